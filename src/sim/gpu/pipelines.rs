//! Every compute pipeline of the registered kernels, queued once in `RenderStartup`, each
//! with a layout that holds only the bindings its entry point uses.

use bevy::{prelude::*, render::render_resource::*, shader::ShaderDefVal};
use std::{borrow::Cow, collections::HashMap, sync::Arc};

use super::{
    layout::{Binding, BindingKind, KernelBindings, KernelLayouts},
    shaders::FluidShaders,
};
use crate::sim::registry::{KernelDef, Registry};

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
    /// Pipeline id.
    pub id: CachedComputePipelineId,
    /// Layout descriptor of each group `0..group_count`.
    pub layouts: Vec<BindGroupLayoutDescriptor>,
    /// The bindings behind `layouts`.
    pub bindings: KernelBindings,
}

impl KernelPipeline {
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

/// `RenderStartup`: queue every pipeline, each with the layout its shader reflects.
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
        .map(|(&k, bindings)| {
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
            let id = cache.queue_compute_pipeline(ComputePipelineDescriptor {
                label: Some(format!("phasefluid/{}/{}", k.file, k.entry).into()),
                layout: layouts.clone(),
                shader: shaders.get(k.file),
                shader_defs,
                entry_point: Some(Cow::Borrowed(k.entry)),
                zero_initialize_workgroup_memory: true,
                ..default()
            });
            KernelPipeline {
                kernel: k,
                id,
                layouts,
                bindings: bindings.clone(),
            }
        })
        .collect();
    let index = kernels
        .iter()
        .enumerate()
        .map(|(i, kp)| (kp.kernel, i))
        .collect();
    commands.insert_resource(FluidPipelines { kernels, index });
}
