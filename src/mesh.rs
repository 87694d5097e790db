//! Triangle meshes as spawn shapes (`IceMesh`): loaded from Wavefront OBJ with the `tobj`
//! crate, scaled to fit a box, and voxelised on the CPU once, at spawn time, into a bit mask
//! over the spawn lattice. The GPU spawn kernel fills the lattice points whose bit is set
//! (`SHAPE_MASK` in `shaders/core/spawn_particles.wgsl`), so the CPU knows the exact count.

use std::path::Path;
use std::sync::Arc;

use bevy::prelude::*;

/// A closed triangle mesh in local coordinates, centred on its bounding box.
#[derive(Debug, PartialEq)]
pub struct TriMesh {
    /// Triangles, m, relative to the bounding box's centre.
    pub triangles: Vec<[Vec3; 3]>,
    /// Half the bounding box's extent, m.
    pub half_extents: Vec3,
}

/// Most lattice points one mesh spawn may cover (its bit mask travels in the spawn buffer).
pub const MAX_MASK_POINTS: u32 = 16 * crate::gpu::buffers::MAX_MASK_WORDS;

impl TriMesh {
    /// Triangles given in any frame: recentred on their bounding box and scaled uniformly so
    /// that the box fits inside `fit` (a full extent, m) on every axis.
    pub fn new(triangles: Vec<[Vec3; 3]>, fit: Vec3) -> Result<Self, String> {
        if triangles.is_empty() {
            return Err("the mesh has no triangles".into());
        }
        if !fit.is_finite() || fit.min_element() <= 0.0 {
            return Err(format!("the box to fit the mesh in is {fit}: must be > 0"));
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for v in triangles.iter().flatten() {
            if !v.is_finite() {
                return Err(format!("the mesh has a vertex at {v}: must be finite"));
            }
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        let size = hi - lo;
        if size.min_element() <= 0.0 {
            return Err(format!(
                "the mesh is flat (extent {size}): a closed volume is needed"
            ));
        }
        let scale = (fit / size).min_element();
        let c = 0.5 * (lo + hi);
        let triangles = triangles
            .into_iter()
            .map(|t| t.map(|v| (v - c) * scale))
            .collect();
        Ok(Self {
            triangles,
            half_extents: 0.5 * size * scale,
        })
    }

    /// Load every model of an OBJ file (triangulated) and fit it into `fit`.
    pub fn from_obj(path: &Path, fit: Vec3) -> Result<Self, String> {
        let opts = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        };
        let (models, _) = tobj::load_obj(path, &opts)
            .map_err(|e| format!("{}: cannot read the OBJ mesh: {e}", path.display()))?;
        let mut tris = Vec::new();
        for m in &models {
            let p = &m.mesh.positions;
            let vertex = |i: u32| -> Result<Vec3, String> {
                let k = 3 * i as usize;
                p.get(k..k + 3)
                    .map(|s| Vec3::new(s[0], s[1], s[2]))
                    .ok_or_else(|| format!("{}: face index {i} out of range", path.display()))
            };
            for f in m.mesh.indices.chunks_exact(3) {
                tris.push([vertex(f[0])?, vertex(f[1])?, vertex(f[2])?]);
            }
        }
        Self::new(tris, fit).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Bit mask of the lattice points `first + (x, y, z)·s`, x-fastest, that lie inside the
    /// mesh placed at `center`, and how many do. A vertical ray through each (x, z) column
    /// crosses the surface an even number of times; points between the 1st and 2nd, 3rd and
    /// 4th, ... crossings are inside.
    pub fn lattice_mask(
        &self,
        center: Vec3,
        first: Vec3,
        dims: UVec3,
        s: f32,
    ) -> Result<(Arc<[u32]>, u32), String> {
        let total = dims.x as u64 * dims.y as u64 * dims.z as u64;
        if total > MAX_MASK_POINTS as u64 {
            return Err(format!(
                "the mesh covers {total} lattice points, more than {MAX_MASK_POINTS}: make it \
                 smaller or the domain's cells larger"
            ));
        }
        let mut columns: Vec<Vec<f32>> = vec![Vec::new(); (dims.x * dims.z) as usize];
        for t in &self.triangles {
            let [a, b, c] = t.map(|v| v + center - first);
            let lo = a.min(b).min(c) / s;
            let hi = a.max(b).max(c) / s;
            let x0 = lo.x.ceil().max(0.0) as u32;
            let z0 = lo.z.ceil().max(0.0) as u32;
            let x1 = (hi.x.floor() as i64).min(dims.x as i64 - 1);
            let z1 = (hi.z.floor() as i64).min(dims.z as i64 - 1);
            for z in z0 as i64..=z1 {
                for x in x0 as i64..=x1 {
                    let (px, pz) = (x as f32 * s, z as f32 * s);
                    if let Some(y) = vertical_hit(a, b, c, px, pz) {
                        columns[(z as u32 * dims.x + x as u32) as usize].push(y / s);
                    }
                }
            }
        }
        let mut words = vec![0u32; total.div_ceil(32) as usize];
        let mut count = 0u32;
        for z in 0..dims.z {
            for x in 0..dims.x {
                let ys = &mut columns[(z * dims.x + x) as usize];
                ys.sort_by(f32::total_cmp);
                for pair in ys.chunks_exact(2) {
                    let y0 = pair[0].ceil().max(0.0) as u32;
                    let y1 = (pair[1].floor() as i64).min(dims.y as i64 - 1);
                    for y in y0 as i64..=y1 {
                        let k = (z * dims.y + y as u32) * dims.x + x;
                        words[(k / 32) as usize] |= 1 << (k % 32);
                        count += 1;
                    }
                }
            }
        }
        Ok((words.into(), count))
    }
}

/// Height at which the vertical line through (px, pz) crosses triangle abc, if it does. A
/// line through an edge shared by two triangles counts once: each edge belongs to one side
/// (a top-left rule on the x-z projection, the triangle turned counter-clockwise first).
fn vertical_hit(a: Vec3, b: Vec3, c: Vec3, px: f32, pz: f32) -> Option<f32> {
    let signed = |a: Vec3, b: Vec3, c: Vec3| (b.x - a.x) * (c.z - a.z) - (b.z - a.z) * (c.x - a.x);
    let (a, b, c) = if signed(a, b, c) < 0.0 {
        (a, c, b)
    } else {
        (a, b, c)
    };
    let area = signed(a, b, c);
    if area == 0.0 {
        return None;
    }
    let e = |p: Vec3, q: Vec3| (q.x - p.x) * (pz - p.z) - (q.z - p.z) * (px - p.x);
    // a point on edge p -> q belongs to this triangle for one of the two edge directions
    let owns = |p: Vec3, q: Vec3| q.z - p.z > 0.0 || (q.z == p.z && q.x - p.x < 0.0);
    let inside = |w: f32, p: Vec3, q: Vec3| w > 0.0 || (w == 0.0 && owns(p, q));
    let (w0, w1, w2) = (e(b, c) / area, e(c, a) / area, e(a, b) / area);
    if !(inside(w0, b, c) && inside(w1, c, a) && inside(w2, a, b)) {
        return None;
    }
    Some(w0 * a.y + w1 * b.y + w2 * c.y)
}

/// [`TriMesh::from_obj`], cached by path and box for the life of the process (a scene is
/// validated, then spawned, and may be reloaded: the file is read once).
pub fn load_obj_cached(path: &Path, fit: Vec3) -> Result<Arc<TriMesh>, String> {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    type Cache = Mutex<HashMap<(std::path::PathBuf, [u32; 3]), Arc<TriMesh>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = (path.to_path_buf(), fit.to_array().map(f32::to_bits));
    let cache = CACHE.get_or_init(Default::default);
    if let Some(m) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
        return Ok(m);
    }
    let m = Arc::new(TriMesh::from_obj(path, fit)?);
    if let Ok(mut c) = cache.lock() {
        c.insert(key, m.clone());
    }
    Ok(m)
}

/// A mesh as a [`SpawnShape`](crate::domain::SpawnShape): shared, compared by identity.
#[derive(Reflect, Clone, Debug)]
#[reflect(opaque, Debug)]
pub struct MeshShape(pub Arc<TriMesh>);

impl PartialEq for MeshShape {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube of 12 triangles.
    fn cube() -> Vec<[Vec3; 3]> {
        let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let q = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| [[a, b, c], [a, c, d]];
        let (o, x, y, z) = (v(0., 0., 0.), v(1., 0., 0.), v(0., 1., 0.), v(0., 0., 1.));
        let xy = x + y;
        let xz = x + z;
        let yz = y + z;
        let xyz = x + y + z;
        [
            q(o, y, xy, x),
            q(z, xz, xyz, yz),
            q(o, z, yz, y),
            q(x, xy, xyz, xz),
            q(o, x, xz, z),
            q(y, yz, xyz, xy),
        ]
        .concat()
    }

    /// A cube mesh fitted to 0.1 m fills exactly the lattice points of the box it spans:
    /// the mask agrees with the box lattice point for point, whatever the lattice offset.
    #[test]
    fn cube_mesh_fills_the_box_lattice() {
        let m = TriMesh::new(cube(), Vec3::splat(0.1)).unwrap();
        assert!((m.half_extents - Vec3::splat(0.05)).length() < 1e-6);
        let s = 0.01;
        // lattice points at -0.0475 + k s, 10 inside [-0.05, 0.05] per axis, 12 per axis spanned
        let first = Vec3::splat(-0.0575);
        let (words, count) = m
            .lattice_mask(Vec3::ZERO, first, UVec3::splat(12), s)
            .unwrap();
        assert_eq!(count, 1000);
        let bit = |x: u32, y: u32, z: u32| {
            let k = (z * 12 + y) * 12 + x;
            words[(k / 32) as usize] >> (k % 32) & 1 == 1
        };
        assert!(bit(1, 1, 1) && bit(10, 10, 10) && !bit(0, 5, 5) && !bit(5, 11, 5));
    }

    /// A sphere-like mesh (an icosphere, subdivided twice) holds the sphere's lattice count to
    /// within its polygonal volume deficit (about 2 %), and bad input is refused by name.
    #[test]
    fn icosphere_mask_matches_its_volume_and_bad_meshes_are_refused() {
        let t = (1.0 + 5f32.sqrt()) / 2.0;
        let mut v: Vec<Vec3> = [
            (-1., t, 0.),
            (1., t, 0.),
            (-1., -t, 0.),
            (1., -t, 0.),
            (0., -1., t),
            (0., 1., t),
            (0., -1., -t),
            (0., 1., -t),
            (t, 0., -1.),
            (t, 0., 1.),
            (-t, 0., -1.),
            (-t, 0., 1.),
        ]
        .iter()
        .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
        let mut f: Vec<[usize; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..3 {
            let mut g = Vec::new();
            for [a, b, c] in f {
                let mut mid = |i: usize, j: usize| {
                    v.push((v[i] + v[j]).normalize());
                    v.len() - 1
                };
                let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
                g.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            f = g;
        }
        let tris: Vec<[Vec3; 3]> = f.iter().map(|t| t.map(|i| v[i])).collect();
        let m = TriMesh::new(tris, Vec3::splat(0.2)).unwrap();
        let s = 0.005;
        let n = 42;
        let first = Vec3::splat(-0.5 * s * (n - 1) as f32);
        let (_, count) = m
            .lattice_mask(Vec3::ZERO, first, UVec3::splat(n), s)
            .unwrap();
        let exact = 4.0 / 3.0 * std::f32::consts::PI * 0.1f32.powi(3) / s.powi(3);
        let rel = (count as f32 - exact) / exact;
        assert!(
            (-0.03..0.01).contains(&rel),
            "count {count}, sphere {exact}"
        );
        assert!(TriMesh::new(Vec::new(), Vec3::ONE).is_err());
        let flat = vec![[Vec3::ZERO, Vec3::X, Vec3::Z]];
        assert!(TriMesh::new(flat, Vec3::ONE).unwrap_err().contains("flat"));
        let too_big = m.lattice_mask(Vec3::ZERO, first, UVec3::splat(2000), s);
        assert!(too_big.unwrap_err().contains("lattice points"));
    }
}
