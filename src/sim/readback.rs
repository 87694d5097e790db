//! Asynchronous readback: the statistics row of every step and the particle dumps, each
//! decoded by an observer on `ReadbackComplete` (the main world never waits for the GPU).

use bevy::{
    asset::RenderAssetUsages,
    prelude::*,
    render::{
        gpu_readback::{Readback, ReadbackComplete},
        render_resource::BufferUsages,
        storage::ShaderBuffer,
    },
};

use super::{
    gpu::FluidShared,
    registry::Registry,
    stats::{FluidDumps, FluidStats, FluidStatsLog, FluidStatsRow, ParticleDump, RecentSolves},
};

/// The read-back buffers.
#[derive(Resource, Default)]
pub(crate) struct ReadbackBuffers {
    pub stats: Handle<ShaderBuffer>,
    pub dump: Option<(Handle<ShaderBuffer>, Entity, u64)>,
    pub frame_id: u64,
}

pub(crate) fn readback_buffer(size: u64) -> ShaderBuffer {
    let mut b = ShaderBuffer::with_size(size as usize, RenderAssetUsages::RENDER_WORLD);
    b.buffer_description.usage |=
        BufferUsages::COPY_SRC | BufferUsages::COPY_DST | BufferUsages::STORAGE;
    b
}

/// `Startup`: the statistics buffer and its readback, whose observer decodes each row.
pub(crate) fn setup_readback(
    mut commands: Commands,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
    mut rb: ResMut<ReadbackBuffers>,
    registry: Option<Res<Registry>>,
) {
    let Some(registry) = registry else {
        return;
    };
    let stats = buffers.add(readback_buffer(registry.stats_buffer_size()));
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
             mut recent: ResMut<RecentSolves>,
             shared: Res<FluidShared>,
             registry: Res<Registry>| {
                let (period, adapter) = shared
                    .0
                    .lock()
                    .map(|s| (s.timestamp_period_ns, s.adapter.clone()))
                    .unwrap_or_default();
                let Some(row) = FluidStatsRow::decode(&e.data, period, &registry) else {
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
                recent.push(row.step, row.pressure_iterations);
                stats.latest = Some(row);
            },
        );
}

pub(crate) fn spawn_dump_readback(
    commands: &mut Commands,
    h: Handle<ShaderBuffer>,
    every: u32,
) -> Entity {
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
