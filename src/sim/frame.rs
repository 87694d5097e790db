//! The frame's core: validating the domain (and rebuilding on change), and what the core
//! hands the render world each frame ([`FluidFrame`]): parameters, spawns, read-back
//! buffers, the material constants.

use bevy::{prelude::*, render::storage::ShaderBuffer};

use super::{
    ActiveDomain, ParticleLedger, PendingSpawns,
    domain::FluidDomain,
    gpu::{
        FluidFrame, FluidShared,
        buffers::{GpuParams, GpuThermal},
    },
    readback::{ReadbackBuffers, readback_buffer, spawn_dump_readback},
    stats::{FluidDiagnostics, FluidStats},
};
use crate::{heat::buoyancy::ThermalBuoyancy, settings::PhaseFluidSettings};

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
    mut recent: ResMut<super::stats::RecentSolves>,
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
    active.gas_present = false;
    active.bodies.clear();
    active.frozen_slot = None;
    active.spawners_seen = 0;
    *ledger = ParticleLedger::default();
    stats.latest = None;
    recent.0.clear();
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

/// Thermal constants for the GPU.
pub fn gpu_thermal(d: &FluidDomain, s: &PhaseFluidSettings) -> GpuThermal {
    let m = &d.materials;
    let h = d.cell_size();
    let buoyancy = ThermalBuoyancy::gpu(m.thermal_buoyancy.as_ref());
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
        subcell: [
            s.heat_subcell_rate * m.liquid_conductivity
                / (m.liquid_density * m.liquid_specific_heat * h * h),
            if s.heat_sharpen { 1.0 } else { 0.0 },
            buoyancy[0],
            buoyancy[1],
        ],
    }
}

/// Hand the core's part of this frame to the render world (the features add theirs, after
/// this, in [`FluidSystems::Publish`](crate::FluidSystems::Publish)).
#[allow(clippy::too_many_arguments)]
pub(crate) fn publish_frame(
    mut frame: ResMut<FluidFrame>,
    active: Res<ActiveDomain>,
    settings: Res<PhaseFluidSettings>,
    ledger: Res<ParticleLedger>,
    mut pending: ResMut<PendingSpawns>,
    mut diag: ResMut<FluidDiagnostics>,
    mut rb: ResMut<ReadbackBuffers>,
    mut last_settings_error: Local<Option<String>>,
) {
    rb.frame_id += 1;
    frame.frame_id = rb.frame_id;
    frame.generation = active.generation;
    frame.stats = rb.stats.clone();
    frame.dump = rb.dump.as_ref().map(|(h, _, _)| h.clone());
    frame.spawns = std::mem::take(&mut pending.0);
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
    frame.params = active
        .domain
        .as_ref()
        .map(|(d, origin)| gpu_params(d, *origin, &settings));
    if let Some((d, _)) = active.domain.as_ref() {
        frame.thermal = gpu_thermal(d, &settings);
    }
    if active.gas_present
        && let Some(p) = frame.params.as_mut()
    {
        p.walls[3] |= FLAG_GAS;
    }
    frame.run = settings_ok && !settings.paused && ledger.count > 0;
    frame.dump_every = settings.dump_every;
    frame.check_finite = settings.check_finite;
}

/// `params.walls.w` bit: the domain holds gas (`FLAG_GAS` in common.wgsl).
pub const FLAG_GAS: u32 = 16;

/// `params.walls.w` bit, read on the CPU only: the domain has sub-grid bubbles, so its
/// buffers hold their IISPH scratch (`sub_head`, `sub_a`, `sub_b`, `sub_c`).
pub const FLAG_SUBGRID: u32 = 32;

/// The preconditioner's `params.walls.w` bits (the particle count settles `Auto` later,
/// in the render world's prepare: [`crate::solver::multigrid::settle_auto`]).
fn multigrid_flags(p: crate::settings::Preconditioner, dims: [u32; 3]) -> u32 {
    use crate::{settings::Preconditioner, solver::multigrid};
    if !multigrid::usable(dims) {
        return 0;
    }
    match p {
        Preconditioner::Multigrid => multigrid::FLAG_MULTIGRID,
        Preconditioner::Auto => multigrid::FLAG_MULTIGRID | multigrid::FLAG_MULTIGRID_AUTO,
        Preconditioner::Jacobi => 0,
    }
}

/// GPU parameters of a domain under the given settings.
pub fn gpu_params(d: &FluidDomain, origin: Vec3, s: &PhaseFluidSettings) -> GpuParams {
    let r = d.resolution;
    let cells = r.x * r.y * r.z;
    let faces = (r.x + 1) * r.y * r.z + r.x * (r.y + 1) * r.z + r.x * r.y * (r.z + 1);
    let ppc = super::domain::PARTICLES_PER_CELL_AXIS.pow(3) as f32;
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
            u32::from(s.keep_real_time)
                | (u32::from(s.cull_idle_stages) << 1)
                | multigrid_flags(s.preconditioner, [r.x, r.y, r.z])
                | if d.materials.subgrid_bubbles.is_some() {
                    FLAG_SUBGRID
                } else {
                    0
                },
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
            d.materials.gas_density / d.materials.liquid_density,
            0.0,
        ],
        tolerances: [
            s.pressure_tolerance,
            s.density_tolerance,
            s.heat_tolerance,
            s.volume_source,
        ],
    }
}
