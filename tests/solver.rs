//! The shared CG on the software adapter: each solve stops at its own tolerance and within
//! its own budget, and the multigrid preconditioner solves the same systems as Jacobi in far
//! fewer iterations, on a flow with a free surface, walls and a moving front.

use phasefluid::{headless::HeadlessSim, scene::FluidScene, stats::FluidStatsRow};

/// A small dam break (32 x 16 x 8 cells, a free surface and four walls), with heat: the
/// column is warmer than the tank's air, so the heat stage solves every frame too, with heat
/// sped up 10⁶ times (as the paper's scenes are) so that its solve has work to do.
fn dam(solver: &str) -> FluidScene {
    let text = format!(
        "(domain: (size: (1.0, 0.5, 0.25), resolution: (32, 16, 8), capacity: 20000),
          solver: (thermal_time_scale: 1e6, {solver}),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.3, 0.4, 0.25), temperature: 330.0)])"
    );
    FluidScene::from_ron(&text, "solver-test.ron").unwrap_or_else(|e| panic!("{e}"))
}

fn run(solver: &str, steps: u32) -> Vec<FluidStatsRow> {
    let mut sim = HeadlessSim::new(&dam(solver), None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(steps, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    sim.rows
}

/// Rows after the first (whose solves start from a lattice at rest).
fn moving(rows: &[FluidStatsRow]) -> &[FluidStatsRow] {
    &rows[2..]
}

/// The same flow, to the solves' tolerance: the surge front within a quarter of a cell (of
/// size h), the largest speed within 1 %.
fn assert_same_flow(a: &FluidStatsRow, b: &FluidStatsRow, h: f32) {
    assert!(
        (a.front_x - b.front_x).abs() < 0.25 * h,
        "step {}: front {} vs {}",
        a.step,
        a.front_x,
        b.front_x
    );
    assert!(
        (a.max_speed - b.max_speed).abs() <= 0.01 * b.max_speed.max(1e-3),
        "step {}: largest speed {} vs {}",
        a.step,
        a.max_speed,
        b.max_speed
    );
}

/// Every tolerance and every budget is obeyed by its own solve: a loose tolerance stops a
/// solve early, a tight one runs it further, and a budget of one iteration leaves it at one.
/// The multigrid and Jacobi agree on the flow, and the multigrid needs at most a quarter of
/// Jacobi's pressure iterations at this size.
#[test]
fn each_solve_obeys_its_own_tolerance_and_budget() {
    let steps = 12;
    let tight = "pressure_tolerance: 1e-6, density_tolerance: 1e-4, heat_tolerance: 1e-7, \
                 pressure_iterations: 60, density_iterations: 60, heat_iterations: 60";
    let loose = "pressure_tolerance: 1e-2, density_tolerance: 3e-1, heat_tolerance: 1e-2";
    let capped = "pressure_iterations: 1, density_iterations: 1, heat_iterations: 1, \
                  pressure_tolerance: 1e-6, density_tolerance: 1e-4, heat_tolerance: 1e-7";
    let t = run(tight, steps);
    let l = run(loose, steps);
    let c = run(capped, steps);
    for ((rt, rl), rc) in moving(&t).iter().zip(moving(&l)).zip(moving(&c)) {
        // converged to each tolerance (the residual the GPU measured at its last iteration)
        assert!(
            rt.pressure_residual <= 1e-6,
            "pressure {}",
            rt.pressure_residual
        );
        assert!(
            rt.density_residual <= 1e-4,
            "density {}",
            rt.density_residual
        );
        assert!(rt.heat_residual <= 1e-7, "heat {}", rt.heat_residual);
        assert!(rl.pressure_residual <= 1e-2 && rl.density_residual <= 3e-1);
        assert!(rl.heat_residual <= 1e-2);
        // and a tighter tolerance took more iterations, each solve on its own
        assert!(
            rt.pressure_iterations > rl.pressure_iterations,
            "step {}: pressure {} vs {}",
            rt.step,
            rt.pressure_iterations,
            rl.pressure_iterations
        );
        assert!(rt.density_iterations > rl.density_iterations);
        assert!(rt.heat_iterations > rl.heat_iterations);
        // a budget of one: one iteration, and the residual above the tolerance
        assert_eq!(
            (
                rc.pressure_iterations,
                rc.density_iterations,
                rc.heat_iterations
            ),
            (1, 1, 1)
        );
        assert!(rc.pressure_residual > 1e-6 && rc.heat_residual > 1e-7);
    }
}

#[test]
fn multigrid_and_jacobi_solve_the_same_flow() {
    let steps = 15;
    let common = "pressure_tolerance: 1e-5, density_correction: false";
    let mg = run(
        &format!("{common}, preconditioner: Multigrid, pressure_iterations: 40"),
        steps,
    );
    let jac = run(
        &format!("{common}, preconditioner: Jacobi, pressure_iterations: 400"),
        steps,
    );
    let (mut it_mg, mut it_jac) = (0u32, 0u32);
    for (a, b) in moving(&mg).iter().zip(moving(&jac)) {
        assert!(a.pressure_residual <= 1e-5 && b.pressure_residual <= 1e-5);
        it_mg = it_mg.max(a.pressure_iterations);
        it_jac = it_jac.max(b.pressure_iterations);
        assert_same_flow(a, b, 1.0 / 32.0);
    }
    assert!(it_mg <= 12, "multigrid took {it_mg} iterations");
    assert!(4 * it_mg <= it_jac, "multigrid {it_mg}, Jacobi {it_jac}");
}

/// The pressure solve started from the last substep's pressure (`pressure_warm_start`, the
/// default) stops at the same tolerance, ‖r‖ ≤ tol ‖b‖, as one started from zero, but gets
/// there in fewer iterations, and the flow is the same. In still water, where the pressure
/// is the hydrostatic one every substep, the first guess already meets the tolerance.
#[test]
fn warm_started_pressure_meets_the_tolerance_in_fewer_iterations() {
    let steps = 12;
    let common = "pressure_tolerance: 1e-5, pressure_iterations: 40";
    let warm = run(&format!("{common}, pressure_warm_start: true"), steps);
    let cold = run(&format!("{common}, pressure_warm_start: false"), steps);
    let (mut it_warm, mut it_cold) = (0u32, 0u32);
    for (w, c) in moving(&warm).iter().zip(moving(&cold)) {
        assert!(w.pressure_residual <= 1e-5 && c.pressure_residual <= 1e-5);
        it_warm += w.pressure_iterations;
        it_cold += c.pressure_iterations;
        assert_same_flow(w, c, 1.0 / 32.0);
    }
    eprintln!("dam break: pressure iterations warm {it_warm}, cold {it_cold}");
    assert!(it_warm < it_cold, "warm {it_warm}, cold {it_cold}");

    // still water, its level between two cell faces: the same hydrostatic pressure each
    // substep (the tank stays at rest, u = 0 exactly in the limit: REFERENCE.md §4)
    let tank = |warm: bool| {
        let text = format!(
            "(domain: (size: (0.25, 0.25, 0.25), resolution: (8, 8, 8), capacity: 4000),
              solver: (pressure_tolerance: 1e-5, pressure_warm_start: {warm}),
              bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.25, 0.14, 0.25))])"
        );
        let scene = FluidScene::from_ron(&text, "tank.ron").unwrap_or_else(|e| panic!("{e}"));
        let mut sim = HeadlessSim::new(&scene, None).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(10, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        sim.rows
    };
    let (w, c) = (tank(true), tank(false));
    let sum = |rows: &[FluidStatsRow]| rows[1..].iter().map(|r| r.pressure_iterations).sum::<u32>();
    for (rw, rc) in w.iter().zip(&c) {
        assert!(rw.pressure_residual <= 1e-5 && rc.pressure_residual <= 1e-5);
        let bound = 1e-2 * (9.81f32 * 0.14).sqrt();
        assert!(
            rw.max_speed <= bound,
            "step {}: {} m/s",
            rw.step,
            rw.max_speed
        );
    }
    // every frame after the first starts from the last one's pressure
    eprintln!(
        "still water: pressure iterations warm {}, cold {}",
        sum(&w),
        sum(&c)
    );
    assert!(
        3 * sum(&w) <= sum(&c),
        "still water: warm {} iterations, cold {}",
        sum(&w),
        sum(&c)
    );
}

/// The multigrid where matter fills a small part of a large box: its coarse levels above the
/// V-cycle's tail sweep only the workgroups near unknowns (multigrid.wgsl, `mark_live`). A
/// V-cycle that skipped a part it needs would no longer be a good preconditioner: the
/// iterations stay at the multigrid's handful, and the flow is Jacobi's.
#[test]
fn multigrid_on_a_sparse_grid_solves_like_jacobi() {
    // 64 x 16 x 16 cells (level 1, 32 x 8 x 8, is above the tail), water in one corner
    let scene = |pc: &str, iterations: u32| {
        let text = format!(
            "(domain: (size: (2.0, 0.5, 0.5), resolution: (64, 16, 16), capacity: 8000),
              solver: (preconditioner: {pc}, pressure_tolerance: 1e-5,
                       pressure_iterations: {iterations}, density_correction: false),
              bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.25, 0.25, 0.25))])"
        );
        FluidScene::from_ron(&text, "sparse.ron").unwrap_or_else(|e| panic!("{e}"))
    };
    let run = |s: FluidScene| {
        let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(10, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        sim.rows
    };
    let mg = run(scene("Multigrid", 40));
    let jac = run(scene("Jacobi", 400));
    let mut most = 0;
    for (a, b) in moving(&mg).iter().zip(moving(&jac)) {
        assert!(a.pressure_residual <= 1e-5 && b.pressure_residual <= 1e-5);
        most = most.max(a.pressure_iterations);
        assert_same_flow(a, b, 2.0 / 64.0);
    }
    assert!(most <= 12, "multigrid took {most} iterations");
}
