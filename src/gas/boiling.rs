//! Dissolved gas and boiling (paper §4.3, eq. 9–12, with the corrections of REFERENCE.md §1
//! and §3): the law the GPU implements, its constants, and the checks of a scene's values.
//!
//! The model, as built (`shaders/gas/release.wgsl`):
//! - **Dissolved air.** Every liquid particle carries dissolved air, kg, starting at
//!   saturation for its temperature the first frame the stage sees it. Solubility is Henry's
//!   law with van 't Hoff temperature dependence (eq. 10–11, T⊖ = 298.15 K), summed over O₂
//!   and N₂ (Sander 2023), at their mole fractions of the air's partial pressure
//!   `ambient_pressure − p_sat(T)` (moist air; p_sat by Buck 1981). So the solubility falls
//!   to zero at the boiling point, as the measured curve does (REFERENCE.md §3). Gas beyond
//!   the solubility is released (eq. 12) into the particle's cell.
//! - **Boiling.** A liquid particle above `boiling_point` is held there; the heat above it
//!   is stored (the paper's ΔL_p). Beyond `vapour_threshold` (the paper's L_THmax, J/kg) the
//!   store turns liquid mass into vapour at `latent_heat_vaporisation` (eq. 9's c_trans), taken
//!   from the particle. A particle whose whole mass is vapour is `evaporated` (kept, counted).
//!   Under `thermal_time_scale` s > 1 (heat flowing s times faster, so that a pot heats in
//!   seconds), each kilogram of vapour takes s·L_v: vapour forms at the rate the physical heat
//!   flow would make it, not s times faster (which would fill a game's pot with steam).
//!   Below the boiling point a particle's store returns to sensible heat first, so a boil
//!   stops when cold water (or melting ice) cools the bottom.
//! - **Seeding** (paper §4.3). Released air and vapour are summed per cell in integer units
//!   of 1/65536 of a gas particle's mass, so the books are exact. A cell seeds a gas particle
//!   (of the summed composition) when it holds one particle's worth and has a nucleation site:
//!   a random preset fraction of the cells on closed walls, or a gas particle already there.
//!   Seeded particles take free slots of a pool the plugin reserves; when it is used up the
//!   gas stays in its cell, counted, until slots free up (never lost).
//! - **Condensation** (`shaders/gas/condense.wgsl`; issue #16 item 4, which paper Fig. 9 needs:
//!   the paper itself leaves condensation out, its §7). Vapour condenses into the liquid within
//!   one cell of it (the 3×3×3 block of cells around it) while that liquid is below the
//!   boiling point, as fast as the liquid can take the latent heat without passing the
//!   boiling point. Each liquid particle offers the heat that would bring it to
//!   `boiling_point` (its sink, (m − vapour taken) c (T_b − T)); each cell's sink is shared
//!   among the vapour within reach of it (in gas particles, and released vapour still waiting
//!   in the cells) in proportion to that vapour; the condensed mass and its latent heat (the
//!   same `L_v`, times `thermal_time_scale`, that made it) go back to those cells' liquid in
//!   proportion to their sinks. So mass and energy are conserved, no particle passes T_b, and
//!   the rate is the rate at which heat conduction (the heat solve) refills the sinks around a
//!   bubble: a vapour bubble rising into cold water shrinks over frames, and a boil under water
//!   that ice has cooled stops reaching the surface. The reach of one cell stands for the
//!   water around a bubble that is smaller than its cell, which in water holds far more heat
//!   capacity than the vapour needs (Jakob number ρ_l c ΔT / (ρ_v L_v) ≈ 20 at 7 K of
//!   subcooling); `thermal_time_scale` s cuts that margin by s, since a kilogram of vapour
//!   then holds s L_v. A gas particle whose vapour has all condensed gives its air back to its
//!   cell (it is seeded again with other released air) and its slot to the pool. The sums are
//!   in the books' integer units, so the result does not depend on thread order. Air does not
//!   redissolve.
//!
//! Not modelled: the vapour's own density (a seeded particle of vapour has the gas particle's
//! mass at `gas_density`), air dissolving back into undersaturated water, and argon (about
//! 1 % of air).

use bevy::prelude::*;
use bytemuck::{Pod, Zeroable};
use serde::{Deserialize, Serialize};

/// Units of a gas particle's mass in the release books (`SEED_UNITS` in boiling.wgsl).
pub const SEED_UNITS: u32 = 65536;

/// Standard temperature of the Henry's-law constants (Sander 2023), K.
pub const T_STANDARD: f64 = 298.15;

/// Henry's-law constants at [`T_STANDARD`] and van 't Hoff coefficients (Sander 2023, ACP
/// 23:10901), mole fractions of dry air, and molar masses: (H_cp mol/(m³·Pa), C K, x, M kg/mol).
pub const OXYGEN: [f64; 4] = [1.3e-5, 1500.0, 0.2095, 0.031_998];
/// See [`OXYGEN`].
pub const NITROGEN: [f64; 4] = [6.4e-6, 1300.0, 0.7808, 0.028_014];

/// Saturation vapour pressure of water, Pa (Buck 1981), for T in kelvin.
pub fn vapour_pressure(t: f64) -> f64 {
    let c = t - 273.15;
    611.21 * ((18.678 - c / 234.5) * (c / (257.14 + c))).exp()
}

/// Mass of air a cubic metre of water holds at saturation, kg/m³, at temperature `t` (K)
/// under `pressure` (Pa): the law the GPU implements (`saturation` in release.wgsl).
pub fn air_solubility(t: f64, pressure: f64) -> f64 {
    let p_air = (pressure - vapour_pressure(t)).max(0.0);
    let inv = 1.0 / t.max(1.0) - 1.0 / T_STANDARD;
    [OXYGEN, NITROGEN]
        .iter()
        .map(|g| g[0] * (g[1] * inv).exp() * g[2] * g[3])
        .sum::<f64>()
        * p_air
}

/// Dissolved gas and boiling of a domain's liquid (`materials.boiling`). Off (`None`) by
/// default: a scene that neither boils nor fizzes runs none of it.
#[derive(Reflect, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Boiling {
    /// Boiling point, K (373.15 at 1 atm).
    pub boiling_point: f32,
    /// Latent heat of vaporisation, J/kg (2256.4e3 at 100 °C; the paper rounds to 2260e3).
    pub latent_heat_vaporisation: f32,
    /// Heat a particle stores above the boiling point before it makes vapour, J/kg (the
    /// paper's L_THmax; 4182 is one kelvin of superheat).
    pub vapour_threshold: f32,
    /// Liquid carries dissolved air, released by Henry's law as it warms.
    pub dissolved_air: bool,
    /// Pressure above the liquid, Pa (101325).
    pub ambient_pressure: f32,
    /// Share of the cells on closed walls that are nucleation sites, 0..=1.
    pub nucleation_sites: f32,
    /// Slots reserved for seeded gas particles (0: a quarter of the capacity).
    pub seed_pool: u32,
}

impl Default for Boiling {
    fn default() -> Self {
        Self {
            boiling_point: 373.15,
            latent_heat_vaporisation: 2256.4e3,
            vapour_threshold: 4182.0,
            dissolved_air: true,
            ambient_pressure: 101_325.0,
            nucleation_sites: 0.25,
            seed_pool: 0,
        }
    }
}

impl Boiling {
    /// Check every value; the error names the field and the fix.
    pub fn validate(&self) -> Result<(), String> {
        let fields = [
            ("boiling_point", self.boiling_point, "373.15 K"),
            (
                "latent_heat_vaporisation",
                self.latent_heat_vaporisation,
                "2256.4e3 J/kg",
            ),
            ("ambient_pressure", self.ambient_pressure, "101325 Pa"),
        ];
        for (name, v, typical) in fields {
            if !v.is_finite() || v <= 0.0 {
                return Err(format!(
                    "materials.boiling.{name} = {v}: must be finite and > 0 (water: {typical})"
                ));
            }
        }
        if !self.vapour_threshold.is_finite() || self.vapour_threshold < 0.0 {
            return Err(format!(
                "materials.boiling.vapour_threshold = {}: must be finite and >= 0 (4182 J/kg: 1 K of superheat)",
                self.vapour_threshold
            ));
        }
        if !(0.0..=1.0).contains(&self.nucleation_sites) {
            return Err(format!(
                "materials.boiling.nucleation_sites = {}: must be a share in 0..=1 (0.25)",
                self.nucleation_sites
            ));
        }
        Ok(())
    }

    /// Slots of the seed pool in a domain of `capacity` with `free` slots left.
    pub fn pool_size(&self, capacity: u32, free: u32) -> u32 {
        let want = if self.seed_pool > 0 {
            self.seed_pool
        } else {
            capacity / 4
        };
        want.min(free)
    }
}

/// Mirrors `Boiling` in `shaders/gas/boiling.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuBoiling {
    /// O₂: H_cp(T⊖), C, mole fraction, molar mass
    pub o2: [f32; 4],
    /// N₂: the same
    pub n2: [f32; 4],
    /// boiling point, latent heat of vaporisation, vapour threshold (J/kg), ambient pressure
    pub vapour: [f32; 4],
    /// one release unit (kg: a gas particle's mass / SEED_UNITS), nucleation-site share, -, -
    pub misc: [f32; 4],
    /// pool base slot, pool length, flags (1 dissolved air, 2 boiling), site seed
    pub pool: [u32; 4],
}

/// `GpuBoiling::pool[2]` bits.
pub const BOIL_DISSOLVED: u32 = 1;
/// See [`BOIL_DISSOLVED`].
pub const BOIL_VAPOUR: u32 = 2;

impl GpuBoiling {
    /// The uniform for `b`, a gas particle of `gas_particle_mass` kg, the pool, and the
    /// heat's time acceleration (`PhaseFluidSettings::thermal_time_scale`): heat flows that
    /// much faster, and each kilogram of vapour takes that many times `L_v`, so a pot boils at
    /// the rate its physical heat flow would make vapour (at 1, the physical rate).
    pub fn new(b: &Boiling, gas_particle_mass: f32, pool: (u32, u32), time_scale: f32) -> Self {
        let g = |c: [f64; 4]| [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32];
        Self {
            o2: g(OXYGEN),
            n2: g(NITROGEN),
            vapour: [
                b.boiling_point,
                b.latent_heat_vaporisation * time_scale.max(1.0),
                b.vapour_threshold,
                b.ambient_pressure,
            ],
            misc: [
                gas_particle_mass / SEED_UNITS as f32,
                b.nucleation_sites,
                0.0,
                0.0,
            ],
            pool: [
                pool.0,
                pool.1,
                BOIL_VAPOUR | if b.dissolved_air { BOIL_DISSOLVED } else { 0 },
                0x9e37_79b9,
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The implemented law against air-saturated water at 1 atm (REFERENCE.md §3: Weiss
    /// 1970, 0–40 °C): within 5 % from 10 to 40 °C, where two gases with constant C hold
    /// (O₂ and N₂ only; at 0 °C it reads 9.6 % low), and zero at 100 °C.
    #[test]
    fn solubility_follows_the_measured_curve() {
        let table = [
            (0.0, 38.6, 0.11),
            (10.0, 30.2, 0.05),
            (20.0, 24.6, 0.05),
            (30.0, 20.6, 0.05),
            (40.0, 17.7, 0.05),
        ];
        for (c, mg_per_l, tol) in table {
            let s = air_solubility(273.15 + c, 101_325.0) * 1e3;
            let rel = (s - mg_per_l) / mg_per_l;
            assert!(rel.abs() < tol, "{c} °C: {s:.2} mg/L against {mg_per_l}");
        }
        assert!(air_solubility(373.15, 101_325.0) * 1e3 < 0.05);
        // it falls monotonically as the water warms
        let mut last = f64::MAX;
        for c in 0..=100 {
            let s = air_solubility(273.15 + c as f64, 101_325.0);
            assert!(s <= last);
            last = s;
        }
    }

    /// The shipped boiling scenes load, boil, and have room for their water and seed pool.
    #[test]
    fn the_boiling_scenes_load() {
        let scenes = [
            (
                "boiling_pot",
                include_str!("../../assets/scenes/boiling_pot.ron"),
            ),
            (
                "ice_in_boiling_water",
                include_str!("../../assets/scenes/ice_in_boiling_water.ron"),
            ),
            (
                "boiling",
                include_str!("../../assets/scenes/paper/boiling.ron"),
            ),
            (
                "melting_boiling",
                include_str!("../../assets/scenes/paper/melting_boiling.ron"),
            ),
        ];
        for (name, text) in scenes {
            let s =
                crate::scene::FluidScene::from_ron(text, name).unwrap_or_else(|e| panic!("{e}"));
            let d = s.fluid_domain().unwrap_or_else(|e| panic!("{name}: {e}"));
            let b = d
                .materials
                .boiling
                .unwrap_or_else(|| panic!("{name} does not boil"));
            let water: u32 = s
                .spawners()
                .iter()
                .map(|(_, sp, _)| match sp.shape {
                    crate::domain::SpawnShape::Box { half_extents } => {
                        let n = (2.0 * half_extents / d.particle_spacing(sp.phase)).round();
                        (n.x * n.y * n.z) as u32
                    }
                    _ => 0,
                })
                .sum();
            let pool = b.pool_size(d.capacity, d.capacity - water.min(d.capacity));
            assert!(
                water + pool <= d.capacity && pool > 0,
                "{name}: {water} + {pool}"
            );
        }
    }

    #[test]
    fn bad_values_name_the_field() {
        let b = Boiling {
            nucleation_sites: 2.0,
            ..default()
        };
        assert!(b.validate().unwrap_err().contains("nucleation_sites"));
        let b = Boiling {
            boiling_point: f32::NAN,
            ..default()
        };
        assert!(b.validate().unwrap_err().contains("boiling_point"));
        assert!(Boiling::default().validate().is_ok());
    }
}
