//! `phasefluid run`: simulate a scene, write its statistics, dumps and frames.

use std::{io::Write, path::PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use phasefluid::{
    headless::{FrameCapture, HeadlessSim},
    render::{FluidSurfaceSettings, FluidSurfaceView, SurfaceMode},
    scene::FluidScene,
    stats::FluidStatsRow,
};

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

pub(crate) fn parse_iso(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if (0.05..=0.95).contains(&v) => Ok(v),
        _ => Err(format!(
            "--iso {s}: give a volume fraction between 0.05 and 0.95"
        )),
    }
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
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
pub(crate) struct Frames {
    pub(crate) dir: PathBuf,
    pub(crate) every: u32,
    pub(crate) size: (u32, u32),
    pub(crate) phase_colors: bool,
    pub(crate) iso: f32,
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

pub(crate) fn run(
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
