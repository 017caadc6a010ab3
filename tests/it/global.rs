//! Global regions by SIP (Alg. 3) on HyQ, checked by point membership (trunk placed so that
//! the whole-body CoM lands on the point, CoM inside its own local region).

use crate::common::{hyq_model_spec, HYQ_FEET};
use legfeas::feasibility::*;
use legfeas::geometry::ConvexPolygon;
use legfeas::global::*;
use legfeas::math::*;
use legfeas::robot::shipped::shipped;
use legfeas::robot::stance::*;
use legfeas::robot::{Overrides, RobotModel};

const FEET: [[f64; 2]; 4] = HYQ_FEET;

fn spec(payload: f64, legs: usize) -> ModelStanceSpec {
    hyq_model_spec(payload, legs, [0.0, 0.0, 0.58])
}

fn weak_hyq() -> RobotModel {
    let o = Overrides {
        torque_scale: [("kfe".to_string(), 0.35), ("hfe".to_string(), 0.6)].into(),
        ..Default::default()
    };
    shipped("hyq", &o).unwrap().unwrap()
}

/// Every SIP vertex lies on the boundary of the global region: a point 2 mm back towards
/// the default CoM is globally feasible, a point 5 mm beyond it is not. And G ⊆ Y_f.
#[test]
fn sip_vertices_are_on_the_global_boundary() {
    let m = weak_hyq();
    let mut ws = RegionWorkspace::new();
    let cfg = RegionConfig::default();
    let sp = spec(30.0, 4);
    // The thesis's 32 fixed directions.
    let fixed = SipConfig {
        directions: 32,
        max_directions: 32,
        ..Default::default()
    };
    let g = sip(&m, &sp, RegionKind::Feasible, &cfg, &fixed, &mut ws);
    assert_eq!(g.status, GlobalStatus::Ok, "{:?}", g.directions);
    assert_eq!(g.directions.len(), 32);
    let yf = ConvexPolygon::hull(&FEET);
    for d in &g.directions {
        let p = d.point;
        assert!(yf.contains(p, 1e-9));
        let inside = sub2(p, scale2(d.direction, 2e-3));
        let outside = add2(p, scale2(d.direction, 5e-3));
        let mi = membership(&m, &sp, inside, RegionKind::Feasible, &cfg, &mut ws);
        assert!(mi.is_some_and(|x| x >= 0.0), "{d:?}: inside margin {mi:?}");
        let mo = membership(&m, &sp, outside, RegionKind::Feasible, &cfg, &mut ws);
        assert!(mo.is_none_or(|x| x < 0.0), "{d:?}: outside margin {mo:?}");
    }
    assert!(g.area > 0.05 && g.area < yf.area());
}

/// G shrinks as the payload grows; same inputs, same bits.
#[test]
fn sip_shrinks_with_payload_and_is_deterministic() {
    let m = weak_hyq();
    let mut ws = RegionWorkspace::new();
    let cfg = RegionConfig::default();
    let sc = SipConfig {
        directions: 16,
        ..Default::default()
    };
    let a = sip(&m, &spec(10.0, 4), RegionKind::Feasible, &cfg, &sc, &mut ws);
    let b = sip(&m, &spec(40.0, 4), RegionKind::Feasible, &cfg, &sc, &mut ws);
    assert_eq!(a.status, GlobalStatus::Ok);
    assert_eq!(b.status, GlobalStatus::Ok);
    assert!(b.area < a.area, "{} {}", a.area, b.area);
    assert_eq!(
        a,
        sip(
            &m,
            &spec(10.0, 4),
            RegionKind::Feasible,
            &cfg,
            &sc,
            &mut RegionWorkspace::new()
        )
    );
    // Three legs at full torque: a converged, smaller region inside the support triangle.
    let full = shipped("hyq", &Overrides::default()).unwrap().unwrap();
    let t = sip(
        &full,
        &spec(0.0, 3),
        RegionKind::Feasible,
        &cfg,
        &sc,
        &mut ws,
    );
    assert_eq!(t.status, GlobalStatus::Ok, "{:?}", t.directions);
    let tri = ConvexPolygon::hull(&FEET[..3]);
    for v in t.hull.vertices() {
        assert!(tri.contains(*v, 1e-9));
    }
}

/// A trunk placed for a CoM puts the whole-body CoM there.
#[test]
fn trunk_placement_hits_the_com() {
    let m = weak_hyq();
    let sp = spec(20.0, 4);
    let ms = place_trunk(&m, &sp, [0.08, -0.05]).unwrap();
    assert!(dist2([ms.com[0], ms.com[1]], [0.08, -0.05]) < 1e-9);
    assert!(place_trunk(&m, &sp, [1.5, 0.0]).is_none());
}

/// Relative difference of two areas.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.max(b)
}

/// The three methods agree (areas within 2 %) on a 4-stance (weak knees, 30 kg) and a
/// 3-stance (full torque) case; the 1 cm lattice of point memberships (the grid method's
/// samples) is inside each method's region where feasible and outside where not, except
/// within one cell of the boundary; every region lies in the sampling domain `Y_f`.
#[test]
fn grid_voronoi_and_sip_agree() {
    let cases = [
        (weak_hyq(), spec(30.0, 4)),
        (
            shipped("hyq", &Overrides::default()).unwrap().unwrap(),
            spec(0.0, 3),
        ),
    ];
    let cfg = RegionConfig::default();
    let mut ws = RegionWorkspace::new();
    let kind = RegionKind::Feasible;
    for (m, sp) in &cases {
        let h = 0.01;
        let g = grid(m, sp, kind, &cfg, h, &mut ws);
        let v = voronoi(m, sp, kind, &cfg, 300, 0, 0.5, &mut ws);
        let sc = SipConfig {
            directions: 128,
            ..Default::default()
        };
        let s = sip(m, sp, kind, &cfg, &sc, &mut ws);
        for r in [&g, &v, &s] {
            assert_eq!(r.status, GlobalStatus::Ok, "{:?}", r.method);
        }
        // Grid and SIP within 2 %. The refined Voronoi (its boundary bracketed between
        // samples) within 0.5 % of SIP at every seed, from 100 samples and from 4 (the first
        // of them the feasible start: a region the draws miss is not empty); its mean over
        // five seeds within 2 % of the grid.
        let n = sp.contacts.len();
        assert!(
            rel(g.area, s.area) < 0.02,
            "{n} legs: grid {} sip {}",
            g.area,
            s.area
        );
        let seeds: Vec<f64> = (1..5)
            .map(|seed| voronoi(m, sp, kind, &cfg, 100, seed, 0.5, &mut ws).area)
            .chain([v.area])
            .collect();
        let mean = seeds.iter().sum::<f64>() / seeds.len() as f64;
        assert!(
            rel(mean, g.area) < 0.02,
            "{n} legs: voronoi mean {mean} vs grid {}",
            g.area
        );
        for x in &seeds {
            assert!(
                rel(*x, s.area) < 0.005,
                "{n} legs: voronoi {seeds:?} vs sip {}",
                s.area
            );
        }
        for seed in 0..3 {
            let few = voronoi(m, sp, kind, &cfg, 4, seed, 0.5, &mut ws);
            assert_eq!(few.status, GlobalStatus::Ok);
            assert!(
                rel(few.area, s.area) < 0.005,
                "{n} legs, 4 samples: voronoi {} vs sip {}",
                few.area,
                s.area
            );
        }
        assert!(g.counts.feasible > 100 && g.counts.outside > 0);
        // Each method resolves the boundary to its own cell size: h for the grid and SIP (128
        // directions: the chord sag is below h); for Voronoi the diameter of the Voronoi cell
        // the lattice point falls in.
        let vpts: Vec<Vec2> = v.samples.iter().map(|(c, _)| *c).collect();
        let radius: Vec<f64> = voronoi_cells(&v.domain, &vpts)
            .iter()
            .zip(&vpts)
            .map(|(cell, p)| {
                cell.vertices()
                    .iter()
                    .map(|q| dist2(*q, *p))
                    .fold(0.0, f64::max)
            })
            .collect();
        let voronoi_tol = |c: Vec2| {
            let k = (0..vpts.len())
                .min_by(|&i, &j| dist2(vpts[i], c).total_cmp(&dist2(vpts[j], c)))
                .unwrap();
            2.0 * radius[k]
        };
        for r in [&g, &v, &s] {
            for p in r.hull.vertices() {
                assert!(
                    g.domain.contains(*p, 1e-9),
                    "{:?}: {p:?} outside Y_f",
                    r.method
                );
            }
            let (mut checked, mut pockets, mut depth) = (0, 0, 0.0f64);
            for (c, o) in &g.samples {
                let tol = match r.method {
                    GlobalMethod::Voronoi { .. } => voronoi_tol(*c),
                    _ => h,
                };
                let d = r.hull.signed_distance(*c).unwrap();
                if d > tol {
                    checked += 1;
                    if *o != SampleOutcome::Feasible {
                        pockets += 1;
                        depth = depth.max(d);
                    }
                } else if d < -tol {
                    assert_ne!(*o, SampleOutcome::Feasible, "{:?} at {c:?}", r.method);
                    checked += 1;
                }
            }
            // The feasible set need not be convex: near the corners of the 4-stance case its
            // boundary bends inwards, and the hull (the thesis's G) claims a few lattice points
            // up to 1.4 cm deep that are not feasible. Bound them.
            assert!(
                pockets * 200 <= checked && depth < 0.02,
                "{:?}: {pockets} of {checked} claimed points infeasible, {depth} m deep",
                r.method
            );
            assert!(checked > g.samples.len() / 3, "{:?}: {checked}", r.method);
        }
    }
}

/// The Voronoi result is the same bit for bit on 1 and 2 threads (and so is the grid's).
#[test]
fn sampled_methods_are_deterministic_across_threads() {
    let m = weak_hyq();
    let sp = spec(30.0, 4);
    let cfg = RegionConfig::default();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut ws = RegionWorkspace::new();
            (
                voronoi(&m, &sp, RegionKind::Feasible, &cfg, 120, 3, 0.5, &mut ws),
                grid(&m, &sp, RegionKind::Feasible, &cfg, 0.03, &mut ws),
            )
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a, b);
    let bits = |p: &ConvexPolygon| -> Vec<u64> {
        p.vertices()
            .iter()
            .flat_map(|v| [v[0].to_bits(), v[1].to_bits()])
            .collect()
    };
    assert_eq!(bits(&a.0.hull), bits(&b.0.hull));
    // Another seed gives other samples.
    let mut ws = RegionWorkspace::new();
    let c = voronoi(&m, &sp, RegionKind::Feasible, &cfg, 120, 4, 0.5, &mut ws);
    assert_ne!(c.samples, a.0.samples);
}

/// Voronoi cells tile the domain: disjoint, their areas sum to the domain's, each contains
/// its own sample and every point of it is nearer its sample than any other.
#[test]
fn voronoi_cells_tile_the_domain() {
    let domain = ConvexPolygon::hull(&FEET);
    let mut rng = SplitMix64(11);
    let pts: Vec<Vec2> = (0..150)
        .map(|_| loop {
            let c = [rng.uniform(-0.4, 0.4), rng.uniform(-0.35, 0.35)];
            if domain.contains(c, 0.0) {
                break c;
            }
        })
        .collect();
    let cells = voronoi_cells(&domain, &pts);
    let total: f64 = cells.iter().map(|c| c.area()).sum();
    assert!(
        (total - domain.area()).abs() < 1e-9 * domain.area(),
        "{total}"
    );
    for (i, (c, p)) in cells.iter().zip(&pts).enumerate() {
        assert!(c.contains(*p, 1e-12));
        for v in c.vertices() {
            let own = dist2(*v, *p);
            let best = pts
                .iter()
                .map(|q| dist2(*v, *q))
                .fold(f64::INFINITY, f64::min);
            assert!(own <= best + 1e-9, "cell {i} vertex {v:?}");
        }
    }
}

/// A slice where every foothold is out of reach says so; the volume over reachable heights is
/// positive and its slices shrink towards the leg's limits.
#[test]
fn volume_over_heights() {
    let m = weak_hyq();
    let sp = spec(30.0, 4);
    let cfg = RegionConfig::default();
    let mut ws = RegionWorkspace::new();
    let heights = [0.45, 0.5, 0.55, 0.6, 0.65, 0.9];
    let vol = volume(
        &m,
        &sp,
        RegionKind::Feasible,
        &cfg,
        &GlobalMethod::Sip(SipConfig::default()),
        &heights,
        &mut ws,
    );
    assert_eq!(vol.slices.len(), heights.len());
    let last = vol.slices.last().unwrap();
    assert_eq!(last.status, SliceStatus::IkFailure);
    assert_eq!(last.region.area, 0.0);
    assert!(last.singular_ratio.is_none());
    for s in &vol.slices[..5] {
        assert_eq!(s.status, SliceStatus::Ok, "{}", s.height);
        assert!(s.region.area > 0.01);
        assert!(s.singular_ratio.unwrap() > 1e-3);
    }
    // The hull of the stacked slices holds at least the prismatoid between consecutive slices
    // and at most the prisms of the larger one.
    let loft: f64 = vol.slices[..5]
        .windows(2)
        .map(|w| {
            let (a, b) = (&w[0].region.hull, &w[1].region.hull);
            let mid = ConvexPolygon::hull(
                &a.vertices()
                    .iter()
                    .flat_map(|p| {
                        b.vertices()
                            .iter()
                            .map(move |q| [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])])
                    })
                    .collect::<Vec<_>>(),
            );
            (w[1].height - w[0].height) * (a.area() + 4.0 * mid.area() + b.area()) / 6.0
        })
        .sum();
    let prisms: f64 = vol.slices[..5]
        .windows(2)
        .map(|w| (w[1].height - w[0].height) * w[0].region.hull_area.max(w[1].region.hull_area))
        .sum();
    assert!(
        vol.hull_volume >= loft * (1.0 - 1e-9),
        "{} < {loft}",
        vol.hull_volume
    );
    assert!(vol.hull_volume <= prisms, "{} > {prisms}", vol.hull_volume);
    // The volume of the true slices (the trapezoid rule over every height, the last slice's
    // area 0) is below the prisms of the larger hull of each pair, and inside its bounds.
    let all_prisms: f64 = vol
        .slices
        .windows(2)
        .map(|w| (w[1].height - w[0].height) * w[0].region.hull_area.max(w[1].region.hull_area))
        .sum();
    assert!(vol.volume <= all_prisms, "{} > {all_prisms}", vol.volume);
    assert!(vol.volume_inner <= vol.volume * (1.0 + 1e-12) && vol.volume <= vol.volume_outer);
}

/// The ladder (thesis Fig. 5-10) with the G1 humanoid: feet unilateral on a rung, hands
/// bilateral on a higher one, 6- and 7-joint limbs (H-form force polytopes, redundant IK).
/// Every slice below the reach is traced (the slice at 0.65 m is checked against a flood fill
/// in `global_bounds::g1_ladder_against_its_component`), the region vanishes where the
/// legs run out of reach, the legs straighten towards it (the singular ratio falls), and the
/// volume lies between the stacked prismatoids and prisms.
#[test]
fn humanoid_ladder_volume() {
    let text =
        std::fs::read_to_string(crate::common::repo().join("jobs/g1_ladder_volume.json")).unwrap();
    let legfeas::eval::Problem::Volume(p) = legfeas::eval::parse(&text).unwrap() else {
        panic!("not a volume")
    };
    let heights: Vec<f64> = p.heights.iter().step_by(3).copied().collect(); // 0.5 … 0.8
    let mut ws = RegionWorkspace::new();
    let (m, kind, cfg) = (&p.base.model, p.base.kind, &p.base.config);
    let vol = volume(m, &p.base.spec, kind, cfg, &p.method, &heights, &mut ws);
    let n = vol.slices.len();
    assert_eq!(vol.slices[n - 1].status, SliceStatus::IkFailure);
    let ok = &vol.slices[..n - 1];
    let mut last_ratio = f64::INFINITY;
    for s in ok.iter().skip(2) {
        assert_eq!(s.status, SliceStatus::Ok, "{}", s.height);
        assert!(s.region.area > 0.05);
        let r = s.singular_ratio.unwrap();
        assert!(r < last_ratio, "{} {r}", s.height);
        last_ratio = r;
    }
    let pairs = ok.windows(2);
    let prisms: f64 = pairs
        .clone()
        .map(|w| (w[1].height - w[0].height) * w[0].region.hull_area.max(w[1].region.hull_area))
        .sum();
    assert!(
        vol.hull_volume > 0.0 && vol.hull_volume <= prisms,
        "{} {prisms}",
        vol.hull_volume
    );
    let v = vol.volume * (1.0 + 1e-12);
    assert!(vol.volume > 0.0 && vol.volume_inner <= v && vol.volume <= vol.volume_outer);
}

/// The reachable region (kinematics only) contains the global feasible region: every vertex
/// of G (SIP, 64 directions; the weak HyQ with 30 kg on 4 legs, the nominal HyQ on 3 and 4
/// legs) lies inside it, and it is larger. Each of its boundary points is reachable (the
/// trunk is placed with the CoM there) and a point 5 mm farther along its ray is not.
#[test]
fn reachable_region_contains_the_global_region() {
    use legfeas::analysis::reachable::{reachable_region, RayStatus, ReachSettings};
    let s = ReachSettings {
        directions: 128,
        ..ReachSettings::default()
    };
    let mut ws = RegionWorkspace::new();
    let cfg = RegionConfig::default();
    let sip64 = SipConfig {
        directions: 64,
        ..SipConfig::default()
    };
    let nominal = shipped("hyq", &Overrides::default()).unwrap().unwrap();
    for (m, sp) in [
        (weak_hyq(), spec(30.0, 4)),
        (nominal.clone(), spec(0.0, 3)),
        (nominal, spec(0.0, 4)),
    ] {
        let r = reachable_region(&m, &sp, &s);
        assert_eq!(r.status, "ok", "{:?}", r.rays);
        for ray in &r.rays {
            assert_eq!(ray.status, RayStatus::Converged);
            assert!(place_trunk(&m, &sp, ray.point).is_some(), "{ray:?}");
            let beyond = add2(ray.point, scale2(ray.direction, 5e-3));
            assert!(place_trunk(&m, &sp, beyond).is_none(), "{ray:?}");
        }
        let g = sip(&m, &sp, RegionKind::Feasible, &cfg, &sip64, &mut ws);
        assert!(g.area > 0.0);
        // Both polygons are inscribed in their sets (the chords between boundary points cut
        // the corners): a vertex of G may sit outside the reachable polygon by at most the
        // chord's sagitta, but it is always reachable.
        let worst = g
            .hull
            .vertices()
            .iter()
            .map(|v| r.polygon.signed_distance(*v).unwrap())
            .fold(f64::INFINITY, f64::min);
        assert!(
            worst > -5e-4,
            "a G vertex {worst} m outside the reachable region"
        );
        // Reachable: a vertex at the kinematic limit is the feasible end of its ray's
        // bracket, placed there from the ray's last placement; IK from the default pose finds
        // a pose within 1 mm of it, towards the start.
        let c0 = g.center.unwrap();
        for v in g.hull.vertices() {
            let u = scale2(sub2(c0, *v), 1.0 / dist2(c0, *v));
            assert!(
                (0..=10)
                    .any(|i| place_trunk(&m, &sp, add2(*v, scale2(u, 1e-4 * i as f64))).is_some()),
                "G vertex {v:?} unreachable"
            );
        }
        assert!(r.polygon.area() > g.area);
    }
}
