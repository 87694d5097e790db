//! `phasefluid bench`: per-stage GPU ms of scenes, the paper's Table 3 set, and the
//! solvers' iterations against resolution.

use std::path::PathBuf;

use phasefluid::{
    headless::HeadlessSim, scene::FluidScene, settings::Preconditioner, stats::FluidStatsRow,
};

/// Medians over the rows of (dynamics, phase transition) ms per step as the paper's Table 3
/// splits them: the heat stage (heat transfer and latent heat) against every other stage.
fn split_ms(rows: &[FluidStatsRow]) -> (f32, f32) {
    let heat = rows
        .last()
        .and_then(|r| r.stage_names.iter().position(|s| *s == "heat"))
        .unwrap_or(usize::MAX);
    let dynamics = median(
        rows.iter()
            .filter(|r| !r.stage_ms.is_empty())
            .map(|r| {
                r.stage_ms
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != heat)
                    .map(|(_, m)| m)
                    .sum()
            })
            .collect(),
    );
    let phase = median(
        rows.iter()
            .filter_map(|r| r.stage_ms.get(heat).copied())
            .collect(),
    );
    (dynamics, phase)
}

/// The paper's Table 3 rows: (row, scene under assets/scenes, grid the scene runs at (y up),
/// the paper's grid, the paper's particles, dynamics ms, phase-transition ms) on a GTX 1080
/// (Gao et al. 2017, Table 3).
const PAPER_TABLE3: [(&str, &str, [u32; 3], &str, u32, f32, f32); 6] = [
    (
        "sub-grid bubbles (Fig. 5a)",
        "paper/subgrid_bubbles",
        [64, 64, 64],
        "64x64x64",
        645_400,
        155.8,
        0.0,
    ),
    (
        "boiling (Fig. 6)",
        "paper/boiling",
        [96, 64, 96],
        "96x96x64",
        2_060_400,
        276.3,
        75.3,
    ),
    (
        "melting (Fig. 7)",
        "melting",
        [64, 64, 64],
        "64x64x64",
        88_800,
        81.8,
        37.6,
    ),
    (
        "freezing (Fig. 8)",
        "freezing",
        [64, 64, 64],
        "64x64x64",
        82_500,
        80.9,
        38.8,
    ),
    (
        "melting-boiling (Fig. 9)",
        "paper/melting_boiling",
        [96, 96, 96],
        "96x96x96",
        1_578_300,
        222.3,
        72.0,
    ),
    (
        "interaction (Fig. 10)",
        "paper/three_phase",
        [64, 64, 64],
        "64x64x64",
        689_400,
        155.6,
        40.2,
    ),
];

pub(crate) fn bench_paper(steps: u32, full_size: bool) -> Result<(), String> {
    let mut lines = Vec::new();
    let mut adapter = String::new();
    for (name, file, grid, paper_grid, particles, dyn_ms, phase_ms) in PAPER_TABLE3 {
        let path = PathBuf::from(format!("assets/scenes/{file}.ron"));
        let mut scene = FluidScene::from_file(&path).map_err(|e| e.to_string())?;
        // probe the adapter with a throwaway app only when scaling is possible
        let software = !full_size && HeadlessSim::new(&scene, None)?.software_adapter();
        let scale = if software { 2 } else { 1 };
        let res = grid.map(|n| n / scale);
        scene.domain.resolution = Some(res);
        let target = particles / scale.pow(3);
        let mut sim = HeadlessSim::new(&scene, None)?;
        adapter = sim.adapter();
        // pour until the paper's particle count is reached (at most 10 s of scene time)
        let mut warm = 0;
        while sim.rows.last().map(|r| r.particles).unwrap_or(0) < target && warm < 600 {
            sim.advance(10, |_| {})?;
            warm += 10;
        }
        let skip = sim.rows.len();
        sim.advance(steps, |_| {})?;
        let rows = &sim.rows[skip..];
        let (d, p) = split_ms(rows);
        let n = rows.last().map(|r| r.particles).unwrap_or(0);
        lines.push(format!(
            "| {name} | {}x{}x{} | {:.1}k | {d:.1} | {p:.1} | {paper_grid} | {:.1}k | {dyn_ms} | {phase_ms} |{}",
            res[0],
            res[1],
            res[2],
            n as f32 / 1e3,
            particles as f32 / 1e3,
            if software {
                " scaled 1/2 per axis (software adapter)"
            } else {
                ""
            }
        ));
    }
    println!("# The paper's Table 3 set on {adapter} (median ms per step over {steps} steps)\n");
    println!(
        "| scene | grid | particles | dynamics ms | phase transition ms | paper grid | paper particles | paper dynamics ms (GTX 1080) | paper phase transition ms | note\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for l in lines {
        println!("{l}");
    }
    println!(
        "\nDynamics: every stage but `heat`; phase transition: the `heat` stage (heat transfer, \
         latent heat, melting and freezing; the paper's \"phase transition\" column). Particles \
         count every slot in use, the seed pool's free slots included. The boiling scenes run \
         with y up: the paper's 96x96x64 is 96x64x96 here."
    );
    Ok(())
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The dam break of assets/scenes/dam_break.ron at `n` cells across.
fn dam_break_at(n: u32, preconditioner: Preconditioner) -> Result<FluidScene, String> {
    let mut scene = FluidScene::from_file(std::path::Path::new("assets/scenes/dam_break.ron"))
        .map_err(|e| e.to_string())?;
    let r = [n, (n / 2).max(1), (n / 4).max(1)];
    scene.domain.resolution = Some(r);
    scene.domain.cell_size = None;
    // the scene's fill (0.8 x 0.9 of the 2 x 1 tank, 8 particles a cell), with room
    scene.domain.capacity = (r[0] * r[1] * r[2] * 8 * 2 / 5).max(1000);
    scene.solver.preconditioner = preconditioner;
    scene.solver.pressure_tolerance = 1e-4;
    // every solve from zero: the sweep measures the preconditioner, not the first guess
    scene.solver.pressure_warm_start = false;
    scene.solver.pressure_iterations = match preconditioner {
        Preconditioner::Multigrid | Preconditioner::Auto => 40,
        Preconditioner::Jacobi => 1000,
    };
    Ok(scene)
}

pub(crate) fn bench_solvers(steps: u32, warmup: u32, widths: Vec<u32>) -> Result<(), String> {
    let widths = if widths.is_empty() {
        vec![32, 64, 128]
    } else {
        widths
    };
    let mut adapter = String::new();
    let mut lines = Vec::new();
    for &n in &widths {
        for pc in [Preconditioner::Multigrid, Preconditioner::Jacobi] {
            let scene = dam_break_at(n, pc)?;
            let mut sim = HeadlessSim::new(&scene, None)?;
            adapter = sim.adapter();
            sim.advance(warmup, |_| {})?;
            let skip = sim.rows.len();
            sim.advance(steps, |_| {})?;
            let rows = &sim.rows[skip..];
            let iters: Vec<f32> = rows.iter().map(|r| r.pressure_iterations as f32).collect();
            let worst = iters.iter().copied().fold(0.0, f32::max);
            let residual = rows.iter().map(|r| r.pressure_residual).fold(0.0, f32::max);
            let ms = median(rows.iter().filter_map(|r| r.stage("pressure")).collect());
            let total = median(
                rows.iter()
                    .map(|r| r.stage_names.iter().filter_map(|s| r.stage(s)).sum::<f32>())
                    .collect(),
            );
            let r = scene.domain.resolution.unwrap_or_default();
            lines.push(format!(
                "| {n} | {}x{}x{} | {} | {pc:?} | {} | {worst} | {residual:.1e} | {ms:.1} | {total:.1} |",
                r[0],
                r[1],
                r[2],
                rows.last().map(|r| r.particles).unwrap_or(0),
                median(iters.clone()),
            ));
        }
    }
    println!(
        "# Pressure solve against resolution: the dam break (assets/scenes/dam_break.ron) on {adapter}\n\n\
         Steps {warmup}..{} (frames of 1/60 s); iterations are the most of any substep in a \
         frame (median and largest over the frames), to a relative residual of 1e-4, each \
         solve started from zero (`pressure_warm_start: false`).\n",
        warmup + steps
    );
    println!(
        "| cells across | grid | particles | preconditioner | iterations (median) | iterations (max) | largest residual | pressure ms/step | total GPU ms/step |\n|---|---|---|---|---|---|---|---|---|"
    );
    for l in lines {
        println!("{l}");
    }
    Ok(())
}

pub(crate) fn bench(scenes: Vec<PathBuf>, steps: u32, warmup: u32) -> Result<(), String> {
    let scenes = if scenes.is_empty() {
        vec![PathBuf::from("assets/scenes/dam_break.ron")]
    } else {
        scenes
    };
    for path in scenes {
        let scene = FluidScene::from_file(&path).map_err(|e| e.to_string())?;
        let domain = scene.fluid_domain()?;
        let mut sim = HeadlessSim::new(&scene, None)?;
        sim.advance(warmup, |_| {})?;
        let skip = sim.rows.len();
        let t0 = std::time::Instant::now();
        sim.advance(steps, |_| {})?;
        let wall = t0.elapsed().as_secs_f64() * 1e3 / steps as f64;
        let rows = &sim.rows[skip..];
        let r = domain.resolution;
        println!("# {} on {}", path.display(), sim.adapter());
        println!(
            "particles {}, grid {}x{}x{} = {} cells, {} steps (median), wall {:.1} ms/step incl. readback",
            rows.last().map(|r| r.particles).unwrap_or(0),
            r.x,
            r.y,
            r.z,
            r.x * r.y * r.z,
            rows.len(),
            wall
        );
        println!("| stage | ms/step (median) |\n|---|---|");
        let mut total = 0.0;
        let names = rows
            .last()
            .map(|r| r.stage_names.clone())
            .unwrap_or_default();
        for s in names {
            let m = median(rows.iter().filter_map(|r| r.stage(s)).collect());
            total += m;
            println!("| {s} | {m:.3} |");
        }
        println!("| **total GPU** | {total:.3} |");
        let (dynamics, phase) = split_ms(rows);
        println!(
            "dynamics {dynamics:.2} ms + phase transition (heat stage) {phase:.2} ms per step \
             (medians; the paper's Table 3 split)"
        );
        println!(
            "substeps (median) {}, pressure CG iterations (median) {}",
            median(rows.iter().map(|r| r.substeps as f32).collect()),
            median(rows.iter().map(|r| r.pressure_iterations as f32).collect())
        );
    }
    Ok(())
}
