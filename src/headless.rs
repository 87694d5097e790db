//! A headless Bevy app running [`PhaseFluidPlugin`] — the same code path a game runs — used
//! by the runner, the validation cases and the tests. Rendering is not pipelined here, so
//! after each `update()` the GPU has recorded exactly the steps counted so far.

use std::sync::{Arc, Mutex};

use bevy::{
    camera::RenderTarget,
    core_pipeline::tonemapping::Tonemapping,
    prelude::*,
    render::{
        pipelined_rendering::PipelinedRenderingPlugin,
        render_resource::TextureFormat,
        view::screenshot::{Screenshot, ScreenshotCaptured},
    },
    window::ExitCondition,
};

use crate::{
    PhaseFluidPlugins,
    gpu::FluidShared,
    render::{FluidSurfaceRenderPlugin, FluidSurfaceView, surface::FluidSurfaceFrames},
    scene::FluidScene,
    settings::PhaseFluidSettings,
    stats::{FluidDiagnostics, FluidDumps, FluidStats, FluidStatsLog, FluidStatsRow, ParticleDump},
};

/// A headless simulation of one scene.
pub struct HeadlessSim {
    /// The Bevy app.
    pub app: App,
    /// Statistics rows received, in step order.
    pub rows: Vec<FluidStatsRow>,
    /// Dumps received.
    pub dumps: Vec<ParticleDump>,
    /// The image the headless camera renders into, and the camera (with [`FrameCapture`]).
    target: Option<(Handle<Image>, Entity)>,
}

/// Render frames without a window: one camera drawing the liquid and ice surfaces into an
/// image, with the same renderer a game uses ([`FluidSurfaceRenderPlugin`]).
#[derive(Clone, Debug)]
pub struct FrameCapture {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// How the surfaces are drawn.
    pub view: FluidSurfaceView,
    /// Camera placement (default: the scene's camera).
    pub camera: Option<Transform>,
    /// Background colour.
    pub background: Color,
    /// Surface extraction settings.
    pub surface: crate::render::FluidSurfaceSettings,
}

impl Default for FrameCapture {
    fn default() -> Self {
        Self {
            width: 960,
            height: 540,
            view: FluidSurfaceView {
                floor: true,
                ..default()
            },
            camera: None,
            background: Color::srgb(0.16, 0.17, 0.19),
            surface: default(),
        }
    }
}

/// A new `width` × `height` sRGB image that cameras can render into and screenshots read.
pub fn new_target_image(world: &mut World, width: u32, height: u32) -> Handle<Image> {
    let image = Image::new_target_texture(
        width.max(1),
        height.max(1),
        TextureFormat::Rgba8UnormSrgb,
        None,
    );
    world.resource_mut::<Assets<Image>>().add(image)
}

/// Spawn a camera that renders into a new `width` × `height` image; returns the image and
/// the camera.
pub fn spawn_image_camera(
    world: &mut World,
    capture: &FrameCapture,
    transform: Transform,
) -> (Handle<Image>, Entity) {
    let handle = new_target_image(world, capture.width, capture.height);
    let camera = world
        .spawn((
            Camera3d::default(),
            Camera {
                clear_color: ClearColorConfig::Custom(capture.background),
                ..default()
            },
            RenderTarget::Image(handle.clone().into()),
            // the software adapter has no tonemapping lookup tables unless built with them
            Tonemapping::None,
            capture.view,
            // the sub-grid bubbles under the translucent water, as a game's camera has them
            crate::render::FluidParticleView {
                bubbles_only: true,
                ..default()
            },
            transform,
        ))
        .id();
    (handle, camera)
}

/// How [`HeadlessSim::with_options`] builds its app.
pub struct HeadlessOptions {
    /// Settings (default: the scene's).
    pub settings: Option<PhaseFluidSettings>,
    /// A camera whose frames [`HeadlessSim::capture`] returns.
    pub capture: Option<FrameCapture>,
    /// Constrain the device to these limits (e.g. `wgpu::Limits::default()`, WebGPU's).
    pub limits: Option<wgpu::Limits>,
    /// Edits the plugin group, e.g. `|g| g.disable::<HeatPlugin>()` (default: every feature).
    pub features: fn(bevy::app::PluginGroupBuilder) -> bevy::app::PluginGroupBuilder,
}

impl Default for HeadlessOptions {
    fn default() -> Self {
        Self {
            settings: None,
            capture: None,
            limits: None,
            features: |g| g,
        }
    }
}

/// `DefaultPlugins` for an app without a window (examples under `--headless`, tests): no
/// primary window, no exit when there is none, no pipelined rendering (so every `update()`
/// records its frame), no winit. Pipelines compile on every core: Bevy's default gives its
/// async-compute pool, where the pipeline cache compiles, a quarter of the cores (one thread
/// on a 2-core machine), and a headless app has nothing else to do until they are ready.
pub fn headless_plugins() -> bevy::app::PluginGroupBuilder {
    headless_plugins_with_limits(None)
}

/// [`headless_plugins`] on a device whose limits are constrained to `limits` (for instance
/// `wgpu::Limits::default()`, WebGPU's defaults), so a test sees what a browser would.
pub fn headless_plugins_with_limits(limits: Option<wgpu::Limits>) -> bevy::app::PluginGroupBuilder {
    let render = bevy::render::RenderPlugin {
        render_creation: bevy::render::settings::RenderCreation::Automatic(Box::new(
            bevy::render::settings::WgpuSettings {
                constrained_limits: limits,
                ..default()
            },
        )),
        ..default()
    };
    let plugins = DefaultPlugins
        .set(render)
        .set(WindowPlugin {
            primary_window: None,
            exit_condition: ExitCondition::DontExit,
            ..default()
        })
        .disable::<PipelinedRenderingPlugin>()
        .set(bevy::app::TaskPoolPlugin {
            task_pool_options: bevy::app::TaskPoolOptions {
                async_compute: bevy::app::TaskPoolThreadAssignmentPolicy {
                    // a minimum: the pools are sized in turn, and the IO pool's thread
                    // leaves the rest fewer than all
                    min_threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
                    max_threads: usize::MAX,
                    percent: 1.0,
                    on_thread_spawn: None,
                    on_thread_destroy: None,
                },
                ..default()
            },
        });
    #[cfg(feature = "viewer")]
    let plugins = plugins.disable::<bevy::winit::WinitPlugin>();
    plugins
}

/// What `--headless` runs: how long, and where frames go.
#[derive(Clone, Debug)]
pub struct HeadlessRun {
    /// Frames to run at most.
    pub frames: u32,
    /// Wall-clock seconds to run at most.
    pub seconds: f32,
    /// Folder for `frame_<n>.png`.
    pub out: std::path::PathBuf,
    /// Save every K-th frame (and the last).
    pub every: u32,
    /// Frame size, pixels.
    pub size: (u32, u32),
}

/// Run `app` (built with [`headless_plugins`]) for `run.frames` frames or `run.seconds`
/// wall-clock seconds, whichever ends first, rendering every camera into an image and
/// saving frames. Returns the frames run.
pub fn run_headless(app: &mut App, run: &HeadlessRun) -> Result<u32, String> {
    std::fs::create_dir_all(&run.out).map_err(|e| format!("{}: {e}", run.out.display()))?;
    app.finish();
    app.cleanup();
    app.update();
    // every camera renders into one image
    let target = new_target_image(app.world_mut(), run.size.0, run.size.1);
    let cameras: Vec<Entity> = app
        .world_mut()
        .query_filtered::<Entity, With<Camera>>()
        .iter(app.world())
        .collect();
    if cameras.is_empty() {
        return Err("the app spawned no camera".into());
    }
    for e in cameras {
        app.world_mut()
            .entity_mut(e)
            .insert(RenderTarget::Image(target.clone().into()));
    }
    let start = std::time::Instant::now();
    let mut frame = 0;
    let save = |app: &mut App, frame: u32| -> Result<(), String> {
        let img = capture_frame(app, &target, MAX_WAIT_FRAMES)?;
        let path = run.out.join(format!("frame_{frame:05}.png"));
        img.save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))
    };
    while frame < run.frames && start.elapsed().as_secs_f32() < run.seconds {
        app.update();
        frame += 1;
        if let Some(e) = app.world().resource::<FluidDiagnostics>().errors.first() {
            return Err(e.clone());
        }
        if app.should_exit().is_some() {
            return Err("the app stopped (see the log above)".into());
        }
        if run.every > 0 && frame % run.every == 0 {
            save(app, frame)?;
        }
    }
    save(app, frame)?;
    Ok(frame)
}

/// Render one frame of `target` and return it, updating `app` until it arrives (at most
/// `max_frames` updates). Waits first for the surface renderer's first draw.
pub fn capture_frame(
    app: &mut App,
    target: &Handle<Image>,
    max_frames: u32,
) -> Result<image::RgbaImage, String> {
    let drawn = app
        .world()
        .get_resource::<FluidSurfaceFrames>()
        .cloned()
        .ok_or("capture_frame needs FluidSurfaceRenderPlugin")?;
    let mut waited = 0;
    while drawn.get() == 0 {
        app.update();
        waited += 1;
        if waited > max_frames {
            return Err("the surface renderer never drew a frame".into());
        }
    }
    let slot: Arc<Mutex<Option<Image>>> = Arc::default();
    let sink = slot.clone();
    app.world_mut()
        .spawn(Screenshot::image(target.clone()))
        .observe(move |e: On<ScreenshotCaptured>| {
            if let Ok(mut s) = sink.lock() {
                *s = Some(e.image.clone());
            }
        });
    for _ in 0..max_frames {
        app.update();
        let got = slot.lock().ok().and_then(|mut s| s.take());
        if let Some(img) = got {
            return to_rgba(&img);
        }
    }
    Err("the frame never came back from the GPU".into())
}

fn to_rgba(img: &Image) -> Result<image::RgbaImage, String> {
    let (w, h) = (img.width(), img.height());
    let data = img.data.as_ref().ok_or("the captured frame has no data")?;
    let bgra = match img.texture_descriptor.format {
        TextureFormat::Rgba8UnormSrgb | TextureFormat::Rgba8Unorm => false,
        TextureFormat::Bgra8UnormSrgb | TextureFormat::Bgra8Unorm => true,
        f => return Err(format!("captured frame in an unexpected format {f:?}")),
    };
    let row = (data.len() / h.max(1) as usize).max(4 * w as usize);
    let mut out = image::RgbaImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let i = y as usize * row + 4 * x as usize;
            let Some(p) = data.get(i..i + 4) else {
                return Err("the captured frame is smaller than its size".into());
            };
            let px = if bgra {
                [p[2], p[1], p[0], 255]
            } else {
                [p[0], p[1], p[2], 255]
            };
            out.put_pixel(x, y, image::Rgba(px));
        }
    }
    Ok(out)
}

/// Frames to wait for pipelines or a readback before giving up.
const MAX_WAIT_FRAMES: u32 = 20_000;

impl HeadlessSim {
    /// Build the app for `scene` (optionally overriding its settings) and spawn it.
    pub fn new(scene: &FluidScene, settings: Option<PhaseFluidSettings>) -> Result<Self, String> {
        Self::with_frames(scene, settings, None)
    }

    /// [`HeadlessSim::new`], and with `capture` a camera whose frames [`HeadlessSim::capture`]
    /// returns.
    pub fn with_frames(
        scene: &FluidScene,
        settings: Option<PhaseFluidSettings>,
        capture: Option<FrameCapture>,
    ) -> Result<Self, String> {
        Self::with_options(
            scene,
            HeadlessOptions {
                settings,
                capture,
                ..default()
            },
        )
    }

    /// The most general constructor: see [`HeadlessOptions`].
    pub fn with_options(scene: &FluidScene, options: HeadlessOptions) -> Result<Self, String> {
        let HeadlessOptions {
            settings,
            capture,
            limits,
            features,
        } = options;
        let mut app = App::new();
        let plugins = headless_plugins_with_limits(limits);
        let mut settings = settings.unwrap_or_else(|| scene.solver.clone());
        // start paused: steps are counted only once everything is ready
        let run_paused = settings.paused;
        settings.paused = true;
        app.add_plugins(plugins)
            .add_plugins(features(PhaseFluidPlugins::with_settings(settings.clone())));
        if let Some(c) = &capture {
            app.add_plugins((
                FluidSurfaceRenderPlugin,
                crate::render::FluidParticleRenderPlugin,
            ))
            .insert_resource(c.surface);
        }
        app.finish();
        app.cleanup();
        let mut target = None;
        {
            let world = app.world_mut();
            let mut commands = world.commands();
            scene.spawn(&mut commands)?;
            world.flush();
            world.insert_resource(settings.clone());
            if let Some(c) = &capture {
                let t = c.camera.unwrap_or_else(|| scene.camera_transform());
                let (image, camera) = spawn_image_camera(world, c, t);
                // drawn only when captured: the surface is not extracted for steps nobody sees
                if let Some(mut cam) = world.get_mut::<Camera>(camera) {
                    cam.is_active = false;
                }
                target = Some((image, camera));
            }
        }
        let mut sim = Self {
            app,
            rows: Vec::new(),
            dumps: Vec::new(),
            target,
        };
        sim.check_disabled()?;
        // spawn and compile while paused
        for _ in 0..MAX_WAIT_FRAMES {
            sim.app.update();
            sim.check_disabled()?;
            let ready = sim.shared(|s| s.ready);
            let spawned = sim
                .app
                .world()
                .resource::<crate::sim::ParticleLedger>()
                .count
                > 0
                || scene.bodies.is_empty();
            if ready && spawned {
                // one more frame so the spawn has been dispatched
                sim.app.update();
                sim.app
                    .world_mut()
                    .resource_mut::<PhaseFluidSettings>()
                    .paused = run_paused;
                return Ok(sim);
            }
            if !ready {
                // leave the cores to the compiling threads (an update takes about a
                // millisecond; spinning on them would hold one of two cores)
                std::thread::sleep(std::time::Duration::from_millis(4));
            }
        }
        Err("the GPU pipelines did not become ready".into())
    }

    fn shared<T>(&self, f: impl FnOnce(&crate::gpu::SharedInfo) -> T) -> T
    where
        T: Default,
    {
        self.app
            .world()
            .resource::<FluidShared>()
            .0
            .lock()
            .map(|s| f(&s))
            .unwrap_or_default()
    }

    fn check_disabled(&self) -> Result<(), String> {
        if self.app.should_exit().is_some() {
            return Err(
                "the render device reported an error (see the log above); the app stopped".into(),
            );
        }
        if let Some(m) = self.shared(|s| s.disabled.clone()) {
            return Err(m);
        }
        let diag = self.app.world().resource::<FluidDiagnostics>();
        if let Some(e) = diag.errors.first() {
            return Err(e.clone());
        }
        Ok(())
    }

    /// Steps the GPU has recorded.
    pub fn steps(&self) -> u32 {
        self.shared(|s| s.steps_dispatched)
    }

    /// Errors and warnings so far.
    pub fn diagnostics(&self) -> FluidDiagnostics {
        self.app.world().resource::<FluidDiagnostics>().clone()
    }

    /// Mutable settings (take effect next frame).
    pub fn settings_mut(&mut self) -> Mut<'_, PhaseFluidSettings> {
        self.app.world_mut().resource_mut::<PhaseFluidSettings>()
    }

    fn collect(&mut self) {
        let rows = self.app.world().resource::<FluidStatsLog>().drain();
        self.rows.extend(rows);
        let dumps = self.app.world().resource::<FluidDumps>().drain();
        self.dumps.extend(dumps);
    }

    /// Advance exactly `n` more steps and wait until their statistics have come back.
    /// `on_step` sees each frame's step count (for progress bars).
    pub fn advance(&mut self, n: u32, mut on_step: impl FnMut(u32)) -> Result<(), String> {
        let target = self.steps() + n;
        self.settings_mut().paused = false;
        let mut waited = 0;
        while self.steps() < target {
            if self.steps() + 1 >= target {
                // this update records the last step; pause the next
                self.app.update();
                self.settings_mut().paused = true;
            } else {
                self.app.update();
            }
            self.check_disabled()?;
            self.collect();
            on_step(self.steps());
        }
        self.settings_mut().paused = true;
        let dump_every = self.app.world().resource::<PhaseFluidSettings>().dump_every;
        loop {
            let stats_done = self.rows.last().is_some_and(|r| r.step >= target);
            let dumps_done = dump_every == 0
                || target < dump_every
                || self
                    .dumps
                    .last()
                    .is_some_and(|d| d.step >= target - target % dump_every);
            if stats_done && dumps_done {
                return Ok(());
            }
            waited += 1;
            if waited > MAX_WAIT_FRAMES {
                return Err(format!("statistics for step {target} never came back"));
            }
            self.app.update();
            self.collect();
        }
    }

    /// The CPU's exact particle bookkeeping: spawned, capacity, refused for lack of room.
    pub fn ledger(&self) -> crate::sim::ParticleLedger {
        *self.app.world().resource::<crate::sim::ParticleLedger>()
    }

    /// Latest statistics.
    pub fn latest(&self) -> Option<FluidStatsRow> {
        self.app.world().resource::<FluidStats>().latest.clone()
    }

    /// Render the current state (the simulation stays paused meanwhile). Needs
    /// [`HeadlessSim::with_frames`].
    pub fn capture(&mut self) -> Result<image::RgbaImage, String> {
        let (target, camera) = self
            .target
            .clone()
            .ok_or("this simulation was built without FrameCapture")?;
        let was_paused = self.settings_mut().paused;
        self.settings_mut().paused = true;
        let set_active = |app: &mut App, on: bool| {
            if let Some(mut cam) = app.world_mut().get_mut::<Camera>(camera) {
                cam.is_active = on;
            }
        };
        set_active(&mut self.app, true);
        self.app.update();
        let img = capture_frame(&mut self.app, &target, MAX_WAIT_FRAMES);
        set_active(&mut self.app, false);
        self.collect();
        self.settings_mut().paused = was_paused;
        img
    }

    /// The surface renderer's last triangle counts and GPU times (with [`FrameCapture`]).
    pub fn surface_stats(&self) -> Option<crate::render::FluidSurfaceStats> {
        self.app
            .world()
            .get_resource::<crate::render::FluidSurfaceStats>()
            .cloned()
    }

    /// The registered stages, in recording order (the `ms_<stage>` columns).
    pub fn stage_names(&self) -> Vec<&'static str> {
        self.app
            .world()
            .get_resource::<crate::sim::registry::Registry>()
            .map(|r| r.stage_names())
            .unwrap_or_default()
    }

    /// The kernels whose pipelines the simulation has compiled (a feature's only once the
    /// scene needed it: [`crate::sim::registry::FluidRegistry::add_kernels_on_demand`]).
    pub fn compiled_kernels(&self) -> Vec<crate::sim::registry::KernelDef> {
        self.shared(|s| s.queued_kernels.clone())
    }

    /// Adapter name.
    pub fn adapter(&self) -> String {
        self.shared(|s| s.adapter.clone())
    }

    /// Whether the adapter is a software (CPU) one.
    pub fn software_adapter(&self) -> bool {
        self.shared(|s| s.software)
    }
}
