// Liquid and ice surfaces: draws the triangles `surface_extract.wgsl` wrote, straight from
// the storage buffer (vertex pulling, indirect draw, no CPU copy).
//
// Liquid: a translucent tinted surface with Schlick Fresnel, a sky reflection, a key light
// and a specular highlight. Ice: a paler, more opaque solid with wrapped (translucent-looking)
// diffuse light. The phase view draws flat phase colours instead.

struct SurfaceView {
    clip_from_world: mat4x4<f32>,
    // camera position (xyz), view mode (w: 0 shaded, 1 phase colours)
    camera: vec4<f32>,
    // direction towards the key light (xyz), its intensity (w)
    light: vec4<f32>,
    // liquid colour (rgb) and opacity at normal incidence (a)
    liquid: vec4<f32>,
    // ice colour (rgb) and opacity (a)
    ice: vec4<f32>,
    // first vertex of the ice triangles, -, -, -
    split: vec4<u32>,
    // the domain's floor: min corner (xyz), checker size (w, m)
    floor_min: vec4<f32>,
    // max corner (xyz)
    floor_max: vec4<f32>,
}

@group(0) @binding(0) var<uniform> view: SurfaceView;
@group(0) @binding(1) var<storage, read> verts: array<vec4<f32>>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) material: u32,
}

@vertex
fn vertex(@builtin(vertex_index) v: u32, @builtin(instance_index) instance: u32) -> VsOut {
    var out: VsOut;
    if instance == 1u {
        // the floor quad (drawn as instance 1, six vertices)
        var corners = array<vec2<f32>, 6>(
            vec2(0.0, 0.0), vec2(0.0, 1.0), vec2(1.0, 1.0),
            vec2(0.0, 0.0), vec2(1.0, 1.0), vec2(1.0, 0.0),
        );
        let c = corners[v % 6u];
        let lo = view.floor_min.xyz;
        let hi = view.floor_max.xyz;
        let p = vec3<f32>(mix(lo.x, hi.x, c.x), lo.y, mix(lo.z, hi.z, c.y));
        out.world = p;
        out.normal = vec3<f32>(0.0, 1.0, 0.0);
        out.material = 2u;
        out.clip = view.clip_from_world * vec4<f32>(p, 1.0);
        return out;
    }
    let record = verts[v];
    let p = record.xyz;
    out.world = p;
    out.normal = from_octahedral(unpack2x16snorm(bitcast<u32>(record.w)));
    out.material = select(0u, 1u, v >= view.split.x);
    out.clip = view.clip_from_world * vec4<f32>(p, 1.0);
    return out;
}

fn from_octahedral(e: vec2<f32>) -> vec3<f32> {
    var n = vec3<f32>(e, 1.0 - abs(e.x) - abs(e.y));
    if n.z < 0.0 {
        let xy = (vec2<f32>(1.0) - abs(n.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), n.xy >= vec2<f32>(0.0));
        n = vec3<f32>(xy, n.z);
    }
    return normalize(n);
}

fn sky(d: vec3<f32>) -> vec3<f32> {
    let t = clamp(d.y * 0.5 + 0.5, 0.0, 1.0);
    return mix(vec3<f32>(0.30, 0.30, 0.32), vec3<f32>(0.70, 0.82, 0.95), t);
}

@fragment
fn fragment(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    if in.material == 2u {
        let q = floor(in.world.xz / view.floor_min.w);
        let checker = select(0.20, 0.26, (i32(q.x) + i32(q.y)) % 2 == 0);
        let lit = 0.6 + 0.4 * max(normalize(view.light.xyz).y, 0.0);
        return vec4<f32>(vec3<f32>(checker * lit), 1.0);
    }
    if view.camera.w > 0.5 {
        // phase view: flat colours with a little shading so the shape reads
        let shade = 0.75 + 0.25 * max(dot(n, normalize(view.light.xyz)), 0.0);
        if in.material == 1u {
            return vec4<f32>(vec3<f32>(0.95, 0.95, 0.95) * shade, 1.0);
        }
        return vec4<f32>(vec3<f32>(0.05, 0.25, 0.95) * shade, 1.0);
    }
    let v = normalize(view.camera.xyz - in.world);
    let l = normalize(view.light.xyz);
    let h = normalize(l + v);
    let ndv = clamp(dot(n, v), 0.0, 1.0);
    let fresnel = 0.02 + 0.98 * pow(1.0 - ndv, 5.0);
    let reflection = sky(reflect(-v, n));
    if in.material == 1u {
        // ice: wrapped diffuse reads as light scattered inside the solid
        let wrap = clamp((dot(n, l) + 0.5) / 1.5, 0.0, 1.0);
        let spec = pow(max(dot(n, h), 0.0), 48.0) * view.light.w;
        let body = view.ice.rgb * (0.35 + 0.65 * wrap * view.light.w);
        let rgb = mix(body, reflection, fresnel * 0.5) + vec3<f32>(spec * 0.6);
        return vec4<f32>(rgb, view.ice.a);
    }
    let diffuse = max(dot(n, l), 0.0) * view.light.w;
    let spec = pow(max(dot(n, h), 0.0), 120.0) * view.light.w;
    let body = view.liquid.rgb * (0.45 + 0.55 * diffuse);
    let rgb = mix(body, reflection, fresnel) + vec3<f32>(spec);
    let alpha = mix(view.liquid.a, 1.0, fresnel);
    return vec4<f32>(rgb, alpha);
}
