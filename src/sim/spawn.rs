//! Spawning: every [`FluidSpawner`] becomes GPU spawn commands, planned exactly on the CPU
//! (lattice counts, capacity clamping, refusals reported), filled by the spawn kernel.

use bevy::prelude::*;

use super::{
    ActiveDomain, ParticleLedger,
    domain::{FluidDomain, FluidSpawner, SpawnMode, SpawnShape, plan_lattice_spaced, shape_inside},
    gpu::buffers::{GpuSpawn, SpawnCmd},
    stats::FluidDiagnostics,
};
use crate::settings::PhaseFluidSettings;

/// Engine-side state of a [`FluidSpawner`] (what the plugin computed, not what the user wrote).
#[derive(Component, Debug, Default, Clone, Reflect)]
#[reflect(Component)]
pub struct FluidSpawnerState {
    /// Domain generation this state belongs to.
    pub generation: u64,
    /// Particles emitted so far.
    pub emitted: u64,
    /// A `Once` spawner has fired (or failed) in this generation.
    pub done: bool,
    /// Fractional particles carried to the next frame (`Rate`).
    pub carry: f32,
    /// A capacity warning was issued.
    pub warned: bool,
    /// Order in which the spawner was first planned in this generation; it seeds the
    /// spawner's random emission. (Not the entity's index: that shifts with every resource a
    /// plugin adds, since resources are entities, and with it the poured particles.)
    pub serial: u32,
}

/// Spawn commands planned this frame.
#[derive(Resource, Default)]
pub(crate) struct PendingSpawns(pub Vec<SpawnCmd>);

/// Turn spawners into GPU spawn commands, clamped to capacity.
pub(crate) fn plan_spawns(
    mut commands: Commands,
    mut spawners: Query<(
        Entity,
        &FluidSpawner,
        &Transform,
        Option<&mut FluidSpawnerState>,
    )>,
    mut active: ResMut<ActiveDomain>,
    settings: Res<PhaseFluidSettings>,
    mut ledger: ResMut<ParticleLedger>,
    mut diag: ResMut<FluidDiagnostics>,
    mut pending: ResMut<PendingSpawns>,
    mut frame_counter: Local<u32>,
) {
    // the random emitters' seed counts simulated frames only, so a run is reproducible
    // however many paused frames (pipeline compilation, a paused game) came before
    if !settings.paused {
        *frame_counter = frame_counter.wrapping_add(1);
    }
    let Some((domain, origin)) = active.domain.clone() else {
        return;
    };
    let (domain, origin) = (&domain, &origin);
    let before = pending.0.len();
    for (entity, spawner, transform, state) in spawners.iter_mut() {
        let fresh = |active: &mut ActiveDomain| {
            active.spawners_seen += 1;
            FluidSpawnerState {
                generation: active.generation,
                serial: active.spawners_seen - 1,
                ..default()
            }
        };
        let mut state_ref = match state {
            Some(s) => s,
            None => {
                let mut fresh = fresh(&mut *active);
                let seed = *frame_counter ^ fresh.serial;
                // plan with a local state this frame; the component lands after commands
                plan_one(
                    spawner,
                    transform.translation,
                    domain,
                    *origin,
                    &settings,
                    &mut fresh,
                    &mut ledger,
                    &mut diag,
                    &mut pending,
                    seed,
                );
                commands.entity(entity).insert(fresh);
                continue;
            }
        };
        if state_ref.generation != active.generation {
            *state_ref = fresh(&mut *active);
        }
        let seed = *frame_counter ^ state_ref.serial;
        plan_one(
            spawner,
            transform.translation,
            domain,
            *origin,
            &settings,
            &mut state_ref,
            &mut ledger,
            &mut diag,
            &mut pending,
            seed,
        );
    }
    let air = domain.materials.air_temperature;
    if pending.0[before..]
        .iter()
        .any(|c| c.gpu.extra[0] == 1 || (c.gpu.a[3] - air).abs() > 1e-3)
    {
        active.thermal_needed = true;
    }
    if pending.0[before..].iter().any(|c| c.gpu.extra[0] == 2) {
        active.gas_present = true;
    }
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_one(
    spawner: &FluidSpawner,
    center: Vec3,
    domain: &FluidDomain,
    origin: Vec3,
    settings: &PhaseFluidSettings,
    state: &mut FluidSpawnerState,
    ledger: &mut ParticleLedger,
    diag: &mut FluidDiagnostics,
    pending: &mut PendingSpawns,
    seed: u32,
) {
    if state.done {
        return;
    }
    if let Err(msg) = spawner.validate() {
        diag.error(format!("FluidSpawner: {msg}; the spawner is skipped"));
        state.done = true;
        return;
    }
    if !shape_inside(origin, domain, center, spawner.shape.clone()) {
        diag.warn(format!(
            "FluidSpawner at {center}: the shape reaches outside the domain [{origin}, {}]; it is clipped to the domain",
            origin + domain.size
        ));
    }
    let t = spawner.temperature;
    let v = spawner.velocity;
    let mut mask = None;
    let (mut cmd, want) = match spawner.mode {
        SpawnMode::Once => {
            state.done = true;
            let mut plan = plan_lattice_spaced(
                origin,
                domain,
                center,
                spawner.shape.clone(),
                domain.particle_spacing(spawner.phase),
            );
            let (b, mut shape) = match plan.sphere {
                Some((c, r2)) => ([c.x, c.y, c.z, r2], 1),
                None => ([0.0; 4], 0),
            };
            if let SpawnShape::Carved { holes, .. } = &spawner.shape {
                let points = plan.dims.x as u64 * plan.dims.y as u64 * plan.dims.z as u64;
                if points > crate::mesh::MAX_MASK_POINTS as u64 {
                    diag.error(format!(
                        "FluidSpawner: the carved box covers {points} lattice points, more than \
                         {}: split the liquid into boxes around the bubble; the spawner is skipped",
                        crate::mesh::MAX_MASK_POINTS
                    ));
                    return;
                }
                let (words, count) = carve_mask(center, plan.first, plan.dims, plan.spacing, holes);
                mask = Some(words);
                plan.count = count;
                shape = 4;
            }
            if let SpawnShape::Mesh(m) = &spawner.shape {
                match m
                    .0
                    .lattice_mask(center, plan.first, plan.dims, plan.spacing)
                {
                    Ok((words, count)) => {
                        mask = Some(words);
                        plan.count = count;
                        shape = 4;
                    }
                    Err(msg) => {
                        diag.error(format!("FluidSpawner: {msg}; the spawner is skipped"));
                        return;
                    }
                }
            }
            (
                GpuSpawn {
                    a: [plan.first.x, plan.first.y, plan.first.z, t],
                    b,
                    vel: [v.x, v.y, v.z, plan.spacing],
                    info: [shape, 0, 0, 0],
                    // a jittered lattice: its hash seed, and the fraction of the spacing
                    lat: [
                        plan.dims.x,
                        plan.dims.y,
                        plan.dims.z,
                        if spawner.jitter > 0.0 {
                            seed.wrapping_mul(2_654_435_761)
                        } else {
                            0
                        },
                    ],
                    extra: [0, 0, 0, spawner.jitter.to_bits()],
                },
                plan.count,
            )
        }
        SpawnMode::Rate { volume_per_second } => {
            if settings.paused {
                return;
            }
            let s = domain.cell_size() / crate::sim::domain::PARTICLES_PER_CELL_AXIS as f32;
            state.carry += volume_per_second * settings.frame_dt / (s * s * s);
            let k = state.carry.floor();
            state.carry -= k;
            let k = k as u32;
            if k == 0 {
                return;
            }
            let (a, b, shape) = match spawner.shape {
                SpawnShape::Box { half_extents } => {
                    let lo = (center - half_extents).max(origin);
                    let hi = (center + half_extents).min(origin + domain.size);
                    ([lo.x, lo.y, lo.z, t], [hi.x, hi.y, hi.z, 0.0], 2)
                }
                SpawnShape::Sphere { radius } => (
                    [0.0, 0.0, 0.0, t],
                    [center.x, center.y, center.z, radius],
                    3,
                ),
                // refused by validate(): a mesh or carved box fills once
                SpawnShape::Mesh(_) | SpawnShape::Carved { .. } => return,
            };
            (
                GpuSpawn {
                    a,
                    b,
                    vel: [v.x, v.y, v.z, s],
                    info: [shape, 0, 0, 0],
                    lat: [k, 1, 1, seed.wrapping_mul(2_654_435_761)],
                    extra: [0; 4],
                },
                k,
            )
        }
    };
    let room = ledger.capacity - ledger.count;
    let count = want.min(room);
    if count < want {
        ledger.rejected += (want - count) as u64;
        if !state.warned {
            state.warned = true;
            diag.warn(format!(
                "FluidSpawner: {want} particles requested but only {room} of capacity {} remain; \
                 {} were not spawned (raise FluidDomain::capacity)",
                ledger.capacity,
                want - count
            ));
        }
    }
    if count == 0 {
        return;
    }
    cmd.info[1] = ledger.count;
    cmd.info[2] = count;
    cmd.extra[0] = match spawner.phase {
        crate::sim::domain::SpawnPhase::Liquid => 0,
        crate::sim::domain::SpawnPhase::Solid => 1,
        crate::sim::domain::SpawnPhase::Gas => 2,
    };
    ledger.count += count;
    state.emitted += count as u64;
    pending.0.push(SpawnCmd { gpu: cmd, mask });
}

/// The lattice bit mask of a carved box (x fastest, then y, then z, as `crate::mesh`'s):
/// every point outside the holes, and how many there are.
fn carve_mask(
    center: Vec3,
    first: Vec3,
    dims: UVec3,
    s: f32,
    holes: &[crate::sim::domain::Hole],
) -> (std::sync::Arc<[u32]>, u32) {
    let total = dims.x as usize * dims.y as usize * dims.z as usize;
    let mut words = vec![0u32; total.div_ceil(32)];
    let mut count = 0;
    for z in 0..dims.z {
        for y in 0..dims.y {
            for x in 0..dims.x {
                let p = first + Vec3::new(x as f32, y as f32, z as f32) * s - center;
                if !holes.iter().any(|h| h.contains(p)) {
                    let k = (z * dims.y + y) * dims.x + x;
                    words[(k / 32) as usize] |= 1 << (k % 32);
                    count += 1;
                }
            }
        }
    }
    (words.into(), count)
}
