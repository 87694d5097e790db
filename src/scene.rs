//! Scene files: a RON description of the domain, solver settings and bodies, loaded as a
//! Bevy asset (games) or straight from a file (the runner). Errors carry the file, line,
//! column and the offending field.
//!
//! ```ron
//! (
//!     domain: (size: (2.0, 1.0, 0.5), resolution: (64, 32, 16), capacity: 150000),
//!     solver: (frame_dt: 0.0166667, cfl: 1.0, gravity: (0.0, -9.81, 0.0)),
//!     bodies: [ LiquidBox(min: (0.0, 0.0, 0.0), max: (0.6, 0.8, 0.5)) ],
//! )
//! ```

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{
    domain::{
        FluidDomain, FluidSpawner, Hole, Materials, SpawnMode, SpawnPhase, SpawnShape, Walls,
        shape_inside,
    },
    heat::{EmitterRegion, HeatEmitter, HeatOutput, WallSide},
    ice::{IceBody, IceMotion},
    settings::PhaseFluidSettings,
};

/// Serialize a `Vec3` as `[x, y, z]`.
pub mod vec3_serde {
    use bevy::math::Vec3;
    use serde::{Deserialize, Deserializer, Serializer};

    /// Serialize.
    pub fn serialize<S: Serializer>(v: &Vec3, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(&v.to_array(), s)
    }

    /// Deserialize.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec3, D::Error> {
        <[f32; 3]>::deserialize(d).map(Vec3::from_array)
    }
}

fn default_temperature() -> f32 {
    293.15
}

/// The simulation box of a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDomain {
    /// Minimum corner, m.
    #[serde(default, with = "vec3_serde")]
    pub min: Vec3,
    /// Extent, m.
    #[serde(with = "vec3_serde")]
    pub size: Vec3,
    /// Cells per axis (give this or `cell_size`).
    #[serde(default)]
    pub resolution: Option<[u32; 3]>,
    /// Cell edge, m (give this or `resolution`).
    #[serde(default)]
    pub cell_size: Option<f32>,
    /// Particle capacity.
    pub capacity: u32,
    /// Walls.
    #[serde(default)]
    pub walls: Walls,
    /// Material constants (SI defaults from REFERENCE.md).
    #[serde(default)]
    pub materials: Materials,
}

/// A body in a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SceneBody {
    /// A box of liquid, filled once.
    LiquidBox {
        /// Minimum corner, m.
        #[serde(with = "vec3_serde")]
        min: Vec3,
        /// Maximum corner, m.
        #[serde(with = "vec3_serde")]
        max: Vec3,
        /// Temperature, K.
        #[serde(default = "default_temperature")]
        temperature: f32,
        /// Initial velocity, m/s.
        #[serde(default, with = "vec3_serde")]
        velocity: Vec3,
        /// Each particle moved by up to this fraction of the lattice spacing per axis
        /// (0..=0.5; 0: the exact lattice).
        #[serde(default)]
        jitter: f32,
    },
    /// A sphere of liquid, filled once.
    LiquidSphere {
        /// Centre, m.
        #[serde(with = "vec3_serde")]
        center: Vec3,
        /// Radius, m.
        radius: f32,
        /// Temperature, K.
        #[serde(default = "default_temperature")]
        temperature: f32,
        /// Initial velocity, m/s.
        #[serde(default, with = "vec3_serde")]
        velocity: Vec3,
    },
    /// A box of ice: an [`IceBody`], fixed unless `dynamic: true`.
    IceBox {
        /// Minimum corner, m.
        #[serde(with = "vec3_serde")]
        min: Vec3,
        /// Maximum corner, m.
        #[serde(with = "vec3_serde")]
        max: Vec3,
        /// Temperature, K (at most the melting point).
        temperature: f32,
        /// A rigid body coupled with the liquid (floats, drifts) rather than fixed.
        #[serde(default)]
        dynamic: bool,
    },
    /// A sphere of ice: an [`IceBody`], fixed unless `dynamic: true`.
    IceSphere {
        /// Centre, m.
        #[serde(with = "vec3_serde")]
        center: Vec3,
        /// Radius, m.
        radius: f32,
        /// Temperature, K (at most the melting point).
        temperature: f32,
        /// A rigid body coupled with the liquid rather than fixed.
        #[serde(default)]
        dynamic: bool,
    },
    /// Ice in the shape of a closed triangle mesh (Wavefront OBJ, read with `tobj`), scaled
    /// uniformly to fit the box `min`..`max`, centred in x and z and standing on `min.y`:
    /// an [`IceBody`], fixed unless `dynamic: true`. A relative `path` is relative to the
    /// scene file (`assets/` for scenes loaded as assets). The lattice is voxelised once, on
    /// the CPU, when the body spawns.
    IceMesh {
        /// OBJ file.
        path: String,
        /// Minimum corner of the box the mesh is fitted into, m.
        #[serde(with = "vec3_serde")]
        min: Vec3,
        /// Maximum corner, m.
        #[serde(with = "vec3_serde")]
        max: Vec3,
        /// Temperature, K (at most the melting point).
        temperature: f32,
        /// A rigid body coupled with the liquid rather than fixed.
        #[serde(default)]
        dynamic: bool,
    },
    /// A source of bubbles ([`crate::gas::GasInjector`]): `rate` m³/s of gas from a box of
    /// `size` centred at `center` (a sphere of `radius` when that is > 0).
    GasInjector {
        /// Centre, m.
        #[serde(with = "vec3_serde")]
        center: Vec3,
        /// Box size, m.
        #[serde(default, with = "vec3_serde")]
        size: Vec3,
        /// Sphere radius, m (0: a box).
        #[serde(default)]
        radius: f32,
        /// Gas volume per second, m³/s.
        rate: f32,
        /// Initial velocity, m/s.
        #[serde(default, with = "vec3_serde")]
        velocity: Vec3,
        /// Releasing at the start.
        #[serde(default = "enabled")]
        enabled: bool,
    },
    /// A heat emitter: a region or wall held at a temperature or heating with a power.
    HeatEmitter {
        /// Where it acts.
        region: SceneRegion,
        /// `Temperature(K)` or `Power(W)`.
        output: HeatOutput,
        /// Switched on at the start.
        #[serde(default = "enabled")]
        enabled: bool,
    },
    /// A box of gas (a bubble, or an air layer trapped under a lid), filled once on the
    /// liquid's lattice at `materials.gas_density`. Gas that touches free air bursts, so a
    /// layer of gas stays only where it is closed in.
    GasBox {
        /// Minimum corner, m.
        #[serde(with = "vec3_serde")]
        min: Vec3,
        /// Maximum corner, m.
        #[serde(with = "vec3_serde")]
        max: Vec3,
        /// Initial velocity, m/s.
        #[serde(default, with = "vec3_serde")]
        velocity: Vec3,
        /// Each particle moved by up to this fraction of the lattice spacing per axis
        /// (0..=0.5; 0: the exact lattice).
        #[serde(default)]
        jitter: f32,
    },
    /// A sphere of gas (a bubble), filled once.
    GasSphere {
        /// Centre, m.
        #[serde(with = "vec3_serde")]
        center: Vec3,
        /// Radius, m.
        radius: f32,
        /// Initial velocity, m/s.
        #[serde(default, with = "vec3_serde")]
        velocity: Vec3,
    },
    /// A continuous source emitting liquid in a box.
    LiquidSource {
        /// Minimum corner, m.
        #[serde(with = "vec3_serde")]
        min: Vec3,
        /// Maximum corner, m.
        #[serde(with = "vec3_serde")]
        max: Vec3,
        /// Emitted volume, m³/s.
        volume_per_second: f32,
        /// Temperature, K.
        #[serde(default = "default_temperature")]
        temperature: f32,
        /// Velocity of the emitted liquid, m/s.
        #[serde(default, with = "vec3_serde")]
        velocity: Vec3,
    },
}

/// Where a scene emitter acts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SceneRegion {
    /// A box.
    Box {
        /// Minimum corner, m.
        #[serde(with = "vec3_serde")]
        min: Vec3,
        /// Maximum corner, m.
        #[serde(with = "vec3_serde")]
        max: Vec3,
    },
    /// A sphere.
    Sphere {
        /// Centre, m.
        #[serde(with = "vec3_serde")]
        center: Vec3,
        /// Radius, m.
        radius: f32,
    },
    /// A domain wall.
    Wall(WallSide),
}

fn enabled() -> bool {
    true
}

/// A scene: domain, solver settings and bodies.
#[derive(Asset, TypePath, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidScene {
    /// The simulation box.
    pub domain: SceneDomain,
    /// Time step, CFL, gravity and solver settings.
    #[serde(default)]
    pub solver: PhaseFluidSettings,
    /// Bodies, spawned in order.
    #[serde(default)]
    pub bodies: Vec<SceneBody>,
    /// Where the headless renderer and the examples put the camera (default: a three-quarter
    /// view of the whole domain).
    #[serde(default)]
    pub camera: Option<SceneCamera>,
}

/// A camera placement, world space, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneCamera {
    /// Eye position.
    #[serde(with = "vec3_serde")]
    pub eye: Vec3,
    /// Point looked at.
    #[serde(with = "vec3_serde")]
    pub target: Vec3,
}

impl FluidScene {
    /// The scene's camera, or a three-quarter view from the front that frames the domain.
    pub fn camera_transform(&self) -> Transform {
        let (eye, target) = match self.camera {
            Some(c) => (c.eye, c.target),
            None => {
                let size = self.domain.size;
                let target = self.domain.min + size * Vec3::new(0.5, 0.35, 0.5);
                let dir = Vec3::new(0.35, 0.45, 1.0).normalize();
                (target + dir * size.length() * 1.25, target)
            }
        };
        Transform::from_translation(eye).looking_at(target, Vec3::Y)
    }
}

/// A scene that failed to parse or validate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// File.
        path: String,
        /// Reason.
        message: String,
    },
    /// RON syntax or a field of the wrong type.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// File.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A value that is not physical or does not fit.
    #[error("{path}: {field}: {message}")]
    Invalid {
        /// File.
        path: String,
        /// The offending field, e.g. `bodies[1].max`.
        field: String,
        /// What is wrong and how to fix it.
        message: String,
    },
}

impl FluidScene {
    /// Parse and validate RON text; `path` is used in error messages.
    pub fn from_ron(text: &str, path: &str) -> Result<Self, SceneError> {
        let mut scene: FluidScene = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .from_str(text)
            .map_err(|e| SceneError::Parse {
                path: path.to_string(),
                line: e.span.start.line,
                column: e.span.start.col,
                message: e.code.to_string(),
            })?;
        // mesh files are found next to the scene
        if let Some(dir) = std::path::Path::new(path).parent() {
            for b in scene.bodies.iter_mut() {
                if let SceneBody::IceMesh { path: mesh, .. } = b
                    && std::path::Path::new(mesh.as_str()).is_relative()
                {
                    *mesh = dir.join(mesh.as_str()).display().to_string();
                }
            }
        }
        scene.validate(path)?;
        Ok(scene)
    }

    /// The meshes of the `IceMesh` bodies, loaded (and cached) and fitted to their boxes.
    fn mesh_of(min: Vec3, max: Vec3, path: &str) -> Result<crate::mesh::MeshShape, String> {
        crate::mesh::load_obj_cached(std::path::Path::new(path), max - min)
            .map(crate::mesh::MeshShape)
    }

    /// Read, parse and validate a file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Self, SceneError> {
        let p = path.as_ref().display().to_string();
        let text = std::fs::read_to_string(path.as_ref()).map_err(|e| SceneError::Io {
            path: p.clone(),
            message: e.to_string(),
        })?;
        Self::from_ron(&text, &p)
    }

    /// The [`FluidDomain`] and its minimum corner.
    pub fn fluid_domain(&self) -> Result<FluidDomain, String> {
        let d = &self.domain;
        let resolution = match (d.resolution, d.cell_size) {
            (Some(r), None) => UVec3::from_array(r),
            (None, Some(h)) => {
                if !h.is_finite() || h <= 0.0 {
                    return Err(format!("domain.cell_size = {h}: must be > 0"));
                }
                let r = (d.size / h).round();
                UVec3::new(r.x as u32, r.y as u32, r.z as u32)
            }
            (Some(_), Some(_)) => {
                return Err("domain: give resolution or cell_size, not both".into());
            }
            (None, None) => return Err("domain: give resolution or cell_size".into()),
        };
        let fd = FluidDomain {
            size: d.size,
            resolution,
            capacity: d.capacity,
            walls: d.walls,
            materials: d.materials,
        };
        fd.validate().map_err(|m| format!("domain.{m}"))?;
        Ok(fd)
    }

    /// Spawners for the bodies, with their transforms, by body index (emitters excluded).
    pub fn spawners(&self) -> Vec<(usize, FluidSpawner, Transform)> {
        // gas is spawned at the air's temperature (it carries no heat of its own yet)
        let air = self.domain.materials.air_temperature;
        // gas bodies displace the liquid boxes they lie in (world coordinates)
        let gas_holes: Vec<Hole> = self
            .bodies
            .iter()
            .filter_map(|b| match *b {
                SceneBody::GasBox { min, max, .. } => Some(Hole::Box { min, max }),
                SceneBody::GasSphere { center, radius, .. } => {
                    Some(Hole::Sphere { center, radius })
                }
                _ => None,
            })
            .collect();
        let liquid_box = |min: Vec3, max: Vec3| {
            let c = 0.5 * (min + max);
            let holes: Vec<_> = gas_holes
                .iter()
                .filter(|h| h.overlaps(min, max))
                .map(|h| h.shifted(-c))
                .collect();
            let half_extents = 0.5 * (max - min);
            if holes.is_empty() {
                SpawnShape::Box { half_extents }
            } else {
                SpawnShape::Carved {
                    half_extents,
                    holes,
                }
            }
        };
        let liquid = |shape, temperature, velocity, mode| FluidSpawner {
            shape,
            temperature,
            velocity,
            mode,
            phase: SpawnPhase::Liquid,
            jitter: 0.0,
        };
        let ice = |shape, temperature| FluidSpawner {
            shape,
            temperature,
            velocity: Vec3::ZERO,
            mode: SpawnMode::Once,
            phase: SpawnPhase::Solid,
            jitter: 0.0,
        };
        let boxed = |min: Vec3, max: Vec3| SpawnShape::Box {
            half_extents: 0.5 * (max - min),
        };
        let at = Transform::from_translation;
        self.bodies
            .iter()
            .enumerate()
            .filter_map(|(i, b)| {
                let (s, t) = match *b {
                    SceneBody::LiquidBox {
                        min,
                        max,
                        temperature,
                        velocity,
                        jitter,
                    } => (
                        FluidSpawner {
                            jitter,
                            ..liquid(liquid_box(min, max), temperature, velocity, SpawnMode::Once)
                        },
                        at(0.5 * (min + max)),
                    ),
                    SceneBody::LiquidSphere {
                        center,
                        radius,
                        temperature,
                        velocity,
                    } => (
                        liquid(
                            SpawnShape::Sphere { radius },
                            temperature,
                            velocity,
                            SpawnMode::Once,
                        ),
                        at(center),
                    ),
                    SceneBody::LiquidSource {
                        min,
                        max,
                        volume_per_second,
                        temperature,
                        velocity,
                    } => (
                        liquid(
                            boxed(min, max),
                            temperature,
                            velocity,
                            SpawnMode::Rate { volume_per_second },
                        ),
                        at(0.5 * (min + max)),
                    ),
                    SceneBody::IceBox {
                        min,
                        max,
                        temperature,
                        ..
                    } => (ice(boxed(min, max), temperature), at(0.5 * (min + max))),
                    SceneBody::IceSphere {
                        center,
                        radius,
                        temperature,
                        ..
                    } => (ice(SpawnShape::Sphere { radius }, temperature), at(center)),
                    SceneBody::IceMesh {
                        ref path,
                        min,
                        max,
                        temperature,
                        ..
                    } => {
                        // a mesh that does not load is reported by validate()
                        let m = Self::mesh_of(min, max, path).ok()?;
                        let half = m.0.half_extents;
                        let c = 0.5 * (min + max);
                        let centre = Vec3::new(c.x, min.y + half.y, c.z);
                        (ice(SpawnShape::Mesh(m), temperature), at(centre))
                    }
                    SceneBody::GasBox {
                        min,
                        max,
                        velocity,
                        jitter,
                    } => (
                        FluidSpawner {
                            jitter,
                            phase: SpawnPhase::Gas,
                            ..liquid(boxed(min, max), air, velocity, SpawnMode::Once)
                        },
                        at(0.5 * (min + max)),
                    ),
                    SceneBody::GasSphere {
                        center,
                        radius,
                        velocity,
                    } => (
                        FluidSpawner {
                            phase: SpawnPhase::Gas,
                            ..liquid(
                                SpawnShape::Sphere { radius },
                                air,
                                velocity,
                                SpawnMode::Once,
                            )
                        },
                        at(center),
                    ),
                    SceneBody::HeatEmitter { .. } | SceneBody::GasInjector { .. } => {
                        return None;
                    }
                };
                Some((i, s, t))
            })
            .collect()
    }

    /// Heat emitters of the scene, with their transforms, by body index.
    pub fn emitters(&self) -> Vec<(usize, HeatEmitter, Transform)> {
        self.bodies
            .iter()
            .enumerate()
            .filter_map(|(i, b)| match b {
                SceneBody::HeatEmitter {
                    region,
                    output,
                    enabled,
                } => {
                    let (region, t) = match *region {
                        SceneRegion::Box { min, max } => (
                            EmitterRegion::Box {
                                half_extents: 0.5 * (max - min),
                            },
                            Transform::from_translation(0.5 * (min + max)),
                        ),
                        SceneRegion::Sphere { center, radius } => (
                            EmitterRegion::Sphere { radius },
                            Transform::from_translation(center),
                        ),
                        SceneRegion::Wall(side) => {
                            (EmitterRegion::Wall(side), Transform::default())
                        }
                    };
                    Some((
                        i,
                        HeatEmitter {
                            region,
                            output: *output,
                            enabled: *enabled,
                        },
                        t,
                    ))
                }
                _ => None,
            })
            .collect()
    }

    /// Check every field; errors name the field and the fix.
    pub fn validate(&self, path: &str) -> Result<(), SceneError> {
        let invalid = |field: &str, message: String| SceneError::Invalid {
            path: path.to_string(),
            field: field.to_string(),
            message,
        };
        let domain = self.fluid_domain().map_err(|m| {
            let field = m
                .split(&[' ', ':'][..])
                .next()
                .unwrap_or("domain")
                .to_string();
            invalid(&field, m)
        })?;
        self.solver.validate().map_err(|m| {
            let field = format!("solver.{}", m.split(&[' ', ':'][..]).next().unwrap_or(""));
            invalid(&field, m)
        })?;
        for (i, em, _) in self.emitters() {
            em.validate().map_err(|m| {
                let f = m.split(&[' ', ':', '.'][..]).next().unwrap_or("");
                invalid(&format!("bodies[{i}].{f}"), m.clone())
            })?;
        }
        for (i, b) in self.bodies.iter().enumerate() {
            if let SceneBody::IceMesh {
                path: mesh,
                min,
                max,
                ..
            } = b
            {
                if !(*max - *min).cmpgt(Vec3::ZERO).all() {
                    return Err(invalid(
                        &format!("bodies[{i}].max"),
                        format!("max = {max} must exceed min = {min} on every axis"),
                    ));
                }
                Self::mesh_of(*min, *max, mesh)
                    .map_err(|m| invalid(&format!("bodies[{i}].path"), m))?;
            }
        }
        for (i, sp, tf) in self.spawners().iter() {
            let i = *i;
            if let SceneBody::LiquidBox { min, max, .. }
            | SceneBody::LiquidSource { min, max, .. }
            | SceneBody::GasBox { min, max, .. } = self.bodies[i]
                && !(max - min).cmpgt(Vec3::ZERO).all()
            {
                return Err(invalid(
                    &format!("bodies[{i}].max"),
                    format!("max = {max} must exceed min = {min} on every axis"),
                ));
            }
            sp.validate().map_err(|m| {
                let f = m.split(&[' ', ':', '.'][..]).next().unwrap_or("");
                invalid(&format!("bodies[{i}].{f}"), m.clone())
            })?;
            let melting = domain.materials.melting_point;
            if sp.phase == SpawnPhase::Solid && sp.temperature > melting + 1e-3 {
                return Err(invalid(
                    &format!("bodies[{i}].temperature"),
                    format!(
                        "temperature = {} K: ice must be at or below the melting point {melting} K",
                        sp.temperature
                    ),
                ));
            }
            if !shape_inside(self.domain.min, &domain, tf.translation, sp.shape.clone()) {
                return Err(invalid(
                    &format!("bodies[{i}]"),
                    format!(
                        "the body reaches outside the domain [{}, {}]; move or shrink it",
                        self.domain.min,
                        self.domain.min + self.domain.size
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Spawn the domain and bodies into a world, and install the solver settings.
    pub fn spawn(&self, commands: &mut Commands) -> Result<Entity, String> {
        let domain = self.fluid_domain()?;
        commands.insert_resource(self.solver.clone());
        let e = commands
            .spawn((
                Name::new("phasefluid/domain"),
                domain,
                Transform::from_translation(self.domain.min),
            ))
            .id();
        for (i, s, t) in self.spawners() {
            let name = Name::new(format!("phasefluid/body{i}"));
            match self.bodies[i] {
                SceneBody::IceBox { dynamic, .. }
                | SceneBody::IceSphere { dynamic, .. }
                | SceneBody::IceMesh { dynamic, .. } => {
                    let motion = if dynamic {
                        IceMotion::Dynamic
                    } else {
                        IceMotion::Fixed
                    };
                    commands.spawn((
                        name,
                        IceBody {
                            shape: s.shape,
                            temperature: s.temperature,
                            motion,
                        },
                        t,
                    ));
                }
                _ => {
                    commands.spawn((name, s, t));
                }
            }
        }
        for (i, e, t) in self.emitters() {
            commands.spawn((Name::new(format!("phasefluid/emitter{i}")), e, t));
        }
        for (i, b) in self.bodies.iter().enumerate() {
            if let Some((inj, t)) = crate::gas::injector::from_scene(b) {
                commands.spawn((Name::new(format!("phasefluid/injector{i}")), inj, t));
            }
        }
        Ok(e)
    }
}

#[path = "scene_loader.rs"]
mod loader;
pub use loader::{FluidSceneLoader, FluidScenePlugin, FluidSceneRoot};

#[cfg(test)]
#[path = "scene_tests.rs"]
mod tests;
