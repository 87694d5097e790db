//! What every example shares: the command line (`--headless --frames N --out DIR`), the
//! plugins (simulation, surface and particle renderers, and the inspector in a window), the
//! camera, and the controls a later boiling-pot example reuses unchanged:
//!
//! - `Space` pauses, `R` restarts the scene, `V` cycles the view (surface, phase colours,
//!   temperature, speed);
//! - hold the left mouse button to pour water where the cursor points (`Pour`);
//! - right click drops an ice cube there (`IceDrop`);
//! - `B` toggles every heat emitter, the burner; `↑` and `↓` turn it up and down (10 K, or
//!   25 % of its power).
//!
//! Under `--headless` there is no window and no mouse: an autopilot pours and drops ice on
//! a schedule, every camera renders into an image, and frames are saved to `--out`.

#![allow(dead_code)]

use std::path::PathBuf;

use bevy::{prelude::*, render::view::Msaa};
use clap::Parser;
use phasefluid::{
    headless::{HeadlessRun, headless_plugins, run_headless},
    heat::HeatOutput,
    inspector::{FluidViewKind, InspectorView, PhaseFluidInspectorPlugin},
    prelude::*,
    scene::SceneBody,
};

/// The examples' command line.
#[derive(Parser, Resource, Clone, Debug)]
pub struct Args {
    /// No window: render into images and exit after `--frames` or `--seconds`.
    #[arg(long)]
    pub headless: bool,
    /// Frames to run under `--headless`.
    #[arg(long, default_value_t = 600)]
    pub frames: u32,
    /// Wall-clock seconds to run under `--headless` at most.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f32,
    /// Folder for the headless frames.
    #[arg(long, default_value = "out/example")]
    pub out: PathBuf,
    /// Save every K-th headless frame (0: only the last).
    #[arg(long, default_value_t = 0)]
    pub every: u32,
}

/// A scene and what the controls do in it.
#[derive(Resource, Clone)]
pub struct Example {
    /// RON text of the scene.
    pub scene: &'static str,
    /// Path shown in error messages.
    pub path: &'static str,
    /// Temperature of poured water, K (`None`: no pouring).
    pub pour: Option<f32>,
    /// Side of a dropped ice cube, m (`None`: no ice drops).
    pub ice_drop: Option<f32>,
    /// Drop one ice cube of this side (m) over the middle once the simulation reaches this
    /// time (s), with a window or without (`None`: only the player and the autopilot drop).
    pub timed_drop: Option<(f32, f32)>,
    /// Temperature-view range, K.
    pub cold: f32,
    /// See `cold`.
    pub hot: f32,
}

/// Build and run an example; returns the process exit status.
pub fn run(example: Example) -> AppExit {
    let args = Args::parse();
    let mut app = App::new();
    if args.headless {
        app.add_plugins(headless_plugins());
    } else {
        app.add_plugins(DefaultPlugins);
    }
    app.add_plugins((
        PhaseFluidPlugin,
        FluidSurfaceRenderPlugin,
        FluidParticleRenderPlugin,
    ));
    if !args.headless {
        // after the renderers: the inspector adds only what is missing
        app.add_plugins(PhaseFluidInspectorPlugin);
    }
    app.insert_resource(InspectorView {
        view: FluidViewKind::Surface,
        cold: example.cold,
        hot: example.hot,
    })
    .insert_resource(example)
    .insert_resource(args.clone())
    .add_systems(Startup, setup)
    .add_systems(Update, (keys, pour, drop_ice, autopilot, timed_drop));
    if !args.headless {
        return app.run();
    }
    let run = HeadlessRun {
        frames: args.frames,
        seconds: args.seconds,
        out: args.out.clone(),
        every: args.every,
        size: (960, 540),
    };
    match run_headless(&mut app, &run) {
        Ok(n) => {
            println!("{n} frames; frames in {}", args.out.display());
            AppExit::Success
        }
        Err(e) => {
            eprintln!("error: {e}");
            AppExit::error()
        }
    }
}

/// Marks what the scene spawned, for restarts.
#[derive(Component)]
struct SceneMatter;

/// The stream poured from the cursor.
#[derive(Component)]
pub struct Pour;

/// An ice cube the player dropped.
#[derive(Component)]
pub struct IceDrop;

fn spawn_scene(commands: &mut Commands, ex: &Example) -> Option<FluidScene> {
    match FluidScene::from_ron(ex.scene, ex.path) {
        Ok(mut scene) => {
            if ex.pour.is_some() {
                // the player (or the autopilot) pours instead of the scene's fixed source
                scene
                    .bodies
                    .retain(|b| !matches!(b, SceneBody::LiquidSource { .. }));
            }
            if let Err(e) = scene.spawn(commands) {
                error!("{e}");
            }
            Some(scene)
        }
        Err(e) => {
            error!("{e}");
            None
        }
    }
}

fn setup(mut commands: Commands, ex: Res<Example>) {
    let Some(scene) = spawn_scene(&mut commands, &ex) else {
        return;
    };
    commands.spawn((
        Camera3d::default(),
        Msaa::Sample4,
        FluidSurfaceView {
            floor: true,
            ..default()
        },
        // the sub-grid bubbles, drawn under the translucent water
        FluidParticleView {
            bubbles_only: true,
            ..default()
        },
        scene.camera_transform(),
    ));
    // the surfaces take their key light from the game's first directional light
    commands.spawn((
        DirectionalLight {
            illuminance: 10_000.0,
            ..default()
        },
        Transform::from_xyz(0.4, 1.0, 0.6).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.insert_resource(SceneInfo(scene));
}

#[derive(Resource)]
struct SceneInfo(FluidScene);

#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn keys(
    keys: Res<ButtonInput<KeyCode>>,
    mut settings: ResMut<PhaseFluidSettings>,
    mut view: ResMut<InspectorView>,
    mut emitters: Query<&mut HeatEmitter>,
    mut commands: Commands,
    ex: Res<Example>,
    matter: Query<
        Entity,
        Or<(
            With<FluidDomain>,
            With<FluidSpawner>,
            With<IceBody>,
            With<HeatEmitter>,
        )>,
    >,
) {
    if keys.just_pressed(KeyCode::Space) {
        settings.paused = !settings.paused;
    }
    if keys.just_pressed(KeyCode::KeyR) {
        for e in matter.iter() {
            commands.entity(e).despawn();
        }
        spawn_scene(&mut commands, &ex);
    }
    if keys.just_pressed(KeyCode::KeyV) {
        use FluidViewKind::*;
        view.view = match view.view {
            Surface => SurfacePhases,
            SurfacePhases => Temperature,
            Temperature => Speed,
            Speed | ParticlePhases => Surface,
        };
    }
    if keys.just_pressed(KeyCode::KeyB) {
        for mut e in emitters.iter_mut() {
            e.enabled = !e.enabled;
        }
    }
    // the burner (every emitter): up and down by 10 K, or 25 % of its power
    let step = if keys.just_pressed(KeyCode::ArrowUp) {
        1.0
    } else if keys.just_pressed(KeyCode::ArrowDown) {
        -1.0
    } else {
        0.0
    };
    if step != 0.0 {
        for mut e in emitters.iter_mut() {
            e.output = match e.output {
                HeatOutput::Temperature(t) => HeatOutput::Temperature((t + 10.0 * step).max(1.0)),
                HeatOutput::Power(p) => HeatOutput::Power(p * 1.25f32.powf(step)),
            };
            info!("burner: {:?}", e.output);
        }
    }
}

/// Where the cursor points, on the horizontal plane at `height` inside the domain.
fn cursor_point(
    windows: &Query<&Window>,
    cameras: &Query<(&Camera, &GlobalTransform)>,
    scene: &FluidScene,
    height: f32,
) -> Option<Vec3> {
    let cursor = windows.iter().next()?.cursor_position()?;
    let (camera, gt) = cameras.iter().next()?;
    let ray = camera.viewport_to_world(gt, cursor).ok()?;
    let d = ray.intersect_plane(Vec3::Y * height, InfinitePlane3d::new(Vec3::Y))?;
    Some(clamp_inside(scene, ray.get_point(d)))
}

fn clamp_inside(scene: &FluidScene, p: Vec3) -> Vec3 {
    let lo = scene.domain.min + Vec3::splat(0.06) * scene.domain.size;
    let hi = scene.domain.min + Vec3::splat(0.94) * scene.domain.size;
    p.clamp(lo, hi)
}

fn pour_height(scene: &FluidScene) -> f32 {
    scene.domain.min.y + 0.8 * scene.domain.size.y
}

fn spawn_pour(commands: &mut Commands, scene: &FluidScene, at: Vec3, temperature: f32) {
    let r = 0.04 * scene.domain.size.x.min(scene.domain.size.z);
    commands.spawn((
        Pour,
        FluidSpawner {
            shape: SpawnShape::Box {
                half_extents: Vec3::new(r, 0.02 * scene.domain.size.y, r),
            },
            temperature,
            velocity: Vec3::new(0.0, -1.0, 0.0),
            mode: SpawnMode::Rate {
                volume_per_second: 0.004 * scene.domain.size.x * scene.domain.size.z / 0.41,
            },
            phase: SpawnPhase::Liquid,
            jitter: 0.0,
        },
        Transform::from_translation(at),
    ));
}

fn spawn_ice(commands: &mut Commands, side: f32, at: Vec3) {
    commands.spawn((
        IceDrop,
        IceBody {
            temperature: 258.15,
            ..IceBody::ice_box(Vec3::splat(side / 2.0)).dynamic()
        },
        Transform::from_translation(at),
    ));
}

#[allow(clippy::too_many_arguments)]
fn pour(
    mut commands: Commands,
    buttons: Res<ButtonInput<MouseButton>>,
    windows: Query<&Window>,
    cameras: Query<(&Camera, &GlobalTransform)>,
    info: Option<Res<SceneInfo>>,
    ex: Res<Example>,
    mut pours: Query<(Entity, &mut Transform), With<Pour>>,
) {
    let (Some(info), Some(temp)) = (info, ex.pour) else {
        return;
    };
    let at = cursor_point(&windows, &cameras, &info.0, pour_height(&info.0));
    if buttons.pressed(MouseButton::Left)
        && let Some(at) = at
    {
        if let Ok((_, mut t)) = pours.single_mut() {
            t.translation = at;
        } else {
            spawn_pour(&mut commands, &info.0, at, temp);
        }
    } else if buttons.just_released(MouseButton::Left) {
        for (e, _) in pours.iter() {
            commands.entity(e).despawn();
        }
    }
}

fn drop_ice(
    mut commands: Commands,
    buttons: Res<ButtonInput<MouseButton>>,
    windows: Query<&Window>,
    cameras: Query<(&Camera, &GlobalTransform)>,
    info: Option<Res<SceneInfo>>,
    ex: Res<Example>,
) {
    let (Some(info), Some(side)) = (info, ex.ice_drop) else {
        return;
    };
    if buttons.just_pressed(MouseButton::Right)
        && let Some(at) = cursor_point(&windows, &cameras, &info.0, pour_height(&info.0))
    {
        spawn_ice(&mut commands, side, at);
    }
}

/// Headless only: pour for the first 3 s (of frames) beside the middle, drop one cube at 1 s.
fn autopilot(
    mut commands: Commands,
    args: Res<Args>,
    info: Option<Res<SceneInfo>>,
    ex: Res<Example>,
    mut frame: Local<u32>,
    pours: Query<Entity, With<Pour>>,
) {
    let Some(info) = info else {
        return;
    };
    if !args.headless {
        return;
    }
    *frame += 1;
    let scene = &info.0;
    let mid = scene.domain.min + scene.domain.size * Vec3::new(0.5, 0.0, 0.5);
    if let Some(t) = ex.pour {
        if *frame == 1 {
            let at = clamp_inside(scene, mid + Vec3::new(0.0, pour_height(scene), 0.0));
            spawn_pour(&mut commands, scene, at, t);
        } else if *frame == 180 {
            for e in pours.iter() {
                commands.entity(e).despawn();
            }
        }
    }
    if let (Some(side), 60, None) = (ex.ice_drop, *frame, ex.timed_drop) {
        let at = mid + Vec3::new(0.25 * scene.domain.size.x, pour_height(scene), 0.0);
        spawn_ice(&mut commands, side, clamp_inside(scene, at));
    }
}

/// The example's timed drop (`Example::timed_drop`): one cube over the middle, once the
/// simulated time passes the drop time (again after a restart, when the time is back at 0).
fn timed_drop(
    mut commands: Commands,
    info: Option<Res<SceneInfo>>,
    ex: Res<Example>,
    stats: Res<FluidStats>,
    mut dropped: Local<bool>,
) {
    let (Some(info), Some((at, side))) = (info, ex.timed_drop) else {
        return;
    };
    let Some(t) = stats.latest.as_ref().map(|r| r.time) else {
        return;
    };
    if t < at {
        *dropped = false;
    } else if !*dropped {
        *dropped = true;
        let scene = &info.0;
        let mid = scene.domain.min + scene.domain.size * Vec3::new(0.5, 0.0, 0.5);
        let y = scene.domain.size.y - 0.6 * side;
        spawn_ice(&mut commands, side, clamp_inside(scene, mid + Vec3::Y * y));
    }
}
