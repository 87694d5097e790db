//! Ice: bodies of solid particles, fixed or dynamic. A dynamic body is a rigid body in
//! two-way coupling with the liquid (its velocity comes from the pressure solve, Batty et
//! al. 2007); every body melts particle by particle and grows where liquid freezes onto it.
//!
//! [`IcePlugin`] turns [`IceBody`] entities into GPU body slots ([`plan`]), registers the
//! `rigid` stage and the coupling kernels ([`stages`]), and writes the simulated states
//! back into [`IceBodyState`] and the entity's `Transform`. Culled while a domain has no
//! body.

pub mod plan;
pub mod stages;

use bevy::{
    prelude::*,
    render::{
        Render, RenderApp, RenderSystems,
        extract_resource::{ExtractResource, ExtractResourcePlugin},
    },
};
use serde::{Deserialize, Serialize};

use crate::{
    FluidSystems,
    sim::{
        domain::{FluidSpawner, SpawnMode, SpawnPhase, SpawnShape},
        gpu::{FluidRenderSystems, buffers::GpuBody},
        registry::RegistryAppExt,
    },
};

/// The ice feature. Part of [`crate::PhaseFluidPlugins`]; without it an [`IceBody`] is
/// reported as an error and not spawned.
#[derive(Default)]
pub struct IcePlugin;

impl Plugin for IcePlugin {
    fn build(&self, app: &mut App) {
        stages::register(&mut app.fluid_registry());
        app.register_type::<IceBody>()
            .register_type::<IceBodyState>()
            .init_resource::<plan::PendingBodies>()
            .init_resource::<IceFrame>()
            .add_plugins(ExtractResourcePlugin::<IceFrame>::default())
            .add_systems(
                PostUpdate,
                (
                    // bodies follow the latest readback
                    plan::write_back_bodies.in_set(FluidSystems::Configure),
                    // after the spawners, so particle order is spawners first, then bodies
                    (plan::plan_ice_bodies, plan::reserve_frozen_body)
                        .chain()
                        .in_set(FluidSystems::Spawn)
                        .after(crate::sim::plan_spawns),
                    plan::publish_ice
                        .in_set(FluidSystems::Publish)
                        .after(crate::sim::publish_frame),
                ),
            );
        if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
            render_app
                .init_resource::<stages::IcePlan>()
                .init_resource::<stages::IceUploads>()
                .add_systems(
                    Render,
                    stages::prepare_ice
                        .in_set(FluidRenderSystems::PrepareFeatures)
                        .in_set(RenderSystems::PrepareResources),
                );
        }
    }
}

/// What the main world hands the ice stages each frame.
#[derive(Resource, Clone, Debug, Default, ExtractResource)]
pub struct IceFrame {
    /// Main-world frame number (uploads are taken once per frame).
    pub frame_id: u64,
    /// Domain generation the uploads belong to.
    pub generation: u64,
    /// Initial states of ice bodies created this frame, by slot.
    pub body_writes: Vec<(u32, GpuBody)>,
    /// Run the rigid-body stage (some ice body exists).
    pub rigid: bool,
    /// Couple dynamic ice bodies to the pressure solve (some ice body is dynamic).
    pub coupled: bool,
}

/// How an [`IceBody`] moves.
#[derive(Reflect, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum IceMotion {
    /// Held in place (the paper's ice bunny); it melts or grows where it stands.
    #[default]
    Fixed,
    /// A rigid body in two-way coupling with the liquid: it floats, drifts and turns, and
    /// pushes the liquid back. Its `Transform` follows the simulation.
    Dynamic,
}

/// A body of ice: a box or sphere of solid particles at a temperature, fixed or dynamic.
/// Spawn it with a `Transform` (the shape's centre; the lattice is axis-aligned). Its solid
/// particles carry the body's id: they melt off it one by one, and liquid that freezes next
/// to it joins it. For a dynamic body the plugin writes the simulated position and rotation
/// back to the entity's `Transform` (one or two frames late, by asynchronous readback), and
/// keeps [`IceBodyState`] up to date.
#[derive(Component, Reflect, Clone, Debug, PartialEq)]
#[reflect(Component)]
#[require(Transform)]
pub struct IceBody {
    /// Region filled with ice.
    pub shape: SpawnShape,
    /// Temperature of the ice, K (at most the melting point).
    pub temperature: f32,
    /// Fixed or dynamic.
    pub motion: IceMotion,
}

impl IceBody {
    /// A fixed box of ice at −10 °C.
    pub fn ice_box(half_extents: Vec3) -> Self {
        Self {
            shape: SpawnShape::Box { half_extents },
            temperature: 263.15,
            motion: IceMotion::Fixed,
        }
    }

    /// A fixed sphere of ice at −10 °C.
    pub fn ice_sphere(radius: f32) -> Self {
        Self {
            shape: SpawnShape::Sphere { radius },
            ..Self::ice_box(Vec3::ZERO)
        }
    }

    /// The same body, dynamic.
    pub fn dynamic(mut self) -> Self {
        self.motion = IceMotion::Dynamic;
        self
    }

    /// The equivalent one-off solid spawner (validation and lattice planning).
    pub fn spawner(&self) -> FluidSpawner {
        FluidSpawner {
            shape: self.shape.clone(),
            temperature: self.temperature,
            velocity: Vec3::ZERO,
            mode: SpawnMode::Once,
            phase: SpawnPhase::Solid,
            jitter: 0.0,
        }
    }
}

/// Marks the fixed [`IceBody`] the plugin creates, once a domain holds something colder than
/// the melting point, to collect liquid that freezes away from every other body (within a
/// cell of a body, frozen liquid joins that body instead). Its [`IceBodyState`] reports the
/// frozen mass and particle count. One per domain; it spawns no particles of its own.
#[derive(Component, Reflect, Clone, Copy, Debug, Default, PartialEq)]
#[reflect(Component)]
pub struct FrozenIce;

/// What the simulation says about an [`IceBody`] (inserted by the plugin; one or two frames
/// late).
#[derive(Component, Reflect, Clone, Debug, Default, PartialEq)]
#[reflect(Component)]
pub struct IceBodyState {
    /// GPU body slot.
    pub slot: u32,
    /// Domain generation the body was spawned in.
    pub generation: u64,
    /// Centre of mass when spawned, m.
    pub spawn_center: Vec3,
    /// The entity's transform when spawned.
    pub spawn_transform: Transform,
    /// Mass still frozen, kg.
    pub mass: f32,
    /// Solid particles still in the body.
    pub particles: u32,
    /// Centre of mass, m.
    pub center: Vec3,
    /// Rotation since spawning.
    pub rotation: Quat,
    /// Linear velocity, m/s.
    pub linear_velocity: Vec3,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec3,
}
