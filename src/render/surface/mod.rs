//! The liquid and ice surfaces, extracted on the GPU and drawn in the `Core3d` main pass.
//!
//! Each frame the simulation stepped, `shaders/render/surface_extract.wgsl` splats the liquid and
//! the ice particles onto a render grid [`FluidSurfaceSettings::subdivisions`] times finer
//! than the simulation's, and runs marching tetrahedra on each phase's 0.5 volume-fraction
//! level. `shaders/render/render_surface.wgsl` draws the triangles straight from the GPU buffer with
//! one indirect draw per phase: ice as a pale translucent solid (so it visibly shrinks as it
//! melts and grows as it freezes), liquid as a translucent tinted surface with Fresnel
//! reflection. Both are depth-tested against the game's opaque geometry, after Bevy's opaque
//! pass and before its transparent pass, so they compose with the game's camera, MSAA and
//! post-processing.
//!
//! Add [`FluidSurfaceRenderPlugin`] next to [`crate::PhaseFluidPlugin`] and put
//! [`FluidSurfaceView`] on a camera. Triangle counts and the GPU time of the extraction and of
//! the draw arrive in [`FluidSurfaceStats`].
//!
//! Gas is phase 2 in the particle buffer and is skipped here; the bubble renderer (instanced
//! spheres for sub-grid bubbles, a third field for grid bubbles) slots in beside the ice
//! field when the gas phase lands.

use bevy::{
    asset::RenderAssetUsages,
    core_pipeline::schedule::Core3d,
    prelude::*,
    render::{
        Render, RenderApp, RenderStartup, RenderSystems,
        extract_component::{ExtractComponent, ExtractComponentPlugin},
        extract_resource::{ExtractResource, ExtractResourcePlugin},
        gpu_readback::{Readback, ReadbackComplete},
        render_asset::RenderAssets,
        render_resource::*,
        renderer::{
            RenderContext, RenderDevice, RenderGraph, RenderGraphSystems, RenderQueue, ViewQuery,
        },
        storage::{GpuShaderBuffer, ShaderBuffer},
        view::{ExtractedView, Msaa, ViewDepthTexture, ViewTarget},
    },
};
use bytemuck::{Pod, Zeroable};
use std::{
    collections::HashMap,
    sync::{
        Arc,
        atomic::{AtomicU64, Ordering},
    },
};
use wgpu::{
    ComputePassTimestampWrites, QuerySet, QuerySetDescriptor, QueryType, RenderPassTimestampWrites,
};

mod gpu;

use gpu::{
    SurfaceGpu, draw_surface, extract_surface, init_surface, prepare_surface, prepare_surface_views,
};

use crate::{
    domain::PARTICLES_PER_CELL_AXIS,
    gpu::{FluidGpu, FluidRenderSystems, FluidShared},
};

/// Put on a camera to draw the liquid and ice surfaces it sees.
#[derive(Component, ExtractComponent, Clone, Copy, Debug, Reflect)]
#[reflect(Component)]
pub struct FluidSurfaceView {
    /// Shaded surfaces, or flat phase colours.
    pub mode: SurfaceMode,
    /// Liquid tint (linear RGB) and its opacity seen face-on (alpha); grazing views reflect more.
    pub liquid: LinearRgba,
    /// Ice colour (linear RGB) and opacity (alpha).
    pub ice: LinearRgba,
    /// Direction towards the key light, world space (used when `scene_light` is off or the
    /// world has no `DirectionalLight`).
    pub light_direction: Vec3,
    /// Light the surfaces with the game's first `DirectionalLight` (its direction, and its
    /// illuminance relative to 10 klx as the intensity).
    pub scene_light: bool,
    /// Key light intensity (1 = full).
    pub light_intensity: f32,
    /// Draw the domain's floor as a grey checkerboard (for views without scenery of their
    /// own, such as the headless frames; a game usually has its own floor).
    pub floor: bool,
}

impl Default for FluidSurfaceView {
    fn default() -> Self {
        Self {
            mode: SurfaceMode::Shaded,
            liquid: LinearRgba::new(0.03, 0.22, 0.45, 0.62),
            ice: LinearRgba::new(0.80, 0.90, 0.97, 0.82),
            light_direction: Vec3::new(0.4, 1.0, 0.6),
            scene_light: true,
            light_intensity: 1.0,
            floor: false,
        }
    }
}

/// What the surface view shows.
#[derive(Reflect, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SurfaceMode {
    /// Translucent shaded liquid and ice.
    #[default]
    Shaded,
    /// Opaque flat colours: liquid blue, ice white (a debug view; also what the tests read).
    Phase,
}

/// How finely the surfaces are extracted.
#[derive(Resource, ExtractResource, Clone, Copy, Debug, PartialEq, Reflect)]
#[reflect(Resource)]
pub struct FluidSurfaceSettings {
    /// Render-grid nodes per simulation cell along each axis (1..=4).
    pub subdivisions: u32,
    /// Kernel radius in particle spacings (larger: smoother, rounder surface).
    pub smoothing: f32,
    /// Largest render grid, nodes; `subdivisions` is lowered to stay under it.
    pub max_nodes: u32,
    /// Volume fraction drawn as the surface (0.5: half full; lower keeps thin sheets and
    /// small drops joined at the price of a slightly fuller bulk).
    pub iso: f32,
}

impl Default for FluidSurfaceSettings {
    fn default() -> Self {
        Self {
            subdivisions: 2,
            smoothing: 2.0,
            max_nodes: 4_500_000,
            iso: 0.35,
        }
    }
}

/// What the surface renderer last produced (one or two frames late, like [`crate::FluidStats`]).
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct FluidSurfaceStats {
    /// Liquid surface triangles.
    pub liquid_triangles: u32,
    /// Ice surface triangles.
    pub ice_triangles: u32,
    /// The triangle buffer was full and the surface is incomplete (raise nothing: lower
    /// `subdivisions`, or report it).
    pub truncated: bool,
    /// GPU time of the last extraction (splat + marching tetrahedra), ms; `None` without
    /// timestamp queries.
    pub extract_ms: Option<f32>,
    /// GPU time of the last surface draw of one view, ms; `None` without timestamp queries.
    pub draw_ms: Option<f32>,
    /// Render-grid nodes per simulation cell in use.
    pub subdivisions: u32,
}

/// Frames in which a surface was drawn (shared by both worlds; the headless capture waits
/// for the first).
#[derive(Resource, Clone, Default)]
pub struct FluidSurfaceFrames(pub Arc<AtomicU64>);

impl FluidSurfaceFrames {
    /// Surface draws recorded so far.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// Registers the surface renderer.
pub struct FluidSurfaceRenderPlugin;

const EXTRACT_SHADER: &str = include_str!("../../../shaders/render/surface_extract.wgsl");
const DRAW_SHADER: &str = include_str!("../../../shaders/render/render_surface.wgsl");
const READBACK_SIZE: u64 = 64;
/// Three vertices of one vec4 each (position, packed normal).
const TRIANGLE_BYTES: u64 = 48;

#[derive(Resource, ExtractResource, Clone)]
struct SurfaceReadback(Handle<ShaderBuffer>);

/// The game's key light: direction towards it and relative intensity.
#[derive(Resource, ExtractResource, Clone, Copy, Default)]
struct SceneKeyLight(Option<(Vec3, f32)>);

fn find_key_light(
    lights: Query<(&bevy::light::DirectionalLight, &GlobalTransform)>,
    mut key: ResMut<SceneKeyLight>,
) {
    let found = lights.iter().next().map(|(l, t)| {
        // a directional light shines along its forward axis
        (
            -t.forward().as_vec3(),
            (l.illuminance / 10_000.0).clamp(0.2, 2.0),
        )
    });
    if key.0 != found {
        key.0 = found;
    }
}

#[derive(Resource, Clone)]
struct SurfaceShaders {
    extract: Handle<Shader>,
    draw: Handle<Shader>,
}

impl Plugin for FluidSurfaceRenderPlugin {
    fn build(&self, app: &mut App) {
        let mut shaders = app.world_mut().resource_mut::<Assets<Shader>>();
        let extract = shaders.add(Shader::from_wgsl(
            EXTRACT_SHADER,
            "phasefluid/surface_extract.wgsl",
        ));
        let draw = shaders.add(Shader::from_wgsl(
            DRAW_SHADER,
            "phasefluid/render_surface.wgsl",
        ));
        let mut rb =
            ShaderBuffer::with_size(READBACK_SIZE as usize, RenderAssetUsages::RENDER_WORLD);
        rb.buffer_description.usage |= BufferUsages::COPY_SRC | BufferUsages::COPY_DST;
        let handle = app
            .world_mut()
            .resource_mut::<Assets<ShaderBuffer>>()
            .add(rb);
        let frames = FluidSurfaceFrames::default();
        app.register_type::<FluidSurfaceView>()
            .register_type::<FluidSurfaceSettings>()
            .init_resource::<FluidSurfaceSettings>()
            .init_resource::<FluidSurfaceStats>()
            .insert_resource(SurfaceReadback(handle.clone()))
            .init_resource::<SceneKeyLight>()
            .add_systems(PostUpdate, find_key_light)
            .insert_resource(frames.clone())
            .add_plugins((
                ExtractComponentPlugin::<FluidSurfaceView>::default(),
                ExtractResourcePlugin::<FluidSurfaceSettings>::default(),
                ExtractResourcePlugin::<SurfaceReadback>::default(),
                ExtractResourcePlugin::<SceneKeyLight>::default(),
            ));
        app.world_mut()
            .spawn((
                Name::new("phasefluid/surface_readback"),
                Readback::buffer(handle),
            ))
            .observe(
                |e: On<ReadbackComplete>,
                 mut stats: ResMut<FluidSurfaceStats>,
                 shared: Res<FluidShared>| {
                    let period = shared.0.lock().ok().and_then(|s| s.timestamp_period_ns);
                    if let Some(s) = decode(&e.data, period) {
                        if s.truncated && !stats.truncated {
                            warn!(
                                "phasefluid: the surface has more triangles than its buffer \
                                 holds and is drawn incomplete; lower \
                                 FluidSurfaceSettings::subdivisions"
                            );
                        }
                        *stats = s;
                    }
                },
            );
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .insert_resource(SurfaceShaders { extract, draw })
            .insert_resource(frames)
            .init_resource::<SurfaceGpu>()
            .add_systems(RenderStartup, init_surface)
            .add_systems(
                Render,
                (
                    prepare_surface
                        .in_set(RenderSystems::PrepareResources)
                        .after(FluidRenderSystems::Prepare),
                    prepare_surface_views.in_set(RenderSystems::PrepareBindGroups),
                ),
            )
            .add_systems(
                RenderGraph,
                extract_surface
                    .in_set(RenderGraphSystems::Render)
                    .after(FluidRenderSystems::Dispatch)
                    .before(bevy::core_pipeline::schedule::camera_driver),
            )
            .add_systems(
                Core3d,
                draw_surface
                    .after(bevy::core_pipeline::core_3d::main_opaque_pass_3d)
                    // the particle view's opaque spheres first (the bubble overlay), so the
                    // translucent surfaces blend over them
                    .after(super::draw_particles)
                    .before(bevy::core_pipeline::core_3d::main_transparent_pass_3d),
            );
    }
}

/// Layout of the readback buffer, bytes: 0 triangles written (liquid, ice: u32), 8 their
/// capacities, 16 extraction timestamps (2 × u64), 32 draw timestamps, 48 subdivisions.
fn decode(data: &[u8], period_ns: Option<f32>) -> Option<FluidSurfaceStats> {
    if data.len() < 52 {
        return None;
    }
    let u = |i: usize| u32::from_le_bytes(data[4 * i..4 * i + 4].try_into().unwrap_or_default());
    let t = |i: usize| u64::from_le_bytes(data[8 * i..8 * i + 8].try_into().unwrap_or_default());
    let caps = (u(2), u(3));
    let span = |a: u64, b: u64| {
        period_ns
            .filter(|_| b > a && a > 0)
            .map(|p| ((b - a) as f64 * p as f64 * 1e-6) as f32)
    };
    Some(FluidSurfaceStats {
        liquid_triangles: u(0).min(caps.0),
        ice_triangles: u(1).min(caps.1),
        truncated: u(0) > caps.0 || u(1) > caps.1,
        extract_ms: span(t(2), t(3)),
        draw_ms: span(t(4), t(5)),
        subdivisions: u(12),
    })
}
