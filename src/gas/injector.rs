//! [`GasInjector`]: a source of bubbles (paper Fig. 5 and 10), as an ECS component and a
//! scene body. It releases gas at a volume rate, with an initial velocity, from a box or a
//! sphere, through the core's continuous spawning (a gas [`FluidSpawner`] it keeps on its own
//! entity), so its particles are planned, clamped to capacity and reported like any spawn.

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sim::{
    domain::{FluidSpawner, SpawnMode, SpawnPhase, SpawnShape},
    stats::FluidDiagnostics,
};

/// Where a [`GasInjector`] releases its gas, centred on its `Transform`.
#[derive(Reflect, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum InjectorRegion {
    /// An axis-aligned box of these half extents, m.
    Box {
        /// Half extent, m.
        half_extents: Vec3,
    },
    /// A sphere of this radius, m.
    Sphere {
        /// Radius, m.
        radius: f32,
    },
}

/// Releases gas (air at `materials.gas_density`, at the air's temperature) into the domain:
/// `rate` cubic metres per second, moving at `velocity`, from `region`. Switch it with
/// `enabled`. Needs the gas feature ([`crate::gas::GasPlugin`]).
#[derive(Component, Reflect, Clone, Debug, PartialEq)]
#[reflect(Component)]
#[require(Transform)]
pub struct GasInjector {
    /// Where the gas appears.
    pub region: InjectorRegion,
    /// Gas volume per second, m³/s.
    pub rate: f32,
    /// Initial velocity of the gas, m/s.
    pub velocity: Vec3,
    /// Releasing now.
    pub enabled: bool,
}

impl GasInjector {
    /// Check the fields; the error names the field and the fix.
    pub fn validate(&self) -> Result<(), String> {
        if !self.rate.is_finite() || self.rate < 0.0 {
            return Err(format!(
                "GasInjector.rate = {}: must be a finite volume rate >= 0 m³/s (a fish-tank bubbler: 1e-5)",
                self.rate
            ));
        }
        if !self.velocity.is_finite() {
            return Err(format!(
                "GasInjector.velocity = {}: must be finite",
                self.velocity
            ));
        }
        match self.region {
            InjectorRegion::Box { half_extents }
                if !half_extents.is_finite() || half_extents.min_element() <= 0.0 =>
            {
                Err(format!(
                    "GasInjector.region.half_extents = {half_extents}: must be > 0"
                ))
            }
            InjectorRegion::Sphere { radius } if !radius.is_finite() || radius <= 0.0 => {
                Err(format!("GasInjector.region.radius = {radius}: must be > 0"))
            }
            _ => Ok(()),
        }
    }

    /// The gas spawner that carries it out, at temperature `air` (K).
    pub fn spawner(&self, air: f32) -> FluidSpawner {
        let shape = match self.region {
            InjectorRegion::Box { half_extents } => SpawnShape::Box { half_extents },
            InjectorRegion::Sphere { radius } => SpawnShape::Sphere { radius },
        };
        FluidSpawner {
            shape,
            temperature: air,
            velocity: self.velocity,
            mode: SpawnMode::Rate {
                volume_per_second: if self.enabled { self.rate } else { 0.0 },
            },
            phase: SpawnPhase::Gas,
            jitter: 0.0,
        }
    }
}

/// Keep each injector's spawner in step with it (inserted when it appears or changes; a bad
/// injector is reported by name and releases nothing until it is fixed).
#[allow(clippy::type_complexity)]
pub(crate) fn sync_injectors(
    mut commands: Commands,
    injectors: Query<(Entity, Ref<GasInjector>, Option<&FluidSpawner>)>,
    active: Res<crate::sim::ActiveDomain>,
    mut diag: ResMut<FluidDiagnostics>,
) {
    let air = active
        .domain
        .as_ref()
        .map_or(293.15, |(d, _)| d.materials.air_temperature);
    for (e, inj, spawner) in injectors.iter() {
        if !inj.is_changed() && spawner.is_some() {
            continue;
        }
        match inj.validate() {
            Ok(()) => {
                commands.entity(e).insert(inj.spawner(air));
            }
            Err(msg) => {
                if inj.is_changed() {
                    diag.error(format!(
                        "{msg}; the injector releases nothing until it is fixed"
                    ));
                }
                commands.entity(e).remove::<FluidSpawner>();
            }
        }
    }
}

/// The injector of a scene body (`None` for every other body).
pub(crate) fn from_scene(body: &crate::scene::SceneBody) -> Option<(GasInjector, Transform)> {
    let crate::scene::SceneBody::GasInjector {
        center,
        size,
        radius,
        rate,
        velocity,
        enabled,
    } = *body
    else {
        return None;
    };
    let region = if radius > 0.0 {
        InjectorRegion::Sphere { radius }
    } else {
        InjectorRegion::Box {
            half_extents: 0.5 * size,
        }
    };
    Some((
        GasInjector {
            region,
            rate,
            velocity,
            enabled,
        },
        Transform::from_translation(center),
    ))
}
