//! Heat and phase-change cases: heat-erf, cube-cooling, the Stefan problems and the
//! insulated box (REFERENCE.md §2).

use std::f64::consts::PI;

use super::{CaseReport, Metric, Size, Timing, count_metric, parse, start};

/// The error function, Abramowitz & Stegun 7.1.26 (|error| <= 1.5e-7).
pub fn erf(x: f64) -> f64 {
    let s = x.signum();
    let x = x.abs();
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-x * x).exp();
    s * y
}

/// Root λ of the one-phase Stefan problem, λ e^{λ²} erf(λ) = St/√π (REFERENCE.md §2), by
/// bisection.
pub fn stefan_lambda(st: f64) -> f64 {
    bisect(0.0, 3.0, |l| {
        l * (l * l).exp() * erf(l) - st / std::f64::consts::PI.sqrt()
    })
}

/// Root of `f` in [lo, hi] by bisection, for f that changes sign once there (either way).
fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let rising = f(hi) > f(lo);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == rising {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

const HEAT_ERF: &str = "(
    domain: (size: (0.032, 0.001, 0.001), resolution: (64, 2, 2), capacity: 2048),
    solver: (frame_dt: 1.0, gravity: (0.0, 0.0, 0.0), density_correction: false, heat_tolerance: 1e-6),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: (0.032, 0.001, 0.001), temperature: 293.15),
        HeatEmitter(region: Wall(XMin), output: Temperature(303.15)),
    ],
)";

/// Σ over odd m = 1, 3, 5, … of `coefficient(m) · e^{−rate(m)}`, summed until the
/// exponential falls below 1e-16 (the series of the slab solutions below; positive rates).
fn odd_series(coefficient: impl Fn(f64) -> f64, rate: impl Fn(f64) -> f64) -> f64 {
    let mut sum = 0.0;
    for n in 0..100_000u32 {
        let m = (2 * n + 1) as f64;
        let decay = (-rate(m)).exp();
        sum += coefficient(m) * decay;
        if decay < 1e-16 {
            break;
        }
    }
    sum
}

/// The insulated slab 0 ≤ x ≤ L, held at T_s at x = 0 from t = 0 and insulated at x = L:
/// θ = (T − T_s)/(T_i − T_s) = Σₙ 4/((2n+1)π) sin(kₙx) e^{−kₙ² a t}, kₙ = (2n+1)π/(2L)
/// (Carslaw & Jaeger §3.3; REFERENCE.md §2), for t > 0.
pub fn slab_theta(x: f64, len: f64, a: f64, t: f64) -> f64 {
    let k = |m: f64| m * PI / (2.0 * len);
    odd_series(
        |m| 4.0 / (m * PI) * (k(m) * x).sin(),
        |m| k(m) * k(m) * a * t,
    )
}

/// A slab 0 ≤ x ≤ A with both faces held at 0 from a uniform start of 1:
/// f = Σ_{m odd} 4/(mπ) sin(mπx/A) e^{−m²π² Fo}, Fo = a t / A². The cube of side A is the
/// product of three (REFERENCE.md §2 tabulates its centre and mean).
pub fn wall_slab_theta(x: f64, side: f64, fo: f64) -> f64 {
    odd_series(
        |m| 4.0 / (m * PI) * (m * PI * x / side).sin(),
        |m| (m * PI).powi(2) * fo,
    )
}

/// The mean over 0 ≤ x ≤ A of [`wall_slab_theta`]: Σ_{m odd} 8/(m²π²) e^{−m²π² Fo}.
pub fn wall_slab_mean(fo: f64) -> f64 {
    odd_series(|m| 8.0 / (m * PI).powi(2), |m| (m * PI).powi(2) * fo)
}

/// heat-erf: a wall stepped from 20 °C to 30 °C against a water slab 32 mm long whose far
/// wall is insulated. The exact answer is the finite-slab series ([`slab_theta`]): at 600 s
/// it differs from the semi-infinite erf solution by about 0.9 % (relative L2), so erf is
/// only printed beside it. Relative L2 error of the particle temperatures at t = 600 s,
/// against the size of the change. A sweep refines Δt with h (Δt = 1 s at 64 cells), so its
/// observed order is that of the whole scheme (backward Euler in time: first order at best).
pub fn heat_erf(size: Size) -> Result<CaseReport, String> {
    let mut scene = parse(HEAT_ERF, "heat-erf")?;
    let steps = match size {
        Size::Full | Size::Sweep(_) => 600,
        Size::Small => {
            scene.domain.resolution = Some([32, 2, 2]);
            scene.domain.size = bevy::math::Vec3::new(0.032, 0.002, 0.002);
            scene.domain.capacity = 32 * 4 * 8;
            if let Some(SceneBodyBox { max, .. }) = scene.bodies.first_mut().map(as_box) {
                *max = scene.domain.size;
            }
            300
        }
    };
    let mut steps = steps;
    if let Some(n) = size.cells() {
        // n cells along the same 32 mm, two cells across; Δt ∝ h (1 s at 64 cells), the
        // same 600 s
        let h = 0.032 / n as f32;
        scene.domain.resolution = Some([n, 2, 2]);
        scene.domain.size = bevy::math::Vec3::new(0.032, 2.0 * h, 2.0 * h);
        scene.domain.capacity = n * 4 * 8;
        if let Some(SceneBodyBox { max, .. }) = scene.bodies.first_mut().map(as_box) {
            *max = scene.domain.size;
        }
        scene.solver.frame_dt = 64.0 / n as f32;
        steps = (600 * n).div_ceil(64);
    }
    scene.solver.dump_every = steps;
    let m = scene.domain.materials;
    let a = (m.liquid_conductivity / (m.liquid_density * m.liquid_specific_heat)) as f64;
    let len = scene.domain.size.x as f64;
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let dump = sim.dumps.last().ok_or("no particle dump")?;
    let t = sim
        .rows
        .last()
        .map(|r| r.time as f64)
        .ok_or("no statistics")?;
    let (ts, ti) = (303.15f64, 293.15f64);
    let (mut num, mut den, mut num_erf) = (0.0, 0.0, 0.0);
    for p in &dump.particles {
        let x = p[1] as f64;
        let exact = ts + (ti - ts) * slab_theta(x, len, a, t);
        let semi_infinite = ts + (ti - ts) * erf(x / (2.0 * (a * t).sqrt()));
        num += (p[7] as f64 - exact).powi(2);
        num_erf += (p[7] as f64 - semi_infinite).powi(2);
        den += (exact - ti).powi(2);
    }
    let rel = (num / den).sqrt();
    let rel_erf = (num_erf / den).sqrt();
    let x_half = 0.954 * (a * t).sqrt();
    let last = sim.rows.last().ok_or("no statistics")?;
    // issue #17's 0.3 % is stated at 64 cells; the small run (32 cells, Δt = 1 s, 300 s) is
    // held to it scaled by the second order of the space discretisation, 4 × 0.3 %
    let (tolerance, source) = match size {
        Size::Small => (
            0.012,
            "issue #17's 0.3 % at 64 cells, scaled by (64/32)^2 (second order in space) to the \
             small run's 32 cells; against the insulated finite slab's series solution \
             (Carslaw & Jaeger §3.3, REFERENCE.md §2)",
        ),
        _ => (
            0.003,
            "issue #17: <= 0.3 % at 64 cells, against the insulated finite slab's series \
             solution (Carslaw & Jaeger §3.3, REFERENCE.md §2)",
        ),
    };
    Ok(CaseReport {
        metrics: vec![Metric::new(
            "heat-erf",
            "relative_l2_error",
            rel,
            Some(tolerance),
            source,
        )],
        table: vec![format!(
            "t = {t:.0} s, dt = {:.3} s, a = {a:.4e} m^2/s, half-way point {:.2} mm, heat CG {} it \
             (res {:.1e}); against erf (the semi-infinite body, not this slab) {:.4} %",
            scene.solver.frame_dt,
            x_half * 1e3,
            last.heat_iterations,
            last.heat_residual,
            rel_erf * 100.0
        )],
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

struct SceneBodyBox<'a> {
    max: &'a mut bevy::math::Vec3,
}

fn as_box(b: &mut crate::scene::SceneBody) -> SceneBodyBox<'_> {
    match b {
        crate::scene::SceneBody::LiquidBox { max, .. }
        | crate::scene::SceneBody::IceBox { max, .. } => SceneBodyBox { max },
        _ => unreachable!("heat cases start with a box"),
    }
}

/// Root λ of the two-phase Stefan problem (REFERENCE.md §2, ρ_s = ρ_l):
/// St_l/(e^{λ²} erf λ) − St_s/(ν e^{ν²λ²} erfc(νλ)) = λ√π, ν = √(a_l/a_s), by bisection.
pub fn stefan_two_phase_lambda(st_l: f64, st_s: f64, nu: f64) -> f64 {
    bisect(1e-6, 3.0, |l| {
        st_l / ((l * l).exp() * erf(l))
            - st_s / (nu * (nu * nu * l * l).exp() * (1.0 - erf(nu * l)))
            - l * std::f64::consts::PI.sqrt()
    })
}

/// Materials of the Stefan cases: REFERENCE.md §2's ice/water values with ρ_s = ρ_l
/// (a_l = 1.330e-7, a_s = 1.163e-6 m²/s).
const STEFAN_MATERIALS: &str = "materials: (liquid_density: 999.8, liquid_specific_heat: 4218.0, \
    liquid_conductivity: 0.561, solid_density: 999.8, solid_specific_heat: 2101.0, \
    solid_conductivity: 2.443, latent_heat_fusion: 334000.0)";

/// One 1D Stefan problem: a slab of `cells` cells of 0.25 mm (0.5 mm for freezing), a wall
/// held at `t_wall` at x = 0, the initial matter, and (two-phase) the far wall held at the
/// initial temperature.
#[derive(Clone, Copy)]
struct StefanSpec {
    name: &'static str,
    cells: u32,
    cell: f32,
    t_wall: f32,
    ice: bool,
    t_init: f32,
    far_wall_held: bool,
    seconds: f64,
    tolerance: f64,
    source: &'static str,
}

fn stefan_scene(sp: &StefanSpec, cells: u32) -> String {
    let len = sp.cell * cells as f32;
    let body = if sp.ice { "IceBox" } else { "LiquidBox" };
    let far = if sp.far_wall_held {
        format!(
            "HeatEmitter(region: Wall(XMax), output: Temperature({})),",
            sp.t_init
        )
    } else {
        String::new()
    };
    format!(
        "(domain: (size: ({len}, {c2}, {c2}), resolution: ({cells}, 2, 2), capacity: {cap}, {STEFAN_MATERIALS}),
          solver: (frame_dt: 5.0, gravity: (0.0, 0.0, 0.0), density_correction: false, heat_tolerance: 1e-6),
          bodies: [
            {body}(min: (0.0, 0.0, 0.0), max: ({len}, {c2}, {c2}), temperature: {t}),
            HeatEmitter(region: Wall(XMin), output: Temperature({tw})),
            {far}
          ])",
        c2 = 2.0 * sp.cell,
        cap = cells * 4 * 8 * 2,
        t = sp.t_init,
        tw = sp.t_wall,
    )
}

/// Run a Stefan case: the front (the slab's liquid fraction for melting, solid fraction for
/// freezing, times its length: the enthalpy method's front) against 2λ√(a t).
fn stefan_case(sp: &StefanSpec, size: Size) -> Result<CaseReport, String> {
    // Small: half the cells, twice as wide, over half the time (the front stays inside)
    let (cells, seconds, spec) = match size {
        Size::Full | Size::Sweep(_) => (sp.cells, sp.seconds, None),
        Size::Small => (sp.cells / 2, sp.seconds / 2.0, Some(2.0 * sp.cell)),
    };
    // a sweep keeps the slab's length and changes the cell count
    let (cells, spec) = match size.cells() {
        Some(n) => (n, Some(sp.cell * sp.cells as f32 / n as f32)),
        None => (cells, spec),
    };
    let sp = &StefanSpec {
        cell: spec.unwrap_or(sp.cell),
        ..*sp
    };
    let scene = parse(&stefan_scene(sp, cells), sp.name)?;
    let m = scene.domain.materials;
    let tm = m.melting_point as f64;
    let a_l = (m.liquid_conductivity / (m.liquid_density * m.liquid_specific_heat)) as f64;
    let a_s = (m.solid_conductivity / (m.solid_density * m.solid_specific_heat)) as f64;
    let lf = m.latent_heat_fusion as f64;
    let melting = (sp.t_wall as f64) > tm;
    let (lambda, a_front, label) = if melting {
        let st_l = m.liquid_specific_heat as f64 * (sp.t_wall as f64 - tm) / lf;
        let st_s = m.solid_specific_heat as f64 * (tm - sp.t_init as f64).max(0.0) / lf;
        if st_s > 0.0 {
            let nu = (a_l / a_s).sqrt();
            (
                stefan_two_phase_lambda(st_l, st_s, nu),
                a_l,
                format!("St_l = {st_l:.5}, St_s = {st_s:.5}"),
            )
        } else {
            (stefan_lambda(st_l), a_l, format!("St = {st_l:.5}"))
        }
    } else {
        let st_s = m.solid_specific_heat as f64 * (tm - sp.t_wall as f64) / lf;
        (stefan_lambda(st_s), a_s, format!("St_s = {st_s:.5}"))
    };
    let len = (sp.cell * cells as f32) as f64;
    let h = sp.cell as f64;
    let steps = (seconds / scene.solver.frame_dt as f64).round() as u32;
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let mut worst: f64 = 0.0;
    // the whole run, the first frames included (reported, not judged)
    let mut worst_all: f64 = 0.0;
    // a grid so coarse that the front never spans 8 cells is judged at the end of the run
    let (mut resolved, mut last_err) = (false, f64::NAN);
    let mut worst_row = String::new();
    let mut table = vec![
        format!("{label}, lambda = {lambda:.6}"),
        "   t (s)   front (mm)   exact (mm)   rel. error".to_string(),
    ];
    for (k, r) in sim.rows.iter().enumerate() {
        let t = r.time as f64;
        let exact = 2.0 * lambda * (a_front * t).sqrt();
        let liquid_fraction = r.latent_particles as f64 / r.particles.max(1) as f64;
        let fraction = if melting {
            liquid_fraction
        } else {
            1.0 - liquid_fraction
        };
        let front = fraction * len;
        let err = (front - exact).abs() / exact;
        worst_all = worst_all.max(err);
        // the front is resolved once it has crossed 8 cells
        let mut new_worst = false;
        if exact >= 8.0 * h {
            new_worst = err > worst;
            worst = worst.max(err);
            resolved = true;
        }
        last_err = err;
        if new_worst {
            worst_row = format!(
                "worst: t = {t:.0} s, front {:.3} mm, exact {:.3} mm, rel. error {err:.4}",
                front * 1e3,
                exact * 1e3
            );
        }
        if k % (sim.rows.len() / 8).max(1) == 0 || k + 1 == sim.rows.len() {
            table.push(format!(
                "{t:8.0} {:12.3} {:12.3} {err:12.4}",
                front * 1e3,
                exact * 1e3
            ));
        }
    }
    if resolved {
        table.push(worst_row);
    } else {
        worst = last_err;
        table.push("the front never spanned 8 cells: the error is the final one".into());
    }
    let counts_constant = sim.rows.iter().all(|r| r.liquid + r.solid == r.particles);
    Ok(CaseReport {
        metrics: vec![
            Metric::new(
                sp.name,
                "max_front_relative_error",
                worst,
                Some(sp.tolerance),
                sp.source,
            ),
            Metric::new(
                sp.name,
                "max_front_relative_error_whole_run",
                worst_all,
                None,
                "every frame, the first included (issue #17 asks for 3 %); reported",
            ),
            count_metric(sp.name, "ice_plus_water_count_changes", counts_constant),
        ],
        table,
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

/// stefan-melt: ice at 0 °C melted from a wall at 10 °C; s = 2λ√(a_l t), λ e^{λ²} erf λ =
/// St/√π (REFERENCE.md §2: St = 0.12629, λ = 0.246236, s(1 h) = 10.777 mm). 64 cells over
/// 16 mm, 1 h.
pub fn stefan_melt(size: Size) -> Result<CaseReport, String> {
    stefan_case(
        &StefanSpec {
            name: "stefan-melt",
            cells: 64,
            cell: 0.25e-3,
            t_wall: 283.15,
            ice: true,
            t_init: 273.15,
            far_wall_held: false,
            seconds: 3600.0,
            tolerance: 0.05,
            source: "issue #3: within 5 % of the Neumann solution (once the front spans 8 cells); REFERENCE.md §2",
        },
        size,
    )
}

/// stefan-melt-st1: ice at 0 °C melted from a wall at 80 °C, Stefan number
/// c_l ΔT / L = 1.01 (REFERENCE.md §2 tabulates λ = 0.620063 at St 1; the case solves for its
/// own St). 64 cells over 16 mm, 600 s: the front reaches about 11 mm.
pub fn stefan_melt_st1(size: Size) -> Result<CaseReport, String> {
    stefan_case(
        &StefanSpec {
            name: "stefan-melt-st1",
            cells: 64,
            cell: 0.25e-3,
            t_wall: 353.15,
            ice: true,
            t_init: 273.15,
            far_wall_held: false,
            seconds: 600.0,
            tolerance: 0.03,
            source: "issue #17: within 3 % of the Neumann solution at St 1 (once the front spans 8 cells); REFERENCE.md §2",
        },
        size,
    )
}

/// stefan-two-phase: ice at −10 °C melted from a wall at 10 °C (REFERENCE.md §2: λ =
/// 0.197875, s(1 h) = 8.660 mm). Heat reaches ~√(a_s t) into the ice, ~30 times the front
/// distance, so the slab is 256 cells of 0.25 mm (the melt case's cell size) with the far
/// wall held at −10 °C, over 600 s.
pub fn stefan_two_phase(size: Size) -> Result<CaseReport, String> {
    // `--small` keeps the case's own 0.25 mm cells (at 0.5 mm the front is 5.3 % off with
    // sub-cell relaxation, 1.2 % without: docs/benchmarks/heat-scheme.md) over half the time
    let small = matches!(size, Size::Small);
    stefan_case(
        &StefanSpec {
            name: "stefan-two-phase",
            cells: 256,
            cell: 0.25e-3,
            t_wall: 283.15,
            ice: true,
            t_init: 263.15,
            far_wall_held: true,
            seconds: if small { 300.0 } else { 600.0 },
            tolerance: 0.05,
            source: "issue #3: within 5 % of the two-phase Neumann solution (once the front spans 8 cells); REFERENCE.md §2",
        },
        if small { Size::Full } else { size },
    )
}

/// stefan-freeze: water at 0 °C frozen from a wall at −10 °C; s = 2λ√(a_s t) (REFERENCE.md
/// §2: St_s = 0.06290, λ = 0.175532, s(1 h) = 22.716 mm). 64 cells over 32 mm, 1 h.
pub fn stefan_freeze(size: Size) -> Result<CaseReport, String> {
    stefan_case(
        &StefanSpec {
            name: "stefan-freeze",
            cells: 64,
            cell: 0.5e-3,
            t_wall: 263.15,
            ice: false,
            t_init: 273.15,
            far_wall_held: false,
            seconds: 3600.0,
            tolerance: 0.05,
            source: "issue #3: within 5 % of the Neumann solution (once the front spans 8 cells); REFERENCE.md §2",
        },
        size,
    )
}

/// cube-cooling: a water cube at 30 °C whose six walls are held at 10 °C. REFERENCE.md §2
/// tabulates the centre and mean of (T − T_w)/(T₀ − T_w) against Fo = a t / A²; issue #17
/// asks for 2 % relative error at Fo = 0.05 and 0.1. The exact solution is the product of
/// three wall-held slabs ([`wall_slab_theta`], checked against the table in the unit tests),
/// evaluated at the very particles that are averaged: the centre is the particles within a
/// cell of it, the mean is every particle. 20³ cells (A = 10 mm), Δt = 0.1 s (backward
/// Euler's error on the slowest mode is ~n z²/2 ≈ 0.6 % at Fo 0.1; 0.25 s at the small size).
pub fn cube_cooling(size: Size) -> Result<CaseReport, String> {
    let (n, dt) = match size {
        Size::Full => (20u32, 0.1f32),
        Size::Small => (12, 0.25),
        Size::Sweep(s) => (s.cells, 0.1),
    };
    let a_side = 0.01f32;
    let (t0, tw) = (303.15f32, 283.15f32);
    let walls: String = ["XMin", "XMax", "YMin", "YMax", "ZMin", "ZMax"]
        .iter()
        .map(|w| format!("HeatEmitter(region: Wall({w}), output: Temperature({tw})),"))
        .collect();
    let text = format!(
        "(domain: (size: ({a_side}, {a_side}, {a_side}), resolution: ({n}, {n}, {n}), capacity: {cap}),
          solver: (frame_dt: {dt}, gravity: (0.0, 0.0, 0.0), density_correction: false, heat_tolerance: 1e-6),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: ({a_side}, {a_side}, {a_side}), temperature: {t0}), {walls}])",
        cap = n * n * n * 8
    );
    let mut scene = parse(&text, "cube-cooling")?;
    let m = scene.domain.materials;
    let a = (m.liquid_conductivity / (m.liquid_density * m.liquid_specific_heat)) as f64;
    let side = a_side as f64;
    let fo_time = |fo: f64| fo * side.powi(2) / a;
    let step_05 = (fo_time(0.05) / dt as f64).round() as u32;
    scene.solver.dump_every = step_05;
    let mut sim = start(&scene, size)?;
    sim.advance(2 * step_05, |_| {})?;
    let reference = [(0.05, 0.46066, 0.12196), (0.1, 0.10683, 0.02758)];
    let mut metrics = Vec::new();
    let mut table = vec![
        "   Fo   centre   exact (table)   mean   exact (table)   rel. error centre, mean"
            .to_string(),
    ];
    for (k, (fo, c_ref, m_ref)) in reference.iter().enumerate() {
        let step = step_05 * (k as u32 + 1);
        let dump = sim
            .dumps
            .iter()
            .find(|d| d.step == step)
            .ok_or("cube-cooling: missing particle dump")?;
        let row = sim
            .rows
            .iter()
            .find(|r| r.step == step)
            .ok_or("cube-cooling: missing statistics")?;
        let fo_actual = a * row.time as f64 / side.powi(2);
        let exact_at = |p: &[f32]| -> f64 {
            (1..4)
                .map(|i| wall_slab_theta(p[i] as f64, side, fo_actual))
                .product()
        };
        let theta = |p: &[f32]| ((p[7] - tw) / (t0 - tw)) as f64;
        let half = 0.5 * a_side;
        let h = a_side / n as f32;
        let centre: Vec<&[f32]> = dump
            .particles
            .iter()
            .map(|p| &p[..])
            .filter(|p| {
                (p[1] - half).abs() < h && (p[2] - half).abs() < h && (p[3] - half).abs() < h
            })
            .collect();
        let mean_of = |ps: &[&[f32]], f: &dyn Fn(&[f32]) -> f64| {
            ps.iter().map(|p| f(p)).sum::<f64>() / ps.len().max(1) as f64
        };
        let all: Vec<&[f32]> = dump.particles.iter().map(|p| &p[..]).collect();
        let (c, c_exact) = (mean_of(&centre, &theta), mean_of(&centre, &exact_at));
        let (mean, mean_exact) = (mean_of(&all, &theta), mean_of(&all, &exact_at));
        let (ec, em) = (
            (c - c_exact).abs() / c_exact,
            (mean - mean_exact).abs() / mean_exact,
        );
        table.push(format!(
            "{fo_actual:6.3} {c:8.5} {c_exact:8.5} ({c_ref:.5}) {mean:8.5} {mean_exact:8.5} ({m_ref:.5}) {:7.3} % {:7.3} %",
            ec * 100.0,
            em * 100.0
        ));
        let source = "issue #17: within 2 % relative error of the exact series at the same \
                      particles (REFERENCE.md §2)";
        metrics.push(Metric::new(
            "cube-cooling",
            &format!("centre_relative_error_fo_{fo}"),
            ec,
            Some(0.02),
            source,
        ));
        metrics.push(Metric::new(
            "cube-cooling",
            &format!("mean_relative_error_fo_{fo}"),
            em,
            Some(0.02),
            source,
        ));
    }
    // the case's error, first (the report plots the first metric)
    let worst = metrics.iter().map(|m| m.value).fold(0.0, f64::max);
    metrics.insert(
        0,
        Metric::new(
            "cube-cooling",
            "max_relative_error",
            worst,
            Some(0.02),
            "largest of the centre and mean relative errors at Fo 0.05 and 0.1",
        ),
    );
    Ok(CaseReport {
        metrics,
        table,
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

const ENTHALPY_INSULATED: &str = "(
    domain: (size: (0.01, 0.01, 0.00125), resolution: (16, 16, 2), capacity: 4096),
    solver: (frame_dt: 2.0, gravity: (0.0, 0.0, 0.0), density_correction: false, heat_tolerance: 1e-6),
    bodies: [
        IceBox(min: (0.0, 0.0, 0.0), max: (0.005, 0.01, 0.00125), temperature: 263.15),
        LiquidBox(min: (0.005, 0.0, 0.0), max: (0.01, 0.01, 0.00125), temperature: 303.15),
    ],
)";

/// enthalpy-insulated: ice at −10 °C beside water at 30 °C in a closed, insulated box. The
/// enthalpy Σ m (l + c (T − T_m)) must stay constant while ice melts (REFERENCE.md §2,
/// energy bookkeeping), and ice + water particles are conserved one for one.
pub fn enthalpy_insulated(size: Size) -> Result<CaseReport, String> {
    let scene = parse(ENTHALPY_INSULATED, "enthalpy-insulated")?;
    let steps = match size {
        Size::Full | Size::Sweep(_) => 600,
        Size::Small => 150,
    };
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let first = sim.rows.first().ok_or("no statistics")?;
    let last = sim.rows.last().ok_or("no statistics")?;
    let drift = ((last.enthalpy - first.enthalpy) as f64 / first.enthalpy as f64).abs();
    let counts_constant = sim
        .rows
        .iter()
        .all(|r| r.liquid + r.solid == first.particles);
    Ok(CaseReport {
        metrics: vec![
            Metric::new(
                "enthalpy-insulated",
                "enthalpy_drift",
                drift,
                Some(0.005),
                "issue #3: <= 0.5 %; conservation of energy in an insulated box",
            ),
            count_metric(
                "enthalpy-insulated",
                "ice_plus_water_count_changes",
                counts_constant,
            ),
        ],
        table: vec![format!(
            "t = {:.0} s: solid {} -> {}, liquid {} -> {}, mean T liquid {:.2} K, solid {:.2} K, H {:.4} -> {:.4} J",
            last.time,
            first.solid,
            last.solid,
            first.liquid,
            last.liquid,
            last.mean_temp_liquid,
            last.mean_temp_solid,
            first.enthalpy,
            last.enthalpy
        )],
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

/// ice-melt: a cube of ice at −5 °C, half the box wide, in water at 60 °C filling the rest of
/// a closed, insulated box, no gravity (issue #17: "an 8³ ice block in 60 °C water melts
/// completely"). The water holds about seven times the heat the ice needs, so the ice must
/// melt to the last particle; the box then holds water at the adiabatic mixing temperature
/// T_f = T_m + (ē − L_f)/c_l, ē the particles' mean specific enthalpy at the start. With
/// particles that never even out inside a cell (FLIP heat, no sub-cell relaxation) the last
/// ice particles stall at T_m once their cells' means stop changing. 16³ cells of 1 mm, the
/// block 8³ cells (`--small`: 8³, the block 4³).
pub fn ice_melt(size: Size) -> Result<CaseReport, String> {
    let n = match size {
        Size::Full => 16u32,
        Size::Small => 8,
        Size::Sweep(s) => s.cells,
    };
    let h = 1e-3f32;
    let side = n as f32 * h;
    let (lo, hi) = (0.25 * side, 0.75 * side);
    let (t_ice, t_water) = (268.15f32, 333.15f32);
    // the water: five boxes around the block (a slab under it, one beside it on each side
    // of x, two on z, one above)
    let boxes = [
        ([0.0, 0.0, 0.0], [side, lo, side]),
        ([0.0, hi, 0.0], [side, side, side]),
        ([0.0, lo, 0.0], [lo, hi, side]),
        ([hi, lo, 0.0], [side, hi, side]),
        ([lo, lo, 0.0], [hi, hi, lo]),
        ([lo, lo, hi], [hi, hi, side]),
    ];
    let water: String = boxes
        .iter()
        .map(|(a, b)| {
            format!(
                "LiquidBox(min: ({}, {}, {}), max: ({}, {}, {}), temperature: {t_water}),",
                a[0], a[1], a[2], b[0], b[1], b[2]
            )
        })
        .collect();
    let text = format!(
        "(domain: (size: ({side}, {side}, {side}), resolution: ({n}, {n}, {n}), capacity: {cap}),
          solver: (frame_dt: 0.5, gravity: (0.0, 0.0, 0.0), density_correction: false, heat_tolerance: 1e-6),
          bodies: [IceBox(min: ({lo}, {lo}, {lo}), max: ({hi}, {hi}, {hi}), temperature: {t_ice}), {water}])",
        cap = n * n * n * 8
    );
    let scene = parse(&text, "ice-melt")?;
    let m = scene.domain.materials;
    let seconds = match size {
        Size::Small => 150.0,
        _ => 300.0,
    };
    let steps = (seconds / 0.5f32).round() as u32;
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let first = sim.rows.first().ok_or("ice-melt: no statistics")?;
    let last = sim.rows.last().ok_or("ice-melt: no statistics")?;
    let (ni, nw) = (first.solid as f64, first.liquid as f64);
    let (tm, lf) = (m.melting_point as f64, m.latent_heat_fusion as f64);
    let (cl, cs) = (m.liquid_specific_heat as f64, m.solid_specific_heat as f64);
    let e_mean =
        (nw * (lf + cl * (t_water as f64 - tm)) + ni * cs * (t_ice as f64 - tm)) / (ni + nw);
    let t_mix = tm + (e_mean - lf) / cl;
    let left = last.solid as f64 / ni.max(1.0);
    let melted_at = sim
        .rows
        .iter()
        .find(|r| r.solid == 0)
        .map(|r| format!("{:.1} s", r.time))
        .unwrap_or_else(|| "never".into());
    let t_err = (last.mean_temp_liquid as f64 - t_mix).abs();
    let drift = ((last.enthalpy - first.enthalpy) as f64 / first.enthalpy as f64).abs();
    let counts_constant = sim
        .rows
        .iter()
        .all(|r| r.liquid + r.solid == first.particles);
    // a drift of 0.5 % of the enthalpy (enthalpy-insulated's tolerance) moves the mixing
    // temperature by 0.005 ē / c_l
    let t_tol = 0.005 * e_mean / cl;
    Ok(CaseReport {
        metrics: vec![
            Metric::new(
                "ice-melt",
                "solid_fraction_left",
                left,
                Some(0.0),
                "issue #17: the block melts completely (the water holds ~7x the heat it needs)",
            ),
            Metric::new(
                "ice-melt",
                "mixing_temperature_error_k",
                t_err,
                Some(t_tol),
                "conservation of energy: the adiabatic mixing temperature, within 0.5 % of the enthalpy",
            ),
            Metric::new(
                "ice-melt",
                "enthalpy_drift",
                drift,
                Some(0.005),
                "conservation of energy in an insulated box (enthalpy-insulated's tolerance)",
            ),
            count_metric("ice-melt", "ice_plus_water_count_changes", counts_constant),
        ],
        table: vec![format!(
            "{n}^3 cells, block {} cells wide: solid {} -> {} (melted: {melted_at}), t = {:.0} s; mean T liquid {:.3} K, mixing T {t_mix:.3} K; H {:.5e} -> {:.5e} J",
            n / 2,
            first.solid,
            last.solid,
            last.time,
            last.mean_temp_liquid,
            first.enthalpy,
            last.enthalpy
        )],
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}
