//! Main-world systems: validate the domain, plan spawns, hand the frame to the render world,
//! and receive statistics and dumps through asynchronous readback.

use bevy::{
    asset::RenderAssetUsages,
    prelude::*,
    render::{
        gpu_readback::{Readback, ReadbackComplete},
        render_resource::BufferUsages,
        storage::ShaderBuffer,
    },
};

use crate::{
    domain::{
        EmitterRegion, FluidDomain, FluidSpawner, HeatEmitter, HeatOutput, IceBody, IceBodyState,
        IceMotion, SpawnMode, SpawnPhase, SpawnShape, plan_lattice_spaced, shape_inside,
    },
    gpu::{
        FluidFrame, FluidShared,
        buffers::{
            GpuBody, GpuEmitter, GpuParams, GpuSpawn, GpuThermal, MAX_BODIES, MAX_EMITTERS,
            SpawnCmd,
        },
    },
    settings::PhaseFluidSettings,
    stats::{
        FluidDiagnostics, FluidDumps, FluidStats, FluidStatsLog, FluidStatsRow, ParticleDump,
        STATS_BUFFER_SIZE,
    },
};

/// The domain being simulated, as validated.
#[derive(Resource, Default, Debug)]
pub struct ActiveDomain {
    /// Entity holding the [`FluidDomain`].
    pub entity: Option<Entity>,
    /// The validated domain and its minimum corner.
    pub domain: Option<(FluidDomain, Vec3)>,
    /// Bumped whenever the domain is rebuilt (particles are cleared).
    pub generation: u64,
    /// Some matter was spawned at a temperature other than the air's, or as ice, so the
    /// heat stage has work.
    pub thermal_needed: bool,
    /// Ice bodies by GPU slot: the entity and whether it is dynamic.
    pub bodies: Vec<(Entity, bool)>,
    /// Slot of the [`FrozenIce`](crate::domain::FrozenIce) body, once reserved.
    pub frozen_slot: Option<u32>,
    /// Spawners planned so far in this generation (the next one's serial).
    pub spawners_seen: u32,
}

/// Initial states of bodies created this frame, by slot.
#[derive(Resource, Default)]
pub(crate) struct PendingBodies(pub Vec<(u32, GpuBody)>);

/// Particle bookkeeping on the CPU, exact: the CPU decides every spawn's size.
#[derive(Resource, Default, Debug, Clone, Copy, Reflect)]
#[reflect(Resource)]
pub struct ParticleLedger {
    /// Particles spawned into the domain.
    pub count: u32,
    /// Capacity of the domain.
    pub capacity: u32,
    /// Particles refused because the domain was full.
    pub rejected: u64,
}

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

/// The read-back buffers.
#[derive(Resource, Default)]
pub(crate) struct ReadbackBuffers {
    pub stats: Handle<ShaderBuffer>,
    pub dump: Option<(Handle<ShaderBuffer>, Entity, u64)>,
    pub frame_id: u64,
}

fn readback_buffer(size: u64) -> ShaderBuffer {
    let mut b = ShaderBuffer::with_size(size as usize, RenderAssetUsages::RENDER_WORLD);
    b.buffer_description.usage |=
        BufferUsages::COPY_SRC | BufferUsages::COPY_DST | BufferUsages::STORAGE;
    b
}

pub(crate) fn setup_readback(
    mut commands: Commands,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
    mut rb: ResMut<ReadbackBuffers>,
) {
    let stats = buffers.add(readback_buffer(STATS_BUFFER_SIZE));
    rb.stats = stats.clone();
    commands
        .spawn((
            Name::new("phasefluid/stats_readback"),
            Readback::buffer(stats),
        ))
        .observe(
            |e: On<ReadbackComplete>,
             mut stats: ResMut<FluidStats>,
             log: Res<FluidStatsLog>,
             shared: Res<FluidShared>| {
                let (period, adapter) = shared
                    .0
                    .lock()
                    .map(|s| (s.timestamp_period_ns, s.adapter.clone()))
                    .unwrap_or_default();
                let Some(row) = FluidStatsRow::decode(&e.data, period) else {
                    return;
                };
                stats.adapter = adapter;
                stats.gpu_timestamps = period.is_some();
                if row.step == 0 || stats.latest.as_ref().is_some_and(|l| l.step >= row.step) {
                    return;
                }
                if let Ok(mut v) = log.0.lock() {
                    if v.len() >= FluidStatsLog::CAPACITY {
                        // nobody drains the log (a game): keep the newer half
                        v.drain(..FluidStatsLog::CAPACITY / 2);
                    }
                    v.push(row.clone());
                }
                stats.latest = Some(row);
            },
        );
}

/// Validate the first [`FluidDomain`] and the settings; rebuild when the domain changes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn configure_domain(
    mut commands: Commands,
    domains: Query<(Entity, Ref<FluidDomain>, Ref<Transform>)>,
    settings: Res<PhaseFluidSettings>,
    mut active: ResMut<ActiveDomain>,
    mut ledger: ResMut<ParticleLedger>,
    mut diag: ResMut<FluidDiagnostics>,
    mut stats: ResMut<FluidStats>,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
    mut rb: ResMut<ReadbackBuffers>,
    shared: Res<FluidShared>,
) {
    let mut iter = domains.iter();
    let Some((entity, domain, transform)) = iter.next() else {
        if active.entity.take().is_some() {
            active.domain = None;
            active.generation += 1;
        }
        return;
    };
    if iter.next().is_some() && active.entity != Some(entity) {
        diag.warn("more than one FluidDomain: only the first is simulated".into());
    }
    if active.entity == Some(entity) && !domain.is_changed() && !transform.is_changed() {
        return;
    }
    active.entity = Some(entity);
    active.generation += 1;
    active.thermal_needed = false;
    active.bodies.clear();
    active.frozen_slot = None;
    active.spawners_seen = 0;
    *ledger = ParticleLedger::default();
    stats.latest = None;
    let max_binding = shared.0.lock().map(|s| s.max_binding).unwrap_or(u64::MAX);
    let check = domain.validate().and_then(|_| {
        let need = 16 * domain.capacity as u64;
        if need > max_binding {
            Err(format!(
                "capacity = {}: needs {need} bytes per particle buffer but this device binds at most {max_binding}; lower the capacity",
                domain.capacity
            ))
        } else {
            Ok(())
        }
    });
    match check {
        Ok(()) => {
            ledger.capacity = domain.capacity;
            active.domain = Some(((*domain).clone(), transform.translation));
            if let Some((_, e, _)) = rb.dump.take() {
                commands.entity(e).despawn();
            }
            if settings.dump_every > 0 {
                let h = buffers.add(readback_buffer(16 + 32 * domain.capacity as u64));
                let e = spawn_dump_readback(&mut commands, h.clone(), settings.dump_every);
                rb.dump = Some((h, e, active.generation));
            }
        }
        Err(msg) => {
            diag.error(format!("FluidDomain: {msg}"));
            active.domain = None;
        }
    }
}

fn spawn_dump_readback(commands: &mut Commands, h: Handle<ShaderBuffer>, every: u32) -> Entity {
    let mut last = 0u32;
    commands
        .spawn((Name::new("phasefluid/dump_readback"), Readback::buffer(h)))
        .observe(move |e: On<ReadbackComplete>, dumps: Res<FluidDumps>| {
            let f: &[f32] = match bytemuck::try_cast_slice(&e.data) {
                Ok(f) => f,
                Err(_) => return,
            };
            if f.len() < 4 {
                return;
            }
            let step = f[0] as u32;
            let n = (f[1] as usize).min((f.len() - 4) / 8);
            if step == 0 || step <= last || step % every != 0 {
                return;
            }
            last = step;
            let particles = f[4..4 + 8 * n]
                .chunks_exact(8)
                .map(|c| <[f32; 8]>::try_from(c).unwrap_or([0.0; 8]))
                .collect();
            if let Ok(mut v) = dumps.0.lock() {
                v.push(ParticleDump { step, particles });
            }
        })
        .id()
}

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
        .any(|c| c.gpu.extra[0] != 0 || (c.gpu.a[3] - air).abs() > 1e-3)
    {
        active.thermal_needed = true;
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
    bodies: Query<IceBodyItem, Without<crate::domain::FrozenIce>>,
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

/// Reserve the [`FrozenIce`](crate::domain::FrozenIce) body slot once liquid can freeze in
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
    existing: Query<(), With<crate::domain::FrozenIce>>,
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
            e.enabled && matches!(e.output, crate::domain::HeatOutput::Temperature(t) if t < tm)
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
            .spawn((
                Name::new("phasefluid/frozen ice"),
                crate::domain::FrozenIce,
                body,
                state,
            ))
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

#[allow(clippy::too_many_arguments)]
fn plan_one(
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
                    lat: [plan.dims.x, plan.dims.y, plan.dims.z, 0],
                    extra: [0; 4],
                },
                plan.count,
            )
        }
        SpawnMode::Rate { volume_per_second } => {
            if settings.paused {
                return;
            }
            let s = domain.cell_size() / crate::domain::PARTICLES_PER_CELL_AXIS as f32;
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
                // refused by validate(): a mesh fills once
                SpawnShape::Mesh(_) => return,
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
        crate::domain::SpawnPhase::Liquid => 0,
        crate::domain::SpawnPhase::Solid => 1,
    };
    ledger.count += count;
    state.emitted += count as u64;
    pending.0.push(SpawnCmd { gpu: cmd, mask });
}

/// GPU form of the enabled, valid emitters (invalid ones are reported once and skipped).
fn gather_emitters(
    emitters: &Query<(Entity, &HeatEmitter, &Transform)>,
    domain: &FluidDomain,
    origin: Vec3,
    diag: &mut FluidDiagnostics,
    reported: &mut Vec<Entity>,
) -> Vec<GpuEmitter> {
    let h = domain.cell_size();
    let mut out = Vec::new();
    for (e, em, t) in emitters.iter() {
        if let Err(m) = em.validate() {
            if !reported.contains(&e) {
                reported.push(e);
                diag.error(format!("HeatEmitter: {m}; the emitter is ignored"));
            }
            continue;
        }
        if !em.enabled {
            continue;
        }
        if out.len() >= MAX_EMITTERS {
            if !reported.contains(&e) {
                reported.push(e);
                diag.warn(format!(
                    "more than {MAX_EMITTERS} heat emitters: the rest are ignored"
                ));
            }
            continue;
        }
        let c = t.translation;
        let (shape, a, b, side) = match em.region {
            EmitterRegion::Box { half_extents } => (0, c - half_extents, c + half_extents, 0),
            EmitterRegion::Sphere { radius } => (1, c, Vec3::new(radius, 0.0, 0.0), 0),
            EmitterRegion::Wall(side) => (2, Vec3::ZERO, Vec3::ZERO, side as u32),
        };
        let (mode, value) = match em.output {
            HeatOutput::Temperature(t) => (0, t),
            HeatOutput::Power(p) => {
                // spread the power over the region's cells: W -> W/m³ (only the cells of the
                // region's bounding box are visited)
                let r = domain.resolution.as_ivec3();
                let (blo, bhi) = match em.region {
                    EmitterRegion::Sphere { radius } => {
                        (c - Vec3::splat(radius), c + Vec3::splat(radius))
                    }
                    _ => (a, b),
                };
                let i0 = ((blo - origin) / h)
                    .floor()
                    .as_ivec3()
                    .clamp(IVec3::ZERO, r);
                let i1 = ((bhi - origin) / h).ceil().as_ivec3().clamp(IVec3::ZERO, r);
                let mut n = 0u32;
                for z in i0.z..i1.z {
                    for y in i0.y..i1.y {
                        for x in i0.x..i1.x {
                            if region_contains(
                                &em.region,
                                c,
                                origin + (IVec3::new(x, y, z).as_vec3() + 0.5) * h,
                            ) {
                                n += 1;
                            }
                        }
                    }
                }
                (
                    1,
                    if n == 0 {
                        0.0
                    } else {
                        p / (n as f32 * h * h * h)
                    },
                )
            }
        };
        out.push(GpuEmitter {
            a: [a.x, a.y, a.z, value],
            b: [b.x, b.y, b.z, 0.0],
            info: [shape, mode, side, 1],
        });
    }
    out
}

/// Does a box or sphere region centred at `c` contain `x`? (Walls contain no cell centre.)
fn region_contains(region: &EmitterRegion, c: Vec3, x: Vec3) -> bool {
    match *region {
        EmitterRegion::Box { half_extents } => (x - c).abs().cmple(half_extents).all(),
        EmitterRegion::Sphere { radius } => x.distance(c) <= radius,
        EmitterRegion::Wall(_) => false,
    }
}

/// Thermal constants for the GPU.
pub fn gpu_thermal(d: &FluidDomain, s: &PhaseFluidSettings) -> GpuThermal {
    let m = &d.materials;
    GpuThermal {
        liquid: [
            m.liquid_conductivity,
            m.liquid_density * m.liquid_specific_heat,
            m.liquid_specific_heat,
            m.liquid_density,
        ],
        solid: [
            m.solid_conductivity,
            m.solid_density * m.solid_specific_heat,
            m.solid_specific_heat,
            m.solid_density,
        ],
        phase: [
            m.melting_point,
            m.latent_heat_fusion,
            m.air_conductivity,
            s.frame_dt * s.thermal_time_scale,
        ],
        misc: [
            m.air_temperature,
            0.0,
            s.heat_kernel_radius,
            s.heat_flip_alpha,
        ],
    }
}

/// Hand this frame to the render world.
#[allow(clippy::too_many_arguments)]
pub(crate) fn publish_frame(
    emitters: Query<(Entity, &HeatEmitter, &Transform)>,
    mut reported: Local<Vec<Entity>>,
    mut frame: ResMut<FluidFrame>,
    active: Res<ActiveDomain>,
    settings: Res<PhaseFluidSettings>,
    ledger: Res<ParticleLedger>,
    mut pending: ResMut<PendingSpawns>,
    mut pending_bodies: ResMut<PendingBodies>,
    mut diag: ResMut<FluidDiagnostics>,
    mut rb: ResMut<ReadbackBuffers>,
    mut last_settings_error: Local<Option<String>>,
    mut spawned: Local<(u64, f32, f32)>,
    stats: Res<FluidStats>,
) {
    rb.frame_id += 1;
    frame.frame_id = rb.frame_id;
    frame.generation = active.generation;
    frame.stats = rb.stats.clone();
    frame.dump = rb.dump.as_ref().map(|(h, _, _)| h.clone());
    frame.spawns = std::mem::take(&mut pending.0);
    frame.body_writes = std::mem::take(&mut pending_bodies.0);
    // static bodies too: the solve keeps every body's mass, centre and particle count (the
    // game's IceBodyState) as it melts or grows; only dynamic ones are moved
    frame.rigid = !settings.cull_idle_stages || !active.bodies.is_empty();
    // dynamic bodies take part in the pressure solve (the coupling's kernels exit at once on
    // the GPU when no body is dynamic, so forcing them on changes no result)
    frame.coupled = !settings.cull_idle_stages || active.bodies.iter().any(|(_, d)| *d);
    let settings_ok = match settings.validate() {
        Ok(()) => {
            *last_settings_error = None;
            true
        }
        Err(msg) => {
            if last_settings_error.as_deref() != Some(msg.as_str()) {
                diag.error(format!(
                    "PhaseFluidSettings: {msg}; the simulation is paused until it is fixed"
                ));
                *last_settings_error = Some(msg);
            }
            false
        }
    };
    frame.params = active.domain.as_ref().map(|(d, origin)| {
        let mut p = gpu_params(d, *origin, &settings);
        p.walls[3] |= (active.bodies.len() as u32) << 8;
        // liquid freezing away from every body joins this one (slot + 1; 0: none)
        p.rigid[1] = active.frozen_slot.map_or(0.0, |s| (s + 1) as f32);
        p
    });
    frame.emitters = match active.domain.as_ref() {
        Some((d, origin)) => gather_emitters(&emitters, d, *origin, &mut diag, &mut reported),
        None => Vec::new(),
    };
    frame.heat_substeps = 1;
    if let Some((d, _)) = active.domain.as_ref() {
        frame.thermal = gpu_thermal(d, &settings);
        let mut temps: Vec<f32> = Vec::new();
        if let Some(r) = stats.latest.as_ref() {
            temps.extend([r.temperature_range.0, r.temperature_range.1]);
        }
        // every temperature spawned into this domain (stats lag a few frames behind)
        if spawned.0 != active.generation {
            *spawned = (active.generation, f32::INFINITY, f32::NEG_INFINITY);
        }
        for c in &frame.spawns {
            spawned.1 = spawned.1.min(c.gpu.a[3]);
            spawned.2 = spawned.2.max(c.gpu.a[3]);
        }
        temps.extend([spawned.1, spawned.2]);
        temps.extend(
            frame
                .emitters
                .iter()
                .filter(|e| e.info[1] == 0 && e.info[3] != 0)
                .map(|e| e.a[3]),
        );
        let walls = frame
            .emitters
            .iter()
            .any(|e| e.info[0] == 2 && e.info[3] != 0);
        // the air counts where some cell is empty (or before the first statistics)
        let r = d.resolution;
        let air = stats
            .latest
            .as_ref()
            .is_none_or(|s| s.occupied_cells < r.x * r.y * r.z);
        frame.heat_substeps = heat_substeps(
            &d.materials,
            d.cell_size(),
            frame.thermal.phase[3],
            &temps,
            air,
            walls,
            settings.max_heat_substeps,
        );
        frame.thermal.phase[3] /= frame.heat_substeps as f32;
    }
    frame.heat = settings.heat_transfer
        && (!settings.cull_idle_stages || active.thermal_needed || !frame.emitters.is_empty());
    frame.heat_iterations = settings.heat_iterations;
    frame.run = settings_ok && !settings.paused && ledger.count > 0;
    frame.density_correction = settings.density_correction;
    frame.iterations = (settings.pressure_iterations, settings.density_iterations);
    frame.dump_every = settings.dump_every;
    frame.check_finite = settings.check_finite;
}

/// Heat substeps for one frame: a front cell holds T_m through a solve and takes up only its
/// own latent heat, so the flux into it over a substep must not melt (or freeze) more than
/// half a cell, ρ L h / 2. The largest flux comes from the temperature furthest from T_m
/// across one cell (k ΔT / h; half a cell, 2 k ΔT / h, from a held wall), through the melt
/// on the hot side (k_l) and through the ice on the cold side (k_s). Hence
/// N = ⌈dt / dt_front⌉ with dt_front = ρ L h² / (2 f k ΔT), f = 2 with a held wall, else 1,
/// capped at `max`. `temps` are every temperature of matter present or held; the air (if
/// `air`) reaches matter through the harmonic mean of its conductivity, at most 2 k_air.
pub fn heat_substeps(
    m: &crate::domain::Materials,
    h: f32,
    dt: f32,
    temps: &[f32],
    air: bool,
    walls: bool,
    max: u32,
) -> u32 {
    let (mut hot, mut cold) = (0.0f32, 0.0f32);
    for &t in temps.iter().filter(|t| t.is_finite()) {
        hot = hot.max(t - m.melting_point);
        cold = cold.max(m.melting_point - t);
    }
    let mut flux_h = (m.liquid_conductivity * hot).max(m.solid_conductivity * cold);
    if air {
        flux_h = flux_h.max(2.0 * m.air_conductivity * (m.air_temperature - m.melting_point).abs());
    }
    let f = if walls { 2.0 } else { 1.0 };
    let latent = m.liquid_density.min(m.solid_density) * m.latent_heat_fusion * h * h;
    if flux_h <= 0.0 || latent <= 0.0 || !dt.is_finite() {
        return 1;
    }
    let dt_front = latent / (2.0 * f * flux_h);
    ((dt / dt_front).ceil() as u32).clamp(1, max.max(1))
}

/// GPU parameters of a domain under the given settings.
pub fn gpu_params(d: &FluidDomain, origin: Vec3, s: &PhaseFluidSettings) -> GpuParams {
    let r = d.resolution;
    let cells = r.x * r.y * r.z;
    let faces = (r.x + 1) * r.y * r.z + r.x * (r.y + 1) * r.z + r.x * r.y * (r.z + 1);
    let ppc = crate::domain::PARTICLES_PER_CELL_AXIS.pow(3) as f32;
    GpuParams {
        dims: [r.x, r.y, r.z, cells],
        origin_h: [origin.x, origin.y, origin.z, d.cell_size()],
        gravity_dt: [s.gravity.x, s.gravity.y, s.gravity.z, s.frame_dt],
        counts: [0, d.capacity, faces, 0],
        solver: [
            s.flip_alpha,
            s.cfl,
            s.pressure_tolerance,
            s.density_relaxation,
        ],
        walls: [
            d.walls.open_mask(),
            s.max_substeps,
            s.extrapolation_layers,
            u32::from(s.keep_real_time) | (u32::from(s.cull_idle_stages) << 1),
        ],
        material: [
            d.materials.liquid_density,
            d.particle_mass(),
            ppc,
            d.materials.air_temperature,
        ],
        rigid: [
            d.materials.solid_density / d.materials.liquid_density,
            0.0,
            0.0,
            0.0,
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::heat_substeps;
    use crate::domain::Materials;

    /// The Stefan melt case (REFERENCE.md §2 materials, h = 0.25 mm, a 10 °C wall, 5 s
    /// frames): ρ L h² / (2·2·k_l·10 K) = 0.93 s per substep, so 6 substeps.
    #[test]
    fn heat_substeps_keep_a_front_to_half_a_cell() {
        let m = Materials {
            liquid_density: 999.8,
            solid_density: 999.8,
            liquid_conductivity: 0.561,
            solid_conductivity: 2.443,
            latent_heat_fusion: 334000.0,
            ..Materials::default()
        };
        let wall = [283.15, 273.15];
        assert_eq!(heat_substeps(&m, 0.25e-3, 5.0, &wall, false, true, 64), 6);
        // the same flux without a held wall (cell to cell) needs half as many
        assert_eq!(heat_substeps(&m, 0.25e-3, 5.0, &wall, false, false, 64), 3);
        // the cap holds, and uniform T_m (no flux) needs one
        assert_eq!(heat_substeps(&m, 0.25e-3, 5.0, &wall, false, true, 4), 4);
        assert_eq!(
            heat_substeps(&m, 0.25e-3, 5.0, &[273.15], false, true, 64),
            1
        );
        // a cold side conducts through ice (k_s): −10 °C gives 4.35× the flux of +10 °C
        let cold = heat_substeps(&m, 0.25e-3, 5.0, &[263.15], false, true, 64);
        assert_eq!(cold, (5.0f32 / (20.87 / (4.0 * 24.43))).ceil() as u32);
        // a game scene (h = 1 cm, 2e4 × 1/60 s, 60 °C water on −5 °C ice, air at 20 °C)
        // needs no substep; NaN temperatures are ignored
        let game = [333.15, 268.15, f32::NAN];
        assert_eq!(heat_substeps(&m, 0.01, 333.3, &game, true, false, 8), 1);
    }
}
