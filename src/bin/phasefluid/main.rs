//! The headless runner: `phasefluid run | validate | bench`. It runs the same
//! `PhaseFluidPlugin` a game runs, in a headless Bevy app.

use std::{path::PathBuf, process::ExitCode};

use clap::{Parser, Subcommand};

mod bench;
mod report;
mod run;

use bench::{bench, bench_paper, bench_solvers};
use report::{merge_reports, report_cmd, validate_cmd};
use run::{Frames, parse_iso, parse_size, run};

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
