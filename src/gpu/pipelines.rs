//! Every compute pipeline of the solver, queued once in `RenderStartup`.

use bevy::{prelude::*, render::render_resource::*, shader::ShaderDefVal};
use std::borrow::Cow;

use super::shaders::FluidShaders;

/// One compute kernel: WGSL file (by role), entry point, and whether it binds group 3
/// (indirect args, stats, spawns) — such kernels are dispatched directly, never indirectly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Kernel {
    FrameBegin,
    SubstepBegin,
    CgStartSubstep,
    CgStartFrame,
    CgAlpha,
    CgBeta,
    CgFinishPressure,
    CgFinishDensity,
    SpawnBegin,
    Spawn,
    SortClear,
    SortCount,
    SortScan,
    SortScatter,
    SortRecount,
    P2gSplat,
    P2gNormalize,
    Classify,
    Gravity,
    PressureAssemble,
    PressureGradient,
    CgInit,
    CgApply,
    CgUpdateX,
    CgUpdateP,
    Extrapolate1,
    Extrapolate2,
    Extrapolate3,
    G2p,
    Advect,
    Walls,
    DensitySplat,
    DensityAssemble,
    DensityGradient,
    DensityShift,
    StatsBegin,
    StatsParticles,
    StatsCells,
    StatsFinish,
    Dump,
    HeatClear,
    HeatSplat,
    HeatCells,
    HeatAssemble,
    HeatUpdate,
    CgFinishHeat,
}

impl Kernel {
    /// Every kernel.
    pub const ALL: [Kernel; 46] = {
        use Kernel::*;
        [
            FrameBegin,
            SubstepBegin,
            CgStartSubstep,
            CgStartFrame,
            CgAlpha,
            CgBeta,
            CgFinishPressure,
            CgFinishDensity,
            SpawnBegin,
            Spawn,
            SortClear,
            SortCount,
            SortScan,
            SortScatter,
            SortRecount,
            P2gSplat,
            P2gNormalize,
            Classify,
            Gravity,
            PressureAssemble,
            PressureGradient,
            CgInit,
            CgApply,
            CgUpdateX,
            CgUpdateP,
            Extrapolate1,
            Extrapolate2,
            Extrapolate3,
            G2p,
            Advect,
            Walls,
            DensitySplat,
            DensityAssemble,
            DensityGradient,
            DensityShift,
            StatsBegin,
            StatsParticles,
            StatsCells,
            StatsFinish,
            Dump,
            HeatClear,
            HeatSplat,
            HeatCells,
            HeatAssemble,
            HeatUpdate,
            CgFinishHeat,
        ]
    };

    /// (shader file, entry point, binds group 3, shader defs)
    pub fn source(self) -> (&'static str, &'static str, bool, Vec<ShaderDefVal>) {
        use Kernel::*;
        let layer = |l: u32| vec![ShaderDefVal::UInt("LAYER".into(), l)];
        match self {
            FrameBegin => ("control", "frame_begin", true, vec![]),
            SubstepBegin => ("control", "substep_begin", true, vec![]),
            CgStartSubstep => ("control", "cg_start_substep", true, vec![]),
            CgStartFrame => ("control", "cg_start_frame", true, vec![]),
            CgAlpha => ("control", "cg_alpha", true, vec![]),
            CgBeta => ("control", "cg_beta", true, vec![]),
            CgFinishPressure => ("control", "cg_finish_pressure", true, vec![]),
            CgFinishDensity => ("control", "cg_finish_density", true, vec![]),
            SpawnBegin => ("spawn_particles", "spawn_begin", true, vec![]),
            Spawn => ("spawn_particles", "spawn", true, vec![]),
            SortClear => ("sort_particles", "clear", false, vec![]),
            SortCount => ("sort_particles", "count", false, vec![]),
            SortScan => ("sort_particles", "scan", false, vec![]),
            SortScatter => ("sort_particles", "scatter", false, vec![]),
            SortRecount => ("sort_particles", "recount", false, vec![]),
            P2gSplat => ("transfer_p2g", "splat", false, vec![]),
            P2gNormalize => ("transfer_p2g", "normalize", false, vec![]),
            Classify => ("transfer_p2g", "classify", false, vec![]),
            Gravity => ("forces_apply", "gravity", false, vec![]),
            PressureAssemble => ("pressure_project", "assemble", false, vec![]),
            PressureGradient => ("pressure_project", "gradient", false, vec![]),
            CgInit => ("cg_solve", "init", false, vec![]),
            CgApply => ("cg_solve", "apply", false, vec![]),
            CgUpdateX => ("cg_solve", "update_x", false, vec![]),
            CgUpdateP => ("cg_solve", "update_p", false, vec![]),
            Extrapolate1 => ("extrapolate_velocity", "extrapolate", false, layer(1)),
            Extrapolate2 => ("extrapolate_velocity", "extrapolate", false, layer(2)),
            Extrapolate3 => ("extrapolate_velocity", "extrapolate", false, layer(3)),
            G2p => ("transfer_g2p", "g2p", false, vec![]),
            Advect => ("advect_particles", "advect", false, vec![]),
            Walls => ("advect_particles", "walls", false, vec![]),
            DensitySplat => ("transfer_p2g", "splat_density_only", false, vec![]),
            DensityAssemble => ("density_correct", "assemble", false, vec![]),
            DensityGradient => ("density_correct", "gradient", false, vec![]),
            DensityShift => ("density_correct", "shift", false, vec![]),
            StatsBegin => ("stats_reduce", "stats_begin", true, vec![]),
            StatsParticles => ("stats_reduce", "stats_particles", true, vec![]),
            StatsCells => ("stats_reduce", "stats_cells", true, vec![]),
            StatsFinish => ("stats_reduce", "stats_finish", true, vec![]),
            Dump => ("stats_reduce", "dump", true, vec![]),
            HeatClear => ("heat_transfer", "heat_clear", true, vec![]),
            HeatSplat => ("heat_transfer", "heat_splat", true, vec![]),
            HeatCells => ("heat_transfer", "heat_cells", true, vec![]),
            HeatAssemble => ("heat_transfer", "heat_assemble", true, vec![]),
            HeatUpdate => ("heat_transfer", "heat_update", true, vec![]),
            CgFinishHeat => ("control", "cg_finish_heat", true, vec![]),
        }
    }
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
pub const STORAGE_BUFFERS_PER_STAGE: u32 = 2 + 5 + 18 + 5;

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
        BindGroupLayoutDescriptor::new("phasefluid/group2", &storage_entries(18, None)),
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
