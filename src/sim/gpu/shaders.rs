//! The registered WGSL sources (each feature embeds its own, under `shaders/<feature>/`),
//! added to Bevy's shader assets so `#import phasefluid::common` resolves without an asset
//! folder.

use bevy::prelude::*;

use crate::sim::registry::FluidRegistry;

/// Strong handles to every shader, by file stem.
#[derive(Resource, Clone)]
pub struct FluidShaders(pub Vec<(&'static str, Handle<Shader>)>);

impl FluidShaders {
    /// Handle of a file stem.
    pub fn get(&self, stem: &str) -> Handle<Shader> {
        self.0
            .iter()
            .find(|(s, _)| *s == stem)
            .map(|(_, h)| h.clone())
            .unwrap_or_default()
    }
}

/// Add every registered source to `Assets<Shader>`.
pub fn register(app: &mut App, registry: &FluidRegistry) -> FluidShaders {
    let mut assets = app.world_mut().resource_mut::<Assets<Shader>>();
    let handles = registry
        .shaders
        .iter()
        .map(|(stem, src)| {
            let shader = Shader::from_wgsl(*src, format!("phasefluid/{stem}.wgsl"));
            (*stem, assets.add(shader))
        })
        .collect();
    FluidShaders(handles)
}

#[cfg(test)]
mod tests {
    use naga_oil::compose::{Composer, NagaModuleDescriptor};

    /// The renderers' standalone shaders (loaded by `src/render`).
    const RENDER_SOURCES: [(&str, &str); 3] = [
        (
            "render_particles",
            include_str!("../../../shaders/render/render_particles.wgsl"),
        ),
        (
            "surface_extract",
            include_str!("../../../shaders/render/surface_extract.wgsl"),
        ),
        (
            "render_surface",
            include_str!("../../../shaders/render/render_surface.wgsl"),
        ),
    ];

    fn wgsl_files(dir: &std::path::Path, out: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).expect("shaders/") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                wgsl_files(&path, out);
            } else if path.extension().is_some_and(|e| e == "wgsl") {
                let stem = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or_default();
                out.push(stem.to_string());
            }
        }
    }

    /// Every WGSL file under `shaders/` is registered by a feature or loaded by a renderer
    /// (a file left out would never run), and no two share a stem.
    #[test]
    fn every_shader_file_is_registered() {
        let r = crate::sim::registry::full_registry();
        let mut stems = Vec::new();
        wgsl_files(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders")),
            &mut stems,
        );
        stems.sort();
        let n = stems.len();
        stems.dedup();
        assert_eq!(n, stems.len(), "two WGSL files share a stem");
        for stem in &stems {
            assert!(
                r.shaders.iter().any(|(s, _)| s == stem)
                    || RENDER_SOURCES.iter().any(|(s, _)| s == stem),
                "shaders/**/{stem}.wgsl is registered by no feature"
            );
        }
    }

    /// The renderers' shaders compose and pass naga's validator (the compute shaders are
    /// composed and validated, with their shader defs, by the layout reflection's test).
    #[test]
    fn render_shaders_validate() {
        let mut composer = Composer::default();
        for (stem, src) in RENDER_SOURCES {
            let path = format!("shaders/render/{stem}.wgsl");
            let made = composer.make_naga_module(NagaModuleDescriptor {
                source: src,
                file_path: &path,
                ..Default::default()
            });
            match made {
                Ok(m) => {
                    let info = naga::valid::Validator::new(
                        naga::valid::ValidationFlags::all(),
                        naga::valid::Capabilities::all(),
                    )
                    .validate(&m);
                    assert!(info.is_ok(), "{path}: {info:?}");
                    assert!(!m.entry_points.is_empty(), "{path} has no entry point");
                }
                Err(e) => panic!("{path}: {}", e.emit_to_string(&composer)),
            }
        }
    }
}
