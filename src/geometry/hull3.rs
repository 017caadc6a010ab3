//! Layer 2 (geometry) — may use: math, lp.
//!
//! The convex hull of a 3-D point set (incremental, `O(n·f)`: fine for the few hundred
//! points of a stack of polygons) with its triangulated faces and volume.
//!
//! Points are added in input order; a point is outside a face when it is farther than
//! `tol · scale` from the face's plane, `scale` the point set's extent, so nearly coplanar
//! points are dropped rather than producing slivers. Fewer than four affinely independent
//! points give an empty face list and volume 0 ([`Hull3::flat`] is then true).

use crate::math::*;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hull3 {
    /// The hull's vertices (a subset of the input).
    pub vertices: Vec<Vec3>,
    /// Triangles indexing `vertices`, counter-clockwise seen from outside.
    pub faces: Vec<[usize; 3]>,
    pub volume: f64,
}

impl Hull3 {
    /// True when the points span less than three dimensions.
    pub fn flat(&self) -> bool {
        self.faces.is_empty()
    }
}

fn plane(p: &[Vec3], f: [usize; 3]) -> (Vec3, f64) {
    let n = cross3(sub3(p[f[1]], p[f[0]]), sub3(p[f[2]], p[f[0]]));
    let len = norm3(n);
    let n = if len > 0.0 { scale3(n, 1.0 / len) } else { n };
    (n, dot3(n, p[f[0]]))
}

/// The convex hull of `points` (see the module doc for `tol`, relative; 1e-9 is a good value).
pub fn convex_hull_3d(points: &[Vec3], tol: f64) -> Hull3 {
    let n = points.len();
    if n < 4 {
        return Hull3 {
            vertices: points.to_vec(),
            ..Default::default()
        };
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let scale = norm3(sub3(hi, lo)).max(1e-300);
    let eps = tol * scale;
    let p = points;
    // An initial tetrahedron: extreme in x, farthest from it, from the line, from the plane.
    let i0 = (0..n).min_by(|&a, &b| p[a][0].total_cmp(&p[b][0])).unwrap();
    let far = |f: &dyn Fn(usize) -> f64| (0..n).max_by(|&a, &b| f(a).total_cmp(&f(b))).unwrap();
    let i1 = far(&|i| norm3(sub3(p[i], p[i0])));
    let d01 = sub3(p[i1], p[i0]);
    let i2 = far(&|i| norm3(cross3(d01, sub3(p[i], p[i0]))));
    let nrm = cross3(d01, sub3(p[i2], p[i0]));
    let nn = norm3(nrm);
    let i3 = far(&|i| (dot3(nrm, sub3(p[i], p[i0])) / nn.max(1e-300)).abs());
    if norm3(d01) <= eps
        || nn <= eps * norm3(d01)
        || (dot3(nrm, sub3(p[i3], p[i0])) / nn).abs() <= eps
    {
        return Hull3 {
            vertices: Vec::new(),
            ..Default::default()
        };
    }
    let inner = scale3(
        [
            p[i0][0] + p[i1][0] + p[i2][0] + p[i3][0],
            p[i0][1] + p[i1][1] + p[i2][1] + p[i3][1],
            p[i0][2] + p[i1][2] + p[i2][2] + p[i3][2],
        ],
        0.25,
    );
    let mut faces: Vec<[usize; 3]> = Vec::new();
    for f in [[i0, i1, i2], [i0, i1, i3], [i0, i2, i3], [i1, i2, i3]] {
        let (nv, d) = plane(p, f);
        faces.push(if dot3(nv, inner) - d > 0.0 {
            [f[0], f[2], f[1]]
        } else {
            f
        });
    }
    let mut planes: Vec<(Vec3, f64)> = faces.iter().map(|&f| plane(p, f)).collect();
    for (i, &q) in p.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&i) {
            continue;
        }
        let visible: Vec<bool> = planes
            .iter()
            .map(|(nv, d)| dot3(*nv, q) - d > eps)
            .collect();
        if !visible.iter().any(|v| *v) {
            continue;
        }
        // Horizon: directed edges of visible faces whose reverse is on no visible face.
        let mut edges: Vec<(usize, usize)> = Vec::new();
        for (f, _) in faces.iter().zip(&visible).filter(|(_, v)| **v) {
            for k in 0..3 {
                edges.push((f[k], f[(k + 1) % 3]));
            }
        }
        let horizon: Vec<(usize, usize)> = edges
            .iter()
            .filter(|&&(a, b)| !edges.contains(&(b, a)))
            .copied()
            .collect();
        let mut kept_faces = Vec::with_capacity(faces.len());
        let mut kept_planes = Vec::with_capacity(faces.len());
        for ((f, pl), v) in faces.iter().zip(&planes).zip(&visible) {
            if !v {
                kept_faces.push(*f);
                kept_planes.push(*pl);
            }
        }
        for (a, b) in horizon {
            let f = [a, b, i];
            kept_planes.push(plane(p, f));
            kept_faces.push(f);
        }
        faces = kept_faces;
        planes = kept_planes;
    }
    // Re-index to the vertices used.
    let mut map = vec![usize::MAX; n];
    let mut vertices = Vec::new();
    for f in &mut faces {
        for v in f.iter_mut() {
            if map[*v] == usize::MAX {
                map[*v] = vertices.len();
                vertices.push(p[*v]);
            }
            *v = map[*v];
        }
    }
    let volume = faces
        .iter()
        .map(|f| {
            let (a, b, c) = (
                sub3(vertices[f[0]], inner),
                sub3(vertices[f[1]], inner),
                sub3(vertices[f[2]], inner),
            );
            dot3(a, cross3(b, c)) / 6.0
        })
        .sum();
    Hull3 {
        vertices,
        faces,
        volume,
    }
}
