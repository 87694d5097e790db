// Stage 6: velocity extrapolation into faces no liquid touches. face_valid holds the layer a
// face became known at (0 = fluid or wall); pass k fills unknown faces from faces known
// before it, so no face reads a value written in the same pass.
#import phasefluid::common::{params, face_vel, face_valid, face_decode, face_dims, face_index, unit}

// one pipeline per layer; LAYER comes from Rust as a shader def
const LAYER: u32 = #{LAYER}u;

@compute @workgroup_size(64)
fn extrapolate(@builtin(global_invocation_id) id: vec3<u32>) {
    let f = id.x;
    let layer = LAYER;
    if f >= params.counts.z || face_valid[f] != 0xffffu {
        return;
    }
    let fc = face_decode(f);
    let axis = u32(fc.w);
    let d = face_dims(axis);
    var sum = 0.0;
    var n = 0.0;
    for (var a = 0u; a < 3u; a++) {
        for (var s = -1; s <= 1; s += 2) {
            let c = fc.xyz + s * unit(a);
            if all(c >= vec3<i32>(0)) && all(c < d) {
                let g = face_index(axis, c);
                if face_valid[g] < layer {
                    sum += face_vel[g];
                    n += 1.0;
                }
            }
        }
    }
    if n > 0.0 {
        face_vel[f] = sum / n;
        face_valid[f] = layer;
    }
}
