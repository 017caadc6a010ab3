//! Physical invariants of the friction, actuation and feasible regions: analytic cases,
//! inclusions, monotonicity, point-feasibility certificates and a direct LP, with property
//! tests over random stances.

use crate::common::*;
use legfeas::feasibility::*;
use legfeas::geometry::{ConvexPolygon, ProjectionMethod};
use legfeas::math::*;
use proptest::prelude::*;

const KINDS: [RegionKind; 3] = [
    RegionKind::Friction,
    RegionKind::Actuation,
    RegionKind::Feasible,
];

/// Coplanar flat feet, friction only: the region is exactly the convex hull of the feet
/// (Bretl & Lall's support polygon), whatever the mass and μ > 0.
#[test]
fn flat_feet_give_the_support_polygon() {
    let feet = [
        [0.36, 0.21],
        [0.36, -0.21],
        [-0.36, 0.21],
        [-0.36, -0.21],
        [0.0, 0.3],
    ];
    let hull = ConvexPolygon::hull(&feet);
    for (mass, mu) in [(90.0, 0.5), (5.0, 0.05), (300.0, 1.2)] {
        let r = region(&flat_stance(mass, &feet, mu), RegionKind::Friction);
        assert_eq!(r.status, RegionStatus::Ok);
        assert!(r.polygon.hausdorff(&hull) < 1e-9, "{:?}", r.polygon);
        assert_eq!(r.polygon.len(), hull.len());
    }
}

/// The closed form of the friction region on coplanar flat contacts (the support polygon,
/// no solve) against the program solved two other ways — by Clarabel, and by the thesis's
/// iterative projection on the simplex — over random feet, masses, μ and pyramids; and a
/// stance on tall steps, where friction couples move the CoM beyond the hull, is left to the
/// program (its region is larger than the hull).
#[test]
fn support_polygon_closed_form_matches_the_program() {
    let mut rng = SplitMix64(7);
    let mut iterative = tight();
    iterative.projection.method = ProjectionMethod::Iterative;
    for case in 0..40 {
        let n = 3 + case % 4;
        let xy: Vec<Vec2> = (0..n)
            .map(|_| [rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4)])
            .collect();
        let mut s = flat_stance(rng.uniform(5.0, 300.0), &xy, rng.uniform(0.05, 1.2));
        let z = rng.uniform(-0.3, 0.3);
        for c in &mut s.contacts {
            c.position[2] = z;
        }
        s.friction = match case % 3 {
            0 => FrictionModel::PyramidOuter { edges: 4 },
            1 => FrictionModel::PyramidInner { edges: 8 },
            _ => FrictionModel::PyramidOuter { edges: 6 },
        };
        let hull = ConvexPolygon::hull(&xy);
        let fast = region(&s, RegionKind::Friction);
        assert_eq!(fast.status, RegionStatus::Ok);
        assert_eq!(fast.solves, 0, "case {case}: the closed form");
        assert!(fast.polygon.hausdorff(&hull) < 1e-12);
        for cfg in [tight_clarabel(), iterative] {
            let r = region_with(&s, RegionKind::Friction, &cfg);
            assert_eq!(r.status, RegionStatus::Ok);
            assert!(r.solves > 0);
            let gap = r.polygon.hausdorff(&fast.polygon);
            assert!(gap < 1e-6, "case {case} {:?}: {gap}", cfg.backend);
        }
    }
    // Front feet 1.2 m up (a wall's ledge), μ 1: pushing the front feet back and the hind feet
    // forward with a force F adds 1.2 F / (m g) to the CoM's reach, more than the 0.6 F the
    // weight moved onto the hind feet costs: the CoM may stand ahead of the front feet.
    let mut s = flat_stance(
        80.0,
        &[[0.3, 0.2], [0.3, -0.2], [-0.3, 0.2], [-0.3, -0.2]],
        1.0,
    );
    s.contacts[0].position[2] = 1.2;
    s.contacts[1].position[2] = 1.2;
    let r = region(&s, RegionKind::Friction);
    assert!(r.solves > 0);
    let hull_area = 0.6 * 0.4;
    assert!(
        r.area > hull_area * 1.05,
        "{} vs the hull's {hull_area}",
        r.area
    );
}

/// Feet on steps with vertical normals: still the hull of the feet's xy.
#[test]
fn steps_with_vertical_normals_give_the_support_polygon() {
    let mut s = flat_stance(
        80.0,
        &[[0.3, 0.2], [0.35, -0.2], [-0.3, 0.25], [-0.3, -0.2]],
        0.6,
    );
    for (c, z) in s.contacts.iter_mut().zip([0.2, -0.1, 0.05, 0.4]) {
        c.position[2] = z;
    }
    let xy: Vec<Vec2> = s
        .contacts
        .iter()
        .map(|c| [c.position[0], c.position[1]])
        .collect();
    let r = region(&s, RegionKind::Friction);
    assert!(r.polygon.hausdorff(&ConvexPolygon::hull(&xy)) < 1e-9);
}

/// A horizontal push `F_x` at CoM height `h` shifts the support polygon by `−h F_x / (m g)`
/// (moment balance about the contact plane), as long as friction can carry the push.
#[test]
fn horizontal_push_shifts_the_region() {
    let feet = [[0.3, 0.2], [0.3, -0.2], [-0.3, 0.2], [-0.3, -0.2]];
    let mut s = flat_stance(50.0, &feet, 0.8);
    let (fx, h) = (60.0, 0.5);
    s.external_force = [fx, 0.0, 0.0];
    s.com_height = h;
    let shift = -h * fx / (50.0 * STANDARD_GRAVITY);
    let expected = ConvexPolygon::hull(&feet.map(|p| [p[0] + shift, p[1]]));
    let r = region(&s, RegionKind::Friction);
    assert!(r.polygon.hausdorff(&expected) < 1e-9, "{:?}", r.polygon);
    // A push beyond μ m g cannot be carried: empty.
    s.external_force = [0.81 * 50.0 * STANDARD_GRAVITY, 0.0, 0.0];
    assert_eq!(region(&s, RegionKind::Friction).status, RegionStatus::Empty);
}

/// Rotating the whole stance by 180° about the vertical (the point reflection of the plane)
/// reflects every region. Four-edge pyramids are symmetric under that rotation.
#[test]
fn point_reflection_reflects_the_region() {
    for base in [hyq4(), hyq3()] {
        let mut refl = base.clone();
        for c in &mut refl.contacts {
            c.position = [-c.position[0], -c.position[1], c.position[2]];
            c.normal = [-c.normal[0], -c.normal[1], c.normal[2]];
            if let Some(a) = &mut c.actuation {
                for col in &mut a.columns {
                    *col = [-col[0], -col[1], col[2]];
                }
            }
        }
        for kind in KINDS {
            let a = region(&base, kind).polygon;
            let b = region(&refl, kind).polygon;
            let minus_a = ConvexPolygon::hull(
                &a.vertices()
                    .iter()
                    .map(|p| [-p[0], -p[1]])
                    .collect::<Vec<_>>(),
            );
            assert!(b.hausdorff(&minus_a) < 1e-8, "{kind:?}");
        }
    }
}

/// Eq. 5-18: `Y_fa ⊆ Y_f ∩ Y_a`, and on HyQ strictly smaller than the friction region.
#[test]
fn feasible_region_lies_in_both() {
    for s in [hyq4(), hyq3()] {
        let f = region(&s, RegionKind::Friction).polygon;
        let a = region(&s, RegionKind::Actuation).polygon;
        let fa = region(&s, RegionKind::Feasible).polygon;
        let both = f.intersection(&a);
        for v in fa.vertices() {
            assert!(both.contains(*v, 1e-9), "{v:?}");
        }
        assert!(fa.area() < f.area() - 1e-3);
    }
}

/// Lowering μ or a torque limit, or adding payload, never enlarges a region.
#[test]
fn tighter_limits_never_enlarge() {
    let base = hyq4();
    for kind in KINDS {
        let r0 = region(&base, kind).polygon;
        let mut lower_mu = base.clone();
        for c in &mut lower_mu.contacts {
            c.mu *= 0.5;
        }
        let mut lower_tau = base.clone();
        for c in &mut lower_tau.contacts {
            let a = c.actuation.as_mut().unwrap();
            a.torque_max[2] *= 0.7;
            a.torque_min[2] *= 0.7;
        }
        let mut heavier = base.clone();
        heavier.mass *= 1.3;
        for s in [lower_mu, lower_tau, heavier] {
            let r = region(&s, kind).polygon;
            for v in r.vertices() {
                assert!(r0.contains(*v, 1e-9), "{kind:?}: {v:?} outside");
            }
        }
    }
}

/// Point-feasibility certificates: every vertex is feasible (simplex, the exact vertex) and
/// points 1e-6 m beyond each outer edge are infeasible (simplex). Clarabel, an independent
/// solver, must not contradict at points 1e-6 m inside and 1e-4 m outside; so close to the
/// boundary it sometimes gives no verdict (`NumericalError`), which is not counted, but at
/// least half of its answers must be verdicts.
fn certify(s: &Stance, kind: RegionKind, r: &RegionOutcome) -> Result<(), String> {
    let poly = &r.polygon;
    let c = poly.centroid().unwrap();
    let ip = RegionConfig {
        backend: Backend::Clarabel,
        ..RegionConfig::default()
    };
    let mut ws = RegionWorkspace::new();
    let (mut asked, mut answered) = (0, 0);
    let mut clarabel_says = |p: Vec2, want: bool| -> Result<(), String> {
        asked += 1;
        match is_feasible(s, kind, p, &ip, &mut ws) {
            Some(v) if v != want => Err(format!("clarabel: {p:?} feasible = {v}")),
            Some(_) => {
                answered += 1;
                Ok(())
            }
            None => Ok(()),
        }
    };
    for v in poly.vertices() {
        if !feasible_at(s, kind, *v, Backend::Auto) {
            return Err(format!("vertex {v:?} infeasible"));
        }
        let inward = normalize2(sub2(c, *v), 1e-12).map_or(*v, |d| add2(*v, scale2(d, 1e-6)));
        clarabel_says(inward, true)?;
    }
    let outer = if r.outer.len() >= 3 { &r.outer } else { poly };
    for (a, b) in outer.halfplanes() {
        // The point of the outer edge's line closest to the region centroid, pushed out.
        let at = |d: f64| add2(c, scale2(a, b - dot2(a, c) + d));
        if feasible_at(s, kind, at(1e-6), Backend::Auto) {
            return Err(format!("{:?} (outside) feasible", at(1e-6)));
        }
        clarabel_says(at(1e-4), false)?;
    }
    if 2 * answered < asked {
        return Err(format!("clarabel answered only {answered} of {asked}"));
    }
    Ok(())
}

#[test]
fn hyq_regions_are_certified() {
    for s in [hyq4(), hyq3()] {
        for kind in KINDS {
            let r = region(&s, kind);
            assert_eq!(r.status, RegionStatus::Ok);
            certify(&s, kind, &r).unwrap();
        }
    }
}

/// The support function of the result matches a direct LP (Clarabel, fresh problem per
/// direction) in 64 directions.
#[test]
fn support_matches_a_direct_lp() {
    for s in [hyq4(), hyq3()] {
        for kind in KINDS {
            let r = region(&s, kind);
            let direct = region_with(&s, kind, &tight_clarabel());
            let gap = support_gap(&r.polygon, &direct.polygon, 64);
            assert!(gap < 1e-6, "{kind:?}: {gap}");
        }
    }
}

fn tight_clarabel() -> RegionConfig {
    RegionConfig {
        backend: Backend::Clarabel,
        ..tight()
    }
}

/// The friction region of HyQ's three-leg stance with tilted normals and μ = 0.4 (a curved
/// boundary under the cone model) for friction model `m`.
fn tilted_friction_region(m: FrictionModel) -> RegionOutcome {
    let mut s = hyq3();
    for (c, n) in s
        .contacts
        .iter_mut()
        .zip([[0.3, 0.0, 1.0], [0.0, -0.4, 1.0], [-0.2, 0.2, 1.0]])
    {
        c.normal = scale3(n, 1.0 / norm3(n));
        c.mu = 0.4;
    }
    s.friction = m;
    region(&s, RegionKind::Friction)
}

/// The exact cone lies between the inscribed and the circumscribed pyramids, and both
/// pyramids converge to it as the number of edges grows.
#[test]
fn cone_lies_between_the_pyramids() {
    let with = tilted_friction_region;
    let cone = with(FrictionModel::Cone);
    assert!(matches!(cone.status, RegionStatus::Ok), "{:?}", cone.status);
    let mut gaps = Vec::new();
    for edges in [4, 8, 32] {
        let inner = with(FrictionModel::PyramidInner { edges }).polygon;
        let outer = with(FrictionModel::PyramidOuter { edges }).polygon;
        for v in inner.vertices() {
            assert!(
                cone.polygon.contains(*v, 3e-5),
                "inner pyramid {edges}: {v:?}"
            );
        }
        for v in cone.polygon.vertices() {
            assert!(outer.contains(*v, 1e-7), "outer pyramid {edges}: {v:?}");
        }
        gaps.push(support_gap(&inner, &outer, 64));
    }
    // The pyramids close in on the cone as 1/n² (measured: 0.11, 0.034, 0.0022 m).
    assert!(
        gaps[1] < gaps[0] / 3.0 && gaps[2] < gaps[1] / 10.0 && gaps[2] < 5e-3,
        "{gaps:?}"
    );
}

/// Default tolerances on a curved (cone) boundary: within 0.5 mm of the exact region, which
/// is bracketed by the 256-edge inscribed and circumscribed pyramids (exact polygons, ~3e-5 m
/// apart).
#[test]
fn cone_accuracy_with_default_tolerances() {
    let with = tilted_friction_region;
    let cone = with(FrictionModel::Cone);
    assert_eq!(cone.status, RegionStatus::Ok);
    let inner = with(FrictionModel::PyramidInner { edges: 256 }).polygon;
    let outer = with(FrictionModel::PyramidOuter { edges: 256 }).polygon;
    assert!(support_gap(&inner, &outer, 256) < 1e-4);
    assert!(
        cone.polygon.hausdorff(&inner) < 5e-4,
        "{}",
        cone.polygon.hausdorff(&inner)
    );
    for v in cone.polygon.vertices() {
        assert!(outer.contains(*v, 1e-7));
    }
}

/// A solve budget that is too small ends as `max_solves`, with a valid inner polygon.
#[test]
fn solve_budget_is_a_status() {
    let mut cfg = RegionConfig::default();
    cfg.projection.max_solves = 6;
    let r = region_with(&hyq4(), RegionKind::Feasible, &cfg);
    assert_eq!(r.status, RegionStatus::MaxSolves);
    assert_eq!(r.solves, 6);
    certify(&hyq4(), RegionKind::Feasible, &r).unwrap();
}

/// One contact: a point (under the foot); two contacts: the segment between them.
#[test]
fn degenerate_regions() {
    let r = region(&flat_stance(10.0, &[[0.1, 0.2]], 0.5), RegionKind::Friction);
    assert_eq!(r.status, RegionStatus::Degenerate);
    assert_eq!(r.polygon.len(), 1);
    assert!(dist2(r.polygon.vertices()[0], [0.1, 0.2]) < 1e-9);
    let r = region(
        &flat_stance(10.0, &[[0.1, 0.2], [-0.3, 0.0]], 0.5),
        RegionKind::Friction,
    );
    assert_eq!(r.status, RegionStatus::Degenerate);
    assert_eq!(r.polygon.len(), 2);
    let seg = ConvexPolygon::hull(&[[0.1, 0.2], [-0.3, 0.0]]);
    assert!(r.polygon.hausdorff(&seg) < 1e-9);
}

/// Torque limits too small for the weight: no CoM position works.
#[test]
fn overloaded_robot_is_empty() {
    let mut s = hyq4();
    s.mass = 2000.0;
    let r = region(&s, RegionKind::Feasible);
    assert_eq!(r.status, RegionStatus::Empty);
    assert!(r.polygon.is_empty());
}

/// A chimney: two opposing walls, feet pressed sideways; the region is unbounded along the
/// walls. With μ = 1 on walls normal to ±y, the robot can slide its CoM anywhere in x.
#[test]
fn chimney_is_unbounded_along_the_walls() {
    let mut s = Stance::new(60.0, Vec::new());
    for (p, n) in [
        ([0.3, 0.4, 0.5], [0.0, -1.0, 0.0]),
        ([-0.3, 0.4, 0.5], [0.0, -1.0, 0.0]),
        ([0.3, -0.4, 0.5], [0.0, 1.0, 0.0]),
        ([-0.3, -0.4, 0.5], [0.0, 1.0, 0.0]),
    ] {
        let mut c = Contact::flat(p, 1.0);
        c.normal = n;
        s.contacts.push(c);
    }
    let r = region(&s, RegionKind::Friction);
    assert_eq!(r.status, RegionStatus::Unbounded);
    // Squeezing harder carries any moment: the whole plane.
    assert_eq!(r.rays.len(), 4, "{:?}", r.rays);
    // The clipped region is the whole default clip box.
    assert!((r.area - 100.0).abs() < 1e-6, "{}", r.area);
}

/// The ladder of the reference data: rays at ±29.4° about +x (checked against the shared
/// reference in `reference`), and a tighter clip box gives the same rays.
#[test]
fn ladder_rays_do_not_depend_on_the_clip_box() {
    let p = reference_problem("shared", "friction_ladder4_mu10");
    let mut cfg = RegionConfig::default();
    let a = region_with(&p.stance, p.kind, &cfg);
    cfg.clip_half_width = 2.0;
    let b = region_with(&p.stance, p.kind, &cfg);
    assert_eq!(a.status, RegionStatus::Unbounded);
    assert_eq!(a.rays.len(), 2);
    for (x, y) in a.rays.iter().zip(&b.rays) {
        assert!(dist2(*x, *y) < 1e-9);
    }
    assert!(a.area > b.area);
}

/// The same input gives bit-identical output, with a fresh or a reused workspace.
#[test]
fn deterministic() {
    let mut ws = RegionWorkspace::new();
    let s = hyq4();
    let cfg = RegionConfig::default();
    let a = compute_region(&s, RegionKind::Feasible, &cfg, &mut ws);
    let _ = compute_region(&hyq3(), RegionKind::Actuation, &cfg, &mut ws);
    let b = compute_region(&s, RegionKind::Feasible, &cfg, &mut ws);
    let c = compute_region(&s, RegionKind::Feasible, &cfg, &mut RegionWorkspace::new());
    assert_eq!(a, b);
    assert_eq!(a, c);
}

/// Both refinement orders give the same polygon on a polyhedral region.
#[test]
fn refinement_orders_agree() {
    let mut cfg = tight();
    let a = region_with(&hyq4(), RegionKind::Feasible, &cfg);
    cfg.projection.order = legfeas::geometry::RefineOrder::LargestCap;
    let b = region_with(&hyq4(), RegionKind::Feasible, &cfg);
    assert!(a.polygon.hausdorff(&b.polygon) < 1e-9);
    assert_eq!(a.polygon.len(), b.polygon.len());
}

/// A random stance around HyQ's: feet displaced, on steps, tilted normals, random μ and
/// torque limits, optional push. `squeeze` pulls the feet together towards a segment (a
/// near-degenerate stance).
fn random_stance() -> impl Strategy<Value = Stance> {
    (
        prop::collection::vec(
            (
                -0.1..0.1f64,
                -0.1..0.1f64,
                -0.1..0.1f64,
                -0.3..0.3f64,
                -0.3..0.3f64,
            ),
            4,
        ),
        3usize..=4,
        0.2..1.0f64,
        0.3..1.5f64,
        prop::bool::weighted(0.2),
        (-20.0..20.0f64, -20.0..20.0f64),
    )
        .prop_map(|(d, nc, mu, tscale, squeeze, push)| {
            let mut s = hyq4();
            for (c, (dx, dy, dz, nx, ny)) in s.contacts.iter_mut().zip(d) {
                c.position[0] += dx;
                c.position[1] = if squeeze {
                    c.position[1] * 1e-4
                } else {
                    c.position[1] + dy
                };
                c.position[2] += dz;
                let n = [nx, ny, 1.0];
                c.normal = scale3(n, 1.0 / norm3(n));
                c.mu = mu;
                let a = c.actuation.as_mut().unwrap();
                for t in a.torque_max.iter_mut().chain(a.torque_min.iter_mut()) {
                    *t *= tscale;
                }
            }
            s.contacts.truncate(nc);
            s.external_force = [push.0, push.1, 0.0];
            s.com_height = 0.5;
            s
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn random_stances_are_certified(s in random_stance()) {
        for kind in KINDS {
            let r = region(&s, kind);
            match r.status {
                RegionStatus::Ok => {
                    prop_assert!(r.polygon.check(1e-12).is_ok());
                    if let Err(e) = certify(&s, kind, &r) {
                        return Err(TestCaseError::fail(format!("{kind:?}: {e}")));
                    }
                }
                RegionStatus::Empty => {
                    // Confirmed by Clarabel at the contacts' centroid and a few other points
                    // is not a proof; check the Clarabel projection is empty too.
                    let c = region_with(&s, kind, &clarabel());
                    prop_assert_eq!(c.status, RegionStatus::Empty);
                }
                RegionStatus::Degenerate => {
                    for v in r.polygon.vertices() {
                        prop_assert!(feasible_at(&s, kind, *v, Backend::Auto));
                    }
                }
                other => return Err(TestCaseError::fail(format!("{kind:?}: status {other:?}"))),
            }
        }
        // Y_fa ⊆ Y_f ∩ Y_a ⊆ outer(Y_f) ∩ outer(Y_a): rigorous whatever the tolerances.
        let outer = |k| {
            let r = region(&s, k);
            if r.outer.len() >= 3 { r.outer } else { r.polygon }
        };
        let both = outer(RegionKind::Friction).intersection(&outer(RegionKind::Actuation));
        for v in region(&s, RegionKind::Feasible).polygon.vertices() {
            prop_assert!(both.contains(*v, 1e-8), "{:?} outside {:?}", v, both);
        }
    }

    /// The parametric sweep (the default on the simplex) and the iterative projection to
    /// ~1e-9 m — two algorithms over the same program — give the same region: the sweep's
    /// polygon contains the iterative inner polygon and lies in its outer polygon (to 1e-8 m:
    /// on a nearly straight edge the sweep can pass over a vertex that bulges ~1e-9 m out of
    /// it, when its range of directions is below the angle resolution), their areas agree,
    /// and the statuses match.
    #[test]
    fn parametric_sweep_matches_the_iterative_projection(
        s in random_stance(),
        edges in prop::sample::select(vec![4usize, 8]),
    ) {
        let mut s = s;
        s.friction = FrictionModel::PyramidOuter { edges };
        let mut iterative = tight();
        iterative.projection.method = ProjectionMethod::Iterative;
        for kind in KINDS {
            let a = region(&s, kind);
            let b = region_with(&s, kind, &iterative);
            prop_assert_eq!(a.status, b.status, "{:?}", kind);
            if a.status != RegionStatus::Ok {
                continue;
            }
            prop_assert_eq!(a.method, ProjectionMethod::Parametric, "{:?}", kind);
            prop_assert_eq!(a.polygon.clone(), a.outer.clone());
            for v in b.polygon.vertices() {
                prop_assert!(a.polygon.contains(*v, 1e-8), "{:?}: inner {:?} outside", kind, v);
            }
            for v in a.polygon.vertices() {
                prop_assert!(b.outer.contains(*v, 1e-8), "{:?}: {:?} beyond outer", kind, v);
            }
            prop_assert!(
                b.area - 1e-9 <= a.area && a.area <= b.outer_area + 1e-9,
                "{:?}: {} not in [{}, {}]", kind, a.area, b.area, b.outer_area
            );
        }
    }

    /// The simplex path (the exact polygon of the parametric sweep) and the Clarabel path
    /// to 1e-7 m (an interior-point solver, the iterative projection) give the same region.
    /// With Clarabel's default tolerances the comparison would measure their approximation:
    /// the area gap can stop the projection while a thin region is still 1.5e-4 m short.
    #[test]
    fn backends_agree(s in random_stance()) {
        let mut fine = clarabel();
        fine.projection.area_abs = 1e-12;
        fine.projection.area_rel = 0.0;
        fine.projection.distance = 1e-7;
        fine.projection.max_solves = 2000;
        for kind in KINDS {
            let a = region(&s, kind);
            let b = region_with(&s, kind, &fine);
            prop_assert_eq!(a.status == RegionStatus::Empty, b.status == RegionStatus::Empty);
            if a.status == RegionStatus::Ok && b.status == RegionStatus::Ok {
                let gap = support_gap(&a.polygon, &b.polygon, 64);
                prop_assert!(gap < 1e-6, "{:?}: {}", kind, gap);
            }
        }
    }
}
