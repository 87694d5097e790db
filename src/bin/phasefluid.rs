//! The headless runner: `phasefluid run | validate | bench`. It runs the same
//! `PhaseFluidPlugin` a game runs, in a headless Bevy app.

use std::{io::Write, path::PathBuf, process::ExitCode};

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use phasefluid::{
    headless::{FrameCapture, HeadlessSim},
    render::{FluidSurfaceSettings, FluidSurfaceView, SurfaceMode},
    scene::FluidScene,
    settings::Preconditioner,
    stats::FluidStatsRow,
    validate::{self, Size},
};

#[derive(Parser)]
#[command(
    name = "phasefluid",
    about = "Heat-driven three-phase fluids on the GPU: headless runner"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene and write DIR/stats.csv, DIR/bodies.csv (ice bodies) and particle dumps.
    Run {
        /// Scene file (RON).
        scene: PathBuf,
        /// Steps (frames) to simulate.
        #[arg(long, default_value_t = 100)]
        steps: u32,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Write DIR/particles_<step>.csv every K steps.
        #[arg(long, default_value_t = 0)]
        dump_every: u32,
        /// Render frames of the liquid and ice surfaces into PNGDIR/frame_<step>.png (no
        /// window needed; any adapter, the software one included).
        #[arg(long, value_name = "PNGDIR")]
        png: Option<PathBuf>,
        /// Render a frame every K steps (and the first and last).
        #[arg(long, default_value_t = 10)]
        every: u32,
        /// Frame size, pixels, as WIDTHxHEIGHT.
        #[arg(long, default_value = "960x540", value_parser = parse_size)]
        size: (u32, u32),
        /// Draw flat phase colours instead of the shaded surfaces.
        #[arg(long)]
        phase_colors: bool,
        /// Volume fraction drawn as the surface (0.05..0.95).
        #[arg(long, default_value_t = 0.35, value_parser = parse_iso)]
        iso: f32,
    },
    /// Run validation cases and compare with their references.
    Validate {
        /// Cases (default: all).
        cases: Vec<String>,
        /// One JSON object per metric and line.
        #[arg(long)]
        json: bool,
        /// Reduced resolution and duration.
        #[arg(long)]
        small: bool,
        /// Run at this resolution instead (cells along the case's main axis: the bubble's
        /// diameter for bubble-rise), with the full duration.
        #[arg(long, conflicts_with = "small")]
        cells: Option<u32>,
        /// The hard cases for numerical stability instead (NaN/Inf, lost particles, mass and
        /// energy drift, largest speed, particles in the domain).
        #[arg(long)]
        hard: bool,
    },
    /// Speed against error: every validation case across resolutions and CG tolerances and
    /// every hard case, written to DIR/report.md, DIR/report.json and DIR/plot_<case>.svg.
    Report {
        /// Output folder.
        #[arg(long, default_value = "out/report")]
        out: PathBuf,
        /// Fewer sweep points and the reduced hard cases (minutes on a software adapter).
        #[arg(long)]
        quick: bool,
        /// Only these cases (default: all).
        #[arg(long = "case")]
        cases: Vec<String>,
        /// Also write the Markdown here, with plot links into DIR (e.g. `--out
        /// docs/benchmarks --md docs/BENCHMARKS.md`).
        #[arg(long)]
        md: Option<PathBuf>,
        /// Run nothing: rewrite the Markdown and the plots from earlier runs' report.json
        /// files, merged in order (e.g. runs of disjoint `--case` sets made in parallel).
        #[arg(long, value_name = "REPORT_JSON", num_args = 1..)]
        from_json: Vec<PathBuf>,
        /// Only the culling comparison of the shipped scenes (no cases).
        #[arg(long)]
        culling_only: bool,
        /// The culling comparison for only these scenes of assets/scenes (e.g. `melting`;
        /// default: every shipped scene).
        #[arg(long = "scene", value_name = "NAME")]
        scenes: Vec<String>,
    },
    /// Time each stage (median ms per step).
    Bench {
        /// Scene files (default: assets/scenes/dam_break.ron).
        scenes: Vec<PathBuf>,
        /// Measured steps.
        #[arg(long, default_value_t = 30)]
        steps: u32,
        /// Warm-up steps.
        #[arg(long, default_value_t = 5)]
        warmup: u32,
        /// The paper's Table 3 set (all six scenes) at its grid sizes and particle counts,
        /// next to the paper's GTX 1080 figures; halved per axis on a software adapter (and
        /// said so) unless --full-size.
        #[arg(long)]
        paper: bool,
        /// With --paper: the paper's size even on a software adapter.
        #[arg(long)]
        full_size: bool,
        /// The solver sweep instead: pressure iterations per substep (relative residual
        /// 1e-4) and pressure ms per step on the dam break at 32, 64 and 128 cells across,
        /// with the multigrid and with the Jacobi preconditioner side by side.
        #[arg(long)]
        solvers: bool,
        /// With --solvers: these widths instead (cells across the tank; the grid is
        /// N x N/2 x N/4).
        #[arg(long, value_delimiter = ',')]
        widths: Vec<u32>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scene,
            steps,
            out,
            dump_every,
            png,
            every,
            size,
            phase_colors,
            iso,
        } => run(
            scene,
            steps,
            out,
            dump_every,
            png.map(|dir| Frames {
                dir,
                every: every.max(1),
                size,
                phase_colors,
                iso,
            }),
        ),
        Command::Validate {
            cases,
            json,
            small,
            cells,
            hard,
        } => return validate_cmd(cases, json, small, cells, hard),
        Command::Report {
            out,
            quick,
            cases,
            md,
            from_json,
            culling_only,
            scenes,
        } => {
            if from_json.is_empty() {
                report_cmd(out, quick, cases, md, culling_only, scenes)
            } else {
                merge_reports(&from_json, &out, md.as_deref())
            }
        }
        Command::Bench {
            scenes,
            steps,
            warmup,
            paper,
            full_size,
            solvers,
            widths,
        } => {
            if solvers {
                bench_solvers(steps, warmup, widths)
            } else if paper {
                bench_paper(steps, full_size)
            } else {
                bench(scenes, steps, warmup)
            }
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn csv_header(stages: &[&str]) -> String {
    let mut h = "step,time,dt,substeps,liquid,solid,gas,outflow,rejected,liquid_kg,solid_kg,enthalpy_j,mean_t_liquid,mean_t_solid,volume_m3,occupied_cells,kinetic_energy_j,max_speed,front_x,pressure_iters,pressure_residual,density_iters,density_residual,heat_iters,heat_residual,cfl_clamped,potential_energy_j,outside,nonfinite_stage,burst,gas_kg,burst_kg,dissolved_kg,air_released_kg,vapour_kg,pending_air_kg,pending_vapour_kg,seeded,boiling,evaporated,volume_3h_m3,bubbles,bubble_cells,condensed_kg,collapsed,subgrid_bubbles,subgrid_slip,subgrid_rise,grid_tiles,grid_fraction".to_string();
    for s in stages {
        h.push_str(&format!(",ms_{s}"));
    }
    h
}

fn csv_row(r: &FluidStatsRow, stages: &[&str]) -> String {
    let mut s = format!(
        "{},{},{},{},{},{},{},{},{},{:.6e},{:.6e},{:.6e},{:.4},{:.4},{:.6e},{},{:.6e},{:.6e},{:.6e},{},{:.3e},{},{:.3e},{},{:.3e},{},{:.6e},{},{},{},{:.6e},{:.6e}",
        r.step,
        r.time,
        r.dt,
        r.substeps,
        r.liquid,
        r.solid,
        r.gas,
        r.outflow,
        r.rejected,
        r.liquid_mass(),
        r.solid_mass(),
        r.enthalpy,
        r.mean_temp_liquid,
        r.mean_temp_solid,
        r.volume,
        r.occupied_cells,
        r.kinetic_energy,
        r.max_speed,
        r.front_x,
        r.pressure_iterations,
        r.pressure_residual,
        r.density_iterations,
        r.density_residual,
        r.heat_iterations,
        r.heat_residual,
        u8::from(r.cfl_clamped),
        r.potential_energy,
        r.outside,
        r.nonfinite_stage.unwrap_or(""),
        r.burst,
        r.gas_mass(),
        r.burst_mass()
    );
    // the release stage's books (empty where it did not run)
    match &r.gas_books {
        Some(b) => {
            let (pa, pv) = b.pending();
            s.push_str(&format!(
                ",{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{}",
                b.dissolved,
                b.released_air(),
                b.released_vapour(),
                pa,
                pv,
                b.seeds,
                b.boiling,
                b.evaporated
            ));
        }
        None => s.push_str(",,,,,,,,"),
    }
    s.push_str(&format!(
        ",{:.6e},{},{}",
        r.volume_3h, r.bubbles, r.bubble_cells
    ));
    match &r.gas_books {
        Some(b) => s.push_str(&format!(",{:.6e},{}", b.condensed(), b.collapsed)),
        None => s.push_str(",,"),
    }
    s.push_str(&format!(
        ",{},{:.5},{:.5},{},{:.4}",
        r.subgrid_bubbles,
        r.subgrid_slip,
        r.subgrid_rise,
        r.grid_tiles.0,
        r.grid_fraction()
    ));
    for name in stages {
        match r.stage(name) {
            Some(ms) => s.push_str(&format!(",{ms:.4}")),
            None => s.push(','),
        }
    }
    s
}

fn parse_iso(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if (0.05..=0.95).contains(&v) => Ok(v),
        _ => Err(format!(
            "--iso {s}: give a volume fraction between 0.05 and 0.95"
        )),
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("--size {s}: give WIDTHxHEIGHT, e.g. 960x540");
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    let (w, h) = (
        w.trim().parse::<u32>().map_err(|_| bad())?,
        h.trim().parse::<u32>().map_err(|_| bad())?,
    );
    if w == 0 || h == 0 || w > 8192 || h > 8192 {
        return Err(format!("--size {s}: each side must be 1..=8192 pixels"));
    }
    Ok((w, h))
}

/// `run --png`: where and how often to render.
struct Frames {
    dir: PathBuf,
    every: u32,
    size: (u32, u32),
    phase_colors: bool,
    iso: f32,
}

fn save_frame(
    sim: &mut HeadlessSim,
    dir: &std::path::Path,
    log: &mut std::fs::File,
) -> Result<(), String> {
    let img = sim.capture()?;
    let path = dir.join(format!("frame_{:06}.png", sim.steps()));
    img.save(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    // the surface pass's cost (timestamp queries; they come back a frame or two late)
    if let Some(s) = sim.surface_stats() {
        let ms = |v: Option<f32>| v.map_or(String::new(), |m| format!("{m:.3}"));
        writeln!(
            log,
            "{},{},{},{},{},{},{}",
            sim.steps(),
            s.subdivisions,
            s.liquid_triangles,
            s.ice_triangles,
            u8::from(s.truncated),
            ms(s.extract_ms),
            ms(s.draw_ms)
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn run(
    scene_path: PathBuf,
    steps: u32,
    out: PathBuf,
    dump_every: u32,
    frames: Option<Frames>,
) -> Result<(), String> {
    let scene = FluidScene::from_file(&scene_path).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut settings = scene.solver.clone();
    settings.dump_every = dump_every;
    let capture = frames.as_ref().map(|f| FrameCapture {
        width: f.size.0,
        height: f.size.1,
        view: FluidSurfaceView {
            mode: if f.phase_colors {
                SurfaceMode::Phase
            } else {
                SurfaceMode::Shaded
            },
            floor: true,
            ..Default::default()
        },
        surface: FluidSurfaceSettings {
            iso: f.iso,
            ..Default::default()
        },
        ..Default::default()
    });
    if let Some(f) = &frames {
        std::fs::create_dir_all(&f.dir).map_err(|e| format!("{}: {e}", f.dir.display()))?;
    }
    let mut sim = HeadlessSim::with_frames(&scene, Some(settings), capture)?;
    let bar = ProgressBar::new(steps as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} steps {elapsed} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start = sim.steps();
    match &frames {
        None => sim.advance(steps, |s| bar.set_position((s - start) as u64))?,
        Some(f) => {
            let path = f.dir.join("surface.csv");
            let mut log =
                std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            writeln!(
                log,
                "step,subdivisions,liquid_triangles,ice_triangles,truncated,extract_ms,draw_ms"
            )
            .map_err(|e| e.to_string())?;
            save_frame(&mut sim, &f.dir, &mut log)?;
            let mut done = 0;
            while done < steps {
                let n = f.every.min(steps - done);
                sim.advance(n, |s| bar.set_position((s - start) as u64))?;
                done += n;
                save_frame(&mut sim, &f.dir, &mut log)?;
            }
        }
    }
    bar.finish();
    let mut f = std::fs::File::create(out.join("stats.csv")).map_err(|e| e.to_string())?;
    let stages = sim.stage_names();
    writeln!(f, "{}", csv_header(&stages)).map_err(|e| e.to_string())?;
    for r in &sim.rows {
        writeln!(f, "{}", csv_row(r, &stages)).map_err(|e| e.to_string())?;
    }
    if sim.rows.iter().any(|r| !r.bodies.is_empty()) {
        let mut f = std::fs::File::create(out.join("bodies.csv")).map_err(|e| e.to_string())?;
        writeln!(
            f,
            "step,time,body,dynamic,particles,mass_kg,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz"
        )
        .map_err(|e| e.to_string())?;
        for r in &sim.rows {
            for b in &r.bodies {
                let (c, q, v, w) = (b.center, b.rotation, b.linear_velocity, b.angular_velocity);
                writeln!(
                    f,
                    "{},{},{},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.6},{:.6},{:.6},{:.5e},{:.5e},{:.5e},{:.5e},{:.5e},{:.5e}",
                    r.step, r.time, b.slot, u8::from(b.dynamic), b.particles, b.mass,
                    c.x, c.y, c.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z
                )
                .map_err(|e| e.to_string())?;
            }
        }
    }
    for d in &sim.dumps {
        let path = out.join(format!("particles_{:06}.csv", d.step));
        let mut f =
            std::io::BufWriter::new(std::fs::File::create(&path).map_err(|e| e.to_string())?);
        writeln!(f, "phase,x,y,z,vx,vy,vz,temperature").map_err(|e| e.to_string())?;
        for p in &d.particles {
            let phase = match p[0] as u32 {
                0 => "liquid",
                1 => "solid",
                2 => "gas",
                3 => "bubble",
                14 => "burst",
                16 => "evaporated",
                17 => "free",
                _ => "outflow",
            };
            writeln!(
                f,
                "{phase},{},{},{},{},{},{},{}",
                p[1], p[2], p[3], p[4], p[5], p[6], p[7]
            )
            .map_err(|e| e.to_string())?;
        }
    }
    let last = sim.rows.last();
    println!(
        "{} steps on {}: {} particles, wrote {}",
        sim.rows.len(),
        sim.adapter(),
        last.map(|r| r.particles).unwrap_or(0),
        out.display()
    );
    Ok(())
}

fn validate_cmd(
    cases: Vec<String>,
    json: bool,
    small: bool,
    cells: Option<u32>,
    hard: bool,
) -> ExitCode {
    let group = if hard {
        validate::Group::Hard
    } else {
        validate::Group::Validation
    };
    let cases: Vec<String> = if cases.is_empty() {
        validate::case_names(group)
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        cases
    };
    let size = match (small, cells) {
        (true, _) => Size::Small,
        (false, Some(cells)) => Size::Sweep(validate::Sweep {
            cells,
            tolerance: None,
            cfl: None,
        }),
        (false, None) => Size::Full,
    };
    let mut ok = true;
    for c in cases {
        match validate::run_case(&c, size) {
            Ok(rep) => {
                for m in &rep.metrics {
                    ok &= m.pass;
                    if json {
                        println!("{}", serde_json::to_string(m).unwrap_or_default());
                    } else {
                        let tol = m
                            .tolerance
                            .map(|t| format!("{t:.3e}"))
                            .unwrap_or_else(|| "-".into());
                        println!(
                            "{:14} {:28} {:12.4e}  tol {:>10}  {}  [{}]",
                            m.case,
                            m.metric,
                            m.value,
                            tol,
                            if m.pass { "PASS" } else { "FAIL" },
                            m.source
                        );
                    }
                }
                if !json {
                    println!("  adapter: {}", rep.adapter);
                    for line in &rep.table {
                        println!("  {line}");
                    }
                }
            }
            Err(e) => {
                ok = false;
                eprintln!("{c}: error: {e}");
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// Rewrite a report from one or more report.json files (adapter and commit of the first).
fn merge_reports(
    files: &[PathBuf],
    out: &std::path::Path,
    md: Option<&std::path::Path>,
) -> Result<(), String> {
    let (mut adapter, mut commit) = (String::new(), String::new());
    let (mut entries, mut cull) = (Vec::new(), Vec::new());
    for f in files {
        let (a, c, e, k) = validate::report::read_json(f)?;
        // runs made at several commits name them all
        if !commit.split(", ").any(|x| x == c) {
            if !commit.is_empty() {
                commit.push_str(", ");
            }
            commit.push_str(&c);
        }
        if adapter.is_empty() {
            adapter = a;
        } else if a != adapter && !e.is_empty() {
            return Err(format!(
                "{}: ran on {a}, the first file on {adapter}; merge runs of one adapter",
                f.display()
            ));
        }
        entries.extend(e);
        cull.extend(k);
    }
    validate::report::write(out, &entries, &cull, &adapter, &commit, md)?;
    println!("rewrote {} from {} report(s)", out.display(), files.len());
    Ok(())
}

fn report_cmd(
    out: PathBuf,
    quick: bool,
    only: Vec<String>,
    md: Option<PathBuf>,
    culling_only: bool,
    scenes: Vec<String>,
) -> Result<(), String> {
    use validate::{Group, report};
    for c in &only {
        if !validate::CASES.iter().any(|k| k.name == c) {
            return Err(format!("--case {c}: unknown case"));
        }
    }
    let mut plan = Vec::new();
    for c in validate::CASES
        .iter()
        .filter(|c| !culling_only && (only.is_empty() || only.iter().any(|o| o == c.name)))
    {
        let sizes = match c.group {
            Group::Validation => report::sweep(c.name, quick),
            Group::Hard if quick => vec![Size::Small],
            Group::Hard => vec![Size::Full],
        };
        for s in sizes {
            plan.push((c, s));
        }
    }
    let bar = ProgressBar::new(plan.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} {msg}")
            .map_err(|e| e.to_string())?,
    );
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let adapter_of = |entries: &[report::Entry]| {
        entries
            .iter()
            .find(|e| !e.adapter.is_empty())
            .map(|e| e.adapter.clone())
            .unwrap_or_else(|| "unknown adapter".into())
    };
    let mut entries = Vec::new();
    for (c, size) in plan {
        bar.set_message(c.name.to_string());
        let e = report::Entry::new(c.name, c.group, size, (c.run)(size));
        // (println on a hidden bar, e.g. when piped, prints nothing; suspend always runs)
        let line = format!(
            "{:22} cells {:>5}  error {:>11}  {:>8.2} GPU ms/step  {}",
            e.case,
            e.cells
                .map(|n| n.to_string())
                .unwrap_or_else(|| "case".into()),
            e.error_value()
                .map(|v| format!("{v:.4e}"))
                .unwrap_or_else(|| "-".into()),
            e.timing.gpu_ms_per_step,
            if e.pass() { "pass" } else { "FAIL" }
        );
        bar.suspend(|| println!("{line}"));
        entries.push(e);
        // written after every run, so an interrupted report keeps what it measured
        report::write(&out, &entries, &[], &adapter_of(&entries), &commit, None)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    // culling: each shipped scene with and without skipping idle stages
    let mut cull = Vec::new();
    if only.is_empty() {
        let steps = if quick { 6 } else { 20 };
        let mut names: Vec<String> = std::fs::read_dir("assets/scenes")
            .map_err(|e| format!("assets/scenes: {e}"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .filter(|n| scenes.is_empty() || scenes.contains(n))
            .collect();
        names.sort();
        for s in &scenes {
            if !names.contains(s) {
                return Err(format!("--scene {s}: no assets/scenes/{s}.ron"));
            }
        }
        for name in &names {
            let path = PathBuf::from(format!("assets/scenes/{name}.ron"));
            let scene = FluidScene::from_file(&path).map_err(|e| e.to_string())?;
            match report::culling(name, &scene, steps) {
                Ok(c) => {
                    println!(
                        "culling {name:14} {:8.2} ms/step culled, {:8.2} all stages, skipped [{}], max dx {:.2e} m",
                        c.ms_culled,
                        c.ms_all,
                        c.skipped.join(", "),
                        c.max_position_diff
                    );
                    cull.push(c);
                }
                Err(e) => eprintln!("culling {name}: {e}"),
            }
        }
    }
    let adapter = adapter_of(&entries);
    report::write(&out, &entries, &cull, &adapter, &commit, md.as_deref())?;
    let failed = entries.iter().filter(|e| !e.pass()).count();
    println!(
        "{} runs on {adapter}, {failed} outside tolerance; wrote {}/report.md",
        entries.len(),
        out.display()
    );
    Ok(())
}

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

fn bench_paper(steps: u32, full_size: bool) -> Result<(), String> {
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

fn bench_solvers(steps: u32, warmup: u32, widths: Vec<u32>) -> Result<(), String> {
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

fn bench(scenes: Vec<PathBuf>, steps: u32, warmup: u32) -> Result<(), String> {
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
