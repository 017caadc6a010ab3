//! Layer 2 (geometry) — may use: math.
//!
//! [`SimplePolygon`]: a simple polygon of the plane that need not be convex (a global
//! feasible region as it really is), counter-clockwise, without repeating the first vertex at
//! the end; and [`star_polygon`], the polygon of points given by their angle about a centre.

use crate::geometry::polygon::{closest_on_segment, ConvexPolygon};
use crate::math::*;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimplePolygon {
    v: Vec<Vec2>,
}

impl SimplePolygon {
    /// The polygon with these vertices in order; reversed when they run clockwise, and
    /// consecutive repeats dropped. Non-finite vertices give the empty polygon.
    pub fn new(mut v: Vec<Vec2>) -> Self {
        if v.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return SimplePolygon::default();
        }
        v.dedup();
        while v.len() > 1 && v.first() == v.last() {
            v.pop();
        }
        if signed_area(&v) < 0.0 {
            v.reverse();
        }
        SimplePolygon { v }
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

    /// The area (shoelace), 0 below three vertices.
    pub fn area(&self) -> f64 {
        signed_area(&self.v).abs()
    }

    /// The area centroid; `None` when the area is 0.
    pub fn centroid(&self) -> Option<Vec2> {
        let (a, cx, cy) = fan_moments(&self.v);
        let o = *self.v.first()?;
        (a.abs() > 0.0).then(|| [o[0] + cx / (3.0 * a), o[1] + cy / (3.0 * a)])
    }

    /// Whether `p` is inside (even-odd rule); a point on the boundary may go either way.
    pub fn contains(&self, p: Vec2) -> bool {
        let n = self.v.len();
        if n < 3 {
            return false;
        }
        let mut inside = false;
        for i in 0..n {
            let (a, b) = (self.v[i], self.v[(i + 1) % n]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Distance of `p` to the boundary, positive inside, negative outside; `None` when empty.
    pub fn signed_distance(&self, p: Vec2) -> Option<f64> {
        let n = self.v.len();
        if n == 0 {
            return None;
        }
        let d = (0..n)
            .map(|i| dist2(p, closest_on_segment(self.v[i], self.v[(i + 1) % n], p)))
            .fold(f64::INFINITY, f64::min);
        Some(if self.contains(p) { d } else { -d })
    }
}

/// The shoelace area of the closed polyline `v`: positive counter-clockwise, 0 below three
/// vertices.
pub(crate) fn signed_area(v: &[Vec2]) -> f64 {
    fan_moments(v).0 * 0.5
}

/// The fan from `v[0]` over the closed polyline `v` (at least three vertices, else zeros):
/// twice the signed area and the sums `Σ w (p + q)` of its triangles `(v₀, p, q)` (relative
/// to `v₀`, weighted by `w = p × q`), from which the area centroid is
/// `v₀ + Σ w (p + q) / (3 · 2A)`.
pub(crate) fn fan_moments(v: &[Vec2]) -> (f64, f64, f64) {
    let n = v.len();
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    if n < 3 {
        return (a, cx, cy);
    }
    let o = v[0];
    for i in 1..n - 1 {
        let (p, q) = (sub2(v[i], o), sub2(v[i + 1], o));
        let w = cross2(p, q);
        a += w;
        cx += w * (p[0] + q[0]);
        cy += w * (p[1] + q[1]);
    }
    (a, cx, cy)
}

/// The polygon through `center + r_k (cos θ_k, sin θ_k)` in the given (increasing) angle
/// order: star-shaped from `center` by construction.
pub fn star_polygon(center: Vec2, rays: impl IntoIterator<Item = (Vec2, f64)>) -> SimplePolygon {
    SimplePolygon::new(
        rays.into_iter()
            .map(|(a, r)| add2(center, scale2(a, r)))
            .collect(),
    )
}

/// The boundary of the union of convex `pieces` seen from `center`, along `rays` rays
/// (evenly spaced from +x): on each ray, the end of the covered stretch that starts at the
/// centre (pieces closer than `1e-9` m count as touching). Star-shaped by construction; for
/// plots of a union of cells. A ray from a centre outside every piece has length 0.
pub fn trace_union(center: Vec2, pieces: &[ConvexPolygon], rays: usize) -> SimplePolygon {
    let discs: Vec<(Vec2, f64)> = pieces
        .iter()
        .map(|p| {
            let c = p
                .centroid()
                .unwrap_or(p.vertices().first().copied().unwrap_or(center));
            let r = p
                .vertices()
                .iter()
                .map(|v| dist2(*v, c))
                .fold(0.0, f64::max);
            (c, r)
        })
        .collect();
    let planes: Vec<Vec<(Vec2, f64)>> = pieces.iter().map(|p| p.halfplanes()).collect();
    let mut spans: Vec<(f64, f64)> = Vec::new();
    let polygon = (0..rays).map(|k| {
        let a = unit_at(std::f64::consts::TAU * k as f64 / rays as f64);
        spans.clear();
        for (i, &(c, r)) in discs.iter().enumerate() {
            let d = sub2(c, center);
            if cross2(a, d).abs() > r + 1e-9 || dot2(a, d) < -r - 1e-9 || pieces[i].len() < 3 {
                continue;
            }
            // The piece's stretch of the ray: every half-plane n·x ≤ b bounds t.
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for (n, b) in &planes[i] {
                let (s, rest) = (dot2(*n, a), b - dot2(*n, center));
                if s > 1e-15 {
                    hi = hi.min(rest / s);
                } else if s < -1e-15 {
                    lo = lo.max(rest / s);
                } else if rest < -1e-12 {
                    hi = f64::NEG_INFINITY;
                }
            }
            if lo <= hi && hi >= 0.0 {
                spans.push((lo, hi));
            }
        }
        spans.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
        let mut reach = 0.0f64;
        let mut started = false;
        for &(lo, hi) in &spans {
            if lo > reach + 1e-9 {
                break;
            }
            started |= lo <= 1e-9;
            reach = reach.max(hi);
        }
        (a, if started { reach } else { 0.0 })
    });
    star_polygon(center, polygon.collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L-shaped hexagon: the unit square with its upper-right quarter removed.
    fn ell() -> SimplePolygon {
        SimplePolygon::new(vec![
            [0.0, 0.0],
            [0.0, 1.0],
            [0.5, 1.0],
            [0.5, 0.5],
            [1.0, 0.5],
            [1.0, 0.0],
        ])
    }

    #[test]
    fn l_shape_area_centroid_and_membership() {
        let l = ell();
        // Given clockwise, stored counter-clockwise.
        assert_eq!(l.vertices()[0], [1.0, 0.0]);
        assert_eq!(l.vertices()[5], [0.0, 0.0]);
        assert!((l.area() - 0.75).abs() < 1e-15);
        // Three unit quarters at (0.25,0.25), (0.75,0.25), (0.25,0.75): mean (5/12, 5/12).
        let c = l.centroid().unwrap();
        assert!((c[0] - 5.0 / 12.0).abs() < 1e-15 && (c[1] - 5.0 / 12.0).abs() < 1e-15);
        assert!(l.contains([0.25, 0.75]) && l.contains([0.75, 0.25]));
        assert!(!l.contains([0.75, 0.75]) && !l.contains([1.5, 0.25]));
        // The notch's corner is 0.25·√2 from (0.75, 0.75), outside.
        let d = l.signed_distance([0.75, 0.75]).unwrap();
        assert!((d + 0.25).abs() < 1e-15, "{d}");
        assert!((l.signed_distance([0.25, 0.25]).unwrap() - 0.25).abs() < 1e-15);
        assert_eq!(
            SimplePolygon::new(vec![[0.0, f64::NAN]]),
            SimplePolygon::default()
        );
    }

    #[test]
    fn star_of_a_circle_converges_to_pi() {
        let n = 1000;
        let p = star_polygon(
            [1.0, 2.0],
            (0..n).map(|k| (unit_at(std::f64::consts::TAU * k as f64 / n as f64), 1.0)),
        );
        // The inscribed n-gon: (n/2) sin(2π/n).
        let exact = 0.5 * n as f64 * (std::f64::consts::TAU / n as f64).sin();
        assert!((p.area() - exact).abs() < 1e-12);
        assert!(p.contains([1.0, 2.0]) && !p.contains([2.01, 2.0]));
    }
    #[test]
    fn trace_of_two_squares_is_their_union() {
        // Two unit squares side by side, traced from inside the first: a 2 × 1 rectangle.
        let a = ConvexPolygon::rectangle([0.0, 0.0], [1.0, 1.0]);
        let b = ConvexPolygon::rectangle([1.0, 0.0], [2.0, 1.0]);
        let t = trace_union([0.9, 0.5], &[a.clone(), b], 720);
        assert!((t.area() - 2.0).abs() < 0.02, "{}", t.area());
        // With a gap, the second square is not reached.
        let far = ConvexPolygon::rectangle([1.1, 0.0], [2.0, 1.0]);
        let t = trace_union([0.5, 0.5], &[a, far], 720);
        assert!((t.area() - 1.0).abs() < 0.01, "{}", t.area());
    }
}
