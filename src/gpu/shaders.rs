//! The WGSL sources under `shaders/`, embedded in the binary and registered as Bevy shader
//! assets, so `#import phasefluid::common` resolves without an asset folder.

use bevy::prelude::*;

/// (file stem, source) of every WGSL file.
pub const SOURCES: [(&str, &str); 18] = [
    ("common", include_str!("../../shaders/common.wgsl")),
    ("coupling", include_str!("../../shaders/coupling.wgsl")),
    (
        "rigid_coupling",
        include_str!("../../shaders/rigid_coupling.wgsl"),
    ),
    ("control", include_str!("../../shaders/control.wgsl")),
    (
        "spawn_particles",
        include_str!("../../shaders/spawn_particles.wgsl"),
    ),
    (
        "sort_particles",
        include_str!("../../shaders/sort_particles.wgsl"),
    ),
    (
        "transfer_p2g",
        include_str!("../../shaders/transfer_p2g.wgsl"),
    ),
    (
        "forces_apply",
        include_str!("../../shaders/forces_apply.wgsl"),
    ),
    (
        "pressure_project",
        include_str!("../../shaders/pressure_project.wgsl"),
    ),
    ("cg_solve", include_str!("../../shaders/cg_solve.wgsl")),
    (
        "extrapolate_velocity",
        include_str!("../../shaders/extrapolate_velocity.wgsl"),
    ),
    (
        "transfer_g2p",
        include_str!("../../shaders/transfer_g2p.wgsl"),
    ),
    (
        "advect_particles",
        include_str!("../../shaders/advect_particles.wgsl"),
    ),
    (
        "rigid_bodies",
        include_str!("../../shaders/rigid_bodies.wgsl"),
    ),
    (
        "density_correct",
        include_str!("../../shaders/density_correct.wgsl"),
    ),
    (
        "stats_reduce",
        include_str!("../../shaders/stats_reduce.wgsl"),
    ),
    (
        "heat_transfer",
        include_str!("../../shaders/heat_transfer.wgsl"),
    ),
    (
        "finite_check",
        include_str!("../../shaders/finite_check.wgsl"),
    ),
];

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

/// Add every source to `Assets<Shader>`.
pub fn register(app: &mut App) -> FluidShaders {
    let mut assets = app.world_mut().resource_mut::<Assets<Shader>>();
    let handles = SOURCES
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
    use super::SOURCES;

    /// The renderers' standalone shaders (loaded by `src/render`).
    const RENDER_SOURCES: [(&str, &str); 3] = [
        (
            "render_particles",
            include_str!("../../shaders/render_particles.wgsl"),
        ),
        (
            "surface_extract",
            include_str!("../../shaders/surface_extract.wgsl"),
        ),
        (
            "render_surface",
            include_str!("../../shaders/render_surface.wgsl"),
        ),
    ];
    use naga_oil::compose::{
        ComposableModuleDescriptor, Composer, NagaModuleDescriptor, ShaderDefValue,
    };
    use std::collections::HashMap;

    /// The spawn shader finds the mesh masks right after the commands.
    #[test]
    fn spawn_mask_base_matches_the_command_count() {
        let src = include_str!("../../shaders/spawn_particles.wgsl");
        let want = format!(
            "const MASK_BASE: u32 = {}u;",
            crate::gpu::buffers::MAX_SPAWNS_PER_FRAME
        );
        assert!(src.contains(&want), "spawn_particles.wgsl lacks `{want}`");
    }

    /// Every compute shader under `shaders/` is embedded (a file missing from `SOURCES` would
    /// not load).
    #[test]
    fn every_shader_file_is_embedded() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
        for entry in std::fs::read_dir(dir).expect("shaders/") {
            let path = entry.expect("entry").path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let stem = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or_default();
                // the renderers' shaders belong to the render module
                assert!(
                    SOURCES.iter().any(|(s, _)| *s == stem)
                        || RENDER_SOURCES.iter().any(|(s, _)| *s == stem),
                    "shaders/{stem}.wgsl is not in SOURCES"
                );
            }
        }
    }

    /// Every WGSL file composes (imports resolved, shader defs substituted) and passes naga's
    /// validator, the same front end wgpu uses — no GPU needed.
    #[test]
    fn every_wgsl_file_validates() {
        let mut composer = Composer::default();
        let (_, common) = SOURCES[0];
        let added = composer.add_composable_module(ComposableModuleDescriptor {
            source: common,
            file_path: "shaders/common.wgsl",
            ..Default::default()
        });
        if let Err(e) = added {
            panic!("common.wgsl: {}", e.emit_to_string(&composer));
        }
        for (stem, src) in SOURCES.iter().skip(1) {
            let path = format!("shaders/{stem}.wgsl");
            if src.contains("#define_import_path") {
                // a module other shaders import (coupling.wgsl): composed, not an entry
                let added = composer.add_composable_module(ComposableModuleDescriptor {
                    source: src,
                    file_path: &path,
                    ..Default::default()
                });
                if let Err(e) = added {
                    panic!("{path}: {}", e.emit_to_string(&composer));
                }
                continue;
            }
            let defs: HashMap<String, ShaderDefValue> =
                [("LAYER".to_string(), ShaderDefValue::UInt(1))].into();
            let made = composer.make_naga_module(NagaModuleDescriptor {
                source: src,
                file_path: &path,
                shader_defs: defs,
                ..Default::default()
            });
            let module = match made {
                Ok(m) => m,
                Err(e) => panic!("{path}: {}", e.emit_to_string(&composer)),
            };
            assert!(!module.entry_points.is_empty(), "{path} has no entry point");
        }
        for (stem, src) in RENDER_SOURCES {
            let path = format!("shaders/{stem}.wgsl");
            let made = composer.make_naga_module(NagaModuleDescriptor {
                source: src,
                file_path: &path,
                ..Default::default()
            });
            match made {
                Ok(m) => assert!(!m.entry_points.is_empty(), "{path} has no entry point"),
                Err(e) => panic!("{path}: {}", e.emit_to_string(&composer)),
            }
        }
    }
}
