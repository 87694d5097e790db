//! salva3d's DFSPH on phasefluid's peer dam break (peers/salva/dam_break_peer.ron): a water
//! column 0.146 × 0.292 × 0.146 m in the x = 0 corner of a closed tank 0.584 × 0.584 × 0.146 m,
//! 24 × 48 × 24 = 27,648 particles. Prints `time_s,front_x_m,volume_drift,wall_s` to stdout
//! and `wall_per_sim_s=<value>` at the end; a summary of checks goes to stderr.
//!
//!   salva-peer [--seconds T] [--every S] [--dt DT] [--viscosity XSPH]
//!
//! Our own code; salva's sources were read for how its API is called.

use std::sync::{
    atomic::{AtomicBool, Ordering},
    Arc, Mutex,
};
use std::time::Instant;

use salva3d::geometry::ParticlesContacts;
use salva3d::kernel::CubicSplineKernel;
use salva3d::math::{Real, Vector};
use salva3d::object::{interaction_groups::InteractionGroups, Boundary, Fluid};
use salva3d::solver::{DFSPHSolver, NonPressureForce, XSPHViscosity};
use salva3d::{LiquidWorld, TimestepManager};

/// Column edge along x and z, m (phasefluid's dam_break_peer.ron: 12 cells of 0.146/12 m).
const A: Real = 0.146;
/// Particles across the column in x and z (48 up).
const NX: usize = 24;
/// Tank, m: 4a long, 4a high (≥ 1.5 × the column's 2a), as deep as the column.
const TANK: [Real; 3] = [4.0 * A, 4.0 * A, A];
const RHO0: Real = 1000.0;
const G: Real = -9.81;

/// A "force" that applies nothing: it only copies the densities salva computed for this
/// substep (from the positions at its start) when armed. `NonPressureForce::solve` is the one
/// place salva hands its per-particle densities out (its DFSPH solver keeps them private).
struct DensityProbe {
    armed: Arc<AtomicBool>,
    out: Arc<Mutex<Vec<Real>>>,
}

impl NonPressureForce for DensityProbe {
    fn solve(
        &mut self,
        _timestep: &TimestepManager,
        _kernel_radius: Real,
        _fluid_fluid_contacts: &ParticlesContacts,
        _fluid_boundaries_contacts: &ParticlesContacts,
        _fluid: &mut Fluid,
        _boundaries: &[Boundary],
        densities: &[Real],
    ) {
        if self.armed.swap(false, Ordering::AcqRel) {
            let mut out = self.out.lock().unwrap();
            out.clear();
            out.extend_from_slice(densities);
        }
    }
}

struct Args {
    seconds: f64,
    every: f64,
    dt: Real,
    viscosity: Real,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        seconds: 0.5,
        every: 0.05,
        // 0.5 ms, stable here: over 0.25 s the fastest particle reached 3.6–4.0 m/s (the
        // front meeting the far wall), 2 mm a step, a third of the 6.08 mm spacing.
        dt: 0.0005,
        // XSPH smoothing off: with DFSPH at dt = 0.5 ms this dam break ran stable without
        // any viscosity (0.25 s: no particle past the boundary layer, no NaN; see the stderr
        // checks), so the smallest stable viscosity is none. `--viscosity E` adds XSPH with
        // coefficient E.
        viscosity: 0.0,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = |name: &str| -> Result<f64, String> {
            it.next()
                .ok_or_else(|| format!("{name} needs a value"))?
                .parse::<f64>()
                .map_err(|e| format!("{name}: {e}"))
        };
        match flag.as_str() {
            "--seconds" => a.seconds = value("--seconds")?,
            "--every" => a.every = value("--every")?,
            "--dt" => a.dt = value("--dt")? as Real,
            "--viscosity" => a.viscosity = value("--viscosity")? as Real,
            "-h" | "--help" => {
                println!("salva-peer [--seconds T (0.5)] [--every S (0.05)] [--dt DT (0.0005)] [--viscosity XSPH (0)]");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if !(a.seconds > 0.0 && a.every > 0.0 && a.dt > 0.0 && a.viscosity >= 0.0) {
        return Err("--seconds, --every and --dt must be > 0, --viscosity >= 0".into());
    }
    Ok(a)
}

/// The column's particles: a lattice of spacing s = a/24, centres half a spacing off the
/// walls (the same positions phasefluid seeds, 2 × 2 × 2 per cell of a/12).
fn column(s: Real) -> Vec<Vector<Real>> {
    let mut p = Vec::with_capacity(NX * 2 * NX * NX);
    for i in 0..NX {
        for j in 0..2 * NX {
            for k in 0..NX {
                p.push(Vector::new(
                    (i as Real + 0.5) * s,
                    (j as Real + 0.5) * s,
                    (k as Real + 0.5) * s,
                ));
            }
        }
    }
    p
}

/// The closed tank as one layer of static boundary particles: the shell of the fluid's
/// lattice extended by one spacing on every side (centres at −s/2 and L + s/2 across each
/// wall, edges and corners included), so a wall's boundary particles sit where the next
/// layer of fluid would be and the walls the fluid feels are at 0 and L. One surface layer
/// at the fluid's spacing is how salva samples a collider (`salva3d::sampling`, twice the
/// particle radius); the boundary volumes are salva's own (Akinci et al. 2012, 1 / Σ W over
/// the boundary neighbours, computed every substep). With the layer on the wall plane
/// itself, half a spacing from the first fluid layer, the fluid next to the walls starts at
/// about 1.5 ρ0 (salva's kernel, support 2 s) and the column blows apart in the first steps.
fn tank(s: Real) -> Vec<Vector<Real>> {
    let n = TANK.map(|l| (l / s).round() as i64);
    let mut p = Vec::new();
    for i in -1..=n[0] {
        for j in -1..=n[1] {
            for k in -1..=n[2] {
                let shell = [i, j, k].iter().zip(&n).any(|(&c, &m)| c == -1 || c == m);
                if shell {
                    p.push(Vector::new(
                        (i as Real + 0.5) * s,
                        (j as Real + 0.5) * s,
                        (k as Real + 0.5) * s,
                    ));
                }
            }
        }
    }
    p
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let s = A / NX as Real;
    let radius = s / 2.0;
    // smoothing factor 2: kernel support 2 · 2 · radius = 2 s (salva's examples' choice)
    let mut world = LiquidWorld::new(
        DFSPHSolver::<CubicSplineKernel, CubicSplineKernel>::new(),
        radius,
        2.0,
        1.0,
    );

    let mut fluid = Fluid::new(column(s), radius, RHO0, InteractionGroups::default());
    // Each particle holds its lattice cell, s³ (mass ρ0 s³, as phasefluid's), instead of
    // salva's default 0.8 (2r)³ = 0.8 s³: on this lattice salva's cubic spline (support 2 s)
    // sums to exactly 1/s³, so the column starts at ρ0 and holds the nominal volume
    // a × 2a × a, where with 0.8 s³ it would start at 0.8 ρ0 and settle 20 % lower.
    fluid.volumes.iter_mut().for_each(|v| *v = s * s * s);
    let armed = Arc::new(AtomicBool::new(false));
    let densities = Arc::new(Mutex::new(Vec::new()));
    fluid.nonpressure_forces.push(Box::new(DensityProbe {
        armed: armed.clone(),
        out: densities.clone(),
    }));
    if args.viscosity > 0.0 {
        fluid
            .nonpressure_forces
            .push(Box::new(XSPHViscosity::new(args.viscosity, 0.0)));
    }
    let n = fluid.num_particles();
    let mass = fluid.particle_mass(0);
    let fluid_handle = world.add_fluid(fluid);
    let walls = tank(s);
    let nb = walls.len();
    let _ = world.add_boundary(Boundary::new(walls, InteractionGroups::default()));
    let gravity = Vector::new(0.0, G, 0.0);
    eprintln!(
        "salva3d DFSPH: {n} fluid particles (spacing {s:.6} m, mass {mass:.4e} kg), {nb} boundary particles, dt {} s, XSPH viscosity {}, {} threads",
        args.dt,
        args.viscosity,
        rayon_threads()
    );

    // Volume, m³: Σ m_i / max(ρ_i, ρ0) with ρ_i the density salva computed. Clamped at ρ0
    // from below because a particle at the free surface (or a splash drop) has fewer
    // neighbours and an SPH density below ρ0 without being any bigger; unclamped, Σ m/ρ grows
    // with the free surface's area as the column spreads, which is not a volume change.
    // Clamped, it measures compression only — the error DFSPH itself drives to
    // max_density_error (it, too, counts under-density as no error) — the counterpart of
    // phasefluid's Σ_cells min(ρ/ρ0, 1) h³. The unclamped Σ m/ρ goes to stderr at the end.
    let volumes = |d: &[Real]| -> (f64, f64) {
        d.iter().fold((0.0, 0.0), |(c, u), &rho| {
            let m = mass as f64;
            (c + m / (rho.max(RHO0) as f64), u + m / rho as f64)
        })
    };

    let steps = (args.seconds / args.dt as f64).round() as u64;
    let every = ((args.every / args.dt as f64).round() as u64).max(1);
    println!("time_s,front_x_m,volume_drift,wall_s");
    let (mut v0, mut u0, mut last) = (0.0f64, 0.0f64, (0.0f64, 0.0f64));
    let mut nonfinite = false;
    let mut max_speed: Real = 0.0;
    let start = Instant::now();
    let mut wall = 0.0;
    // Step k advances from t_k = k dt; at a print time the probe is armed before the step, so
    // the densities it copies are those of the positions at t_k, where the front is read.
    for k in 0..=steps {
        let at_print = k % every == 0 || k == steps;
        let front = if at_print {
            armed.store(true, Ordering::Release);
            let f = world.fluids().get(fluid_handle).unwrap();
            f.positions.iter().map(|p| p.x).fold(Real::MIN, Real::max)
        } else {
            0.0
        };
        if k == steps {
            wall = start.elapsed().as_secs_f64();
        }
        // one more step at the end only to have salva compute the final densities (after
        // the wall time was taken)
        world.step(args.dt, &gravity);
        if at_print {
            let d = densities.lock().unwrap();
            let (v, u) = volumes(&d);
            if k == 0 {
                (v0, u0) = (v, u);
            }
            last = (v, u);
            let w = if k == steps {
                wall
            } else {
                start.elapsed().as_secs_f64()
            };
            println!(
                "{:.4},{:.6},{:.6e},{:.3}",
                k as f64 * args.dt as f64,
                front,
                v / v0 - 1.0,
                w
            );
            let f = world.fluids().get(fluid_handle).unwrap();
            for (p, v) in f.positions.iter().zip(&f.velocities) {
                nonfinite |= !(p.iter().all(|c| c.is_finite()) && v.iter().all(|c| c.is_finite()));
                max_speed = max_speed.max(v.norm());
            }
        }
    }
    let sim = steps as f64 * args.dt as f64;
    println!("wall_per_sim_s={:.3}", wall / sim);

    let f = world.fluids().get(fluid_handle).unwrap();
    let outside = f
        .positions
        .iter()
        .filter(|p| (0..3).any(|a| !(p[a] >= -0.5 * s && p[a] <= TANK[a] + 0.5 * s)))
        .count();
    eprintln!(
        "checks: {} particles, {outside} past the boundary layer (leaked), non-finite state: {nonfinite}, largest speed seen {max_speed:.3} m/s, unclamped Σm/ρ drift {:.4e}, nominal volume {:.6e} m³ (clamped Σm/max(ρ,ρ0) at t=0: {v0:.6e} m³, at the end {:.6e} m³)",
        f.num_particles(),
        last.1 / u0 - 1.0,
        (A * 2.0 * A * A) as f64,
        last.0
    );
}

fn rayon_threads() -> usize {
    // salva's `parallel` feature runs its loops on rayon's global pool (one thread a core)
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
