// Stage 6: velocity extrapolation into faces no liquid touches. face_valid holds the layer a
// face became known at (0 = fluid or wall); pass k fills unknown faces from faces known
// before it, so no face reads a value written in the same pass.
#import phasefluid::common::{params, face_vel, face_valid}
#import phasefluid::lattice::{face_decode, face_dims, face_index, unit}
#import phasefluid::tiles::{grid_faces, NO_FACE}

// one pipeline per layer; LAYER comes from Rust as a shader def
const LAYER: u32 = #{LAYER}u;

@compute @workgroup_size(64)
fn extrapolate(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE && face_valid[fs[k]] == 0xffffu {
            extrapolate_face(fs[k]);
        }
    }
}

fn extrapolate_face(f: u32) {
    let layer = LAYER;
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
