// Spawning on the GPU: each command fills a box lattice, a sphere lattice, or scatters
// random points in a box or sphere (continuous emitters). Slots beyond a command's clamp are
// counted as rejected, never written.
#import phasefluid::common::{
    params, thermal, counters, p_pos, p_vel, p_temp, p_phase, p_gas, PHASE_LIQUID, PHASE_SOLID,
    C_REJECTED, C_SPAWN_CURSOR, hash,
}

// Mirrors `GpuSpawn` in src/gpu/buffers.rs.
struct Spawn {
    // first lattice point (box, sphere) or box minimum (random); temperature (K)
    a: vec4<f32>,
    // box maximum (random box) or sphere centre in lattice units / world; radius^2 or radius
    b: vec4<f32>,
    // initial velocity; lattice spacing
    vel: vec4<f32>,
    // shape, base slot, max count, dispatch offset
    info: vec4<u32>,
    // lattice dims, seed
    lat: vec4<u32>,
    // phase (0 liquid, 1 solid, 2 gas), body slot + 1, first mask word (mask shape), lattice jitter
    // (a fraction of the spacing, f32 bits; 0: none)
    extra: vec4<u32>,
}


const SHAPE_BOX: u32 = 0u;
const SHAPE_SPHERE: u32 = 1u;
const SHAPE_RANDOM_BOX: u32 = 2u;
const SHAPE_RANDOM_SPHERE: u32 = 3u;
// a box lattice of which only the points whose bit is set are filled (a voxelised mesh)
const SHAPE_MASK: u32 = 4u;
// Records before the masks (MAX_SPAWNS_PER_FRAME in src/sim/gpu/buffers.rs).
const MASK_BASE: u32 = #{MAX_SPAWNS_PER_FRAME}u;
// Mask words per record: the u32 fields of a Spawn (info, lat, extra).
const MASK_WORDS: u32 = #{MASK_WORDS_PER_RECORD}u;

// Word w of this frame's masks: 12 per record after the commands, in the u32 fields only.
fn mask_word(w: u32) -> u32 {
    let r = spawns[MASK_BASE + w / MASK_WORDS];
    let q = w % MASK_WORDS;
    let c = q % 4u;
    if q < 4u {
        return r.info[c];
    }
    if q < 8u {
        return r.lat[c];
    }
    return r.extra[c];
}

@group(3) @binding(3) var<storage, read_write> spawns: array<Spawn>;

fn rand3(seed: u32, i: u32) -> vec3<f32> {
    let h0 = hash(seed ^ hash(i));
    let h1 = hash(h0);
    let h2 = hash(h1);
    return vec3<f32>(f32(h0 >> 8u), f32(h1 >> 8u), f32(h2 >> 8u)) / 16777216.0;
}

@compute @workgroup_size(8)
fn spawn_begin(@builtin(local_invocation_index) lid: u32) {
    atomicStore(&counters[C_SPAWN_CURSOR + lid], 0u);
}

@compute @workgroup_size(64)
fn spawn(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = id.x;
    let n = min(params.counts.w, arrayLength(&spawns));
    var k = 0u;
    var found = false;
    for (var j = 0u; j < n; j++) {
        let s = spawns[j];
        let size = s.lat.x * s.lat.y * s.lat.z;
        if t >= s.info.w && t < s.info.w + size {
            k = j;
            found = true;
        }
    }
    if !found {
        return;
    }
    let s = spawns[k];
    let local = t - s.info.w;
    let idx = vec3<u32>(local % s.lat.x, (local / s.lat.x) % s.lat.y, local / (s.lat.x * s.lat.y));
    var p = s.a.xyz + vec3<f32>(idx) * s.vel.w;
    var slot = local;
    if s.info.x == SHAPE_SPHERE {
        // the CPU chose b.w between the largest inside and smallest outside distance, so the
        // GPU's test agrees with its count
        let d = vec3<f32>(idx) - s.b.xyz;
        if dot(d, d) > s.b.w {
            return;
        }
        slot = atomicAdd(&counters[C_SPAWN_CURSOR + k], 1u);
    } else if s.info.x == SHAPE_MASK {
        // (mask word, set bits before it) pairs: the slot is the point's rank among the set
        // bits, so particle order does not depend on thread timing
        let w = s.extra.z + 2u * (local / 32u);
        let bits = mask_word(w);
        let b = local % 32u;
        if (bits & (1u << b)) == 0u {
            return;
        }
        slot = mask_word(w + 1u) + countOneBits(bits & ((1u << b) - 1u));
    } else if s.info.x == SHAPE_RANDOM_BOX {
        p = mix(s.a.xyz, s.b.xyz, rand3(s.lat.w, local));
    } else if s.info.x == SHAPE_RANDOM_SPHERE {
        let r = rand3(s.lat.w, local);
        let z = 2.0 * r.x - 1.0;
        let phi = 6.2831853 * r.y;
        let rad = s.b.w * pow(r.z, 1.0 / 3.0);
        let q = sqrt(max(0.0, 1.0 - z * z));
        p = s.b.xyz + rad * vec3<f32>(q * cos(phi), q * sin(phi), z);
    }
    if s.extra.w != 0u && s.info.x != SHAPE_RANDOM_BOX && s.info.x != SHAPE_RANDOM_SPHERE {
        // a jittered lattice point: up to the fraction along each axis, by its lattice index
        p += (2.0 * rand3(s.lat.w, local) - 1.0) * bitcast<f32>(s.extra.w) * s.vel.w;
    }
    if slot >= s.info.z {
        atomicAdd(&counters[C_REJECTED], 1u);
        return;
    }
    let i = s.info.y + slot;
    // body slot + 1 (0: no body)
    p_pos[i] = vec4<f32>(p, f32(s.extra.y));
    let solid = s.extra.x == PHASE_SOLID;
    // a liquid holds its full latent heat, a solid none (paper eq. 8)
    p_vel[i] = vec4<f32>(select(s.vel.xyz, vec3<f32>(0.0), solid), select(thermal.phase.y, 0.0, solid));
    p_temp[i] = s.a.w;
    // extra.x is the phase itself: liquid, solid or gas (src/sim/spawn.rs)
    p_phase[i] = s.extra.x;
    // no books yet: the release stage sees a fresh particle (gas/release.wgsl)
    p_gas[i] = vec4<f32>(0.0);
}
