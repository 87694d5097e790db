//! A headless Bevy app running [`PhaseFluidPlugin`] — the same code path a game runs — used
//! by the runner, the validation cases and the tests. Rendering is not pipelined here, so
//! after each `update()` the GPU has recorded exactly the steps counted so far.

use bevy::{
    prelude::*, render::pipelined_rendering::PipelinedRenderingPlugin, window::ExitCondition,
};

use crate::{
    PhaseFluidPlugin,
    gpu::FluidShared,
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
}

/// Frames to wait for pipelines or a readback before giving up.
const MAX_WAIT_FRAMES: u32 = 20_000;

impl HeadlessSim {
    /// Build the app for `scene` (optionally overriding its settings) and spawn it.
    pub fn new(scene: &FluidScene, settings: Option<PhaseFluidSettings>) -> Result<Self, String> {
        let mut app = App::new();
        let plugins = DefaultPlugins
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: ExitCondition::DontExit,
                ..default()
            })
            .disable::<PipelinedRenderingPlugin>();
        #[cfg(feature = "viewer")]
        let plugins = plugins.disable::<bevy::winit::WinitPlugin>();
        let mut settings = settings.unwrap_or_else(|| scene.solver.clone());
        // start paused: steps are counted only once everything is ready
        let run_paused = settings.paused;
        settings.paused = true;
        app.add_plugins(plugins).add_plugins(PhaseFluidPlugin {
            settings: settings.clone(),
        });
        app.finish();
        app.cleanup();
        {
            let world = app.world_mut();
            let mut commands = world.commands();
            scene.spawn(&mut commands)?;
            world.flush();
            world.insert_resource(settings.clone());
        }
        let mut sim = Self {
            app,
            rows: Vec::new(),
            dumps: Vec::new(),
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

    /// Latest statistics.
    pub fn latest(&self) -> Option<FluidStatsRow> {
        self.app.world().resource::<FluidStats>().latest.clone()
    }

    /// Adapter name.
    pub fn adapter(&self) -> String {
        self.shared(|s| s.adapter.clone())
    }
}
