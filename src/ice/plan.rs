//! Main-world planning of ice bodies: a body slot and a solid spawn per new [`IceBody`],
//! the [`FrozenIce`] body that collects liquid freezing away from every body, the
//! write-back of simulated states, and the ice part of the frame.

use bevy::prelude::*;

use super::{FrozenIce, IceBody, IceBodyState, IceFrame, IceMotion};
use crate::{
    heat::HeatEmitter,
    settings::PhaseFluidSettings,
    sim::{
        ActiveDomain, FluidSpawnerState, ParticleLedger, PendingSpawns,
        domain::{SpawnPhase, SpawnShape, plan_lattice_spaced},
        gpu::{
            FluidFrame,
            buffers::{GpuBody, MAX_BODIES},
        },
        plan_one,
        stats::{FluidDiagnostics, FluidStats},
    },
};

/// Initial states of bodies created this frame, by slot.
#[derive(Resource, Default)]
pub(crate) struct PendingBodies(pub Vec<(u32, GpuBody)>);

/// Hand the ice part of this frame to the render world, and tell the core's parameters how
/// many bodies there are and which one collects frozen liquid.
pub(crate) fn publish_ice(
    active: Res<ActiveDomain>,
    settings: Res<PhaseFluidSettings>,
    mut pending: ResMut<PendingBodies>,
    mut fluid: ResMut<FluidFrame>,
    mut frame: ResMut<IceFrame>,
) {
    frame.frame_id = fluid.frame_id;
    frame.generation = active.generation;
    frame.body_writes = std::mem::take(&mut pending.0);
    // static bodies too: the solve keeps every body's mass, centre and particle count (the
    // game's IceBodyState) as it melts or grows; only dynamic ones are moved
    frame.rigid = !settings.cull_idle_stages || !active.bodies.is_empty();
    // dynamic bodies take part in the pressure solve (the coupling's kernels exit at once on
    // the GPU when no body is dynamic, so forcing them on changes no result)
    frame.coupled = !settings.cull_idle_stages || active.bodies.iter().any(|(_, d)| *d);
    if let Some(p) = fluid.params.as_mut() {
        p.walls[3] |= (active.bodies.len() as u32) << 8;
        // liquid freezing away from every body joins this one (slot + 1; 0: none)
        p.rigid[1] = active.frozen_slot.map_or(0.0, |s| (s + 1) as f32);
    }
}

/// Turn new [`IceBody`] entities into a GPU body slot and a solid spawn whose particles carry
/// the slot.
/// What `plan_ice_bodies` reads of each ice body.
type IceBodyItem = (
    Entity,
    Ref<'static, IceBody>,
    &'static Transform,
    Option<&'static IceBodyState>,
);

#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_ice_bodies(
    mut commands: Commands,
    bodies: Query<IceBodyItem, Without<FrozenIce>>,
    mut active: ResMut<ActiveDomain>,
    settings: Res<PhaseFluidSettings>,
    mut ledger: ResMut<ParticleLedger>,
    mut diag: ResMut<FluidDiagnostics>,
    mut pending: ResMut<PendingSpawns>,
    mut pending_bodies: ResMut<PendingBodies>,
    mut refused: Local<Vec<Entity>>,
) {
    let Some((domain, origin)) = active.domain.clone() else {
        return;
    };
    for (entity, body, transform, state) in bodies.iter() {
        if body.is_changed() {
            // a refused body is looked at again once the game changes it
            refused.retain(|e| *e != entity);
        }
        if state.is_some_and(|s| s.generation == active.generation) || refused.contains(&entity) {
            continue;
        }
        let spawner = body.spawner();
        let melting = domain.materials.melting_point;
        if let Err(msg) = spawner.validate() {
            diag.error(format!("IceBody: {msg}; the body is skipped"));
            refused.push(entity);
            continue;
        }
        if body.temperature > melting + 1e-3 {
            diag.error(format!(
                "IceBody: temperature = {} K is above the melting point {melting} K;                  give the ice a temperature <= the melting point (or spawn liquid instead)",
                body.temperature
            ));
            refused.push(entity);
            continue;
        }
        if active.bodies.len() >= MAX_BODIES {
            diag.error(format!(
                "IceBody: at most {MAX_BODIES} ice bodies per domain; this one is skipped \
                 (merge bodies or despawn melted ones)"
            ));
            refused.push(entity);
            continue;
        }
        let slot = active.bodies.len() as u32;
        let plan = plan_lattice_spaced(
            origin,
            &domain,
            transform.translation,
            body.shape.clone(),
            domain.particle_spacing(SpawnPhase::Solid),
        );
        let center = match plan.sphere {
            Some(_) => transform.translation,
            None => plan.first + 0.5 * (plan.dims.as_vec3() - Vec3::ONE) * plan.spacing,
        };
        let before = pending.0.len();
        let mut st = FluidSpawnerState {
            generation: active.generation,
            ..default()
        };
        plan_one(
            &spawner,
            transform.translation,
            &domain,
            origin,
            &settings,
            &mut st,
            &mut ledger,
            &mut diag,
            &mut pending,
            slot,
        );
        if pending.0.len() == before {
            // nothing fitted (capacity): the body is not created
            refused.push(entity);
            continue;
        }
        for cmd in &mut pending.0[before..] {
            cmd.gpu.extra[1] = slot + 1;
        }
        let dynamic = body.motion == IceMotion::Dynamic;
        active.bodies.push((entity, dynamic));
        active.thermal_needed = true;
        pending_bodies
            .0
            .push((slot, GpuBody::at_rest(center, dynamic)));
        commands.entity(entity).insert(IceBodyState {
            slot,
            generation: active.generation,
            spawn_center: center,
            spawn_transform: *transform,
            center,
            rotation: Quat::IDENTITY,
            ..default()
        });
    }
}

/// Reserve the [`FrozenIce`](FrozenIce) body slot once liquid can freeze in
/// the domain: liquid was spawned, and something colder than the melting point was spawned,
/// an emitter holds a colder temperature, or the air is colder. Liquid that freezes away from every body then
/// joins it (before that, or with all slots taken, it becomes body-less static ice).
#[allow(clippy::too_many_arguments)]
pub(crate) fn reserve_frozen_body(
    mut commands: Commands,
    mut active: ResMut<ActiveDomain>,
    settings: Res<PhaseFluidSettings>,
    pending: Res<PendingSpawns>,
    emitters: Query<&HeatEmitter>,
    mut pending_bodies: ResMut<PendingBodies>,
    mut entity: Local<Option<Entity>>,
    mut seen: Local<(u64, bool, bool)>,
    existing: Query<(), With<FrozenIce>>,
) {
    let Some((domain, _)) = active.domain.as_ref() else {
        return;
    };
    if active.frozen_slot.is_some() || !settings.heat_transfer || active.bodies.len() >= MAX_BODIES
    {
        return;
    }
    let tm = domain.materials.melting_point - 1e-3;
    // what this domain has spawned so far: liquid, and anything colder than T_m
    if seen.0 != active.generation {
        *seen = (active.generation, false, false);
    }
    seen.1 |= pending.0.iter().any(|c| c.gpu.extra[0] == 0);
    seen.2 |= pending.0.iter().any(|c| c.gpu.a[3] < tm);
    let cold = domain.materials.air_temperature < tm
        || seen.2
        || emitters.iter().any(|e| {
            e.enabled && matches!(e.output, crate::heat::HeatOutput::Temperature(t) if t < tm)
        });
    if !cold || !seen.1 {
        return;
    }
    let slot = active.bodies.len() as u32;
    let generation = active.generation;
    let state = IceBodyState {
        slot,
        generation,
        ..default()
    };
    let body = IceBody {
        shape: SpawnShape::Box {
            half_extents: Vec3::ZERO,
        },
        temperature: domain.materials.melting_point,
        motion: IceMotion::Fixed,
    };
    let e = match *entity {
        Some(e) if existing.get(e).is_ok() => {
            commands.entity(e).insert(state);
            e
        }
        _ => commands
            .spawn((Name::new("phasefluid/frozen ice"), FrozenIce, body, state))
            .id(),
    };
    *entity = Some(e);
    active.bodies.push((e, false));
    active.frozen_slot = Some(slot);
    active.thermal_needed = true;
    pending_bodies
        .0
        .push((slot, GpuBody::at_rest(Vec3::ZERO, false)));
}

/// Copy the latest body states into [`IceBodyState`] and, for dynamic bodies, the entity's
/// `Transform`: x = c + R (x₀ − c₀), rotation R · rotation₀.
pub(crate) fn write_back_bodies(
    stats: Res<FluidStats>,
    active: Res<ActiveDomain>,
    mut bodies: Query<(&IceBody, &mut IceBodyState, &mut Transform)>,
) {
    let Some(row) = stats.latest.as_ref() else {
        return;
    };
    for b in &row.bodies {
        let Some(&(entity, _)) = active.bodies.get(b.slot as usize) else {
            continue;
        };
        let Ok((body, mut state, mut transform)) = bodies.get_mut(entity) else {
            continue;
        };
        if state.generation != active.generation || b.particles == 0 && state.particles == 0 {
            continue;
        }
        state.mass = b.mass;
        state.particles = b.particles;
        state.center = b.center;
        state.rotation = b.rotation;
        state.linear_velocity = b.linear_velocity;
        state.angular_velocity = b.angular_velocity;
        if body.motion == IceMotion::Dynamic && b.particles > 0 {
            let t0 = state.spawn_transform;
            transform.translation = b.center + b.rotation * (t0.translation - state.spawn_center);
            transform.rotation = b.rotation * t0.rotation;
        }
    }
}
