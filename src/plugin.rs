//! The entry points: [`PhaseFluidPlugin`] (everything, one line) and the plugin group
//! [`PhaseFluidPlugins`] (the core plus one plugin per feature, each of which can be
//! disabled).

use bevy::{app::PluginGroupBuilder, prelude::*};

use crate::{
    gas::GasPlugin,
    heat::{HeatEmitter, HeatPlugin},
    ice::{IceBody, IcePlugin},
    liquid::LiquidPlugin,
    settings::PhaseFluidSettings,
    sim::{
        CorePlugin,
        domain::{FluidSpawner, SpawnPhase},
        registry::FluidRegistry,
        stats::FluidDiagnostics,
    },
};

/// The whole simulation: `app.add_plugins(PhaseFluidPlugin)`. The same as
/// [`PhaseFluidPlugins`] with every feature on. Settings come from the
/// [`PhaseFluidSettings`] resource, if the app has one, else from its defaults.
#[derive(Default, Clone, Copy)]
pub struct PhaseFluidPlugin;

impl Plugin for PhaseFluidPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins(PhaseFluidPlugins);
    }
}

/// The plugin group, in the manner of avian's `PhysicsPlugins`:
///
/// | plugin | what it adds |
/// |---|---|
/// | [`CorePlugin`] | domain, particles, sort, spawning, statistics, readback, the shared CG |
/// | [`LiquidPlugin`] | FLIP/PIC transfer, pressure, extrapolation, advection, walls, position correction |
/// | [`HeatPlugin`] | heat transfer, latent-heat melting and freezing, [`HeatEmitter`]s |
/// | [`IcePlugin`] | [`IceBody`]s, fixed or in two-way rigid coupling, frozen-liquid collection |
/// | [`GasPlugin`] | bubbles (gas particles in the two-phase solve), bursting at the surface |
///
/// ```no_run
/// use bevy::prelude::*;
/// use phasefluid::prelude::*;
///
/// // without heat: temperatures stay as spawned, and a HeatEmitter is reported as an error
/// App::new().add_plugins((DefaultPlugins, PhaseFluidPlugins.build().disable::<HeatPlugin>()));
/// ```
#[derive(Default, Clone, Copy)]
pub struct PhaseFluidPlugins;

/// The group's features, each once: its plugin and the function with which its plugin
/// registers shaders, kernels and stages (so the registry can also be built without an app,
/// [`crate::sim::registry::full_registry`]).
macro_rules! features {
    ($($plugin:expr => $register:path),* $(,)?) => {
        impl PluginGroup for PhaseFluidPlugins {
            fn build(self) -> PluginGroupBuilder {
                PluginGroupBuilder::start::<Self>()$(.add($plugin))*
            }
        }

        /// Every feature's registration, in the group's order.
        pub(crate) const REGISTRATIONS: &[fn(&mut FluidRegistry)] = &[$($register),*];
    };
}

features! {
    CorePlugin::default() => crate::sim::register_core,
    LiquidPlugin => crate::liquid::stages::register,
    HeatPlugin => crate::heat::stages::register,
    IcePlugin => crate::ice::stages::register,
    GasPlugin => crate::gas::stages::register,
}

impl PhaseFluidPlugins {
    /// The group with initial settings (used when the app has no [`PhaseFluidSettings`]
    /// resource yet); features can still be disabled on the returned builder.
    pub fn with_settings(settings: PhaseFluidSettings) -> PluginGroupBuilder {
        Self.build().set(CorePlugin {
            settings: Some(settings),
        })
    }
}

/// `PostUpdate`: report once, by entity, each component that needs a feature the app left
/// out of [`PhaseFluidPlugins`]; nothing is simulated for it.
pub(crate) fn report_disabled_features(
    registry: Option<Res<crate::sim::registry::Registry>>,
    emitters: Query<Entity, Added<HeatEmitter>>,
    bodies: Query<Entity, Added<IceBody>>,
    spawners: Query<(Entity, &FluidSpawner), Added<FluidSpawner>>,
    mut diag: ResMut<FluidDiagnostics>,
) {
    let Some(registry) = registry else {
        return;
    };
    let has = |f: &str| registry.features.iter().any(|x| *x == f);
    let report =
        |diag: &mut FluidDiagnostics, e: Entity, what: &str, feature: &str, plugin: &str| {
            diag.error(format!(
                "{what} on entity {e}: needs the {feature} feature, which this app disabled \
             ({plugin} is not in PhaseFluidPlugins); add {plugin}, or remove the {what}"
            ));
        };
    if !has("heat") {
        for e in &emitters {
            report(&mut diag, e, "HeatEmitter", "heat", "HeatPlugin");
        }
    }
    if !has("ice") {
        for e in &bodies {
            report(&mut diag, e, "IceBody", "ice", "IcePlugin");
        }
    }
    if !has("gas") {
        for (e, s) in &spawners {
            if s.phase == SpawnPhase::Gas {
                report(&mut diag, e, "gas FluidSpawner", "gas", "GasPlugin");
            }
        }
    }
    if !has("liquid") {
        for (e, s) in &spawners {
            if s.phase == SpawnPhase::Liquid {
                report(
                    &mut diag,
                    e,
                    "liquid FluidSpawner",
                    "liquid",
                    "LiquidPlugin",
                );
            }
        }
    }
}
