// Debug particle view: one camera-facing impostor sphere per particle, read straight from
// the simulation's storage buffers (no copy, no CPU), coloured by speed or temperature.

struct ParticleView {
    clip_from_world: mat4x4<f32>,
    // camera right (xyz), particle radius (w)
    right: vec4<f32>,
    // camera up (xyz), speed giving full colour (w)
    up: vec4<f32>,
    // camera forward (xyz), particle count (w, as float)
    forward: vec4<f32>,
    // mode (0 speed, 1 temperature, 2 phase), cold (K), hot (K), 1: sub-grid bubbles only
    color: vec4<f32>,
}

@group(0) @binding(0) var<uniform> pview: ParticleView;
@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> phase: array<u32>;
@group(0) @binding(4) var<storage, read> temp: array<f32>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) color: vec3<f32>,
}

@vertex
fn vertex(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> VsOut {
    var corners = array<vec2<f32>, 6>(
        vec2(-1.0, -1.0), vec2(1.0, -1.0), vec2(1.0, 1.0),
        vec2(-1.0, -1.0), vec2(1.0, 1.0), vec2(-1.0, 1.0),
    );
    let c = corners[v];
    var out: VsOut;
    out.uv = c;
    if phase[i] >= 14u || (pview.color.w > 0.5 && phase[i] != 3u) {
        // outflow and burst particles are not drawn; the bubble overlay draws bubbles only
        out.clip = vec4<f32>(0.0, 0.0, -1.0, 1.0);
        return out;
    }
    // a sub-grid bubble (phase 3) is a small sphere
    let r = pview.right.w * select(1.0, 0.4, phase[i] == 3u);
    let p = pos[i].xyz + (c.x * pview.right.xyz + c.y * pview.up.xyz) * r;
    out.clip = pview.clip_from_world * vec4<f32>(p, 1.0);
    if phase[i] == 1u {
        // ice
        out.color = vec3<f32>(0.82, 0.92, 1.0);
        return out;
    }
    if phase[i] == 3u {
        out.color = vec3<f32>(0.95, 0.97, 1.0);
        return out;
    }
    if pview.color.x > 1.5 {
        // phase colours: liquid blue, gas light grey (ice is drawn above)
        out.color = select(vec3<f32>(0.05, 0.25, 0.95), vec3<f32>(0.75, 0.75, 0.78), phase[i] == 2u);
        return out;
    }
    if pview.color.x > 0.5 {
        // blue (cold) through white to red (hot)
        let u = clamp((temp[i] - pview.color.y) / (pview.color.z - pview.color.y), 0.0, 1.0);
        out.color = mix(vec3<f32>(0.1, 0.3, 0.9), vec3<f32>(0.9, 0.9, 0.9), min(2.0 * u, 1.0));
        out.color = mix(out.color, vec3<f32>(0.9, 0.15, 0.1), max(2.0 * u - 1.0, 0.0));
        return out;
    }
    let s = clamp(length(vel[i].xyz) / pview.up.w, 0.0, 1.0);
    // deep blue at rest through cyan to white at speed
    out.color = mix(vec3<f32>(0.05, 0.25, 0.8), vec3<f32>(0.2, 0.8, 1.0), min(2.0 * s, 1.0));
    out.color = mix(out.color, vec3<f32>(1.0), max(2.0 * s - 1.0, 0.0));
    return out;
}

@fragment
fn fragment(in: VsOut) -> @location(0) vec4<f32> {
    let d2 = dot(in.uv, in.uv);
    if d2 > 1.0 {
        discard;
    }
    let n = vec3<f32>(in.uv, sqrt(1.0 - d2));
    let light = normalize(vec3<f32>(0.4, 0.7, 0.6));
    let shade = 0.35 + 0.65 * max(dot(n, light), 0.0);
    return vec4<f32>(in.color * shade, 1.0);
}
