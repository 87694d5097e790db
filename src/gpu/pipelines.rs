//! Every compute pipeline of the solver, queued once in `RenderStartup`.

use bevy::{prelude::*, render::render_resource::*, shader::ShaderDefVal};
use std::borrow::Cow;

use super::shaders::FluidShaders;

/// Declares [`Kernel`] once: variant => (shader file, entry point, binds group 3, LAYER def;
/// 0 = none). Group-3 kernels (indirect args, stats, spawns, thermal) are dispatched directly,
/// never indirectly.
macro_rules! kernels {
    ($($k:ident => ($file:literal, $entry:literal, $g3:literal, $layer:literal)),* $(,)?) => {
        /// One compute kernel of the solver.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[allow(missing_docs)]
        pub enum Kernel {
            $($k),*
        }

        impl Kernel {
            /// Every kernel.
            pub const ALL: &[Kernel] = &[$(Kernel::$k),*];

            /// (shader file, entry point, binds group 3, shader defs)
            pub fn source(self) -> (&'static str, &'static str, bool, Vec<ShaderDefVal>) {
                match self {
                    $(Kernel::$k => ($file, $entry, $g3, layer_def($layer))),*
                }
            }
        }
    };
}

fn layer_def(layer: u32) -> Vec<ShaderDefVal> {
    if layer == 0 {
        vec![]
    } else {
        vec![ShaderDefVal::UInt("LAYER".into(), layer)]
    }
}

kernels! {
    FrameBegin => ("control", "frame_begin", true, 0),
    SubstepBegin => ("control", "substep_begin", true, 0),
    CgStartSubstep => ("control", "cg_start_substep", true, 0),
    CgStartFrame => ("control", "cg_start_frame", true, 0),
    CgAlpha => ("control", "cg_alpha", true, 0),
    CgBeta => ("control", "cg_beta", true, 0),
    CgFinishPressure => ("control", "cg_finish_pressure", true, 0),
    CgFinishDensity => ("control", "cg_finish_density", true, 0),
    SpawnBegin => ("spawn_particles", "spawn_begin", true, 0),
    Spawn => ("spawn_particles", "spawn", true, 0),
    SortClear => ("sort_particles", "clear", false, 0),
    SortCount => ("sort_particles", "count", false, 0),
    SortCountFrame => ("sort_particles", "count_frame", false, 0),
    SortScan => ("sort_particles", "scan", false, 0),
    SortScatter => ("sort_particles", "scatter", false, 0),
    SortRecount => ("sort_particles", "recount", false, 0),
    P2gSplat => ("transfer_p2g", "splat", false, 0),
    P2gNormalize => ("transfer_p2g", "normalize", false, 0),
    Classify => ("transfer_p2g", "classify", false, 0),
    ClassifyExposed => ("transfer_p2g", "classify_exposed", false, 0),
    ClassifyResolve => ("transfer_p2g", "classify_resolve", false, 0),
    Gravity => ("forces_apply", "gravity", false, 0),
    PressureAssemble => ("pressure_project", "assemble", false, 0),
    PressureGradient => ("pressure_project", "gradient", false, 0),
    CgInit => ("cg_solve", "init", false, 0),
    CgApply => ("cg_solve", "apply", false, 0),
    CgUpdateX => ("cg_solve", "update_x", false, 0),
    CgUpdateP => ("cg_solve", "update_p", false, 0),
    Extrapolate1 => ("extrapolate_velocity", "extrapolate", false, 1),
    Extrapolate2 => ("extrapolate_velocity", "extrapolate", false, 2),
    Extrapolate3 => ("extrapolate_velocity", "extrapolate", false, 3),
    G2p => ("transfer_g2p", "g2p", false, 0),
    RigidMeasure => ("rigid_bodies", "measure", false, 0),
    RigidSolve => ("rigid_bodies", "solve", false, 0),
    CoupleReduce => ("rigid_coupling", "couple_reduce", false, 0),
    CoupleSum => ("rigid_coupling", "couple_sum", false, 0),
    CoupleVelocity => ("rigid_coupling", "couple_velocity", false, 0),
    RigidApply => ("rigid_bodies", "apply", false, 0),
    Advect => ("advect_particles", "advect", false, 0),
    Walls => ("advect_particles", "walls", false, 0),
    DensitySplat => ("transfer_p2g", "splat_density_only", false, 0),
    DensityAssemble => ("density_correct", "assemble", false, 0),
    DensityGradient => ("density_correct", "gradient", false, 0),
    DensityShift => ("density_correct", "shift", false, 0),
    StatsBegin => ("stats_reduce", "stats_begin", true, 0),
    StatsParticles => ("stats_reduce", "stats_particles", true, 0),
    StatsCells => ("stats_reduce", "stats_cells", true, 0),
    StatsFinish => ("stats_reduce", "stats_finish", true, 0),
    Dump => ("stats_reduce", "dump", true, 0),
    HeatClear => ("heat_transfer", "heat_clear", true, 0),
    HeatSplat => ("heat_transfer", "heat_splat", true, 0),
    HeatCells => ("heat_transfer", "heat_cells", true, 0),
    HeatAssemble => ("heat_transfer", "heat_assemble", true, 0),
    HeatFront => ("heat_transfer", "heat_front", true, 0),
    HeatUpdate => ("heat_transfer", "heat_update", true, 0),
    CgFinishHeat => ("control", "cg_finish_heat", true, 0),
    CgBlocks => ("cg_solve", "blocks", false, 0),
    FiniteMark => ("finite_check", "mark", false, 0),
    FiniteCheck => ("finite_check", "check", false, 0),
}

fn storage_entries(n: u32, uniform_at: Option<u32>) -> Vec<BindGroupLayoutEntry> {
    (0..n)
        .map(|i| BindGroupLayoutEntry {
            binding: i,
            visibility: ShaderStages::COMPUTE,
            ty: BindingType::Buffer {
                ty: if uniform_at == Some(i) {
                    BufferBindingType::Uniform
                } else {
                    BufferBindingType::Storage { read_only: false }
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect()
}

/// Bind group layouts (0: params/state/counters, 1: particles, 2: grid and CG, 3: control)
/// and the pipeline id of every kernel.
#[derive(Resource)]
pub struct FluidPipelines {
    /// Layout descriptors of groups 0..=3.
    pub layouts: [BindGroupLayoutDescriptor; 4],
    ids: Vec<(Kernel, CachedComputePipelineId)>,
}

/// Storage buffers bound by the largest pipeline layout (checked against device limits).
pub const STORAGE_BUFFERS_PER_STAGE: u32 = 2 + 5 + 20 + 5;

impl FluidPipelines {
    /// Pipeline id of a kernel.
    pub fn id(&self, k: Kernel) -> CachedComputePipelineId {
        self.ids
            .iter()
            .find(|(kk, _)| *kk == k)
            .map(|(_, id)| *id)
            .unwrap_or(self.ids[0].1)
    }

    /// Every (kernel, id).
    pub fn all(&self) -> &[(Kernel, CachedComputePipelineId)] {
        &self.ids
    }
}

/// `RenderStartup`: queue every pipeline.
pub fn queue_pipelines(
    mut commands: Commands,
    cache: Res<PipelineCache>,
    shaders: Res<FluidShaders>,
) {
    let layouts = [
        BindGroupLayoutDescriptor::new("phasefluid/group0", &storage_entries(3, Some(0))),
        BindGroupLayoutDescriptor::new("phasefluid/group1", &storage_entries(5, None)),
        BindGroupLayoutDescriptor::new("phasefluid/group2", &storage_entries(20, None)),
        BindGroupLayoutDescriptor::new("phasefluid/group3", &storage_entries(6, Some(4))),
    ];
    let ids = Kernel::ALL
        .iter()
        .map(|&k| {
            let (file, entry, control, defs) = k.source();
            let n = if control { 4 } else { 3 };
            let id = cache.queue_compute_pipeline(ComputePipelineDescriptor {
                label: Some(format!("phasefluid/{file}/{entry}").into()),
                layout: layouts[..n].to_vec(),
                shader: shaders.get(file),
                shader_defs: defs,
                entry_point: Some(Cow::Borrowed(entry)),
                zero_initialize_workgroup_memory: true,
                ..default()
            });
            (k, id)
        })
        .collect();
    commands.insert_resource(FluidPipelines { layouts, ids });
}
