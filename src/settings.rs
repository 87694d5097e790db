//! Solver settings: one resource, changeable at run time.

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

/// The preconditioner of the CG solves (pressure, density correction, heat).
#[derive(Reflect, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Preconditioner {
    /// The multigrid where matter fills at least an eighth of the grid (particles ≥ cells,
    /// at 8 particles a cell), Jacobi elsewhere, decided each frame from the particle
    /// count. Level 0 keeps to the tiles that hold matter, and the coarse levels above the
    /// V-cycle's tail to the tiles near it, but on a software adapter an iteration of the
    /// multigrid costs several of Jacobi's whatever the cells it holds, so in a big box
    /// with a little matter Jacobi's few iterations cost less: on `melting.ron` (64³, 4 %
    /// full) the pressure took 714 GPU ms/step with Jacobi and 1591 with the multigrid
    /// (about 1750 against 780 with both warm-started); on `dam_break.ron` (36 % full)
    /// 1398 and 525 (llvmpipe).
    #[default]
    Auto,
    /// A geometric multigrid V-cycle (`shaders/solver/multigrid.wgsl`): iterations nearly
    /// independent of the grid's size. Grids too small for two levels (no axis longer than
    /// 4 cells) fall back to Jacobi.
    Multigrid,
    /// The diagonal: cheap iterations, but their number grows with the grid's width.
    /// Give it 3 to 10 times the iterations (`pressure_iterations` 120 at 64 cells).
    Jacobi,
}

/// Numerical settings of the liquid solver. Insert or mutate it as a resource; the plugin
/// copies it to the GPU every frame.
#[derive(Resource, Reflect, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[reflect(Resource)]
#[serde(default, deny_unknown_fields)]
pub struct PhaseFluidSettings {
    /// Simulated seconds advanced per rendered frame (the frame step, split into substeps).
    pub frame_dt: f32,
    /// Gravity, m/s².
    #[serde(with = "crate::scene::vec3_serde")]
    pub gravity: Vec3,
    /// CFL number: a substep moves no particle more than `cfl` cells.
    pub cfl: f32,
    /// Most substeps per frame. The last substep takes what is left of the frame, and the
    /// frame is flagged `cfl_clamped` if that breaks the CFL bound.
    pub max_substeps: u32,
    /// What a frame does when it needs more than `max_substeps` CFL substeps. `false` (the
    /// default) takes `max_substeps` steps of the CFL size and drops the rest of the frame:
    /// the simulation runs slower than real time and stays stable (`cfl_clamped` and the
    /// stats' `dt` say so). `true` stretches the last substep over the rest of the frame,
    /// keeping real time at the price of CFL > `cfl`, which FLIP does not survive for long.
    pub keep_real_time: bool,
    /// PIC/FLIP blend α of paper eq. 3 (1 = pure FLIP, 0 = pure PIC).
    pub flip_alpha: f32,
    /// Preconditioner of every CG solve.
    pub preconditioner: Preconditioner,
    /// CG iteration budget of the pressure solve (recorded each substep; converged
    /// iterations dispatch nothing). Every budget is the most the solve may take: record
    /// no more than it can need, since each recorded iteration costs its (empty)
    /// dispatches after convergence. Under `Auto` the budgets are the multigrid's, and a
    /// frame on which `Auto` chose Jacobi records 6 times as many.
    pub pressure_iterations: u32,
    /// The pressure budget while the domain holds gas (the larger of the two is used): at
    /// the liquid–gas density ratio of about 1000:1 a solve can need several times the
    /// liquid's iterations (docs/GAS.md, a sealed tank half gas from a cold start: 11, 16
    /// and 18 with the multigrid, which aggregates across the jump, at 12³, 24³ and 32³;
    /// about 100 with Jacobi at 12³; `bubbles.ron` up to 28 in a substep). Each recorded
    /// iteration the solve does not need costs its empty dispatches: in `boiling_pot.ron`
    /// 200 of them were most of the pressure's cost, which `adaptive_gas_budget` takes away.
    pub gas_pressure_iterations: u32,
    /// While the domain holds gas, record twice the most iterations any substep took over 8
    /// recent steps, plus 10, within `pressure_iterations..=gas_pressure_iterations`
    /// (`liquid::gas_budget`). The counts are the statistics' (read back, so the budget of
    /// step s is set from steps s - 11 to s - 4, and while step s - 4 is not back yet it is
    /// the whole `gas_pressure_iterations`). A step that needs more than its budget ends
    /// unconverged, and the next budgets grow from its count. `false` records the whole
    /// budget every substep (a step's result then never depends on when a readback came).
    pub adaptive_gas_budget: bool,
    /// Relative residual ‖r‖/‖b‖ at which the pressure solve stops.
    pub pressure_tolerance: f32,
    /// Start each substep's pressure solve from the last substep's pressure (rescaled to
    /// this substep's Δt) instead of from zero. The stopping test stays ‖r‖ ≤ tol ‖b‖, so the
    /// solution meets the same tolerance; between substeps the pressure changes little, so
    /// fewer iterations get there. Not used while dynamic ice is coupled into the solve.
    /// `false` starts from zero, as before (for comparison).
    pub pressure_warm_start: bool,
    /// Position correction by implicit density projection (see `density_correct.wgsl`).
    pub density_correction: bool,
    /// CG iteration budget of the density-correction solve, per pass (2 by default: more
    /// passes correct more than more iterations, see `density_passes`).
    pub density_iterations: u32,
    /// Relative residual at which the density-correction solve stops.
    pub density_tolerance: f32,
    /// Fraction of the density correction applied in each pass, in 0..2 (1.5 by default).
    /// Above 1 it over-relaxes: a pass moves the particles by the gradient of the solve on
    /// the grid, interpolated to them, and their density is splatted back to the cells, and
    /// both steps smooth, so the splatted density changes by less than the grid's Laplacian
    /// predicts, most for errors a few cells across (the front's impact on a wall). Measured
    /// on the peer dam break with one pass after every substep at CFL 2: worst loss 1.28 %
    /// at 1, 0.56 % at 1.5. At 2 or more the smooth part of the error, which the Laplacian
    /// predicts exactly, would be overshot by as much as it is removed, so 2 is refused. The
    /// jittered tank at rest is as still at 1.5 or 2 as at 1 (largest late speed 7.00e-4
    /// √(gH), the bound 1e-3).
    pub density_relaxation: f32,
    /// Run the position correction after every active substep instead of once a frame (on
    /// by default; a substep that the frame does not need corrects nothing). Most of the dam
    /// break's volume loss builds up in the bottom cell layer, where particles that came
    /// down onto the floor stay, and in the frames of the front's impact on the far wall;
    /// one correction a frame does not keep up. With the defaults (`density_relaxation` 1.5,
    /// `density_passes` 2, `density_iterations` 2) the peer dam break (27,648 particles)
    /// loses at worst 0.20 % at 1/60 s frames, 0.14 % at CFL 2 and 0.18 % at 1/240 s,
    /// against 2.58 %, 2.97 % and 1.61 % with the once-a-frame correction shipped before
    /// (`correct_every_substep: false, density_passes: 1, density_iterations: 10,
    /// density_relaxation: 0.5`; 3-cell measure after the frame's correction,
    /// `FluidStatsRow::volume_3h`; docs/benchmarks/volume-experiments.md). One pass every
    /// substep is not enough (0.74 % at 1/60 s, over-relaxed). The cost grows with the
    /// substeps a frame takes: 1.37 times the GPU ms of a frame of that former correction at
    /// CFL 1 (4 substeps), 1.19 at CFL 2 and 0.99 at 1/240 s (one substep), on llvmpipe.
    /// The frame's end then splats the density for the statistics and solves nothing.
    pub correct_every_substep: bool,
    /// Passes of the position correction each time it runs (1..=4; 2 by default): each
    /// splats the density afresh and solves again, so a pass corrects what the one before
    /// left of the linearised step. With `correct_every_substep` the passes run at each
    /// active substep's end, and an idle substep runs none.
    pub density_passes: u32,
    /// Volume source in the pressure solve (off by default: experimental). Where the
    /// liquid's particle density averaged over a 3×3×3 block of cells, ρ̄/ρ₀, exceeds 1.02,
    /// the cell is given the divergence `volume_source · min(ρ̄/ρ₀ − 1.02, 0.1) / Δt`, so the
    /// velocity spreads compressed liquid back out within a few substeps, before FLIP's
    /// drift piles it up (made for the former once-a-frame position correction). The
    /// block mean and the 2 % dead band leave out the particles' sampling noise, which is
    /// not compression. 0..=4; with that correction (`correct_every_substep: false`) 2 cut
    /// the worst volume loss of the peer dam break from 2.58 % to 1.10 % at 1/60 s frames
    /// and from 1.61 % to 0.53 % at 1/240 s, with no gain of energy
    /// (docs/benchmarks/volume-experiments.md); the default correction holds 0.2 % alone.
    /// **Not safe in a nearly closed box:** the expansion all drains into the few air cells
    /// there are, and the `diffusivity-contrast` hard case (a box filled to its lid) blows
    /// up with it. A closed box with no air at all gets no source.
    pub volume_source: f32,
    /// Layers of face velocities extrapolated beyond the liquid (1..=3).
    pub extrapolation_layers: u32,
    /// Heat-transfer time acceleration: heat diffuses `thermal_time_scale` times faster than
    /// physical (the paper's Table 2 values are ~10⁶× physical). Validation runs at 1.
    pub thermal_time_scale: f32,
    /// Heat transfer and phase change (switch off to freeze every temperature and phase;
    /// on, the stage still runs only when the scene has a temperature difference or an
    /// emitter).
    pub heat_transfer: bool,
    /// CG iteration budget of the heat solve.
    pub heat_iterations: u32,
    /// Relative residual at which the heat solve stops.
    pub heat_tolerance: f32,
    /// Most heat substeps a frame may take. A front cell holds its melting point for the
    /// whole solve, so it can take up only its own latent heat within one: the frame's heat
    /// step is split into N ≤ `max_heat_substeps` substeps so that the hottest and coldest
    /// temperatures present move a front by at most half a cell each (see
    /// [`heat_substeps`](crate::heat::plan::heat_substeps)). Game scenes at h = 1 cm need 1 or 2;
    /// fine laboratory grids more. 1 turns it off.
    pub max_heat_substeps: u32,
    /// Radius r of the eq. 5 kernel W = max(0, 1 − d²/r²), in cells (0.5..=1.5). Every
    /// particle reaches its own cell's centre from r ≥ √3/2; larger radii smooth the
    /// temperature field and smear phase fronts.
    pub heat_kernel_radius: f32,
    /// PIC/FLIP blend of the heat update back to particles (1, the default = FLIP: add the
    /// grid's ΔT; 0 = PIC: copy the grid's new T). The PIC share is a numerical smoothing
    /// of the particles' field applied once per step, whatever the step's length, so it
    /// adds a diffusivity that does not vanish as Δt shrinks (heat-erf against erf, issue #17: 1.23 % error at
    /// 0.95 without sub-cell relaxation). Sub-cell deviations are evened out by
    /// [`heat_subcell_rate`](Self::heat_subcell_rate) instead, at a physical rate; this
    /// setting is kept for comparison. Either way each particle is clamped to the physical
    /// range (the coldest and hottest particle, held region, wall or the air), which only
    /// acts when a stiff change would overshoot it.
    pub heat_flip_alpha: f32,
    /// Sub-cell heat relaxation, in units of a_liquid / h² (the default π²: the decay rate of
    /// the slowest temperature mode a cell cannot hold, a wavelength of 2h along one axis).
    /// The particles whose position lies in one cell form a group; at the start of each heat
    /// substep every particle moves by 1 − exp(−rate · a_liquid Δt / h²) of its difference
    /// from the group's linear reconstruction (the group's capacity-weighted mean
    /// temperature plus the slope between the neighbouring groups' means times the
    /// particle's offset from the group's mean position; the slope is limited, by one factor
    /// per group, so that no target leaves the range of the means it was built from). This is the heat
    /// that conduction between particles sharing a cell would exchange. Summed over a group
    /// the change is zero, so heat is conserved cell by cell, and a linear field is left as
    /// it is. The liquid's diffusivity is the lowest of the matter phases (ice's is ~8×
    /// higher), so no deviation relaxes faster than physical. Without it (0) particles in
    /// one cell never even out: an ice particle at T_m in warm water whose cell mean no
    /// longer changes gets no heat, and the last fragments of a melting body stall
    /// (`validate ice-melt`: 34 % of the block left at `--small`).
    pub heat_subcell_rate: f32,
    /// Sharpen the grid's temperature before the solve (one Van Cittert step): each
    /// particle's difference from the splat's interpolant at its position is splatted back
    /// and added. A smooth field then reaches the grid and returns to the particles without
    /// the kernel's O(h²) smoothing (cube-cooling at 20 cells: the centre 1.12 % off at
    /// Fo 0.1 with it, 4.2 % without). The correction sums to zero over the particles, so
    /// the grid holds the particles' heat either way. One extra pass over the particles.
    pub heat_sharpen: bool,
    /// Skip the stages that have no work this frame: heat transfer when every temperature
    /// is equal and no emitter acts, the rigid-body stage when there is no ice body.
    /// `false` runs them anyway (for comparison: the result is the same, only slower).
    pub cull_idle_stages: bool,
    /// Stop advancing the simulation (stats keep coming).
    pub paused: bool,
    /// Scan the particle and grid state for NaN/Inf after every stage, on the GPU, and name
    /// the first stage that produced one (`FluidStatsRow::nonfinite_stage`). One extra pass
    /// over particles and cells per stage: meant for validation and debugging.
    pub check_finite: bool,
    /// Dump every particle every `dump_every` steps through asynchronous readback
    /// (0 = never; meant for the runner, not for games).
    pub dump_every: u32,
}

impl Default for PhaseFluidSettings {
    fn default() -> Self {
        Self {
            frame_dt: 1.0 / 60.0,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            cfl: 1.0,
            max_substeps: 4,
            keep_real_time: false,
            flip_alpha: 0.95,
            preconditioner: Preconditioner::Auto,
            pressure_iterations: 20,
            gas_pressure_iterations: 200,
            adaptive_gas_budget: true,
            pressure_tolerance: 1e-4,
            pressure_warm_start: true,
            density_correction: true,
            heat_transfer: true,
            density_iterations: 2,
            density_tolerance: 1e-2,
            density_relaxation: 1.5,
            correct_every_substep: true,
            density_passes: 2,
            volume_source: 0.0,
            extrapolation_layers: 3,
            thermal_time_scale: 1.0,
            heat_iterations: 20,
            heat_tolerance: 1e-5,
            max_heat_substeps: 8,
            heat_kernel_radius: 1.0,
            heat_flip_alpha: 1.0,
            heat_subcell_rate: std::f32::consts::PI * std::f32::consts::PI,
            heat_sharpen: true,
            paused: false,
            cull_idle_stages: true,
            check_finite: false,
            dump_every: 0,
        }
    }
}

/// Most substeps a frame may record (timestamp slots are sized for it).
pub const MAX_SUBSTEPS: u32 = 8;

impl PhaseFluidSettings {
    /// Check every field; the error names the field and the fix.
    pub fn validate(&self) -> Result<(), String> {
        fn positive(name: &str, v: f32) -> Result<(), String> {
            if !v.is_finite() || v <= 0.0 {
                return Err(format!("{name} = {v}: must be a finite number > 0"));
            }
            Ok(())
        }
        positive("frame_dt", self.frame_dt)?;
        positive("cfl", self.cfl)?;
        if !self.gravity.is_finite() {
            return Err(format!("gravity = {}: must be finite", self.gravity));
        }
        positive("pressure_tolerance", self.pressure_tolerance)?;
        positive("thermal_time_scale", self.thermal_time_scale)?;
        positive("heat_tolerance", self.heat_tolerance)?;
        positive("density_tolerance", self.density_tolerance)?;
        if !(0.5..=1.5).contains(&self.heat_kernel_radius) {
            return Err(format!(
                "heat_kernel_radius = {}: must be 0.5..=1.5 cells",
                self.heat_kernel_radius
            ));
        }
        if !(1..=64).contains(&self.max_heat_substeps) {
            return Err(format!(
                "max_heat_substeps = {}: must be 1..=64",
                self.max_heat_substeps
            ));
        }
        if !(1..=1000).contains(&self.heat_iterations) {
            return Err(format!(
                "heat_iterations = {}: must be 1..=1000",
                self.heat_iterations
            ));
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.max_substeps) {
            return Err(format!(
                "max_substeps = {}: must be 1..={MAX_SUBSTEPS}",
                self.max_substeps
            ));
        }
        if !(0.0..=1.0).contains(&self.flip_alpha) {
            return Err(format!(
                "flip_alpha = {}: must be in 0..=1",
                self.flip_alpha
            ));
        }
        if !(0.0..=1.0).contains(&self.heat_flip_alpha) {
            return Err(format!(
                "heat_flip_alpha = {}: must be in 0..=1",
                self.heat_flip_alpha
            ));
        }
        if !(0.0..=1000.0).contains(&self.heat_subcell_rate) {
            return Err(format!(
                "heat_subcell_rate = {}: must be in 0..=1000 (units of a_liquid/h^2; the default is pi^2 = 9.87, 0 turns it off)",
                self.heat_subcell_rate
            ));
        }
        if !(0.0..2.0).contains(&self.density_relaxation) {
            return Err(format!(
                "density_relaxation = {}: must be in 0..2 (at 2 or more a pass overshoots the \
                 smooth part of the error as much as it removes; 1.5 is the default)",
                self.density_relaxation
            ));
        }
        if !(1..=4).contains(&self.density_passes) {
            return Err(format!(
                "density_passes = {}: must be 1..=4 (1, the default, corrects once each time)",
                self.density_passes
            ));
        }
        if !(0.0..=4.0).contains(&self.volume_source) {
            return Err(format!(
                "volume_source = {}: must be in 0..=4 (2 on an open tank; the default 0 turns it off)",
                self.volume_source
            ));
        }
        if !(1..=1000).contains(&self.pressure_iterations) {
            return Err(format!(
                "pressure_iterations = {}: must be 1..=1000",
                self.pressure_iterations
            ));
        }
        if !(1..=1000).contains(&self.gas_pressure_iterations) {
            return Err(format!(
                "gas_pressure_iterations = {}: must be 1..=1000",
                self.gas_pressure_iterations
            ));
        }
        if self.density_iterations > 1000 {
            return Err(format!(
                "density_iterations = {}: must be 0..=1000",
                self.density_iterations
            ));
        }
        if !(1..=3).contains(&self.extrapolation_layers) {
            return Err(format!(
                "extrapolation_layers = {}: must be 1..=3",
                self.extrapolation_layers
            ));
        }
        Ok(())
    }
}
