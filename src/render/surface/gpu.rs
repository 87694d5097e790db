//! The surface renderer's GPU side: the render grid's buffers, the extraction compute pass
//! (splat, marching tetrahedra, draw commands) and the per-view draw.

use super::*;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuSurfaceParams {
    origin_h: [f32; 4],
    dims: [u32; 4],
    kernel: [f32; 4],
    caps: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuSurfaceView {
    clip_from_world: [[f32; 4]; 4],
    camera: [f32; 4],
    light: [f32; 4],
    liquid: [f32; 4],
    ice: [f32; 4],
    split: [u32; 4],
    floor_min: [f32; 4],
    floor_max: [f32; 4],
}

#[derive(Resource)]
pub(super) struct SurfacePipelines {
    compute_layout: BindGroupLayoutDescriptor,
    draw_layout: BindGroupLayoutDescriptor,
    splat: CachedComputePipelineId,
    extract: CachedComputePipelineId,
    finish: CachedComputePipelineId,
    draw_shader: Handle<Shader>,
    draw: HashMap<(TextureFormat, u32), CachedRenderPipelineId>,
}

/// The render grid's buffers, rebuilt when the domain or the resolution changes.
pub(super) struct SurfaceBuffers {
    key: (u64, [u32; 3], u32),
    params: Buffer,
    field: Buffer,
    verts: Buffer,
    counters: Buffer,
    draws: Buffer,
    group: BindGroup,
    caps: [u32; 2],
    /// domain box (min, max), m
    bounds: (Vec3, Vec3),
    /// floor checker square, m
    checker: f32,
    field_bytes: u64,
    particles: u32,
    timestamps: Option<(QuerySet, Buffer)>,
}

type SurfaceState = (u64, u32, u32, [u32; 3]);

#[derive(Resource, Default)]
pub(super) struct SurfaceGpu {
    buffers: Option<SurfaceBuffers>,
    /// (generation, steps, particles, settings) of the last extraction recorded
    last: Option<SurfaceState>,
    /// ... and of this frame
    now: Option<SurfaceState>,
    /// Extract this frame.
    run: bool,
    subdivisions: u32,
}

pub(super) fn init_surface(
    mut commands: Commands,
    shaders: Res<SurfaceShaders>,
    cache: Res<PipelineCache>,
) {
    let buf = |binding: u32, ty: BufferBindingType, vis: ShaderStages| BindGroupLayoutEntry {
        binding,
        visibility: vis,
        ty: BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let c = ShaderStages::COMPUTE;
    let ro = BufferBindingType::Storage { read_only: true };
    let rw = BufferBindingType::Storage { read_only: false };
    let compute_layout = BindGroupLayoutDescriptor::new(
        "phasefluid/surface_extract",
        &[
            buf(0, BufferBindingType::Uniform, c),
            buf(1, ro, c),
            buf(2, ro, c),
            buf(3, rw, c),
            buf(4, rw, c),
            buf(5, rw, c),
            buf(6, rw, c),
        ],
    );
    let vf = ShaderStages::VERTEX | ShaderStages::FRAGMENT;
    let draw_layout = BindGroupLayoutDescriptor::new(
        "phasefluid/surface_draw",
        &[
            buf(0, BufferBindingType::Uniform, vf),
            buf(1, ro, ShaderStages::VERTEX),
        ],
    );
    let queue = |entry: &'static str| {
        cache.queue_compute_pipeline(ComputePipelineDescriptor {
            label: Some(format!("phasefluid/surface_extract/{entry}").into()),
            layout: vec![compute_layout.clone()],
            shader: shaders.extract.clone(),
            entry_point: Some(entry.into()),
            zero_initialize_workgroup_memory: true,
            ..default()
        })
    };
    commands.insert_resource(SurfacePipelines {
        splat: queue("splat"),
        extract: queue("extract"),
        finish: queue("finish"),
        compute_layout,
        draw_layout,
        draw_shader: shaders.draw.clone(),
        draw: HashMap::new(),
    });
}

fn buffer(device: &RenderDevice, label: &'static str, size: u64, usage: BufferUsages) -> Buffer {
    device.create_buffer(&BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage,
        mapped_at_creation: false,
    })
}

#[allow(clippy::too_many_arguments)]
pub(super) fn prepare_surface(
    mut surface: ResMut<SurfaceGpu>,
    pipes: Option<Res<SurfacePipelines>>,
    gpu: Res<FluidGpu>,
    settings: Option<Res<FluidSurfaceSettings>>,
    views: Query<&FluidSurfaceView>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    cache: Res<PipelineCache>,
    shared: Res<FluidShared>,
) {
    surface.run = false;
    let (Some(pipes), Some(bufs)) = (pipes, gpu.buffers()) else {
        return;
    };
    if views.is_empty() {
        return;
    }
    let settings = settings.map(|s| *s).unwrap_or_default();
    let p = gpu.params();
    let sim = [p.dims[0], p.dims[1], p.dims[2]];
    let h = p.origin_h[3];
    // nodes from one spacing outside the walls to one outside the far walls
    let nodes_for = |f: u32| sim.map(|n| n * f + 3);
    let mut f = settings.subdivisions.clamp(1, 4);
    while f > 1
        && nodes_for(f).iter().map(|&n| n as u64).product::<u64>() > settings.max_nodes as u64
    {
        f -= 1;
    }
    let dims = nodes_for(f);
    let nodes: u64 = dims.iter().map(|&n| n as u64).product();
    let key = (gpu.generation(), dims, f);
    if surface.buffers.as_ref().is_none_or(|b| b.key != key) {
        // Triangles: marching tetrahedra makes ~10 per surface cube; room for a liquid surface
        // twice the area of the box's walls, and as much ice (freezing.ron covers the floor
        // with ice: 412k triangles overflowed a third of it).
        let area = (dims[0] * dims[1] + dims[1] * dims[2] + dims[2] * dims[0]) as u64;
        let cap = (area * 24).clamp(65_536, 4_000_000);
        let max_binding = shared.0.lock().map(|s| s.max_binding).unwrap_or(u64::MAX);
        let cap = cap.min(max_binding / (TRIANGLE_BYTES * 2)) as u32;
        let caps = [cap, cap];
        let storage = BufferUsages::STORAGE | BufferUsages::COPY_DST | BufferUsages::COPY_SRC;
        let params = buffer(
            &device,
            "phasefluid/surface_params",
            std::mem::size_of::<GpuSurfaceParams>() as u64,
            BufferUsages::UNIFORM | BufferUsages::COPY_DST | BufferUsages::COPY_SRC,
        );
        let field_bytes = 2 * nodes * 4;
        let field = buffer(&device, "phasefluid/surface_field", field_bytes, storage);
        let verts = buffer(
            &device,
            "phasefluid/surface_vertices",
            (caps[0] + caps[1]) as u64 * TRIANGLE_BYTES,
            storage,
        );
        let counters = buffer(&device, "phasefluid/surface_counters", 16, storage);
        let draws = buffer(
            &device,
            "phasefluid/surface_draws",
            32,
            storage | BufferUsages::INDIRECT,
        );
        let group = device.create_bind_group(
            "phasefluid/surface_extract",
            &cache.get_bind_group_layout(&pipes.compute_layout),
            &BindGroupEntries::sequential((
                params.as_entire_binding(),
                bufs.pos.as_entire_binding(),
                bufs.phase.as_entire_binding(),
                field.as_entire_binding(),
                verts.as_entire_binding(),
                counters.as_entire_binding(),
                draws.as_entire_binding(),
            )),
        );
        let has_timestamps = shared
            .0
            .lock()
            .map(|s| s.timestamp_period_ns.is_some())
            .unwrap_or(false)
            && device.features().contains(WgpuFeatures::TIMESTAMP_QUERY);
        let timestamps = has_timestamps.then(|| {
            let set = device.wgpu_device().create_query_set(&QuerySetDescriptor {
                label: Some("phasefluid/surface_timestamps"),
                ty: QueryType::Timestamp,
                count: 4,
            });
            let resolve = buffer(
                &device,
                "phasefluid/surface_timestamps_resolve",
                512,
                BufferUsages::QUERY_RESOLVE | BufferUsages::COPY_SRC,
            );
            (set, resolve)
        });
        surface.buffers = Some(SurfaceBuffers {
            key,
            params,
            field,
            verts,
            counters,
            draws,
            group,
            caps,
            bounds: (Vec3::ZERO, Vec3::ZERO),
            checker: 1.0,
            field_bytes,
            particles: 0,
            timestamps,
        });
        surface.last = None;
    }
    let surface = &mut *surface;
    let Some(b) = surface.buffers.as_mut() else {
        return;
    };
    let hn = h / f as f32;
    let spacing = h / PARTICLES_PER_CELL_AXIS as f32;
    let liquid_volume = spacing.powi(3);
    // every particle has the same mass: ice (lighter) takes more room
    let ice_ratio = if p.rigid[0] > 0.0 { p.rigid[0] } else { 0.917 };
    let origin = Vec3::new(p.origin_h[0], p.origin_h[1], p.origin_h[2]) - Vec3::splat(hn);
    let n = gpu.particle_count();
    b.particles = n;
    let lo = Vec3::new(p.origin_h[0], p.origin_h[1], p.origin_h[2]);
    b.bounds = (
        lo,
        lo + Vec3::new(sim[0] as f32, sim[1] as f32, sim[2] as f32) * h,
    );
    b.checker = 4.0 * h;
    let params = GpuSurfaceParams {
        origin_h: origin.extend(hn).to_array(),
        dims: [dims[0], dims[1], dims[2], n],
        kernel: [
            settings.smoothing.clamp(1.0, 4.0) * spacing,
            settings.iso.clamp(0.05, 0.95),
            liquid_volume,
            liquid_volume / ice_ratio,
        ],
        caps: [b.caps[0], b.caps[1], f, 0],
    };
    let state = (
        gpu.generation(),
        gpu.steps(),
        n,
        [
            f,
            settings.smoothing.to_bits(),
            settings.iso.to_bits() ^ settings.max_nodes,
        ],
    );
    if surface.last != Some(state) {
        queue.write_buffer(&b.params, 0, bytemuck::bytes_of(&params));
        surface.now = Some(state);
        surface.run = true;
    }
    surface.subdivisions = f;
}

pub(super) fn extract_surface(
    mut ctx: RenderContext,
    mut surface: ResMut<SurfaceGpu>,
    pipes: Option<Res<SurfacePipelines>>,
    cache: Res<PipelineCache>,
    readback: Option<Res<SurfaceReadback>>,
    shader_buffers: Res<RenderAssets<GpuShaderBuffer>>,
) {
    let surface = &mut *surface;
    let (Some(pipes), Some(b)) = (pipes, surface.buffers.as_ref()) else {
        return;
    };
    let (Some(splat), Some(extract), Some(finish)) = (
        cache.get_compute_pipeline(pipes.splat),
        cache.get_compute_pipeline(pipes.extract),
        cache.get_compute_pipeline(pipes.finish),
    ) else {
        return;
    };
    let encoder = ctx.command_encoder();
    if surface.run {
        encoder.clear_buffer(&b.field, 0, Some(b.field_bytes));
        encoder.clear_buffer(&b.counters, 0, None);
        let timestamp_writes = b
            .timestamps
            .as_ref()
            .map(|(set, _)| ComputePassTimestampWrites {
                query_set: set,
                beginning_of_pass_write_index: Some(0),
                end_of_pass_write_index: Some(1),
            });
        {
            let mut pass = encoder.begin_compute_pass(&ComputePassDescriptor {
                label: Some("phasefluid/surface_extract"),
                timestamp_writes,
            });
            pass.set_bind_group(0, &b.group, &[]);
            pass.set_pipeline(splat);
            pass.dispatch_workgroups(b.particles.div_ceil(64).max(1), 1, 1);
            pass.set_pipeline(extract);
            // the kernel strides over the cubes; 4096 groups keep any device busy
            let [x, y, z] = b.key.1;
            let cubes = (x - 1) * (y - 1) * (z - 1);
            pass.dispatch_workgroups(cubes.div_ceil(64).clamp(1, 4096), 2, 1);
            pass.set_pipeline(finish);
            pass.dispatch_workgroups(1, 1, 1);
        }
        surface.last = surface.now;
        if let Some((set, resolve)) = b.timestamps.as_ref() {
            encoder.resolve_query_set(set, 0..2, resolve, 0);
            if let Some(rb) = readback.as_ref().and_then(|r| shader_buffers.get(&r.0)) {
                encoder.copy_buffer_to_buffer(resolve, 0, &rb.buffer, 16, 16);
            }
        }
    }
    if let Some(rb) = readback.as_ref().and_then(|r| shader_buffers.get(&r.0)) {
        encoder.copy_buffer_to_buffer(&b.counters, 0, &rb.buffer, 0, 8);
        // capacities and the subdivision count, for the decoder
        encoder.copy_buffer_to_buffer(&b.params, 48, &rb.buffer, 8, 8);
        encoder.copy_buffer_to_buffer(&b.params, 56, &rb.buffer, 48, 4);
    }
}

#[derive(Component)]
pub(super) struct ViewSurfaceDraw {
    bind_group: BindGroup,
    pipeline: CachedRenderPipelineId,
    floor: bool,
}

#[allow(clippy::too_many_arguments)]
pub(super) fn prepare_surface_views(
    mut commands: Commands,
    pipes: Option<ResMut<SurfacePipelines>>,
    surface: Res<SurfaceGpu>,
    cache: Res<PipelineCache>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    key_light: Option<Res<SceneKeyLight>>,
    views: Query<(
        Entity,
        &ExtractedView,
        &ViewTarget,
        &FluidSurfaceView,
        Option<&Msaa>,
    )>,
) {
    let (Some(mut pipes), Some(b)) = (pipes, surface.buffers.as_ref()) else {
        return;
    };
    for (entity, view, target, sv, msaa) in views.iter() {
        let samples = msaa.map(|m| m.samples()).unwrap_or(1);
        let key = (target.main_texture_format(), samples);
        let layout = pipes.draw_layout.clone();
        let shader = pipes.draw_shader.clone();
        let id = *pipes.draw.entry(key).or_insert_with(|| {
            crate::render::queue_view_pipeline(
                &cache,
                "phasefluid/surface_draw",
                layout,
                shader,
                key,
                Some(BlendState::ALPHA_BLENDING),
                Some(Face::Back),
            )
        });
        let clip_from_world = view
            .clip_from_world
            .unwrap_or_else(|| view.clip_from_view * view.world_from_view.to_matrix().inverse());
        let (light, intensity) = match key_light.as_ref().and_then(|k| k.0) {
            Some((dir, i)) if sv.scene_light => (dir, i * sv.light_intensity.max(0.0)),
            _ => (
                sv.light_direction.normalize_or(Vec3::Y),
                sv.light_intensity.max(0.0),
            ),
        };
        let u = GpuSurfaceView {
            clip_from_world: clip_from_world.to_cols_array_2d(),
            camera: view
                .world_from_view
                .translation()
                .extend(match sv.mode {
                    SurfaceMode::Shaded => 0.0,
                    SurfaceMode::Phase => 1.0,
                })
                .to_array(),
            light: light.extend(intensity).to_array(),
            liquid: sv.liquid.to_f32_array(),
            ice: sv.ice.to_f32_array(),
            split: [3 * b.caps[0], 0, 0, 0],
            floor_min: b.bounds.0.extend(b.checker).to_array(),
            floor_max: b.bounds.1.extend(f32::from(u8::from(sv.floor))).to_array(),
        };
        let ubuf = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/surface_view_uniform"),
            size: std::mem::size_of::<GpuSurfaceView>() as u64,
            usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(&ubuf, 0, bytemuck::bytes_of(&u));
        let bind_group = device.create_bind_group(
            "phasefluid/surface_draw",
            &cache.get_bind_group_layout(&pipes.draw_layout),
            &BindGroupEntries::sequential((ubuf.as_entire_binding(), b.verts.as_entire_binding())),
        );
        commands.entity(entity).insert(ViewSurfaceDraw {
            bind_group,
            pipeline: id,
            floor: sv.floor,
        });
    }
}

pub(super) fn draw_surface(
    view: ViewQuery<(&ViewTarget, &ViewDepthTexture, &ViewSurfaceDraw)>,
    surface: Res<SurfaceGpu>,
    cache: Res<PipelineCache>,
    readback: Option<Res<SurfaceReadback>>,
    shader_buffers: Res<RenderAssets<GpuShaderBuffer>>,
    frames: Res<FluidSurfaceFrames>,
    mut ctx: RenderContext,
) {
    let (target, depth, draw) = view.into_inner();
    let (Some(pipeline), Some(b), true) = (
        cache.get_render_pipeline(draw.pipeline),
        surface.buffers.as_ref(),
        surface.last.is_some(),
    ) else {
        return;
    };
    frames.0.fetch_add(1, Ordering::Relaxed);
    let encoder = ctx.command_encoder();
    {
        let timestamp_writes = b
            .timestamps
            .as_ref()
            .map(|(set, _)| RenderPassTimestampWrites {
                query_set: set,
                beginning_of_pass_write_index: Some(2),
                end_of_pass_write_index: Some(3),
            });
        let mut pass = encoder.begin_render_pass(&RenderPassDescriptor {
            label: Some("phasefluid/surface_draw"),
            color_attachments: &[Some(target.get_color_attachment())],
            depth_stencil_attachment: Some(depth.get_attachment(StoreOp::Store)),
            timestamp_writes,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &draw.bind_group, &[]);
        if draw.floor {
            pass.draw(0..6, 1..2);
        }
        // ice first: the liquid blends over it
        pass.draw_indirect(&b.draws, 16);
        pass.draw_indirect(&b.draws, 0);
    }
    if let Some((set, resolve)) = b.timestamps.as_ref() {
        encoder.resolve_query_set(set, 2..4, resolve, 256);
        if let Some(rb) = readback.as_ref().and_then(|r| shader_buffers.get(&r.0)) {
            encoder.copy_buffer_to_buffer(resolve, 256, &rb.buffer, 32, 16);
        }
    }
}
