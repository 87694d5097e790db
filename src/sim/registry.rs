//! The one list of what the features put on the GPU: their WGSL sources, their kernels and
//! their stages. A feature plugin registers into it while it is built; the core plugin
//! freezes it in `finish`. Everything that used to be numbered by hand comes from it: a
//! stage's index and pass label, its timestamp slots, its statistics bit, the `ms_<stage>`
//! CSV columns, and the shader defs that tell the WGSL those numbers.
//!
//! A frame records its stages in three places: [`Place::Begin`] once, then
//! [`Place::Substep`] once per substep, then [`Place::End`] once; within a place, in the
//! order of [`StageDef::order`]. Every stage opens its own labelled, timed compute pass, and
//! the pass stays (empty) when the scene does not need the stage, so the timestamp slots of a
//! frame never move.

use bevy::{prelude::*, render::render_resource::ComputePass};
use std::sync::Arc;

use super::gpu::dispatch::StageCtx;

/// One compute kernel: an entry point of a WGSL file, with an optional `LAYER` shader def
/// (one file compiled several times; 0 = none).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct KernelDef {
    /// File stem of the WGSL source (as registered with [`FluidRegistry::add_shader`]).
    pub file: &'static str,
    /// Entry point.
    pub entry: &'static str,
    /// `LAYER` shader def (0 = not defined).
    pub layer: u32,
}

impl KernelDef {
    /// An entry point without a `LAYER`.
    pub const fn new(file: &'static str, entry: &'static str) -> Self {
        Self {
            file,
            entry,
            layer: 0,
        }
    }

    /// An entry point compiled with `LAYER = layer`.
    pub const fn layered(file: &'static str, entry: &'static str, layer: u32) -> Self {
        Self { file, entry, layer }
    }
}

/// Declares a feature's kernels once: a constant per kernel and the list `KERNELS`.
#[macro_export]
#[doc(hidden)]
macro_rules! kernels {
    ($($k:ident => ($file:literal, $entry:literal $(, $layer:literal)?)),* $(,)?) => {
        $(
            #[allow(missing_docs)]
            pub const $k: $crate::sim::registry::KernelDef =
                $crate::sim::registry::KernelDef::layered($file, $entry, 0 $(+ $layer)?);
        )*
        /// Every kernel this feature dispatches.
        pub const KERNELS: &[$crate::sim::registry::KernelDef] = &[$($k),*];
    };
}

/// Where in a frame a stage is recorded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Place {
    /// Once, before the substeps (spawning).
    Begin,
    /// Once per substep.
    Substep,
    /// Once, after the substeps.
    End,
}

/// Records a stage's work into its pass. The world is the render world: a feature reads its
/// own frame plan from it.
pub type RecordFn = fn(&StageCtx, &mut ComputePass, &World);

/// Whether the scene needs a stage this frame (culling). A stage that is not needed keeps
/// its (empty) pass.
pub type NeededFn = fn(&World) -> bool;

/// One simulation stage, as a feature registers it.
#[derive(Clone, Copy, Debug)]
pub struct StageDef {
    /// Short name: `ms_<name>` in the CSV, `phasefluid/<name>` as the pass label.
    pub name: &'static str,
    /// The feature that registered it.
    pub feature: &'static str,
    /// Where in the frame.
    pub place: Place,
    /// Order within its place (smaller first).
    pub order: u32,
    /// Whether the scene needs it this frame.
    pub needed: NeededFn,
    /// Records it.
    pub record: RecordFn,
    /// Scan the state for NaN/Inf after it (`check_finite`).
    pub finite_check: bool,
}

impl StageDef {
    /// A stage that always runs and is checked for NaN/Inf.
    pub const fn new(
        name: &'static str,
        feature: &'static str,
        place: Place,
        order: u32,
        record: RecordFn,
    ) -> Self {
        Self {
            name,
            feature,
            place,
            order,
            needed: always,
            record,
            finite_check: true,
        }
    }

    /// The same stage, culled when `needed` says so.
    pub const fn culled_by(mut self, needed: NeededFn) -> Self {
        self.needed = needed;
        self
    }

    /// The same stage, not followed by a NaN/Inf scan.
    pub const fn unchecked(mut self) -> Self {
        self.finite_check = false;
        self
    }
}

fn always(_: &World) -> bool {
    true
}

/// Substeps of one frame whose passes are timed: all of them (the timestamp buffer holds
/// the settings' largest frame).
pub const TIMED_SUBSTEPS: u32 = crate::settings::MAX_SUBSTEPS;

/// Byte offset of the timestamps in the statistics buffer (the words before it are the
/// statistics that `stats_reduce.wgsl` writes).
pub const STATS_TIMESTAMP_OFFSET: u64 = 384;

/// What the features registered. Built in the main world while the plugins are built,
/// frozen (sorted) by the core plugin's `finish`, then shared with the render world as
/// [`Registry`].
#[derive(Resource, Default, Clone, Debug)]
pub struct FluidRegistry {
    /// Enabled features, in registration order.
    pub features: Vec<&'static str>,
    /// (file stem, source) of every WGSL file.
    pub shaders: Vec<(&'static str, &'static str)>,
    /// Every kernel.
    pub kernels: Vec<KernelDef>,
    /// When each kernel's pipeline is wanted (by position in `kernels`): `None` from the
    /// start, `Some(demand)` once `demand` first holds in the render world (see
    /// [`Self::add_kernels_on_demand`]).
    pub kernel_demand: Vec<Option<NeededFn>>,
    /// Every stage, sorted by place and order once frozen; a stage's index is its position.
    pub stages: Vec<StageDef>,
    /// Each stage's pass label, `phasefluid/<name>` (made once, when frozen).
    pub labels: Vec<String>,
}

impl FluidRegistry {
    /// Register a WGSL source. Import modules (`#define_import_path`) must come before the
    /// files that import them.
    pub fn add_shader(&mut self, stem: &'static str, source: &'static str) -> &mut Self {
        if !self.shaders.iter().any(|(s, _)| *s == stem) {
            self.shaders.push((stem, source));
        }
        self
    }

    /// Register kernels whose pipelines are compiled at startup.
    pub fn add_kernels(&mut self, kernels: &[KernelDef]) -> &mut Self {
        self.add_kernels_with(kernels, None)
    }

    /// Register kernels whose pipelines are compiled only once the scene needs them:
    /// `demand` reads the render world (a feature's extracted frame) before each frame is
    /// prepared, and the first frame for which it holds queues them; no step runs until
    /// they are ready. A feature a scene never uses (the dam break's heat, ice and gas)
    /// costs no compilation. `demand` must hold on every frame that dispatches them (a
    /// kernel dispatched without its pipeline is a bug; debug builds stop there).
    pub fn add_kernels_on_demand(&mut self, kernels: &[KernelDef], demand: NeededFn) -> &mut Self {
        self.add_kernels_with(kernels, Some(demand))
    }

    fn add_kernels_with(&mut self, kernels: &[KernelDef], demand: Option<NeededFn>) -> &mut Self {
        for k in kernels {
            if !self.kernels.contains(k) {
                self.kernels.push(*k);
                self.kernel_demand.push(demand);
            }
        }
        self
    }

    /// Register a stage.
    pub fn add_stage(&mut self, stage: StageDef) -> &mut Self {
        self.stages.push(stage);
        self
    }

    /// Sort the stages into recording order.
    pub fn freeze(&mut self) {
        // stable: equal keys keep their registration order
        self.stages.sort_by_key(|s| (s.place, s.order));
        self.labels = self
            .stages
            .iter()
            .map(|s| format!("phasefluid/{}", s.name))
            .collect();
    }

    /// Stage names in recording order.
    pub fn stage_names(&self) -> Vec<&'static str> {
        self.stages.iter().map(|s| s.name).collect()
    }

    fn in_place(&self, place: Place) -> impl Iterator<Item = usize> + '_ {
        self.stages
            .iter()
            .enumerate()
            .filter(move |(_, s)| s.place == place)
            .map(|(i, _)| i)
    }

    /// Stage index of every timed pass of a frame with `substeps` recorded substeps.
    pub fn pass_layout(&self, substeps: u32) -> Vec<usize> {
        let mut v: Vec<usize> = self.in_place(Place::Begin).collect();
        for _ in 0..substeps {
            v.extend(self.in_place(Place::Substep));
        }
        v.extend(self.in_place(Place::End));
        v
    }

    /// Timestamp queries of the largest timed frame (two per pass).
    pub fn max_queries(&self) -> u32 {
        2 * self.pass_layout(TIMED_SUBSTEPS).len() as u32
    }

    /// Byte offset of the ice-body states in the statistics buffer, after the timestamps.
    pub fn stats_body_offset(&self) -> u64 {
        STATS_TIMESTAMP_OFFSET + 8 * self.max_queries() as u64
    }

    /// Size of the statistics buffer.
    pub fn stats_buffer_size(&self) -> u64 {
        self.stats_body_offset()
            + (super::gpu::buffers::MAX_BODIES
                * std::mem::size_of::<super::gpu::buffers::GpuBody>()) as u64
    }

    /// Shader defs every WGSL file is compiled with: the layout numbers Rust decides.
    /// `STAGE_<NAME>` is a stage's index (its bit in the statistics' `stages_run`); a
    /// stage of a disabled feature is not defined, so a shader that needs it does not
    /// compile rather than set the wrong bit.
    pub fn shader_defs(&self) -> Vec<(String, u32)> {
        let mut defs: Vec<(String, u32)> = self
            .stages
            .iter()
            .enumerate()
            .map(|(i, s)| (format!("STAGE_{}", s.name.to_uppercase()), i as u32))
            .collect();
        defs.push((
            "STATS_BODY_WORD".into(),
            (self.stats_body_offset() / 4) as u32,
        ));
        defs.push((
            "MAX_SPAWNS_PER_FRAME".into(),
            super::gpu::buffers::MAX_SPAWNS_PER_FRAME as u32,
        ));
        defs.push((
            "COUNTER_VEC4S".into(),
            (super::gpu::buffers::COUNTER_WORDS / 4) as u32,
        ));
        defs.push((
            "MAX_EMITTERS".into(),
            super::gpu::buffers::MAX_EMITTERS as u32,
        ));
        defs.push((
            "MASK_WORDS_PER_RECORD".into(),
            super::gpu::buffers::MASK_WORDS_PER_RECORD,
        ));
        defs
    }
}

impl FluidRegistry {
    /// The shader defs of one kernel: [`Self::shader_defs`] and its `LAYER`.
    pub fn kernel_defs(&self, k: KernelDef) -> Vec<(String, u32)> {
        let mut defs = self.shader_defs();
        if k.layer > 0 {
            defs.push(("LAYER".into(), k.layer));
        }
        defs
    }
}

/// The registry of the whole [`crate::PhaseFluidPlugins`] group, frozen, without an app (for
/// tests and tools that inspect the shaders).
pub fn full_registry() -> FluidRegistry {
    let mut r = FluidRegistry::default();
    for register in crate::plugin::REGISTRATIONS {
        register(&mut r);
    }
    r.freeze();
    r
}

/// The frozen registry, in both worlds.
#[derive(Resource, Clone, Debug, Deref)]
pub struct Registry(pub Arc<FluidRegistry>);

/// Registering into the [`FluidRegistry`] from a plugin's `build`.
pub trait RegistryAppExt {
    /// The registry being built (created on first use).
    fn fluid_registry(&mut self) -> Mut<'_, FluidRegistry>;
}

impl RegistryAppExt for App {
    fn fluid_registry(&mut self) -> Mut<'_, FluidRegistry> {
        if !self.world().contains_resource::<FluidRegistry>() {
            self.init_resource::<FluidRegistry>();
        }
        self.world_mut().resource_mut::<FluidRegistry>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noop(_: &StageCtx, _: &mut ComputePass, _: &World) {}

    /// Stages sort by place, then order, and the pass layout repeats the substep stages.
    #[test]
    fn stages_sort_and_lay_out_passes() {
        let mut r = FluidRegistry::default();
        r.add_stage(StageDef::new("stats", "core", Place::End, 100, noop))
            .add_stage(StageDef::new("b", "x", Place::Substep, 20, noop))
            .add_stage(StageDef::new("spawn", "core", Place::Begin, 0, noop))
            .add_stage(StageDef::new("a", "x", Place::Substep, 10, noop));
        r.freeze();
        assert_eq!(r.stage_names(), ["spawn", "a", "b", "stats"]);
        assert_eq!(r.pass_layout(2), [0, 1, 2, 1, 2, 3]);
        assert_eq!(r.max_queries(), 2 * (1 + 2 * TIMED_SUBSTEPS + 1));
        let defs = r.shader_defs();
        assert!(defs.contains(&("STAGE_B".to_string(), 2)));
        let body = r.stats_body_offset() / 4;
        assert!(defs.contains(&("STATS_BODY_WORD".to_string(), body as u32)));
    }
}
