//! Convex polygons and the iterative projection against analytic shapes.

use legfeas::geometry::projection::oracles::{DiscOracle, PolygonOracle};
use legfeas::geometry::*;
use legfeas::lp::Backend;
use legfeas::math::*;
use proptest::prelude::*;

fn points() -> impl Strategy<Value = Vec<Vec2>> {
    prop::collection::vec(
        (-1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y)| [x, y]),
        1..40,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// The hull is convex and CCW, contains every input, and is idempotent and independent
    /// of the input order.
    #[test]
    fn hull_invariants(pts in points()) {
        let h = ConvexPolygon::hull(&pts);
        prop_assert!(h.check(1e-12).is_ok(), "{:?}", h.check(1e-12));
        for p in &pts {
            prop_assert!(h.contains(*p, 1e-9), "{p:?} outside {h:?}");
        }
        prop_assert_eq!(ConvexPolygon::hull(h.vertices()), h.clone());
        let mut rev = pts.clone();
        rev.reverse();
        prop_assert_eq!(ConvexPolygon::hull(&rev), h);
    }

    /// Projection of a random polygon: inner ⊆ P ⊆ outer, and P's vertices are recovered
    /// exactly, in a finite number of queries, in both refinement orders.
    #[test]
    fn projection_recovers_random_polygons(pts in points(), largest in any::<bool>()) {
        let p = ConvexPolygon::hull(&pts);
        let mut cfg = ProjectionConfig { area_abs: 0.0, area_rel: 0.0, distance: 0.0, ..Default::default() };
        if largest {
            cfg.order = RefineOrder::LargestCap;
        }
        let r = project(&mut PolygonOracle(p.vertices().to_vec()), &cfg);
        prop_assert_eq!(r.status, ProjectionStatus::Converged);
        prop_assert!(r.solves <= 2 * p.len() + 3, "{} solves for {} vertices", r.solves, p.len());
        prop_assert!(r.inner.hausdorff(&p) <= 1e-9, "{:?} vs {:?}", r.inner, p);
        prop_assert_eq!(r.inner.len(), p.len());
        for v in r.inner.vertices() {
            prop_assert!(p.contains(*v, 1e-12));
        }
        if p.len() >= 3 {
            for v in p.vertices() {
                prop_assert!(r.outer.contains(*v, 1e-9));
            }
            prop_assert!((r.outer_area - p.area()).abs() <= 1e-9);
        }
    }

    /// Disc: inner area ≤ πr² ≤ outer area at any stopping point, and the distance rule
    /// bounds the Hausdorff error.
    #[test]
    fn projection_of_discs(cx in -1.0..1.0f64, cy in -1.0..1.0f64, r in 0.01..2.0f64, max_solves in 3usize..200) {
        let cfg = ProjectionConfig { max_solves, distance: 1e-4, area_abs: 0.0, area_rel: 0.0, ..Default::default() };
        let res = project(&mut DiscOracle { center: [cx, cy], radius: r }, &cfg);
        let exact = std::f64::consts::PI * r * r;
        prop_assert!(res.inner_area <= exact + 1e-12);
        prop_assert!(res.outer_area >= exact - 1e-12);
        if res.status == ProjectionStatus::Converged {
            // Every inner edge is within 1e-4 of the circle: sagitta of each edge.
            let v = res.inner.vertices();
            for i in 0..v.len() {
                let m = scale2(add2(v[i], v[(i + 1) % v.len()]), 0.5);
                prop_assert!(r - dist2(m, [cx, cy]) <= 1e-4 + 1e-12);
            }
        } else {
            prop_assert_eq!(res.status, ProjectionStatus::MaxSolves);
            prop_assert_eq!(res.solves, max_solves);
        }
    }

    /// Signed distance and closest point agree, and the Chebyshev disc is inscribed and at
    /// least as large as the disc at the centroid.
    #[test]
    fn distances_and_chebyshev(pts in points(), q in (-2.0..2.0f64, -2.0..2.0f64)) {
        let h = ConvexPolygon::hull(&pts);
        let q = [q.0, q.1];
        let d = h.signed_distance(q).unwrap();
        let c = h.closest_point(q).unwrap();
        if d < 0.0 {
            prop_assert!((dist2(q, c) + d).abs() < 1e-12);
        } else {
            prop_assert_eq!(c, q);
        }
        if h.len() >= 3 {
            let ch = h.chebyshev(Backend::Auto).unwrap();
            prop_assert!((h.signed_distance(ch.center).unwrap() - ch.radius).abs() <= 1e-9);
            let at_centroid = h.signed_distance(h.centroid().unwrap()).unwrap();
            prop_assert!(ch.radius >= at_centroid - 1e-9);
            // Scaling about the Chebyshev centre scales the area.
            prop_assert!((h.scaled(0.5, ch.center).area() - 0.25 * h.area()).abs() <= 1e-12);
        }
    }

    /// Clipping by a half-plane splits the area; intersecting with a box equals clipping
    /// by its four half-planes.
    #[test]
    fn clipping(pts in points(), t in 0.0..std::f64::consts::TAU, b in -1.0..1.0f64) {
        let h = ConvexPolygon::hull(&pts);
        let a = unit_at(t);
        let lo = h.clip_halfplane(a, b);
        let hi = h.clip_halfplane(scale2(a, -1.0), -b);
        prop_assert!((lo.area() + hi.area() - h.area()).abs() <= 1e-12);
        let bx = ConvexPolygon::rectangle([-0.5, -0.3], [0.4, 0.6]);
        let direct = h.clip_halfplane([1.0, 0.0], 0.4).clip_halfplane([-1.0, 0.0], 0.5)
            .clip_halfplane([0.0, 1.0], 0.6).clip_halfplane([0.0, -1.0], 0.3);
        prop_assert!((h.intersection(&bx).area() - direct.area()).abs() <= 1e-12);
    }
}

#[test]
fn hull_keeps_close_but_distinct_vertices() {
    // A vertex 1e-6 m off an edge is real and must stay; one 1e-12 m off is a mid-edge point.
    let h = ConvexPolygon::hull(&[[0.0, 0.0], [1.0, 0.0], [0.5, -1e-6], [1.0, 1.0]]);
    assert_eq!(h.len(), 4);
    let h = ConvexPolygon::hull(&[[0.0, 0.0], [1.0, 0.0], [0.5, -1e-12], [1.0, 1.0]]);
    assert_eq!(h.len(), 3);
    // Points 2 mm apart are two vertices.
    let h = ConvexPolygon::hull(&[[0.0, 0.0], [1.0, 0.0], [1.002, 0.0005], [1.0, 1.0]]);
    assert_eq!(h.len(), 4);
}

#[test]
fn area_and_centroid_of_a_triangle() {
    let t = ConvexPolygon::hull(&[[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]]);
    assert_eq!(t.area(), 4.5);
    let c = t.centroid().unwrap();
    assert!(dist2(c, [1.0, 1.0]) < 1e-15);
    // Inscribed circle of a right isosceles triangle with legs 3: r = 3 / (2 + √2).
    let ch = t.chebyshev(Backend::Auto).unwrap();
    assert!((ch.radius - 3.0 / (2.0 + 2f64.sqrt())).abs() < 1e-12);
}

/// An oracle that fails after `ok` answers: the projection stops with `Failed` and keeps
/// what it found.
struct Failing {
    inner: PolygonOracle,
    ok: usize,
}
impl SupportOracle for Failing {
    fn support(&mut self, a: Vec2) -> Support {
        if self.ok == 0 {
            return Support::Failed;
        }
        self.ok -= 1;
        self.inner.support(a)
    }
}

#[test]
fn failures_and_budgets_are_statuses() {
    let sq = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]];
    let r = project(
        &mut Failing {
            inner: PolygonOracle(sq.clone()),
            ok: 4,
        },
        &ProjectionConfig::default(),
    );
    assert_eq!(r.status, ProjectionStatus::Failed);
    assert_eq!(r.solves, 5);
    assert!(r.inner.len() >= 3);
    let cfg = ProjectionConfig {
        max_solves: 4,
        ..Default::default()
    };
    let r = project(&mut PolygonOracle(sq), &cfg);
    assert_eq!(r.status, ProjectionStatus::MaxSolves);
    assert_eq!(r.solves, 4);
    let r = project(&mut PolygonOracle(Vec::new()), &ProjectionConfig::default());
    assert_eq!(r.status, ProjectionStatus::Empty);
}

/// The 3-D hull: a cube with interior, face and edge points has volume 1 and 8 vertices; a
/// square frustum has the analytic volume; every input point is behind every face, and the
/// faces close up (each directed edge appears once, its reverse once).
#[test]
fn hull3_volumes_and_closure() {
    use legfeas::geometry::convex_hull_3d;
    let mut pts = Vec::new();
    for i in 0..8 {
        pts.push([(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]);
    }
    let mut rng = legfeas::math::SplitMix64(5);
    for _ in 0..200 {
        pts.push([
            rng.uniform(0.0, 1.0),
            rng.uniform(0.0, 1.0),
            rng.uniform(0.0, 1.0),
        ]);
        // On a face and on an edge.
        pts.push([rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0), 1.0]);
        pts.push([0.0, rng.uniform(0.0, 1.0), 0.0]);
    }
    let h = convex_hull_3d(&pts, 1e-9);
    assert!((h.volume - 1.0).abs() < 1e-12, "{}", h.volume);
    assert_eq!(h.vertices.len(), 8);
    // Frustum: squares of side 2 at z = 0 and side 1 at z = 3: V = h/3 (A + √(A B) + B).
    let mut f = Vec::new();
    for (s, z) in [(1.0, 0.0), (0.5, 3.0)] {
        for (x, y) in [(-s, -s), (s, -s), (s, s), (-s, s)] {
            f.push([x, y, z]);
        }
    }
    let hf = convex_hull_3d(&f, 1e-9);
    assert!(
        (hf.volume - 3.0 / 3.0 * (4.0 + 2.0 + 1.0)).abs() < 1e-12,
        "{}",
        hf.volume
    );
    // Random points in a ball: closure and containment.
    let ball: Vec<[f64; 3]> = (0..400)
        .map(|_| loop {
            let p = [
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            ];
            if p.iter().map(|x| x * x).sum::<f64>() <= 1.0 {
                break p;
            }
        })
        .collect();
    let hb = convex_hull_3d(&ball, 1e-9);
    let mut edges = std::collections::BTreeSet::new();
    for f in &hb.faces {
        for k in 0..3 {
            assert!(edges.insert((f[k], f[(k + 1) % 3])), "edge twice");
        }
        let [a, b, c] = [hb.vertices[f[0]], hb.vertices[f[1]], hb.vertices[f[2]]];
        let n = legfeas::math::cross3(legfeas::math::sub3(b, a), legfeas::math::sub3(c, a));
        for p in &ball {
            assert!(legfeas::math::dot3(n, legfeas::math::sub3(*p, a)) <= 1e-12);
        }
    }
    for &(a, b) in &edges {
        assert!(edges.contains(&(b, a)), "open edge");
    }
    let (v, e, fc) = (
        hb.vertices.len() as i64,
        edges.len() as i64 / 2,
        hb.faces.len() as i64,
    );
    assert_eq!(v - e + fc, 2);
    assert!(hb.volume > 0.8 * 4.0 / 3.0 * std::f64::consts::PI && hb.volume < 4.2);
    // Coplanar input: flat, volume 0.
    let flat = convex_hull_3d(&f[..4], 1e-9);
    assert!(flat.flat() && flat.volume == 0.0);
}
