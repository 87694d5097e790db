//! A debug view of the particles: instanced impostor spheres drawn in the `Core3d` main pass,
//! straight from the simulation's GPU buffers, coloured by speed. Add
//! [`FluidParticleRenderPlugin`] next to [`crate::PhaseFluidPlugin`] and give the camera
//! [`FluidParticleView`].

use bevy::{
    core_pipeline::{core_3d::CORE_3D_DEPTH_FORMAT, schedule::Core3d},
    prelude::*,
    render::{
        Render, RenderApp, RenderStartup, RenderSystems,
        extract_component::{ExtractComponent, ExtractComponentPlugin},
        render_resource::*,
        renderer::{RenderContext, RenderDevice, RenderQueue, ViewQuery},
        view::{ExtractedView, Msaa, ViewDepthTexture, ViewTarget},
    },
};
use bytemuck::{Pod, Zeroable};
use std::collections::HashMap;

use crate::gpu::FluidGpu;

pub mod surface;
pub use surface::{
    FluidSurfaceRenderPlugin, FluidSurfaceSettings, FluidSurfaceStats, FluidSurfaceView,
    SurfaceMode,
};

/// Put on a camera to draw the particles it sees.
#[derive(Component, ExtractComponent, Clone, Copy, Debug, Reflect)]
#[reflect(Component)]
pub struct FluidParticleView {
    /// Drawn radius as a fraction of the cell size (0.5 = touching at rest density 8/cell).
    pub radius_cells: f32,
    /// Speed, m/s, at which the colour saturates to white.
    pub speed_scale: f32,
    /// What the colour shows.
    pub color: ParticleColor,
    /// Draw only the sub-grid bubbles (small white spheres), as an overlay on a
    /// [`FluidSurfaceView`] of the same camera: the surfaces leave them out (they are smaller
    /// than a cell), and the translucent liquid is drawn over them.
    pub bubbles_only: bool,
}

/// Colour of the particle view.
#[derive(Reflect, Clone, Copy, Debug, PartialEq)]
pub enum ParticleColor {
    /// Liquid blue → white with speed; ice pale blue.
    Speed,
    /// Blue (cold) → red (hot) between two temperatures, K; ice pale blue-white.
    Temperature {
        /// Temperature drawn blue, K.
        cold: f32,
        /// Temperature drawn red, K.
        hot: f32,
    },
    /// Liquid blue, ice pale, gas grey.
    Phase,
}

impl ParticleColor {
    /// The temperature colour map of [`ParticleColor::Temperature`] at `u` in 0..=1 (cold to
    /// hot), linear RGB: for legends.
    pub fn temperature_ramp(u: f32) -> [f32; 3] {
        let u = u.clamp(0.0, 1.0);
        let (cold, mid, hot) = ([0.1, 0.3, 0.9], [0.9, 0.9, 0.9], [0.9, 0.15, 0.1]);
        let mix =
            |a: [f32; 3], b: [f32; 3], t: f32| std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t);
        mix(
            mix(cold, mid, (2.0 * u).min(1.0)),
            hot,
            (2.0 * u - 1.0).max(0.0),
        )
    }
}

impl Default for FluidParticleView {
    fn default() -> Self {
        Self {
            radius_cells: 0.3,
            speed_scale: 3.0,
            color: ParticleColor::Speed,
            bubbles_only: false,
        }
    }
}

/// Registers the particle view.
pub struct FluidParticleRenderPlugin;

const SHADER: &str = include_str!("../../shaders/render/render_particles.wgsl");

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuParticleView {
    clip_from_world: [[f32; 4]; 4],
    right: [f32; 4],
    up: [f32; 4],
    forward: [f32; 4],
    color: [f32; 4],
}

#[derive(Resource)]
struct ParticleRenderPipeline {
    layout: BindGroupLayoutDescriptor,
    shader: Handle<Shader>,
    specialized: HashMap<(TextureFormat, u32), CachedRenderPipelineId>,
}

#[derive(Component)]
struct ViewParticleDraw {
    bind_group: BindGroup,
    pipeline: CachedRenderPipelineId,
    count: u32,
}

#[derive(Resource, Clone)]
struct ParticleShader(Handle<Shader>);

impl Plugin for FluidParticleRenderPlugin {
    fn build(&self, app: &mut App) {
        let shader = app
            .world_mut()
            .resource_mut::<Assets<Shader>>()
            .add(Shader::from_wgsl(
                SHADER,
                "phasefluid/render_particles.wgsl",
            ));
        app.register_type::<FluidParticleView>()
            .add_plugins(ExtractComponentPlugin::<FluidParticleView>::default());
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .insert_resource(ParticleShader(shader))
            .add_systems(RenderStartup, init_pipeline)
            .add_systems(
                Render,
                prepare_particle_views.in_set(RenderSystems::PrepareBindGroups),
            )
            .add_systems(
                Core3d,
                draw_particles
                    .after(bevy::core_pipeline::core_3d::main_opaque_pass_3d)
                    .before(bevy::core_pipeline::core_3d::main_transparent_pass_3d),
            );
    }
}

fn init_pipeline(mut commands: Commands, shader: Res<ParticleShader>) {
    let entry = |binding: u32, ty: BufferBindingType| BindGroupLayoutEntry {
        binding,
        visibility: ShaderStages::VERTEX,
        ty: BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let ro = BufferBindingType::Storage { read_only: true };
    let layout = BindGroupLayoutDescriptor::new(
        "phasefluid/particle_view",
        &[
            entry(0, BufferBindingType::Uniform),
            entry(1, ro),
            entry(2, ro),
            entry(3, ro),
            entry(4, ro),
        ],
    );
    commands.insert_resource(ParticleRenderPipeline {
        layout,
        shader: shader.0.clone(),
        specialized: HashMap::new(),
    });
}

#[allow(clippy::too_many_arguments)]
fn prepare_particle_views(
    mut commands: Commands,
    mut pipeline: ResMut<ParticleRenderPipeline>,
    cache: Res<PipelineCache>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    gpu: Res<FluidGpu>,
    views: Query<(
        Entity,
        &ExtractedView,
        &ViewTarget,
        &FluidParticleView,
        Option<&Msaa>,
    )>,
) {
    let Some(bufs) = gpu.buffers() else {
        return;
    };
    let h = gpu.cell_size();
    for (entity, view, target, pv, msaa) in views.iter() {
        let samples = msaa.map(|m| m.samples()).unwrap_or(1);
        let key = (target.main_texture_format(), samples);
        let layout = pipeline.layout.clone();
        let shader = pipeline.shader.clone();
        let id = *pipeline.specialized.entry(key).or_insert_with(|| {
            queue_view_pipeline(
                &cache,
                "phasefluid/particle_view",
                layout,
                shader,
                key,
                None,
                None,
            )
        });
        let clip_from_world = view
            .clip_from_world
            .unwrap_or_else(|| view.clip_from_view * view.world_from_view.to_matrix().inverse());
        let rot = view.world_from_view.rotation();
        let u = GpuParticleView {
            clip_from_world: clip_from_world.to_cols_array_2d(),
            right: (rot * Vec3::X).extend(pv.radius_cells * h).to_array(),
            up: (rot * Vec3::Y).extend(pv.speed_scale.max(1e-3)).to_array(),
            forward: (rot * Vec3::NEG_Z)
                .extend(gpu.particle_count() as f32)
                .to_array(),
            color: {
                let mut c = match pv.color {
                    ParticleColor::Speed => [0.0; 4],
                    ParticleColor::Temperature { cold, hot } => {
                        [1.0, cold, hot.max(cold + 1e-3), 0.0]
                    }
                    ParticleColor::Phase => [2.0, 0.0, 0.0, 0.0],
                };
                c[3] = if pv.bubbles_only { 1.0 } else { 0.0 };
                c
            },
        };
        let ubuf = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/particle_view_uniform"),
            size: std::mem::size_of::<GpuParticleView>() as u64,
            usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(&ubuf, 0, bytemuck::bytes_of(&u));
        let bind_group = device.create_bind_group(
            "phasefluid/particle_view",
            &cache.get_bind_group_layout(&pipeline.layout),
            &BindGroupEntries::sequential((
                ubuf.as_entire_binding(),
                bufs.pos.as_entire_binding(),
                bufs.vel.as_entire_binding(),
                bufs.phase.as_entire_binding(),
                bufs.temp.as_entire_binding(),
            )),
        );
        commands.entity(entity).insert(ViewParticleDraw {
            bind_group,
            pipeline: id,
            count: gpu.particle_count(),
        });
    }
}

/// Queue a pipeline that draws into a Core3d view's main texture and depth (reverse-Z, depth
/// written), with entry points `vertex` and `fragment` and no vertex buffers.
pub(crate) fn queue_view_pipeline(
    cache: &PipelineCache,
    label: &'static str,
    layout: BindGroupLayoutDescriptor,
    shader: Handle<Shader>,
    (format, samples): (TextureFormat, u32),
    blend: Option<BlendState>,
    cull_mode: Option<Face>,
) -> CachedRenderPipelineId {
    cache.queue_render_pipeline(RenderPipelineDescriptor {
        label: Some(label.into()),
        layout: vec![layout],
        vertex: VertexState {
            shader: shader.clone(),
            entry_point: Some("vertex".into()),
            ..default()
        },
        fragment: Some(FragmentState {
            shader,
            entry_point: Some("fragment".into()),
            targets: vec![Some(ColorTargetState {
                format,
                blend,
                write_mask: ColorWrites::ALL,
            })],
            ..default()
        }),
        primitive: PrimitiveState {
            cull_mode,
            ..default()
        },
        depth_stencil: Some(DepthStencilState {
            format: CORE_3D_DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            // Bevy uses reverse-Z
            depth_compare: Some(CompareFunction::GreaterEqual),
            stencil: default(),
            bias: default(),
        }),
        multisample: MultisampleState {
            count: samples,
            ..default()
        },
        ..default()
    })
}

fn draw_particles(
    view: ViewQuery<(&ViewTarget, &ViewDepthTexture, &ViewParticleDraw)>,
    cache: Res<PipelineCache>,
    mut ctx: RenderContext,
) {
    let (target, depth, draw) = view.into_inner();
    let Some(pipeline) = cache.get_render_pipeline(draw.pipeline) else {
        return;
    };
    if draw.count == 0 {
        return;
    }
    let mut pass = ctx
        .command_encoder()
        .begin_render_pass(&RenderPassDescriptor {
            label: Some("phasefluid/particle_view"),
            color_attachments: &[Some(target.get_color_attachment())],
            depth_stencil_attachment: Some(depth.get_attachment(StoreOp::Store)),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, &draw.bind_group, &[]);
    pass.draw(0..6, 0..draw.count);
}
