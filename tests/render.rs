//! Headless frames of the surface renderer on the software adapter (issue #4): every shipped
//! scene renders a picture that is not blank and shows liquid where the scene put it, and a
//! melting scene's ice visibly shrinks. The frames are read in the phase-colour view (liquid
//! blue, ice white, both opaque), so a pixel's class is unambiguous.
//!
//! The tests share one GPU and run one at a time.

use std::sync::Mutex;

use bevy::prelude::*;
use phasefluid::{
    headless::{FrameCapture, HeadlessSim},
    render::{FluidSurfaceSettings, FluidSurfaceView, SurfaceMode},
    scene::{FluidScene, SceneBody},
};

static GPU: Mutex<()> = Mutex::new(());

fn gpu() -> std::sync::MutexGuard<'static, ()> {
    GPU.lock().unwrap_or_else(|e| e.into_inner())
}

const W: u32 = 240;
const H: u32 = 135;

fn capture() -> FrameCapture {
    FrameCapture {
        width: W,
        height: H,
        view: FluidSurfaceView {
            mode: SurfaceMode::Phase,
            ..default()
        },
        ..default()
    }
}

fn liquid(p: &image::Rgba<u8>) -> bool {
    let [r, _, b, _] = p.0;
    b > 150 && b as i32 > r as i32 + 80
}

fn ice(p: &image::Rgba<u8>) -> bool {
    p.0[..3].iter().all(|&c| c > 180)
}

/// Pixel of a world point under the default perspective projection (vertical fov π/4).
fn project(cam: &Transform, p: Vec3) -> Option<(i32, i32)> {
    let v = cam.to_matrix().inverse().transform_point3(p);
    if v.z >= -1e-3 {
        return None;
    }
    let t = (std::f32::consts::FRAC_PI_4 / 2.0).tan();
    let x = v.x / -v.z / (t * W as f32 / H as f32);
    let y = v.y / -v.z / t;
    Some((
        ((x + 1.0) * 0.5 * W as f32) as i32,
        ((1.0 - y) * 0.5 * H as f32) as i32,
    ))
}

/// Screen rectangle of a world box.
fn screen_rect(cam: &Transform, lo: Vec3, hi: Vec3) -> (i32, i32, i32, i32) {
    let mut r = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    for i in 0..8 {
        let c = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        if let Some((x, y)) = project(cam, c) {
            r = (r.0.min(x), r.1.min(y), r.2.max(x), r.3.max(y));
        }
    }
    r
}

fn count(img: &image::RgbaImage, f: impl Fn(&image::Rgba<u8>) -> bool) -> usize {
    img.pixels().filter(|p| f(p)).count()
}

fn sim_for(scene: &FluidScene) -> HeadlessSim {
    let mut sim =
        HeadlessSim::with_frames(scene, None, Some(capture())).unwrap_or_else(|e| panic!("{e}"));
    // the software adapter is slow: extract at the simulation's own resolution
    sim.app.world_mut().insert_resource(FluidSurfaceSettings {
        subdivisions: 1,
        ..default()
    });
    sim
}

/// Every scene under assets/scenes renders: the picture is not blank (background in the
/// corner, matter elsewhere), and the screen box of the scene's liquid holds liquid pixels —
/// at the box's centre for a liquid box, anywhere along the stream for a source.
#[test]
fn every_shipped_scene_renders_its_liquid() {
    let _g = gpu();
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("assets/scenes")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 4,
        "expected the shipped scenes, found {files:?}"
    );
    for path in files {
        let name = path.display().to_string();
        let scene = FluidScene::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let cam = scene.camera_transform();
        let mut sim = sim_for(&scene);
        let mut boxes = Vec::new();
        let mut sources = false;
        for b in &scene.bodies {
            match b {
                SceneBody::LiquidBox { min, max, .. } => boxes.push((*min, *max)),
                SceneBody::LiquidSource { min, max, .. } => {
                    sources = true;
                    // the stream falls from the source towards the floor
                    boxes.push((Vec3::new(min.x, 0.0, min.z), *max));
                }
                _ => {}
            }
        }
        if sources {
            // let the stream run for a few frames
            sim.advance(6, |_| {})
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let img = sim.capture().unwrap_or_else(|e| panic!("{name}: {e}"));
        let bg = *img.get_pixel(0, 0);
        assert!(
            !liquid(&bg) && !ice(&bg),
            "{name}: the corner pixel {bg:?} should be background"
        );
        let differs = count(&img, |p| {
            p.0.iter()
                .zip(bg.0.iter())
                .map(|(a, b)| (*a as i32 - *b as i32).abs())
                .sum::<i32>()
                > 30
        });
        let total = (W * H) as usize;
        assert!(
            differs * 100 > total,
            "{name}: only {differs} of {total} pixels differ from the background"
        );
        for (lo, hi) in boxes {
            let (x0, y0, x1, y1) = screen_rect(&cam, lo, hi);
            let mut inside = 0;
            for y in y0.max(0)..=y1.min(H as i32 - 1) {
                for x in x0.max(0)..=x1.min(W as i32 - 1) {
                    inside += usize::from(liquid(img.get_pixel(x as u32, y as u32)));
                }
            }
            assert!(
                inside > 20,
                "{name}: {inside} liquid pixels in the liquid's screen box {:?}",
                (x0, y0, x1, y1)
            );
            if !sources {
                let c = project(&cam, (lo + hi) * 0.5).expect("box in front of the camera");
                let p = img.get_pixel(c.0 as u32, c.1 as u32);
                assert!(
                    liquid(p),
                    "{name}: pixel {p:?} at the liquid box's centre {c:?}"
                );
            }
        }
    }
}

/// A block of ice on a floor held at 100 °C melts from below (heat 10⁵× faster than
/// physical): between the first frame and a later one its drawn area shrinks, as its
/// particle count does, and the melt water is drawn as liquid.
#[test]
fn melting_ice_shrinks_on_screen() {
    let _g = gpu();
    let scene = FluidScene::from_ron(
        "(domain: (size: (0.16, 0.16, 0.16), resolution: (16, 16, 16), capacity: 40000),
          solver: (thermal_time_scale: 100000.0),
          camera: Some((eye: (0.08, 0.2, 0.42), target: (0.08, 0.05, 0.08))),
          bodies: [
            IceBox(min: (0.04, 0.0, 0.04), max: (0.12, 0.08, 0.12), temperature: 272.15),
            HeatEmitter(region: Wall(YMin), output: Temperature(373.15)),
          ])",
        "melting-test.ron",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut sim = sim_for(&scene);
    let first = sim.capture().unwrap_or_else(|e| panic!("{e}"));
    sim.advance(1, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let ice_before = sim.latest().expect("stats").solid;
    sim.advance(24, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let ice_after = sim.latest().expect("stats").solid;
    let last = sim.capture().unwrap_or_else(|e| panic!("{e}"));
    let (a0, a1) = (count(&first, ice), count(&last, ice));
    assert!(a0 > 500, "the ice block covers {a0} pixels at first");
    assert!(
        (ice_after as f32) < 0.9 * ice_before as f32,
        "ice particles {ice_before} -> {ice_after}: expected melting"
    );
    assert!(
        (a1 as f32) < 0.9 * a0 as f32,
        "ice pixels {a0} -> {a1} while the ice particles went {ice_before} -> {ice_after}"
    );
    assert!(
        count(&last, liquid) > 20,
        "the melt water is drawn as liquid"
    );
}

/// A large bubble shows as a cavity in the liquid (issue #16 item 7): the liquid surface is
/// extracted from the liquid alone, so a bubble's gas leaves a closed surface inside it,
/// which the translucent view shows. The same tank is drawn at its first frame with a
/// bubble 6 cm across and without one: the pictures differ over the bubble's screen box (at
/// least a quarter of its pixels) and nowhere else (the liquid outside the bubble is the
/// same lattice in both).
#[test]
fn a_bubble_shows_as_a_cavity_in_the_liquid() {
    let _g = gpu();
    let (centre, r) = (Vec3::new(0.08, 0.06, 0.08), 0.03);
    let tank = |gas: &str| {
        FluidScene::from_ron(
            &format!(
                "(domain: (size: (0.16, 0.16, 0.16), resolution: (16, 16, 16), capacity: 40000),
                  camera: Some((eye: (0.08, 0.07, 0.4), target: (0.08, 0.06, 0.08))),
                  bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.16, 0.12, 0.16)), {gas}])"
            ),
            "cavity-test.ron",
        )
        .unwrap_or_else(|e| panic!("{e}"))
    };
    let frame = |scene: &FluidScene| {
        let shaded = FrameCapture {
            width: W,
            height: H,
            ..default()
        };
        let mut sim =
            HeadlessSim::with_frames(scene, None, Some(shaded)).unwrap_or_else(|e| panic!("{e}"));
        sim.app.world_mut().insert_resource(FluidSurfaceSettings {
            subdivisions: 1,
            ..default()
        });
        sim.capture().unwrap_or_else(|e| panic!("{e}"))
    };
    let bubble = tank(&format!(
        "GasSphere(center: ({}, {}, {}), radius: {r})",
        centre.x, centre.y, centre.z
    ));
    let with = frame(&bubble);
    let without = frame(&tank(""));
    let cam = bubble.camera_transform();
    let (x0, y0, x1, y1) = screen_rect(&cam, centre - Vec3::splat(r), centre + Vec3::splat(r));
    assert!(
        x1 - x0 > 10 && y1 - y0 > 10,
        "bubble box {x0},{y0}..{x1},{y1}"
    );
    let (mut inside, mut inside_differ, mut outside_differ) = (0usize, 0usize, 0usize);
    for (x, y, p) in with.enumerate_pixels() {
        let q = without.get_pixel(x, y);
        let differs = p.0[..3]
            .iter()
            .zip(&q.0[..3])
            .any(|(a, b)| (*a as i32 - *b as i32).abs() > 2);
        let (x, y) = (x as i32, y as i32);
        if (x0..=x1).contains(&x) && (y0..=y1).contains(&y) {
            inside += 1;
            inside_differ += usize::from(differs);
        } else if !(x0 - 2..=x1 + 2).contains(&x) || !(y0 - 2..=y1 + 2).contains(&y) {
            outside_differ += usize::from(differs);
        }
    }
    assert!(
        inside_differ * 4 >= inside,
        "only {inside_differ} of {inside} pixels over the bubble differ"
    );
    assert!(
        outside_differ * 100 <= (W * H) as usize,
        "{outside_differ} pixels away from the bubble differ"
    );
}
