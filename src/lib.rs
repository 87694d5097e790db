//! # phasefluid
//!
//! Heat-driven solid–liquid–gas fluids for Bevy, after Gao et al., "An efficient heat-based
//! model for solid-liquid-gas phase transition and dynamic interaction" (Graphical Models
//! 2017). Everything per particle and per cell runs in WGSL compute shaders; the CPU only
//! plans and reads back small statistics asynchronously.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use phasefluid::prelude::*;
//!
//! fn setup(mut commands: Commands) {
//!     commands.spawn(FluidDomain::new(Vec3::new(1.0, 0.5, 0.5), 1.0 / 32.0, 200_000));
//!     commands.spawn((FluidSpawner::liquid_box(Vec3::new(0.2, 0.2, 0.25)), Transform::from_xyz(0.2, 0.2, 0.25)));
//! }
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, PhaseFluidPlugin))
//!     .add_systems(Startup, setup)
//!     .run();
//! ```
//!
//! `PhaseFluidPlugin` is the plugin group [`PhaseFluidPlugins`] with every feature on; the
//! group lets a game leave a feature out (`PhaseFluidPlugins.build().disable::<HeatPlugin>()`)
//! or start from its own settings (`PhaseFluidPlugins::with_settings(…)`). Each feature lives
//! in its own module ([`liquid`], [`heat`], [`ice`], [`gas`]) on the core ([`sim`]) and the shared
//! [`solver`]; `docs/ARCHITECTURE.md` is the map.
//!
//! | feature | status |
//! |---|---|
//! | FLIP/PIC liquid (α = 0.95), MAC grid, GPU PCG pressure (multigrid V-cycle; each substep starts from the last one's pressure), CFL substeps | yes |
//! | deterministic particle-to-grid (fixed-point atomics) | yes |
//! | work only where matter is: idle stages skipped, the CG and the multigrid's levels on the tiles that hold unknowns, each substep's grid passes on the tiles near particles (`docs/ARCHITECTURE.md`, "Grid tiles") | yes, with the once-a-frame stages (heat, position correction, statistics) on the last substep's tiles; the gas's once-a-frame stages still cover the whole grid |
//! | position correction by implicit density projection | yes: after every substep, in two over-relaxed passes; the peer dam break loses at most 0.2 % of its volume |
//! | open and closed walls, GPU spawning, capacity clamping | yes |
//! | RON scenes as Bevy assets, headless runner (`phasefluid run/validate/bench`) | yes |
//! | heat transfer (implicit CG), latent-heat melting/freezing, heat emitters, static ice | yes |
//! | ice from meshes (`IceMesh`), frozen liquid collected in a `FrozenIce` body | yes |
//! | dynamic ice rigid bodies (two-way coupling through the pressure solve) | yes; floats (`ice-float`), rises from under water and from lying on a floor, but `ice-drop` fails (plunge, tilt, floor contact from 100 mm; docs/ICE_FLOAT_EXPERIMENTS.md) |
//! | MultiFLIP gas at 1000:1, bubbles that burst at free air (`docs/GAS.md`) | first part: bubbles break up as they rise |
//! | dissolved air (Henry's law), boiling, nucleation and seeding, condensation, `GasInjector` (`docs/GAS.md`) | yes; ice in the boiling pot does not stop the boil (at heat ×5000 the block melts within 0.4 s and the surface vapour dips by a fifth: docs/GAS.md) |
//! | sub-grid bubbles with buoyancy, drag and the IISPH pressure between them, two-way, joining large bubbles (`materials.subgrid_bubbles`, `docs/GAS.md`) | yes |
//! | thermal buoyancy: warm liquid rises, cold sinks (`materials.thermal_buoyancy`, water's density law; validation `lock-exchange`) | yes; off by default |
#![warn(missing_docs)]

pub mod gas;
pub mod headless;
pub mod heat;
pub mod ice;
#[cfg(feature = "inspector")]
pub mod inspector;
pub mod liquid;
pub mod mesh;
mod plugin;
pub mod render;
pub mod scene;
pub mod settings;
pub mod sim;
pub mod solver;
#[cfg(feature = "runner")]
pub mod validate;

pub use plugin::{PhaseFluidPlugin, PhaseFluidPlugins};
pub use sim::{domain, gpu, stats};

use bevy::prelude::*;

/// The types a game needs.
pub mod prelude {
    pub use crate::{
        FluidSystems, PhaseFluidPlugin, PhaseFluidPlugins,
        gas::GasPlugin,
        heat::{EmitterRegion, HeatEmitter, HeatOutput, HeatPlugin, WallSide},
        ice::{IceBody, IceBodyState, IceMotion, IcePlugin},
        liquid::LiquidPlugin,
        render::{
            FluidParticleRenderPlugin, FluidParticleView, FluidSurfaceRenderPlugin,
            FluidSurfaceSettings, FluidSurfaceStats, FluidSurfaceView, ParticleColor, SurfaceMode,
        },
        scene::{FluidScene, FluidSceneRoot},
        settings::{PhaseFluidSettings, Preconditioner},
        sim::{
            CorePlugin,
            domain::{
                FluidDomain, FluidSpawner, Materials, SpawnMode, SpawnPhase, SpawnShape, WallKind,
                Walls,
            },
            stats::{FluidDiagnostics, FluidStats},
        },
    };
}

/// Main-world system sets, run in `PostUpdate` in this order.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FluidSystems {
    /// Validate the domain and settings; rebuild the GPU state when the domain changes;
    /// bodies take the latest read-back states.
    Configure,
    /// Turn [`domain::FluidSpawner`]s, then the features' bodies, into GPU spawn commands.
    Spawn,
    /// Hand the frame (the core's part, then each feature's) to the render world.
    Publish,
}
