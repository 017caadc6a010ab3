//! Layer 2 (geometry) — may use: math, lp.
//!
//! [`ConvexPolygon`]: a convex polygon of the plane, counter-clockwise, without repeated or
//! collinear vertices and without repeating the first vertex at the end (SPEC §1). It may be
//! degenerate: empty, one point or a segment (two vertices).

use crate::lp::{simplex::Simplex, Backend, LpSolver, LpStatus, Program};
use crate::math::*;

/// Two hull points closer than this (m) are one point, unless a caller passes its own.
pub(crate) const DEFAULT_POINT_TOL: f64 = 1e-9;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConvexPolygon {
    v: Vec<Vec2>,
}

/// The largest inscribed disc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chebyshev {
    pub center: Vec2,
    pub radius: f64,
}

/// The buffers of [`ConvexPolygon::chebyshev_with`]'s LP.
#[derive(Default)]
pub struct ChebyshevScratch {
    program: Program,
    simplex: Simplex,
}

/// Convex hull, counter-clockwise, starting from the lowest-x (then lowest-y) point. Points
/// within `tol` of one another are merged and a vertex within `tol` of the segment joining
/// its neighbours is dropped, so the result has neither near-duplicates nor mid-edge points.
///
/// The chain itself uses exact orientation tests; the tolerance is applied afterwards along
/// the hull, where "the middle point" is the geometric one. (Applied inside the chain, it
/// would drop whichever of three nearly collinear points comes second in x order — on a
/// near-vertical edge with 1e-10 m of noise, possibly the true corner.)
pub(crate) fn convex_hull(points: &[Vec2], tol: f64) -> Vec<Vec2> {
    let mut p: Vec<Vec2> = points
        .iter()
        .copied()
        .filter(|q| q[0].is_finite() && q[1].is_finite())
        .collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    let mut hull: Vec<Vec2> = Vec::with_capacity(2 * p.len());
    if p.len() <= 2 {
        hull = p;
    } else {
        // Andrew's monotone chain with exact left-turn tests.
        let left = |a: Vec2, b: Vec2, c: Vec2| cross2(sub2(b, a), sub2(c, a)) > 0.0;
        for pass in 0..2 {
            let start = hull.len();
            for idx in 0..p.len() {
                let q = if pass == 0 {
                    p[idx]
                } else {
                    p[p.len() - 1 - idx]
                };
                while hull.len() >= start + 2
                    && !left(hull[hull.len() - 2], hull[hull.len() - 1], q)
                {
                    hull.pop();
                }
                hull.push(q);
            }
            hull.pop();
        }
    }
    // Tolerance clean-up along the hull: merge near-duplicates, drop mid-edge points.
    let mut out: Vec<Vec2> = Vec::with_capacity(hull.len());
    for q in hull {
        if out.last().is_none_or(|l| dist2(*l, q) > tol) {
            out.push(q);
        }
    }
    while out.len() > 1 && dist2(out[0], *out.last().unwrap()) <= tol {
        out.pop();
    }
    loop {
        let k = out.len();
        if k < 3 {
            break;
        }
        let mid = (0..k).find(|&i| {
            let (a, b, c) = (out[(i + k - 1) % k], out[i], out[(i + 1) % k]);
            dist2(closest_on_segment(a, c, b), b) <= tol
        });
        match mid {
            Some(i) => {
                out.remove(i);
            }
            None => break,
        }
    }
    if out.len() == 2 && dist2(out[0], out[1]) <= tol {
        out.truncate(1);
    }
    out
}

impl ConvexPolygon {
    /// The convex hull of `points` with the default point tolerance.
    pub fn hull(points: &[Vec2]) -> Self {
        Self::hull_with_tol(points, DEFAULT_POINT_TOL)
    }
    pub(crate) fn hull_with_tol(points: &[Vec2], tol: f64) -> Self {
        ConvexPolygon {
            v: convex_hull(points, tol),
        }
    }
    /// The axis-aligned box `[lo, hi]`.
    pub fn rectangle(lo: Vec2, hi: Vec2) -> Self {
        Self::hull(&[lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
    }
    pub fn vertices(&self) -> &[Vec2] {
        &self.v
    }
    pub(crate) fn into_vertices(self) -> Vec<Vec2> {
        self.v
    }
    pub fn len(&self) -> usize {
        self.v.len()
    }
    pub fn is_empty(&self) -> bool {
        self.v.is_empty()
    }

    /// Validator: CCW, no repeated vertex, every turn strictly convex (beyond `tol`).
    pub fn check(&self, tol: f64) -> Result<(), String> {
        let k = self.v.len();
        for i in 0..k {
            let (a, b) = (self.v[i], self.v[(i + 1) % k]);
            if k >= 2 && dist2(a, b) <= tol {
                return Err(format!("vertices {i} and {} coincide", (i + 1) % k));
            }
            if k >= 3 {
                let c = self.v[(i + 2) % k];
                if cross2(sub2(b, a), sub2(c, b)) <= 0.0 {
                    return Err(format!("vertex {} is not a strict left turn", (i + 1) % k));
                }
            }
        }
        Ok(())
    }

    pub fn area(&self) -> f64 {
        super::simple::signed_area(&self.v)
    }

    pub(crate) fn perimeter(&self) -> f64 {
        let k = self.v.len();
        match k {
            0 | 1 => 0.0,
            2 => 2.0 * dist2(self.v[0], self.v[1]),
            _ => (0..k).map(|i| dist2(self.v[i], self.v[(i + 1) % k])).sum(),
        }
    }

    /// Area centroid; for a segment its midpoint, for a point the point; `None` when empty.
    pub fn centroid(&self) -> Option<Vec2> {
        let k = self.v.len();
        match k {
            0 => None,
            1 => Some(self.v[0]),
            2 => Some(scale2(add2(self.v[0], self.v[1]), 0.5)),
            _ => {
                let o = self.v[0];
                let (a, cx, cy) = super::simple::fan_moments(&self.v);
                if a <= 0.0 {
                    let s = self.v.iter().fold([0.0, 0.0], |s, p| add2(s, *p));
                    return Some(scale2(s, 1.0 / k as f64));
                }
                Some([o[0] + cx / (3.0 * a), o[1] + cy / (3.0 * a)])
            }
        }
    }

    /// The edges as half-planes `a·x ≤ b` with unit outward normals `a` (k ≥ 3 only).
    pub fn halfplanes(&self) -> Vec<(Vec2, f64)> {
        let k = self.v.len();
        if k < 3 {
            return Vec::new();
        }
        (0..k)
            .filter_map(|i| {
                let (p, q) = (self.v[i], self.v[(i + 1) % k]);
                let a = normalize2(right_normal(sub2(q, p)), 0.0)?;
                Some((a, dot2(a, p)))
            })
            .collect()
    }

    /// `max a·x` over the polygon (−∞ when empty).
    pub fn support(&self, a: Vec2) -> f64 {
        self.v
            .iter()
            .map(|p| dot2(a, *p))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The closest point of the polygon to `p` (Eq. 5-20); `p` itself when inside.
    pub fn closest_point(&self, p: Vec2) -> Option<Vec2> {
        let k = self.v.len();
        if k == 0 {
            return None;
        }
        if k >= 3 && self.halfplanes().iter().all(|(a, b)| dot2(*a, p) <= *b) {
            return Some(p);
        }
        let mut best = self.v[0];
        let mut best_d = dist2(p, best);
        for i in 0..k {
            let (a, b) = (self.v[i], self.v[(i + 1) % k]);
            let q = closest_on_segment(a, b, p);
            let d = dist2(p, q);
            if d < best_d {
                best = q;
                best_d = d;
            }
        }
        Some(best)
    }

    /// Signed distance of `p` to the boundary (Eq. 5-22): positive inside, negative outside;
    /// `None` when empty. A degenerate polygon has no inside.
    pub fn signed_distance(&self, p: Vec2) -> Option<f64> {
        let q = self.closest_point(p)?;
        if self.v.len() >= 3 && q == p {
            let inside = self
                .halfplanes()
                .iter()
                .map(|(a, b)| b - dot2(*a, p))
                .fold(f64::INFINITY, f64::min);
            Some(inside)
        } else {
            Some(-dist2(p, q))
        }
    }

    /// True when `p` is inside or within `tol` of the polygon.
    pub fn contains(&self, p: Vec2, tol: f64) -> bool {
        self.signed_distance(p).is_some_and(|d| d >= -tol)
    }

    /// Chebyshev centre and radius (largest inscribed disc), by a 3-variable LP on the
    /// caller's `backend`. Degenerate polygons have radius 0 and their centroid as centre.
    pub fn chebyshev(&self, backend: Backend) -> Option<Chebyshev> {
        self.chebyshev_with(backend, &mut ChebyshevScratch::default())
    }

    /// [`ConvexPolygon::chebyshev`] with the LP's buffers in `scratch`, kept from one call
    /// to the next (one per thread: the analyses' rows).
    pub fn chebyshev_with(
        &self,
        backend: Backend,
        scratch: &mut ChebyshevScratch,
    ) -> Option<Chebyshev> {
        let c = self.centroid()?;
        if self.v.len() < 3 {
            return Some(Chebyshev {
                center: c,
                radius: 0.0,
            });
        }
        // Variables (x − c_x, y − c_y, r): centred for conditioning.
        let p = &mut scratch.program;
        p.reset(3);
        p.lower[2] = 0.0;
        for (a, b) in self.halfplanes() {
            p.push_le(&[a[0], a[1], 1.0], b - dot2(a, c));
        }
        let mut conic;
        let s: &mut dyn LpSolver = if backend.is_conic_for(p) {
            conic = backend.load(p);
            &mut conic
        } else {
            scratch.simplex.load(p);
            &mut scratch.simplex
        };
        match s.maximize(&[(2, 1.0)]) {
            LpStatus::Optimal => {
                let x = s.solution();
                Some(Chebyshev {
                    center: [c[0] + x[0], c[1] + x[1]],
                    radius: x[2],
                })
            }
            _ => Some(Chebyshev {
                center: c,
                radius: 0.0,
            }),
        }
    }

    /// The polygon scaled by `factor` about `center` (§5-5-1: about the centroid or the
    /// Chebyshev centre).
    pub fn scaled(&self, factor: f64, center: Vec2) -> Self {
        let v = self
            .v
            .iter()
            .map(|p| add2(center, scale2(sub2(*p, center), factor)))
            .collect::<Vec<_>>();
        Self::hull(&v)
    }

    /// The part with `a·x ≤ b`.
    pub fn clip_halfplane(&self, a: Vec2, b: f64) -> Self {
        let k = self.v.len();
        let mut out = Vec::with_capacity(k + 1);
        for i in 0..k {
            let (p, q) = (self.v[i], self.v[(i + 1) % k]);
            let (sp, sq) = (dot2(a, p) - b, dot2(a, q) - b);
            if sp <= 0.0 {
                out.push(p);
            }
            if (sp < 0.0 && sq > 0.0) || (sp > 0.0 && sq < 0.0) {
                let t = sp / (sp - sq);
                out.push(add2(p, scale2(sub2(q, p), t)));
            }
        }
        Self::hull(&out)
    }

    /// Intersection with another convex polygon (either may be degenerate).
    pub fn intersection(&self, other: &ConvexPolygon) -> Self {
        let (clipped, by) = match (self.v.len() >= 3, other.v.len() >= 3) {
            (_, true) => (self, other),
            (true, false) => (other, self),
            (false, false) => {
                // Points and segments: the vertices of each lying on the other, and the
                // crossing point of two segments.
                let tol = DEFAULT_POINT_TOL;
                let mut pts: Vec<Vec2> = self
                    .v
                    .iter()
                    .copied()
                    .filter(|p| other.contains(*p, tol))
                    .collect();
                pts.extend(other.v.iter().copied().filter(|p| self.contains(*p, tol)));
                if let ([a, b], [c, d]) = (self.v.as_slice(), other.v.as_slice()) {
                    let (r, q) = (sub2(*b, *a), sub2(*d, *c));
                    let den = cross2(r, q);
                    if den.abs() > 1e-300 {
                        let t = cross2(sub2(*c, *a), q) / den;
                        let u = cross2(sub2(*c, *a), r) / den;
                        if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
                            pts.push(add2(*a, scale2(r, t)));
                        }
                    }
                }
                return Self::hull(&pts);
            }
        };
        let mut r = clipped.clone();
        for (a, b) in by.halfplanes() {
            r = r.clip_halfplane(a, b);
        }
        r
    }

    /// Hausdorff distance to another polygon. For convex sets the distance to a set is a
    /// convex function, so its maximum over a polygon is reached at a vertex.
    pub fn hausdorff(&self, other: &ConvexPolygon) -> f64 {
        let directed = |a: &ConvexPolygon, b: &ConvexPolygon| {
            a.v.iter()
                .map(|p| b.closest_point(*p).map_or(f64::INFINITY, |q| dist2(*p, q)))
                .fold(0.0, f64::max)
        };
        directed(self, other).max(directed(other, self))
    }
}

/// The closest point of segment `a`–`b` to `p`.
pub(crate) fn closest_on_segment(a: Vec2, b: Vec2, p: Vec2) -> Vec2 {
    let ab = sub2(b, a);
    let l2 = dot2(ab, ab);
    if l2 == 0.0 {
        return a;
    }
    let t = (dot2(sub2(p, a), ab) / l2).clamp(0.0, 1.0);
    add2(a, scale2(ab, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_basics() {
        let sq = ConvexPolygon::hull(&[
            [1.0, 1.0],
            [0.0, 0.0],
            [1.0, 0.0],
            [0.5, 0.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ]);
        assert_eq!(
            sq.vertices(),
            &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
        );
        assert_eq!(sq.area(), 1.0);
        assert_eq!(sq.centroid(), Some([0.5, 0.5]));
        let ch = sq.chebyshev(Backend::Auto).unwrap();
        assert!((ch.radius - 0.5).abs() < 1e-12);
        assert!(dist2(ch.center, [0.5, 0.5]) < 1e-12);
        assert!((sq.signed_distance([0.25, 0.5]).unwrap() - 0.25).abs() < 1e-15);
        assert!((sq.signed_distance([2.0, 0.5]).unwrap() + 1.0).abs() < 1e-15);
        assert_eq!(sq.closest_point([2.0, 2.0]), Some([1.0, 1.0]));
        let half = sq.clip_halfplane([1.0, 0.0], 0.5);
        assert!((half.area() - 0.5).abs() < 1e-15);
        let tri = ConvexPolygon::hull(&[[0.5, 0.5], [2.0, 0.5], [0.5, 2.0]]);
        let diag = ConvexPolygon::hull(&[[-1.0, -1.0], [2.0, 2.0]]);
        assert_eq!(sq.intersection(&diag).vertices(), &[[0.0, 0.0], [1.0, 1.0]]);
        let cross = ConvexPolygon::hull(&[[0.0, 1.0], [1.0, 0.0]]);
        assert_eq!(diag.intersection(&cross).vertices(), &[[0.5, 0.5]]);
        assert!((sq.intersection(&tri).area() - 0.25).abs() < 1e-15);
        assert!((sq.scaled(2.0, [0.5, 0.5]).area() - 4.0).abs() < 1e-12);
        assert!((sq.hausdorff(&sq.scaled(2.0, [0.5, 0.5])) - 0.5 * 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn degenerate_hulls() {
        assert_eq!(ConvexPolygon::hull(&[]).len(), 0);
        assert_eq!(ConvexPolygon::hull(&[[1.0, 2.0], [1.0, 2.0]]).len(), 1);
        let seg = ConvexPolygon::hull(&[[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [2.0, 2.0]]);
        assert_eq!(seg.vertices(), &[[0.0, 0.0], [2.0, 2.0]]);
        assert_eq!(seg.area(), 0.0);
        assert!(seg.signed_distance([1.0, 1.0]).unwrap().abs() < 1e-15);
    }
}
