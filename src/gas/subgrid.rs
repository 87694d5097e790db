//! Sub-grid bubbles (paper §5.3, eq. 13 and 16): gas particles alone in the liquid leave the
//! grid and move as bubbles of their own, under buoyancy and the liquid's drag, and join the
//! grid's gas again when they meet a large bubble or gather.
//!
//! The model, as built (`shaders/gas/subgrid.wgsl`, the pressure between bubbles in
//! `shaders/gas/iisph.wgsl`), and where it departs from the paper:
//! - **Which gas is sub-grid.** Once per frame, after the bursting, the frame's splat decides
//!   (the paper checks "the level set value interpolated at its position"): a gas particle in
//!   a cell at least half full of liquid, whose liquid share is at least
//!   [`SubgridBubbles::enter_liquid_share`] (0.6: up to five gas particles among a cell's
//!   eight liquid ones), and around which no cell of the 3×3×3 block is on the gas side of
//!   the level set, becomes a sub-grid bubble. Gas at the edge of a large bubble stays grid
//!   gas, so a large bubble does not lose its particles to the sub-grid where they cross its
//!   interface. A bubble whose cell holds at least as much gas as liquid, counting grid
//!   gas and sub-grid bubbles alike, joins the grid's gas: it met a large bubble, or bubbles
//!   gathered (eight in a full cell). The two thresholds differ so that a particle does not
//!   switch back and forth (the paper's §7 warns of that).
//! - **What a bubble particle is.** It keeps its gas mass, so the gas books stay exact: the
//!   paper re-initialises the particle "with the mass of sub-grid bubble m_p" instead, which
//!   would make or lose gas. A particle's gas volume V (a liquid particle's) is held as a
//!   parcel of N equal spheres of radius R, R drawn per particle between
//!   [`SubgridBubbles::radius_min`] and [`SubgridBubbles::radius_max`] (the paper draws R
//!   from 0.01 to 0.05 h; the defaults, 0.5 to 1.5 mm, are that range at h = 3 cm).
//! - **Forces.** Buoyancy (eq. 13) and weight act on the whole parcel: (ρ_g − ρ_l) V g. The
//!   drag (eq. 16) on each sphere is ½ ρ_l C_D π R² |w| w, w the liquid's velocity relative to
//!   the bubble, with C_D by Schiller and Naumann (1933), 24/Re (1 + 0.15 Re^0.687) up to
//!   Re = 1000 and 0.44 beyond: eq. 16's σ m is ½ ρ_l C_D π R² here, where the paper takes a
//!   constant σ. So a parcel slips through the liquid at the terminal velocity of one
//!   bubble of radius R ([`terminal_velocity`]), whatever N is.
//! - **Integration.** A bubble's inertia is a thousandth of its buoyancy's scale, so the drag
//!   is implicit: m (v' − v)/Δt = (ρ_g − ρ_l) V g + K (u − v'), with K the parcel's drag per
//!   unit slip at its terminal slip (found by bisection on the GPU). Then the pressure
//!   between the bubbles (below), and x += Δt v. It runs every substep, before the liquid's
//!   pressure solve.
//! - **Two-way coupling.** The drag's impulse is taken from the liquid: it is splatted to the
//!   faces around the parcel (trilinear), as a velocity change of ρ_l h³ of liquid per face,
//!   before the pressure solve, which spreads it. So a rising bubble lifts the water, and
//!   a bubble at terminal velocity hands the liquid its buoyancy. The paper's eq. 14–15 (an
//!   SPH-kernel blend of bubble velocities into nearby FLIP particles) is replaced by this
//!   grid transfer, which conserves the exchanged momentum exactly on full faces.
//! - **Bursting.** A bubble in a cell less than half full of liquid, next to free air, has
//!   reached the surface and is removed ("we directly delete it"), booked as large bubbles'
//!   gas is.
//! - **The pressure between bubbles** (the paper's IISPH, Ihmsen et al. 2014). Each substep,
//!   after the drag, the bubbles are SPH particles among themselves: the cubic spline of
//!   support h ([`kernel`]), a parcel's volume over the rest density ([`lattice_density`]: a
//!   parcel among the liquid's own particles, at their spacing h/2), and a pressure clamped at
//!   zero, found by [`SubgridBubbles::pressure_iterations`] relaxed Jacobi iterations from zero
//!   (ω = ½). It only pushes crowded parcels apart; dilute bubbles have no pressure at all.
//!   Walls and ice enter as the axes along which they hold a bubble this substep: the
//!   pressure does not move it there, so its neighbours make the room (without this, four
//!   bubbles under a lid stayed 5 % over the rest density whatever the iterations). The pair
//!   forces cancel, so the bubbles' momentum is unchanged. The neighbours are found through
//!   a chain per cell built each substep (`sub_head`), which the bubbles clear again before
//!   they move. `validate subgrid-crowd` measures it.
//! - **Ice.** A bubble whose move would enter ice (static or a body) keeps the parts of it
//!   along the axes that stay clear, so it slides along the ice's underside.
//! - **Not built:** the added mass of the liquid around a bubble; bubbles bouncing off ice.
//!
//! Heat and condensation treat a sub-grid bubble as any gas particle: it splats its own heat
//! capacity, takes its cell's temperature, and its vapour condenses in subcooled water.

use bevy::prelude::*;
use bytemuck::{Pod, Zeroable};
use serde::{Deserialize, Serialize};

/// Sub-grid bubbles of a domain (`materials.subgrid_bubbles`). Off (`None`) by default.
#[derive(Reflect, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SubgridBubbles {
    /// Smallest bubble radius, m.
    pub radius_min: f32,
    /// Largest bubble radius, m.
    pub radius_max: f32,
    /// Dynamic viscosity of the liquid, Pa·s (water: 1.0016e-3 at 20 °C, 2.82e-4 at 100 °C).
    pub liquid_viscosity: f32,
    /// Liquid share of its cell at which a gas particle becomes a sub-grid bubble, 0.5..=1
    /// (0.6: up to five gas particles with a cell's eight liquid ones).
    pub enter_liquid_share: f32,
    /// Relaxed Jacobi iterations of the IISPH pressure between the bubbles, each substep,
    /// 0..=32 (0: no pressure; the bubbles may then pile onto one another).
    pub pressure_iterations: u32,
}

impl Default for SubgridBubbles {
    fn default() -> Self {
        Self {
            radius_min: 0.5e-3,
            radius_max: 1.5e-3,
            liquid_viscosity: 1.0016e-3,
            enter_liquid_share: 0.6,
            pressure_iterations: 4,
        }
    }
}

impl SubgridBubbles {
    /// Check every value; the error names the field and the fix.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("radius_min", self.radius_min, "0.5e-3 m"),
            ("radius_max", self.radius_max, "1.5e-3 m"),
            ("liquid_viscosity", self.liquid_viscosity, "1.0016e-3 Pa·s"),
        ];
        for (name, v, typical) in pos {
            if !v.is_finite() || v < 1e-6 {
                return Err(format!(
                    "materials.subgrid_bubbles.{name} = {v}: must be finite and at least 1e-6 ({typical})"
                ));
            }
        }
        if self.radius_max < self.radius_min {
            return Err(format!(
                "materials.subgrid_bubbles.radius_max = {}: must be at least radius_min ({})",
                self.radius_max, self.radius_min
            ));
        }
        if !(0.5..=1.0).contains(&self.enter_liquid_share) {
            return Err(format!(
                "materials.subgrid_bubbles.enter_liquid_share = {}: must be a share in 0.5..=1 (0.6)",
                self.enter_liquid_share
            ));
        }
        if self.pressure_iterations > MAX_PRESSURE_ITERATIONS {
            return Err(format!(
                "materials.subgrid_bubbles.pressure_iterations = {}: must be at most {MAX_PRESSURE_ITERATIONS} (4)",
                self.pressure_iterations
            ));
        }
        Ok(())
    }
}

/// Most IISPH iterations a substep records.
pub const MAX_PRESSURE_ITERATIONS: u32 = 32;

/// The SPH kernel of the bubbles' pressure: the cubic spline of support `h` (one cell,
/// twice the particles' spacing), W(q) = σ (6q³ − 6q² + 1) for q = r/h ≤ ½ and 2σ (1 − q)³
/// up to 1, σ = 8/(π h³). In units of 1/h³; `kernel(q)` mirrors `kernel_w` in
/// `shaders/gas/iisph.wgsl`.
pub fn kernel(q: f64) -> f64 {
    let sigma = 8.0 / std::f64::consts::PI;
    if q >= 1.0 {
        0.0
    } else if q <= 0.5 {
        sigma * (6.0 * q.powi(3) - 6.0 * q * q + 1.0)
    } else {
        2.0 * sigma * (1.0 - q).powi(3)
    }
}

/// The SPH density Σ V W of a particle inside the liquid's rest lattice (spacing h/2, each
/// particle h³/8), in units of the rest density: the bubbles' rest density, so that the
/// pressure holds parcels no closer than the liquid's own particles (1.0005 for this kernel).
pub fn lattice_density() -> f64 {
    let mut sum = 0.0;
    for i in -2i32..=2 {
        for j in -2i32..=2 {
            for k in -2i32..=2 {
                let q = 0.5 * ((i * i + j * j + k * k) as f64).sqrt();
                sum += kernel(q) / 8.0;
            }
        }
    }
    sum
}

/// Mirrors `Subgrid` in `shaders/gas/subgrid_shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuSubgrid {
    /// radius min, radius max (m), liquid viscosity (Pa·s), -
    pub bubble: [f32; 4],
    /// enter liquid share, IISPH iterations, 1 / rest density (`lattice_density`), -
    pub mode: [f32; 4],
}

impl GpuSubgrid {
    /// The uniform for `s`.
    pub fn new(s: &SubgridBubbles) -> Self {
        Self {
            bubble: [s.radius_min, s.radius_max, s.liquid_viscosity, 0.0],
            mode: [
                s.enter_liquid_share,
                s.pressure_iterations as f32,
                (1.0 / lattice_density()) as f32,
                0.0,
            ],
        }
    }
}

/// Schiller–Naumann drag coefficient of a sphere, 24/Re (1 + 0.15 Re^0.687) for Re ≤ 1000,
/// 0.44 beyond (REFERENCE.md §4).
pub fn drag_coefficient(re: f64) -> f64 {
    if re > 1000.0 {
        0.44
    } else {
        24.0 / re * (1.0 + 0.15 * re.powf(0.687))
    }
}

/// Terminal slip velocity, m/s, of a spherical bubble of radius `r` (m) of gas density
/// `rho_g` in liquid of density `rho_l` and viscosity `mu` under gravity `g`: the speed at
/// which the sphere's drag ½ ρ_l C_D π r² U² balances (ρ_l − ρ_g) (4/3) π r³ g.
pub fn terminal_velocity(r: f64, rho_l: f64, rho_g: f64, mu: f64, g: f64) -> f64 {
    let f = (rho_l - rho_g) * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * g;
    let drag = |u: f64| {
        let re = rho_l * u * 2.0 * r / mu;
        0.5 * rho_l * drag_coefficient(re.max(1e-12)) * std::f64::consts::PI * r * r * u * u
    };
    let (mut lo, mut hi) = (0.0f64, 100.0f64);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if drag(m) < f {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// In the Stokes limit the balance gives U = Δρ g d² / (18 μ) (REFERENCE.md §4), and the
    /// Schiller–Naumann correction is 0.15 Re^0.687 above it.
    #[test]
    fn terminal_velocity_meets_stokes_for_small_bubbles() {
        let (rho_l, rho_g, mu, g) = (998.2f64, 1.204f64, 1.0016e-3f64, 9.81f64);
        let r = 20e-6f64;
        let stokes = (rho_l - rho_g) * g * (2.0 * r).powi(2) / (18.0 * mu);
        let u = terminal_velocity(r, rho_l, rho_g, mu, g);
        let re = rho_l * u * 2.0 * r / mu;
        assert!(re < 1.0, "Re = {re}");
        let want = stokes / (1.0 + 0.15 * re.powf(0.687));
        assert!(((u - want) / want).abs() < 1e-3, "{u} against {want}");
        // a millimetre bubble: Re of a few hundred, a few tenths of a metre per second
        let u = terminal_velocity(1e-3, rho_l, rho_g, mu, g);
        assert!((0.1..0.4).contains(&u), "{u}");
    }

    /// The kernel is normalised (4π ∫ W r² dr = 1 over its support), and the liquid's rest
    /// lattice sums to its rest density within a fraction of a percent: the rest density the
    /// pressure holds is the one a parcel has among the liquid's own particles.
    #[test]
    fn bubble_kernel_is_normalised() {
        let n = 100_000;
        let integral: f64 = (0..n)
            .map(|k| {
                let q = (k as f64 + 0.5) / n as f64;
                4.0 * std::f64::consts::PI * kernel(q) * q * q / n as f64
            })
            .sum();
        assert!((integral - 1.0).abs() < 1e-6, "{integral}");
        let rest = lattice_density();
        assert!((rest - 1.0).abs() < 0.01, "{rest}");
    }

    #[test]
    fn bad_values_name_the_field() {
        let s = SubgridBubbles {
            radius_max: 1e-4,
            ..default()
        };
        assert!(s.validate().unwrap_err().contains("radius_max"));
        let s = SubgridBubbles {
            liquid_viscosity: f32::NAN,
            ..default()
        };
        assert!(s.validate().unwrap_err().contains("liquid_viscosity"));
        let s = SubgridBubbles {
            pressure_iterations: 100,
            ..default()
        };
        assert!(s.validate().unwrap_err().contains("pressure_iterations"));
        assert!(SubgridBubbles::default().validate().is_ok());
    }
}
