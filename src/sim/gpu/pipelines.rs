//! Every compute pipeline of the registered kernels, each with a layout that holds only the
//! bindings its entry point uses. The core's are queued in `RenderStartup`; a feature's
//! kernels registered on demand ([`FluidRegistry::add_kernels_on_demand`]) are queued by
//! [`demand_pipelines`] on the first frame that needs them.

use bevy::{prelude::*, render::render_resource::*, shader::ShaderDefVal};
use std::{borrow::Cow, collections::HashMap, sync::Arc};

use super::{
    layout::{Binding, BindingKind, KernelBindings, KernelLayouts},
    shaders::FluidShaders,
};
use crate::sim::registry::{KernelDef, NeededFn, Registry};

fn layout_entries(bindings: &[Binding]) -> Vec<BindGroupLayoutEntry> {
    bindings
        .iter()
        .map(|&Binding { binding, kind, .. }| BindGroupLayoutEntry {
            binding,
            visibility: ShaderStages::COMPUTE,
            ty: BindingType::Buffer {
                ty: match kind {
                    BindingKind::Uniform => BufferBindingType::Uniform,
                    BindingKind::Storage { read_only } => BufferBindingType::Storage { read_only },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect()
}

/// One kernel's pipeline: its id, and the layouts of the groups it binds (only the
/// bindings its entry point uses; a group it skips below its highest is empty).
pub struct KernelPipeline {
    /// The kernel.
    pub kernel: KernelDef,
    /// Pipeline id, once queued.
    pub id: Option<CachedComputePipelineId>,
    /// `None`: queued at startup; `Some`: queued once this holds (see
    /// [`crate::sim::registry::FluidRegistry::add_kernels_on_demand`]).
    pub demand: Option<NeededFn>,
    descriptor: ComputePipelineDescriptor,
    /// Layout descriptor of each group `0..group_count`.
    pub layouts: Vec<BindGroupLayoutDescriptor>,
    /// The bindings behind `layouts`.
    pub bindings: KernelBindings,
}

impl KernelPipeline {
    fn queue(&mut self, cache: &PipelineCache) {
        if self.id.is_none() {
            self.id = Some(cache.queue_compute_pipeline(self.descriptor.clone()));
        }
    }

    /// Whether the kernel binds the WGSL variable `name` (or its uniform view).
    pub fn binds(&self, name: &str) -> bool {
        self.bindings
            .groups
            .iter()
            .flatten()
            .any(|b| b.name.strip_suffix("_u").unwrap_or(&b.name) == name)
    }
}

/// The pipeline of every registered kernel, in registration order.
#[derive(Resource)]
pub struct FluidPipelines {
    kernels: Vec<KernelPipeline>,
    index: HashMap<KernelDef, usize>,
}

impl FluidPipelines {
    /// Position of a kernel (`None`: its feature is not registered).
    pub fn index(&self, k: KernelDef) -> Option<usize> {
        self.index.get(&k).copied()
    }

    /// Every kernel's pipeline.
    pub fn all(&self) -> &[KernelPipeline] {
        &self.kernels
    }
}

/// Every registered kernel's reflected bindings (see [`super::layout`]), read once when the
/// plugin is finished, in both worlds.
#[derive(Resource, Clone)]
pub struct ReflectedLayouts(pub Arc<KernelLayouts>);

/// `RenderStartup`: describe every pipeline, each with the layout its shader reflects, and
/// queue those not registered on demand.
pub fn queue_pipelines(
    mut commands: Commands,
    cache: Res<PipelineCache>,
    shaders: Option<Res<FluidShaders>>,
    reflected: Option<Res<ReflectedLayouts>>,
    registry: Option<Res<Registry>>,
) {
    let (Some(shaders), Some(reflected), Some(registry)) = (shaders, reflected, registry) else {
        return;
    };
    let kernels: Vec<KernelPipeline> = registry
        .kernels
        .iter()
        .zip(&reflected.0.kernels)
        .zip(&registry.kernel_demand)
        .map(|((&k, bindings), &demand)| {
            let layouts: Vec<BindGroupLayoutDescriptor> = (0..bindings.group_count())
                .map(|g| {
                    BindGroupLayoutDescriptor::new(
                        format!("phasefluid/{}/{}/group{g}", k.file, k.entry),
                        &layout_entries(&bindings.groups[g]),
                    )
                })
                .collect();
            let shader_defs = registry
                .kernel_defs(k)
                .into_iter()
                .map(|(name, v)| ShaderDefVal::UInt(name, v))
                .collect();
            let descriptor = ComputePipelineDescriptor {
                label: Some(format!("phasefluid/{}/{}", k.file, k.entry).into()),
                layout: layouts.clone(),
                shader: shaders.get(k.file),
                shader_defs,
                entry_point: Some(Cow::Borrowed(k.entry)),
                zero_initialize_workgroup_memory: true,
                ..default()
            };
            let mut kp = KernelPipeline {
                kernel: k,
                id: None,
                demand,
                descriptor,
                layouts,
                bindings: bindings.clone(),
            };
            if demand.is_none() {
                kp.queue(&cache);
            }
            kp
        })
        .collect();
    let index = kernels
        .iter()
        .enumerate()
        .map(|(i, kp)| (kp.kernel, i))
        .collect();
    commands.insert_resource(FluidPipelines { kernels, index });
}

/// Before each frame is prepared: queue the pipelines of every kernel whose demand now holds
/// (their feature's extracted frame says the scene uses it). `prepare_fluid` then waits for
/// every queued pipeline, so the frame that first needs a feature waits for its compilation
/// (a pause of the simulation, once), and a feature that is never used is never compiled.
pub fn demand_pipelines(world: &mut World) {
    let Some(pipes) = world.get_resource::<FluidPipelines>() else {
        return;
    };
    let wanted: Vec<usize> = pipes
        .kernels
        .iter()
        .enumerate()
        .filter(|(_, kp)| kp.id.is_none() && kp.demand.is_some_and(|d| d(world)))
        .map(|(i, _)| i)
        .collect();
    if wanted.is_empty() {
        return;
    }
    world.resource_scope(|world, mut pipes: Mut<FluidPipelines>| {
        let cache = world.resource::<PipelineCache>();
        for i in wanted {
            pipes.kernels[i].queue(cache);
        }
    });
}
