// Liquid and ice surfaces, extracted on the GPU for the surface renderer.
//
// 1. `splat`: every liquid or ice particle adds its volume, spread by a smooth kernel, to the
//    nodes of a render grid (finer than the simulation grid). A node's value is the local
//    volume fraction of that phase, ~1 inside, 0 outside; the surface is the 0.5 level.
// 2. `extract`: marching tetrahedra (each cube cut into six tetrahedra around its main
//    diagonal, the same way in every cube, so neighbouring cubes share their faces' cuts)
//    writes the triangles of each phase's 0.5 level with smooth normals from the field's
//    gradient. Tetrahedra need no case table: a tetrahedron holds one triangle or one quad.
// 3. `finish`: writes the two indirect draw commands.
//
// The outermost ring of nodes is never splatted, so both surfaces are closed at the domain's
// walls. Gas (phase 2) is left for the bubble renderer.

struct SurfaceParams {
    // node 0's position (xyz), node spacing (w), m
    origin_h: vec4<f32>,
    // nodes along x, y, z; particle count
    dims: vec4<u32>,
    // kernel radius (m), iso level, liquid particle volume (m^3), ice particle volume (m^3)
    kernel: vec4<f32>,
    // triangle capacity of each phase, -, -, -
    caps: vec4<u32>,
}

@group(0) @binding(0) var<uniform> sp: SurfaceParams;
@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> phase: array<u32>;
// liquid field (nodes), then ice field (nodes), fixed point
@group(0) @binding(3) var<storage, read_write> field: array<atomic<u32>>;
// one vec4 per vertex: position, octahedral normal packed as 2 x snorm16; liquid triangles
// from 0, ice from caps.x
@group(0) @binding(4) var<storage, read_write> verts: array<vec4<f32>>;
// triangles written per phase (may exceed the capacity: then the rest was dropped)
@group(0) @binding(5) var<storage, read_write> counters: array<atomic<u32>, 4>;
// two draw-indirect commands: vertex count, instance count, first vertex, first instance
@group(0) @binding(6) var<storage, read_write> draws: array<u32, 8>;

const FIXED_SCALE: f32 = 1048576.0;
const PI: f32 = 3.14159265;

fn node_count() -> u32 {
    return sp.dims.x * sp.dims.y * sp.dims.z;
}

fn node_index(n: vec3<i32>) -> u32 {
    return u32(n.x) + sp.dims.x * (u32(n.y) + sp.dims.y * u32(n.z));
}

@compute @workgroup_size(64)
fn splat(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= sp.dims.w {
        return;
    }
    let ph = phase[i];
    if ph > 1u {
        return;
    }
    let p = pos[i].xyz;
    let hn = sp.origin_h.w;
    let r = sp.kernel.x;
    let g = (p - sp.origin_h.xyz) / hn;
    let reach = r / hn;
    let top = vec3<i32>(sp.dims.xyz) - vec3<i32>(2);
    let lo = clamp(vec3<i32>(ceil(g - vec3<f32>(reach))), vec3<i32>(1), top);
    let hi = clamp(vec3<i32>(floor(g + vec3<f32>(reach))), vec3<i32>(1), top);
    // poly6 kernel, normalised to unit integral: (315 / 64 pi r^3) (1 - q^2)^3
    let vol = select(sp.kernel.z, sp.kernel.w, ph == 1u);
    let amp = vol * 315.0 / (64.0 * PI * r * r * r) * FIXED_SCALE;
    let base = select(0u, node_count(), ph == 1u);
    for (var z = lo.z; z <= hi.z; z++) {
        for (var y = lo.y; y <= hi.y; y++) {
            for (var x = lo.x; x <= hi.x; x++) {
                let d = (vec3<f32>(f32(x), f32(y), f32(z)) - g) / reach;
                let q2 = dot(d, d);
                if q2 < 1.0 {
                    let s = 1.0 - q2;
                    let w = amp * s * s * s;
                    if w >= 0.5 {
                        atomicAdd(&field[base + node_index(vec3<i32>(x, y, z))], u32(w + 0.5));
                    }
                }
            }
        }
    }
}

fn value(base: u32, n: vec3<i32>) -> f32 {
    let c = clamp(n, vec3<i32>(0), vec3<i32>(sp.dims.xyz) - vec3<i32>(1));
    return f32(atomicLoad(&field[base + node_index(c)])) / FIXED_SCALE;
}

// outward normal direction: the field falls outwards
fn outward(base: u32, n: vec3<i32>) -> vec3<f32> {
    let dx = value(base, n + vec3<i32>(1, 0, 0)) - value(base, n - vec3<i32>(1, 0, 0));
    let dy = value(base, n + vec3<i32>(0, 1, 0)) - value(base, n - vec3<i32>(0, 1, 0));
    let dz = value(base, n + vec3<i32>(0, 0, 1)) - value(base, n - vec3<i32>(0, 0, 1));
    return -vec3<f32>(dx, dy, dz);
}

struct Corner {
    p: vec3<f32>,
    n: vec3<f32>,
    v: f32,
}

struct Vertex {
    p: vec3<f32>,
    n: vec3<f32>,
}

fn cut(a: Corner, b: Corner, iso: f32) -> Vertex {
    let t = clamp((iso - a.v) / (b.v - a.v), 0.0, 1.0);
    var out: Vertex;
    out.p = mix(a.p, b.p, t);
    out.n = mix(a.n, b.n, t);
    return out;
}

fn emit(material: u32, a: Vertex, b: Vertex, c: Vertex) {
    let t = atomicAdd(&counters[material], 1u);
    let cap = select(sp.caps.x, sp.caps.y, material == 1u);
    if t >= cap {
        return;
    }
    // wind counter-clockwise seen from outside, so back faces can be culled
    let geo = cross(b.p - a.p, c.p - a.p);
    let avg = a.n + b.n + c.n;
    var v1 = b;
    var v2 = c;
    if dot(geo, avg) < 0.0 {
        v1 = c;
        v2 = b;
    }
    let base = (select(0u, sp.caps.x, material == 1u) + t) * 3u;
    let g2 = cross(v1.p - a.p, v2.p - a.p);
    let flat_normal = select(vec3<f32>(0.0, 1.0, 0.0), normalize(g2), length(g2) > 1e-20);
    var vs = array<Vertex, 3>(a, v1, v2);
    for (var k = 0u; k < 3u; k++) {
        let l = length(vs[k].n);
        let n = select(flat_normal, vs[k].n / max(l, 1e-30), l > 1e-12);
        verts[base + k] = vec4<f32>(vs[k].p, bitcast<f32>(pack2x16snorm(octahedral(n))));
    }
}

// unit vector -> octahedral coordinates in [-1, 1]^2 (decoded in render_surface.wgsl)
fn octahedral(n: vec3<f32>) -> vec2<f32> {
    let p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    if n.z >= 0.0 {
        return p;
    }
    return (vec2<f32>(1.0) - abs(p.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
}

fn tetra(material: u32, a: Corner, b: Corner, c: Corner, d: Corner, iso: f32) {
    var cs = array<Corner, 4>(a, b, c, d);
    var inside = array<u32, 4>(0u, 0u, 0u, 0u);
    var outside = array<u32, 4>(0u, 0u, 0u, 0u);
    var ni = 0u;
    var no = 0u;
    for (var k = 0u; k < 4u; k++) {
        if cs[k].v > iso {
            inside[ni] = k;
            ni++;
        } else {
            outside[no] = k;
            no++;
        }
    }
    if ni == 0u || ni == 4u {
        return;
    }
    if ni == 1u || ni == 3u {
        // one corner apart from the other three: one triangle
        var lone: u32;
        var rest: array<u32, 3>;
        if ni == 1u {
            lone = inside[0];
            rest = array<u32, 3>(outside[0], outside[1], outside[2]);
        } else {
            lone = outside[0];
            rest = array<u32, 3>(inside[0], inside[1], inside[2]);
        }
        emit(
            material,
            cut(cs[lone], cs[rest[0]], iso),
            cut(cs[lone], cs[rest[1]], iso),
            cut(cs[lone], cs[rest[2]], iso),
        );
        return;
    }
    // two in, two out: a quad on the four crossing edges
    let i0 = cs[inside[0]];
    let i1 = cs[inside[1]];
    let o0 = cs[outside[0]];
    let o1 = cs[outside[1]];
    let e00 = cut(i0, o0, iso);
    let e01 = cut(i0, o1, iso);
    let e11 = cut(i1, o1, iso);
    let e10 = cut(i1, o0, iso);
    emit(material, e00, e01, e11);
    emit(material, e00, e11, e10);
}

@compute @workgroup_size(64)
fn extract(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let material = gid.y;
    let base = select(0u, node_count(), material == 1u);
    let iso = sp.kernel.y;
    let cx = sp.dims.x - 1u;
    let cy = sp.dims.y - 1u;
    let cubes = cx * cy * (sp.dims.z - 1u);
    let stride = groups.x * 64u;
    var offs = array<vec3<i32>, 8>(
        vec3<i32>(0, 0, 0), vec3<i32>(1, 0, 0), vec3<i32>(1, 1, 0), vec3<i32>(0, 1, 0),
        vec3<i32>(0, 0, 1), vec3<i32>(1, 0, 1), vec3<i32>(1, 1, 1), vec3<i32>(0, 1, 1),
    );
    for (var c = gid.x; c < cubes; c += stride) {
        let n0 = vec3<i32>(i32(c % cx), i32((c / cx) % cy), i32(c / (cx * cy)));
        var vals: array<f32, 8>;
        var ins = 0u;
        for (var k = 0u; k < 8u; k++) {
            vals[k] = value(base, n0 + offs[k]);
            ins += select(0u, 1u, vals[k] > iso);
        }
        if ins == 0u || ins == 8u {
            continue;
        }
        var cs: array<Corner, 8>;
        for (var k = 0u; k < 8u; k++) {
            let n = n0 + offs[k];
            cs[k].p = sp.origin_h.xyz + vec3<f32>(n) * sp.origin_h.w;
            cs[k].n = outward(base, n);
            cs[k].v = vals[k];
        }
        // six tetrahedra around the diagonal 0-6
        tetra(material, cs[0], cs[1], cs[2], cs[6], iso);
        tetra(material, cs[0], cs[2], cs[3], cs[6], iso);
        tetra(material, cs[0], cs[3], cs[7], cs[6], iso);
        tetra(material, cs[0], cs[7], cs[4], cs[6], iso);
        tetra(material, cs[0], cs[4], cs[5], cs[6], iso);
        tetra(material, cs[0], cs[5], cs[1], cs[6], iso);
    }
}

@compute @workgroup_size(1)
fn finish() {
    for (var m = 0u; m < 2u; m++) {
        let cap = select(sp.caps.x, sp.caps.y, m == 1u);
        let n = min(atomicLoad(&counters[m]), cap);
        draws[4u * m] = 3u * n;
        draws[4u * m + 1u] = 1u;
        draws[4u * m + 2u] = 3u * select(0u, sp.caps.x, m == 1u);
        draws[4u * m + 3u] = 0u;
    }
}
