//! Statistics that come back from the GPU asynchronously, one row per simulation step.

use bevy::prelude::*;
use std::sync::{Arc, Mutex};

use super::registry::{FluidRegistry, STATS_TIMESTAMP_OFFSET};

/// One simulation step's statistics, as the GPU measured them.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct FluidStatsRow {
    /// Steps completed (frames simulated).
    pub step: u32,
    /// Simulated time, s.
    pub time: f32,
    /// Simulated seconds this frame advanced: `frame_dt`, or less when the frame ran out
    /// of substeps (see `PhaseFluidSettings::keep_real_time`).
    pub dt: f32,
    /// Substeps taken this frame.
    pub substeps: u32,
    /// Particles in the buffers (including outflow).
    pub particles: u32,
    /// Liquid particles.
    pub liquid: u32,
    /// Solid particles.
    pub solid: u32,
    /// Gas particles.
    pub gas: u32,
    /// Gas particles whose bubble burst at the surface (kept, flagged, counted; seeded gas
    /// that burst gave its slot back to the seed pool and is counted in its books).
    pub burst: u32,
    /// Mass of one gas particle, kg.
    pub gas_particle_mass: f32,
    /// Particles that left through open walls (kept, flagged, never silently dropped).
    pub outflow: u32,
    /// Spawn slots refused by the GPU for lack of capacity (cumulative).
    pub rejected: u32,
    /// Liquid volume, m³: Σ over cells of min(ρ/ρ₀, 1)·h³.
    pub volume: f32,
    /// Liquid volume at the 3-cell scale, m³: Σ over cells of (ρ/ρ₀ − max(ρ̄/ρ₀ − 1, 0))·h³,
    /// where ρ̄ is the mean over the 3×3×3 block of cells. It is the particles' mass over ρ₀
    /// less the over-density that extends over a few cells (compression), and does not count
    /// the particles' sampling noise within a cell or two, which `volume` reads as loss: a
    /// lattice jittered by ±0.1 of its spacing reads 0.55 % less `volume`
    /// (docs/benchmarks/volume-experiments.md).
    pub volume_3h: f32,
    /// Large bubbles this frame, after the burst: connected components (6-neighbours) of
    /// cells holding gas and nothing else that are closed off from free air (paper §5.1's
    /// grid bubbles; 0 where the gas stage did not run). Gas particles in cells shared with
    /// liquid are not counted here.
    pub bubbles: u32,
    /// The cells of those bubbles (their volume over h³).
    pub bubble_cells: u32,
    /// Sub-grid bubbles ([`crate::gas::subgrid`]) that moved this frame, counted before any
    /// joined the grid's gas or burst (0 where they are off).
    pub subgrid_bubbles: u32,
    /// Their mean slip against the liquid along −g, m/s (the terminal velocity of their
    /// bubbles once they have settled).
    pub subgrid_slip: f32,
    /// Their mean rise velocity along −g, m/s.
    pub subgrid_rise: f32,
    /// Cells holding at least one particle.
    pub occupied_cells: u32,
    /// Kinetic energy, J.
    pub kinetic_energy: f32,
    /// Largest particle speed, m/s.
    pub max_speed: f32,
    /// Most pressure CG iterations in any substep.
    pub pressure_iterations: u32,
    /// Largest relative pressure residual ‖r‖/‖b‖.
    pub pressure_residual: f32,
    /// Density-correction CG iterations.
    pub density_iterations: u32,
    /// Relative residual of the density-correction solve.
    pub density_residual: f32,
    /// The last substep had to break the CFL bound (max_substeps too small).
    pub cfl_clamped: bool,
    /// Largest x of any liquid particle, measured from the domain's minimum corner, m.
    pub front_x: f32,
    /// Total enthalpy Σ m (l + c (T − T_m)), J, relative to ice at the melting point.
    pub enthalpy: f32,
    /// Mean temperature of liquid particles, K (0 if none).
    pub mean_temp_liquid: f32,
    /// Mean temperature of solid particles, K (0 if none).
    pub mean_temp_solid: f32,
    /// Heat-solve CG iterations (0: the stage did not run).
    pub heat_iterations: u32,
    /// Relative residual of the heat solve.
    pub heat_residual: f32,
    /// Mass of one particle, kg (mass per phase = count × this).
    pub particle_mass: f32,
    /// Σ over particles of stored latent heat / L_f: the liquid fraction in particle units
    /// (a liquid particle counts 1, a half-melted one ½).
    pub latent_particles: f32,
    /// Potential energy −Σ m g·x relative to the domain's minimum corner, J.
    pub potential_energy: f32,
    /// Particles (other than outflow) found outside the domain box.
    pub outside: u32,
    /// With `PhaseFluidSettings::check_finite`: the first stage this frame after which a
    /// NaN or Inf appeared in the particle, grid, solver or body state (`None`: none, or the
    /// check is off).
    pub nonfinite_stage: Option<&'static str>,
    /// Finite checks that ran this frame (0: the check is off).
    pub finite_checks: u32,
    /// Coldest and hottest particle after the step, K (NaN is seen as 0 K; `f32::MAX` and
    /// 0 when there are no particles).
    pub temperature_range: (f32, f32),
    /// Most 4×4×4 tiles any CG solve of this frame worked on (all tiles without culling).
    pub cg_active_blocks: u32,
    /// The substeps' grid passes (transfer normalisation, classification, gravity, pressure
    /// gradient, extrapolation): the most 4×4×4 tiles any substep of this frame worked on,
    /// and the grid's tiles (all of them without culling, and in the first frame).
    pub grid_tiles: (u32, u32),
    /// Optional stages that did work this frame: bit `s` for `stage_names[s]` (`heat` and `rigid`
    /// are the ones that may be culled; see [`FluidStatsRow::ran`]).
    pub stages_run: u32,
    /// GPU milliseconds per stage (summed over substeps), in `stage_names` order; empty when
    /// the device has no timestamp queries.
    pub stage_ms: Vec<f32>,
    /// The registered stages, in recording order (the registry's).
    pub stage_names: Vec<&'static str>,
    /// Ice bodies, by slot.
    pub bodies: Vec<BodyRow>,
    /// The books of dissolved gas and boiling (`None`: the release stage did not run).
    pub gas_books: Option<GasBooks>,
}

/// Where the dissolved air and the vapour are, kg (the release stage's books; see
/// [`crate::gas::boiling`]). Released gas is counted in whole units of a gas particle's mass /
/// 65536: `released = pending + seeded`, exactly.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct GasBooks {
    /// Air still dissolved in the liquid (and in ice frozen from it).
    pub dissolved: f64,
    /// Liquid mass turned into vapour, as the particles book it.
    pub vapour_taken: f64,
    /// Heat stored above the boiling point, J.
    pub stored_heat: f64,
    /// Air the liquid would hold at saturation at its present temperatures.
    pub solubility: f64,
    /// Air and vapour in gas particles, kg (what their books say).
    pub gas_air: f64,
    /// See `gas_air`.
    pub gas_vapour: f64,
    /// Air and vapour in seeded gas particles that left through an open wall.
    pub burst_air: f64,
    /// See `burst_air`.
    pub burst_vapour: f64,
    /// Released by the liquid so far: air, vapour, in units.
    pub released_units: (u64, u64),
    /// Seeded into gas particles so far: air, vapour, in units.
    pub seeded_units: (u64, u64),
    /// Released but not yet seeded (in the cells): air, vapour, in units.
    pub pending_units: (u64, u64),
    /// One unit, kg.
    pub unit_kg: f64,
    /// Slots of the seed pool taken so far (never used before), and the pool's size.
    pub seeded: u32,
    /// See `seeded`.
    pub pool: u32,
    /// Liquid particles whose whole mass became vapour.
    pub evaporated: u32,
    /// Liquid particles that made vapour this frame (the pot is boiling while this stays up).
    pub boiling: u32,
    /// Free slots given back to the pool by seeded gas that burst.
    pub free_returned: u32,
    /// Seeded gas particles that burst (their slots went back to the pool), so far.
    pub gone: u32,
    /// The air and vapour that burst from them, in units.
    pub gone_units: (u64, u64),
    /// Gas particles seeded so far (into new slots and returned ones).
    pub seeds: u32,
    /// Vapour of gas particles condensed back into the liquid so far, in units.
    pub condensed_units: u64,
    /// Vapour waiting in the cells (released, not yet seeded) that condensed, in units.
    pub condensed_pending_units: u64,
    /// Air given back to the cells by gas particles whose vapour all condensed, in units.
    pub returned_air_units: u64,
    /// Seeded gas particles whose vapour all condensed (their slots went back to the pool).
    pub collapsed: u32,
}

impl GasBooks {
    /// Air released by the liquid so far, kg.
    pub fn released_air(&self) -> f64 {
        self.released_units.0 as f64 * self.unit_kg
    }

    /// Vapour made so far, kg.
    pub fn released_vapour(&self) -> f64 {
        self.released_units.1 as f64 * self.unit_kg
    }

    /// Vapour condensed back into the liquid so far (from gas particles and from the cells),
    /// kg.
    pub fn condensed(&self) -> f64 {
        (self.condensed_units + self.condensed_pending_units) as f64 * self.unit_kg
    }

    /// Released air and vapour still in the cells, kg.
    pub fn pending(&self) -> (f64, f64) {
        (
            self.pending_units.0 as f64 * self.unit_kg,
            self.pending_units.1 as f64 * self.unit_kg,
        )
    }
}

/// One ice body's state after a step.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct BodyRow {
    /// GPU slot (spawn order).
    pub slot: u32,
    /// Dynamic (rigid, coupled) rather than fixed.
    pub dynamic: bool,
    /// Solid particles still in the body.
    pub particles: u32,
    /// Frozen mass, kg.
    pub mass: f32,
    /// Centre of mass, m.
    pub center: Vec3,
    /// Rotation since spawning.
    pub rotation: Quat,
    /// Linear velocity, m/s.
    pub linear_velocity: Vec3,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec3,
}

impl FluidStatsRow {
    /// The share of the grid's tiles the substeps' grid passes worked on (`grid_tiles`).
    pub fn grid_fraction(&self) -> f32 {
        self.grid_tiles.0 as f32 / self.grid_tiles.1.max(1) as f32
    }

    /// Liquid mass, kg: its particles, less the mass boiling turned into vapour.
    pub fn liquid_mass(&self) -> f32 {
        let whole = self.liquid as f32 * self.particle_mass;
        match &self.gas_books {
            Some(b) => whole + b.evaporated as f32 * self.particle_mass - b.vapour_taken as f32,
            None => whole,
        }
    }

    /// Whether the optional stage `name` (`"heat"` or `"rigid"`) did work this frame.
    pub fn ran(&self, name: &str) -> bool {
        self.stage_names
            .iter()
            .position(|s| *s == name)
            .is_some_and(|i| self.stages_run & (1 << i) != 0)
    }

    /// GPU ms of the stage `name` this frame (`None` without timestamps).
    pub fn stage(&self, name: &str) -> Option<f32> {
        let i = self.stage_names.iter().position(|s| *s == name)?;
        self.stage_ms.get(i).copied()
    }

    /// Solid mass, kg.
    pub fn solid_mass(&self) -> f32 {
        self.solid as f32 * self.particle_mass
    }

    /// Gas mass in bubbles, kg.
    pub fn gas_mass(&self) -> f32 {
        self.gas as f32 * self.gas_particle_mass
    }

    /// Gas mass that burst into free air, kg (cumulative).
    pub fn burst_mass(&self) -> f32 {
        self.burst as f32 * self.gas_particle_mass
    }

    /// Decode the statistics buffer (see `stats_reduce.wgsl`).
    pub fn decode(
        bytes: &[u8],
        timestamp_period_ns: Option<f32>,
        registry: &FluidRegistry,
    ) -> Option<Self> {
        if bytes.len() < registry.stats_buffer_size() as usize {
            return None;
        }
        let w = |i: usize| {
            u32::from_le_bytes([
                bytes[4 * i],
                bytes[4 * i + 1],
                bytes[4 * i + 2],
                bytes[4 * i + 3],
            ])
        };
        let f = |i: usize| f32::from_bits(w(i));
        let substeps_recorded = w(19);
        let mut stage_ms = Vec::new();
        if let Some(period) = timestamp_period_ns
            && substeps_recorded > 0
        {
            stage_ms = vec![0.0; registry.stages.len()];
            let ts = |q: usize| {
                let o = STATS_TIMESTAMP_OFFSET as usize + 8 * q;
                u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]))
            };
            for (p, stage) in registry
                .pass_layout(substeps_recorded)
                .into_iter()
                .enumerate()
            {
                let (a, b) = (ts(2 * p), ts(2 * p + 1));
                if b >= a {
                    stage_ms[stage] += (b - a) as f32 * period * 1e-6;
                }
            }
        }
        Some(Self {
            step: w(0),
            substeps: w(1),
            particles: w(2),
            liquid: w(3),
            solid: w(4),
            gas: w(5),
            burst: w(37),
            gas_particle_mass: f(38),
            outflow: w(6),
            rejected: w(7),
            time: f(8),
            dt: f(9),
            kinetic_energy: f(10),
            max_speed: f(11),
            volume: f(12),
            volume_3h: f(71),
            bubbles: w(72),
            bubble_cells: w(73),
            subgrid_bubbles: w(81),
            subgrid_slip: w(82) as i32 as f32 * 1e-4 / w(81).max(1) as f32,
            subgrid_rise: w(83) as i32 as f32 * 1e-4 / w(81).max(1) as f32,
            occupied_cells: w(13),
            pressure_iterations: w(14),
            pressure_residual: f(15),
            density_iterations: w(16),
            density_residual: f(17),
            cfl_clamped: w(18) != 0,
            front_x: f(20),
            enthalpy: f(21),
            mean_temp_liquid: f(22),
            mean_temp_solid: f(23),
            heat_iterations: w(24),
            heat_residual: f(25),
            particle_mass: f(26),
            latent_particles: f(27),
            potential_energy: f(29),
            outside: w(30),
            nonfinite_stage: (w(31) != u32::MAX && w(31) > 0).then(|| {
                registry
                    .pass_layout(substeps_recorded)
                    .get(w(31) as usize - 1)
                    .map(|&s| registry.stages[s].name)
                    .unwrap_or("unknown stage")
            }),
            finite_checks: w(32),
            temperature_range: (f(33), f(34)),
            cg_active_blocks: w(35),
            grid_tiles: (w(84), w(85)),
            stages_run: w(36),
            gas_books: (w(39) == w(0) && w(0) > 0).then(|| {
                let u64_at = |i: usize| w(i) as u64 | (w(i + 1) as u64) << 32;
                let unit = f(38) as f64 / crate::gas::boiling::SEED_UNITS as f64;
                GasBooks {
                    dissolved: f(40) as f64,
                    vapour_taken: f(41) as f64,
                    stored_heat: f(42) as f64,
                    solubility: f(43) as f64,
                    gas_air: f(44) as f64,
                    gas_vapour: f(45) as f64,
                    burst_air: f(46) as f64,
                    burst_vapour: f(47) as f64,
                    released_units: (u64_at(48), u64_at(50)),
                    seeded_units: (u64_at(52), u64_at(54)),
                    pending_units: (u64_at(56), u64_at(58)),
                    unit_kg: unit,
                    seeded: w(60),
                    pool: w(61),
                    evaporated: w(62),
                    boiling: w(63),
                    free_returned: w(64),
                    gone: w(65),
                    gone_units: (u64_at(66), u64_at(68)),
                    seeds: w(70),
                    condensed_units: u64_at(74),
                    returned_air_units: u64_at(76),
                    collapsed: w(78),
                    condensed_pending_units: u64_at(79),
                }
            }),
            bodies: (0..w(28).min(super::gpu::buffers::MAX_BODIES as u32))
                .map(|b| {
                    let o = registry.stats_body_offset() as usize / 4 + 20 * b as usize;
                    let v = |k: usize| Vec3::new(f(o + k), f(o + k + 1), f(o + k + 2));
                    BodyRow {
                        slot: b,
                        dynamic: f(o + 7) == 2.0,
                        particles: f(o + 11) as u32,
                        mass: f(o + 3),
                        center: v(0),
                        rotation: Quat::from_xyzw(f(o + 12), f(o + 13), f(o + 14), f(o + 15)),
                        linear_velocity: v(4),
                        angular_velocity: v(8),
                    }
                })
                .collect(),
            stage_ms,
            stage_names: registry.stage_names(),
        })
        .map(|mut row| {
            // seeded gas that burst gave its slot back: it is burst all the same
            if let Some(b) = &row.gas_books {
                row.burst += b.gone;
            }
            row
        })
    }
}

/// The latest statistics (one or two frames late) and what produced them.
#[derive(Resource, Clone, Debug, Default, Reflect)]
#[reflect(Resource)]
pub struct FluidStats {
    /// Latest row, once the first readback has arrived.
    pub latest: Option<FluidStatsRow>,
    /// Adapter name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub adapter: String,
    /// Whether stage timings come from GPU timestamp queries.
    pub gpu_timestamps: bool,
}

/// The pressure CG iterations of the last read-back steps, `(step, most iterations in a
/// substep)`, oldest first and at most [`RecentSolves::CAPACITY`]: what the gas's pressure
/// budget is set from (`PhaseFluidSettings::adaptive_gas_budget`). Cleared with the domain.
#[derive(Resource, Clone, Debug, Default)]
pub struct RecentSolves(pub std::collections::VecDeque<(u32, u32)>);

impl RecentSolves {
    /// Steps kept.
    pub const CAPACITY: usize = 32;

    pub(crate) fn push(&mut self, step: u32, iterations: u32) {
        if self.0.back().is_some_and(|&(s, _)| s >= step) {
            // a rebuilt domain counts its steps from 1 again
            self.0.clear();
        }
        if self.0.len() >= Self::CAPACITY {
            self.0.pop_front();
        }
        self.0.push_back((step, iterations));
    }
}

/// Every statistics row since it was last drained (the runner writes them to CSV). Holds at
/// most [`FluidStatsLog::CAPACITY`] rows; when full, the older half is dropped.
#[derive(Resource, Clone, Default)]
pub struct FluidStatsLog(pub Arc<Mutex<Vec<FluidStatsRow>>>);

impl FluidStatsLog {
    /// Rows kept before the oldest are dropped.
    pub const CAPACITY: usize = 16_384;

    /// Take every row collected so far.
    pub fn drain(&self) -> Vec<FluidStatsRow> {
        self.0
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }
}

/// One particle of a dump: phase (0 liquid, 1 solid, 2 gas, 15 outflow), position,
/// velocity, temperature; SI units, world coordinates.
pub type DumpParticle = [f32; 8];

/// A particle dump at a step.
#[derive(Clone, Debug)]
pub struct ParticleDump {
    /// Step after which the particles were copied.
    pub step: u32,
    /// The particles, in buffer order.
    pub particles: Vec<DumpParticle>,
}

/// Particle dumps received (when `PhaseFluidSettings::dump_every > 0`).
#[derive(Resource, Clone, Default)]
pub struct FluidDumps(pub Arc<Mutex<Vec<ParticleDump>>>);

impl FluidDumps {
    /// Take every dump received so far.
    pub fn drain(&self) -> Vec<ParticleDump> {
        self.0
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }
}

/// Errors and warnings about the user's input (domain, settings, spawns), kept for UIs and
/// tests, and also logged.
#[derive(Resource, Clone, Debug, Default)]
pub struct FluidDiagnostics {
    /// Problems that stop the simulation (or a spawn) from running.
    pub errors: Vec<String>,
    /// Problems that were worked around (e.g. a spawn clamped to capacity).
    pub warnings: Vec<String>,
}

impl FluidDiagnostics {
    pub(crate) fn error(&mut self, msg: String) {
        error!("phasefluid: {msg}");
        self.errors.push(msg);
    }

    pub(crate) fn warn(&mut self, msg: String) {
        warn!("phasefluid: {msg}");
        self.warnings.push(msg);
    }
}
