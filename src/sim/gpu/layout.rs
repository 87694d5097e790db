//! What each kernel binds, read from its WGSL: every kernel's pipeline layout holds only the
//! buffers its entry point reaches, so no kernel pays for the bindings of another, and the
//! plugin's real need can be checked against the device's limits by name.
//!
//! The shaders are composed here exactly as the pipeline cache composes them (the same
//! sources, imports and shader defs), validated by naga, and each entry point's global uses
//! (which include those of the functions it calls) give its bindings.

use naga_oil::compose::{
    ComposableModuleDescriptor, Composer, NagaModuleDescriptor, ShaderDefValue,
};
use std::collections::HashMap;

use crate::sim::registry::{FluidRegistry, KernelDef};

/// Bind groups a kernel may use (WebGPU's default `maxBindGroups`).
pub const BIND_GROUPS: usize = 4;

/// The type of one binding, as the shader declares it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BindingKind {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>` (`read_only`) or `var<storage, read_write>`.
    Storage {
        /// Declared `read`.
        read_only: bool,
    },
}

/// One binding an entry point uses.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Binding {
    /// `@binding(n)`.
    pub binding: u32,
    /// Its type.
    pub kind: BindingKind,
    /// The WGSL variable's name, which names the buffer bound to it.
    pub name: String,
}

/// The bindings one kernel's entry point uses, per group, in binding order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct KernelBindings {
    /// The bindings of group `g` at index `g`.
    pub groups: [Vec<Binding>; BIND_GROUPS],
}

impl KernelBindings {
    /// Storage buffers bound (the limit `max_storage_buffers_per_shader_stage`).
    pub fn storage_buffers(&self) -> u32 {
        self.count(|k| matches!(k, BindingKind::Storage { .. }))
    }

    /// Uniform buffers bound (the limit `max_uniform_buffers_per_shader_stage`).
    pub fn uniform_buffers(&self) -> u32 {
        self.count(|k| k == BindingKind::Uniform)
    }

    /// Bind groups the pipeline layout needs: one past the highest used group.
    pub fn group_count(&self) -> usize {
        self.groups
            .iter()
            .rposition(|g| !g.is_empty())
            .map_or(0, |g| g + 1)
    }

    fn count(&self, f: impl Fn(BindingKind) -> bool) -> u32 {
        self.groups.iter().flatten().filter(|b| f(b.kind)).count() as u32
    }
}

/// What the whole plugin needs of the device: the largest count any kernel binds, and which
/// kernel it is.
#[derive(Clone, Debug, Default)]
pub struct BindingNeeds {
    /// Most storage buffers of one kernel, and that kernel.
    pub storage_buffers: (u32, String),
    /// Most uniform buffers of one kernel, and that kernel.
    pub uniform_buffers: (u32, String),
    /// Most bind groups of one kernel, and that kernel.
    pub bind_groups: (u32, String),
}

/// The bindings of every registered kernel, in registration order, and the plugin's needs.
#[derive(Clone, Debug, Default)]
pub struct KernelLayouts {
    /// Bindings of `registry.kernels[i]` at index `i`.
    pub kernels: Vec<KernelBindings>,
    /// The largest of each count.
    pub needs: BindingNeeds,
}

/// Compose every registered kernel's shader and read its bindings.
pub fn reflect(registry: &FluidRegistry) -> Result<KernelLayouts, String> {
    let mut composer = Composer::default();
    // import modules, in registration order (each before its users)
    let sources = &registry.shaders;
    for (stem, src) in sources
        .iter()
        .filter(|(_, s)| s.contains("#define_import_path"))
    {
        let added = composer.add_composable_module(ComposableModuleDescriptor {
            source: src,
            file_path: &format!("phasefluid/{stem}.wgsl"),
            shader_defs: defs_map(&[]),
            ..Default::default()
        });
        if let Err(e) = added {
            return Err(format!("{stem}.wgsl: {}", e.emit_to_string(&composer)));
        }
    }
    let mut modules: HashMap<(&str, Vec<(String, u32)>), (naga::Module, naga::valid::ModuleInfo)> =
        HashMap::new();
    let mut layouts = KernelLayouts::default();
    for &k in &registry.kernels {
        let KernelDef { file, entry, .. } = k;
        let defs = registry.kernel_defs(k);
        let key = (file, defs.clone());
        if !modules.contains_key(&key) {
            let src = sources
                .iter()
                .find(|(s, _)| *s == file)
                .map(|(_, s)| *s)
                .ok_or_else(|| format!("{file}.wgsl is not embedded"))?;
            let module = composer
                .make_naga_module(NagaModuleDescriptor {
                    source: src,
                    file_path: &format!("phasefluid/{file}.wgsl"),
                    shader_defs: defs_map(&defs),
                    ..Default::default()
                })
                .map_err(|e| format!("{file}.wgsl: {}", e.emit_to_string(&composer)))?;
            let info = naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::all(),
            )
            .validate(&module)
            .map_err(|e| format!("{file}.wgsl: {e:?}"))?;
            modules.insert(key.clone(), (module, info));
        }
        let (module, info) = &modules[&key];
        let ep = module
            .entry_points
            .iter()
            .position(|e| e.name == entry)
            .ok_or_else(|| format!("{file}.wgsl has no entry point {entry}"))?;
        let uses = info.get_entry_point(ep);
        let mut b = KernelBindings::default();
        for (h, gv) in module.global_variables.iter() {
            let (Some(rb), false) = (&gv.binding, uses[h].is_empty()) else {
                continue;
            };
            let kind = match gv.space {
                naga::AddressSpace::Uniform => BindingKind::Uniform,
                naga::AddressSpace::Storage { access } => BindingKind::Storage {
                    read_only: !access.contains(naga::StorageAccess::STORE),
                },
                _ => continue,
            };
            let g = rb.group as usize;
            if g >= BIND_GROUPS {
                return Err(format!(
                    "{file}.wgsl: {entry} binds group {g}; at most {BIND_GROUPS} groups"
                ));
            }
            b.groups[g].push(Binding {
                binding: rb.binding,
                kind,
                name: undecorated(gv.name.as_deref().unwrap_or_default()),
            });
        }
        for g in &mut b.groups {
            g.sort_by_key(|b| b.binding);
        }
        // a buffer and its uniform view in one dispatch would be a usage conflict
        let names: Vec<&str> = b.groups.iter().flatten().map(|b| b.name.as_str()).collect();
        if let Some(v) = names.iter().find(|n| {
            n.strip_suffix("_u")
                .is_some_and(|base| names.contains(&base))
        }) {
            return Err(format!(
                "{file}.wgsl: {entry} binds both `{v}` and the buffer it views; read one of them"
            ));
        }
        let name = entry_name(k);
        let n = &mut layouts.needs;
        for (have, count) in [
            (&mut n.storage_buffers, b.storage_buffers()),
            (&mut n.uniform_buffers, b.uniform_buffers()),
            (&mut n.bind_groups, b.group_count() as u32),
        ] {
            if count > have.0 {
                *have = (count, name.clone());
            }
        }
        layouts.kernels.push(b);
    }
    Ok(layouts)
}

/// A global's WGSL name: naga_oil suffixes imported items with their module
/// (`params` + `X_naga_oil_mod_X…X`).
fn undecorated(name: &str) -> String {
    name.split("X_naga_oil_mod_X")
        .next()
        .unwrap_or(name)
        .to_string()
}

/// `file/entry` of a kernel, for messages.
fn entry_name(k: KernelDef) -> String {
    format!("{}/{}", k.file, k.entry)
}

fn defs_map(defs: &[(String, u32)]) -> HashMap<String, ShaderDefValue> {
    defs.iter()
        .map(|(k, v)| (k.clone(), ShaderDefValue::UInt(*v)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kernel of the full plugin group is reflected, and the counts the device check
    /// uses are the largest of them. Prints each kernel's counts (`--nocapture`).
    #[test]
    fn every_kernel_is_reflected() {
        let r = crate::sim::registry::full_registry();
        let l = reflect(&r).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(l.kernels.len(), r.kernels.len());
        let most = l.kernels.iter().map(|k| k.storage_buffers()).max();
        assert_eq!(most, Some(l.needs.storage_buffers.0));
        for (k, b) in r.kernels.iter().zip(&l.kernels) {
            assert!(b.group_count() > 0, "{}/{} binds nothing", k.file, k.entry);
            let names: Vec<&str> = b.groups.iter().flatten().map(|b| b.name.as_str()).collect();
            println!(
                "{}/{}: {} storage, {} uniform, {} groups: {}",
                k.file,
                k.entry,
                b.storage_buffers(),
                b.uniform_buffers(),
                b.group_count(),
                names.join(" ")
            );
        }
        println!("needs: {:?}", l.needs);
    }
}
