//! Wrench polytopes (thesis Ch. 4) on HyQ with force-polytope legs, checked by LP
//! certificates, support functions, a second formulation of the feasibility factor and the
//! feasible region of the same stance.

use legfeas::eval::{parse, Problem};
use legfeas::feasibility::*;
use legfeas::lp::simplex::Simplex;
use legfeas::lp::{Backend, LpSolver, LpStatus, Program};
use legfeas::math::*;
use legfeas::wrench::*;

/// The HyQ four-leg stance of `jobs/hyq_feasible.json` (raw Jacobians and torque limits).
fn hyq() -> Stance {
    let text =
        std::fs::read_to_string(crate::common::repo().join("jobs/hyq_feasible.json")).unwrap();
    match parse(&text).unwrap() {
        Problem::Region(p) => p.stance,
        _ => unreachable!(),
    }
}

fn rand_dir(rng: &mut SplitMix64, n: usize) -> Vec<f64> {
    let v: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let l = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.into_iter().map(|x| x / l).collect()
}

/// The largest absolute coordinate of a set of wrenches (the scale of tolerances).
fn largest(ws: &[Wrench]) -> f64 {
    ws.iter()
        .flat_map(|w| w.iter())
        .fold(0.0f64, |a, x| a.max(x.abs()))
}

fn dot6(a: &[f64], b: &Wrench) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Bounded cones: every vertex satisfies every row and has three independent active rows;
/// the support function of the V form equals the LP over the H form in random directions;
/// a capped pyramid whose cap coincides with a torque limit has the analytic five vertices;
/// a force polytope that misses the cone is empty; a cone without a cap is unbounded.
#[test]
fn bounded_cones_are_exact() {
    let st = hyq();
    let mut rng = SplitMix64(3);
    let mut lp = Simplex::new();
    for c in &st.contacts {
        let b = bounded_cone(c, st.friction, WrenchSet::Feasible, Backend::Auto).unwrap();
        for v in &b.vertices {
            let act: Vec<Vec3> = b
                .rows
                .iter()
                .filter(|(r, h)| {
                    let s = dot3(*r, *v) - h;
                    assert!(s <= 1e-6, "row violated by {s}");
                    s.abs() < 1e-6
                })
                .map(|r| r.0)
                .collect();
            let rank3 = act.iter().enumerate().any(|(i, a)| {
                act.iter().enumerate().any(|(j, b2)| {
                    j > i
                        && act
                            .iter()
                            .skip(j + 1)
                            .any(|c3| dot3(cross3(*a, *b2), *c3).abs() > 1e-6)
                })
            });
            assert!(rank3, "vertex {v:?} with active rows {act:?}");
        }
        let mut p = Program::new(3);
        for (r, h) in &b.rows {
            p.push_le(r, *h);
        }
        lp.load(&p);
        for _ in 0..100 {
            let d = rand_dir(&mut rng, 3);
            assert_eq!(
                lp.maximize(&[(0, d[0]), (1, d[1]), (2, d[2])]),
                LpStatus::Optimal
            );
            let x = lp.solution();
            let h = d[0] * x[0] + d[1] * x[1] + d[2] * x[2];
            let v = b
                .vertices
                .iter()
                .map(|v| dot3([d[0], d[1], d[2]], *v))
                .fold(f64::NEG_INFINITY, f64::max);
            assert!((h - v).abs() <= 1e-9 * (1.0 + h.abs()), "{h} vs {v}");
        }
    }
    // Cap n·f ≤ 100 N coinciding with the torque limit of the third joint (J = I): a pyramid
    // of μ = 0.5 capped at 100 N: the apex and (±50, ±50, 100).
    let act = |tmin: [f64; 3], tmax: [f64; 3]| LegActuation {
        columns: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        gravity_torque: vec![0.0; 3],
        torque_max: tmax.to_vec(),
        torque_min: tmin.to_vec(),
    };
    let mut c = Contact::flat([0.0; 3], 0.5);
    c.max_normal_force = Some(100.0);
    c.actuation = Some(act([-100.0; 3], [100.0; 3]));
    let b = bounded_cone(
        &c,
        FrictionModel::PyramidOuter { edges: 4 },
        WrenchSet::Feasible,
        Backend::Auto,
    )
    .unwrap();
    let mut got = b.vertices.clone();
    got.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let want = [
        [-50.0, -50.0, 100.0],
        [-50.0, 50.0, 100.0],
        [0.0, 0.0, 0.0],
        [50.0, -50.0, 100.0],
        [50.0, 50.0, 100.0],
    ];
    assert_eq!(got.len(), 5, "{got:?}");
    for (g, w) in got.iter().zip(&want) {
        assert!(norm3(sub3(*g, *w)) < 1e-9, "{g:?} vs {w:?}");
    }
    // τ = −f ∈ [5, 10]³ puts every force below the ground: empty.
    c.actuation = Some(act([5.0; 3], [10.0; 3]));
    let e = bounded_cone(
        &c,
        FrictionModel::PyramidOuter { edges: 4 },
        WrenchSet::Feasible,
        Backend::Auto,
    );
    assert_eq!(e.unwrap_err(), WrenchStatus::Empty);
    // No force polytope and no cap: unbounded.
    let u = bounded_cone(
        &Contact::flat([0.0; 3], 0.5),
        FrictionModel::PyramidOuter { edges: 4 },
        WrenchSet::Feasible,
        Backend::Auto,
    );
    assert_eq!(u.unwrap_err(), WrenchStatus::Unbounded);
}

/// The FWP of 2 (flat, 5-D) and 3 HyQ contacts: every reported vertex is extreme (an LP
/// finds a direction in which it beats every other vertex by a margin), and in 200 random
/// directions the support of the V form equals the sum of the summands' supports (so no
/// vertex is missing).
#[test]
fn fwp_vertices_are_exactly_the_vertices() {
    let mut rng = SplitMix64(9);
    // The raw stance, and the model-based one (symmetric footholds: degenerate normal-cone LPs
    // that the simplex hands to Clarabel).
    let model = legfeas::robot::shipped::shipped("hyq", &Default::default())
        .unwrap()
        .unwrap();
    let spec = crate::common::hyq_model_spec(0.0, 4, [0.0, 0.0, 0.58]);
    let legfeas::robot::stance::StanceOutcome::Ready(ms) =
        legfeas::robot::stance::build_stance(&model, &spec)
    else {
        panic!("IK")
    };
    for (st, k) in [(hyq(), 2), (hyq(), 3), (ms.stance, 3)] {
        let p = wrench_polytope(
            &st.contacts[..k],
            st.friction,
            WrenchSet::Feasible,
            Backend::Auto,
        );
        assert_eq!(p.status, WrenchStatus::Ok);
        let v = &p.vertices;
        let sc = largest(v);
        // Clarabel (independent of the simplex that enumerated the vertices).
        let mut lp = legfeas::lp::conic::Conic::new();
        for (i, vi) in v.iter().enumerate() {
            // Find d, |d_q| ≤ 1, with d·(v_i − v_j) ≥ 1e-6 |v_i − v_j| for every j ≠ i.
            let mut prog = Program::new(6);
            for q in 0..6 {
                prog.lower[q] = -1.0;
                prog.upper[q] = 1.0;
            }
            for (j, vj) in v.iter().enumerate() {
                if j != i {
                    let diff: Vec<f64> = (0..6).map(|q| (vi[q] - vj[q]) / sc).collect();
                    let len = diff.iter().map(|x| x * x).sum::<f64>().sqrt();
                    let row: Vec<f64> = diff.iter().map(|x| -x / len).collect();
                    prog.push_le(&row, -1e-6);
                }
            }
            lp.load(&prog);
            assert_eq!(
                lp.maximize(&[]),
                LpStatus::Optimal,
                "{k} contacts: vertex {i} is not extreme"
            );
        }
        for _ in 0..200 {
            let d = rand_dir(&mut rng, 6);
            let hv = v
                .iter()
                .map(|w| dot6(&d, w))
                .fold(f64::NEG_INFINITY, f64::max);
            let hs: f64 = p
                .cones
                .iter()
                .map(|c| {
                    c.vertices
                        .iter()
                        .map(|f| dot6(&d, &lift(c.position, *f)))
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .sum();
            assert!((hv - hs).abs() <= 1e-9 * sc, "{k} contacts: {hv} vs {hs}");
        }
    }
}

/// The feasibility factor from the vertices and from the contacts' H forms agree on random
/// wrenches inside and outside (3 contacts, 6-D), and both say "outside the span" for the
/// flat 2-contact polytope when the wrench leaves its affine hull.
#[test]
fn factor_by_vertices_equals_direct_factor() {
    let st = hyq();
    let mut rng = SplitMix64(21);
    let p = wrench_polytope(
        &st.contacts[..3],
        st.friction,
        WrenchSet::Feasible,
        Backend::Auto,
    );
    let c = vertex_mean(&p.vertices);
    let sc = largest(&p.vertices);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..60 {
        let d = rand_dir(&mut rng, 6);
        let r = rng.uniform(0.0, 0.25) * sc;
        let w: Wrench = std::array::from_fn(|k| c[k] + r * d[k]);
        let sv = factor_from_vertices(&p.vertices, &c, &w, Backend::Auto).unwrap();
        let sd = factor_direct(&p.cones, &c, &w, Backend::Auto).unwrap();
        assert!((sv - sd).abs() < 1e-7 * (1.0 + sv.abs()), "{sv} vs {sd}");
        if sv >= 0.0 {
            inside += 1
        } else {
            outside += 1
        }
    }
    assert!(
        inside > 5 && outside > 5,
        "{inside} inside, {outside} outside"
    );
    assert!((factor_from_vertices(&p.vertices, &c, &c, Backend::Auto).unwrap() - 1.0).abs() < 1e-9);
    // Two contacts: 5-D. The normal of the span is orthogonal to every vertex difference.
    let p2 = wrench_polytope(
        &st.contacts[..2],
        st.friction,
        WrenchSet::Feasible,
        Backend::Auto,
    );
    let c2 = vertex_mean(&p2.vertices);
    let w = c2;
    assert!(factor_direct(&p2.cones, &c2, &w, Backend::Auto).is_some());
    // The moment about the line through both feet is zero for every pair of contact forces.
    let (a, b) = (st.contacts[0].position, st.contacts[1].position);
    let axis = sub3(b, a);
    // (τ − a × F)·u = ((b − a) × f_b)·u = 0 with u = b − a: n = (a × u, u).
    let n: Wrench = {
        let t = cross3(a, axis);
        [t[0], t[1], t[2], axis[0], axis[1], axis[2]]
    };
    let off: Wrench = std::array::from_fn(|k| c2[k] + 0.1 * sc * n[k]);
    for v in &p2.vertices {
        assert!(dot6(&n, v).abs() < 1e-6 * sc * norm3(axis), "not flat");
    }
    assert!(factor_from_vertices(&p2.vertices, &c2, &off, Backend::Auto).is_none());
    assert!(factor_direct(&p2.cones, &c2, &off, Backend::Auto).is_none());
}

/// Thesis §4-6-1: the static gravito-inertial wrench of the robot standing in the middle of
/// its feasible region has `s > 0`; moving the CoM out of the feasible region (computed by
/// the projection, independently) drives `s` through 0 at the region's boundary, and loading
/// the robot beyond its torque limits drives it through 0 where the CoM stops being feasible.
#[test]
fn static_factor_crosses_zero_at_the_feasible_region() {
    let st = hyq();
    let p = wrench_polytope(
        &st.contacts,
        st.friction,
        WrenchSet::Feasible,
        Backend::Auto,
    );
    let c = vertex_mean(&p.vertices);
    let region = compute_region(
        &st,
        RegionKind::Feasible,
        &RegionConfig::default(),
        &mut RegionWorkspace::new(),
    );
    let mid = region.polygon.chebyshev(Backend::Auto).unwrap().center;
    let w_at =
        |m: f64, xy: Vec2| gravito_inertial(m, [xy[0], xy[1], 0.0], [0.0; 3], [0.0; 3], st.gravity);
    let s_mid = factor_direct(&p.cones, &c, &w_at(st.mass, mid), Backend::Auto).unwrap();
    assert!(s_mid > 0.05, "{s_mid}");
    for k in 0..8 {
        let a = unit_at(std::f64::consts::TAU * k as f64 / 8.0);
        // The region's boundary along the ray from mid.
        let t_exit = region
            .polygon
            .halfplanes()
            .iter()
            .filter_map(|(n, b)| {
                let na = dot2(*n, a);
                (na > 1e-12).then(|| (b - dot2(*n, mid)) / na)
            })
            .fold(f64::INFINITY, f64::min);
        let s_in = factor_direct(
            &p.cones,
            &c,
            &w_at(st.mass, add2(mid, scale2(a, t_exit - 2e-3))),
            Backend::Auto,
        )
        .unwrap();
        let s_out = factor_direct(
            &p.cones,
            &c,
            &w_at(st.mass, add2(mid, scale2(a, t_exit + 2e-3))),
            Backend::Auto,
        )
        .unwrap();
        assert!(s_in > 0.0 && s_out < 0.0, "direction {k}: {s_in} {s_out}");
        // The vertex form says the same.
        let sv = factor_from_vertices(
            &p.vertices,
            &c,
            &w_at(st.mass, add2(mid, scale2(a, t_exit + 2e-3))),
            Backend::Auto,
        )
        .unwrap();
        assert!(sv < 0.0);
    }
    // Load: heavier and heavier at the middle of the region.
    let mut crossed = false;
    for i in 0..12 {
        let m = st.mass * (1.0 + 0.5 * i as f64);
        let s = factor_direct(&p.cones, &c, &w_at(m, mid), Backend::Auto).unwrap();
        let mut heavy = st.clone();
        heavy.mass = m;
        let feasible = is_feasible(
            &heavy,
            RegionKind::Feasible,
            mid,
            &RegionConfig::default(),
            &mut RegionWorkspace::new(),
        )
        .unwrap();
        assert_eq!(s >= 0.0, feasible, "mass {m}: s = {s}");
        crossed |= s < 0.0;
    }
    assert!(crossed, "the load never exceeded the torque limits");
}

/// With torque limits → ∞ the FWP (friction ∩ force polytope ∩ normal-force cap) becomes the
/// capped CWC, and its factor the CWC margin.
#[test]
fn fwp_factor_tends_to_the_cwc_margin() {
    let mut st = hyq();
    for c in &mut st.contacts {
        c.max_normal_force = Some(600.0);
    }
    let cwc = wrench_polytope(
        &st.contacts[..3],
        st.friction,
        WrenchSet::Contact,
        Backend::Auto,
    );
    let cc = vertex_mean(&cwc.vertices);
    let w = gravito_inertial(
        st.mass * 0.6,
        [0.05, 0.02, 0.0],
        [0.3, 0.0, 0.0],
        [0.0; 3],
        st.gravity,
    );
    let s_cwc = factor_from_vertices(&cwc.vertices, &cc, &w, Backend::Auto).unwrap();
    let mut prev_gap = f64::INFINITY;
    for scale in [1.0, 10.0, 1000.0] {
        let mut strong = st.clone();
        for c in &mut strong.contacts {
            let a = c.actuation.as_mut().unwrap();
            a.torque_max.iter_mut().for_each(|t| *t *= scale);
            a.torque_min.iter_mut().for_each(|t| *t *= scale);
        }
        let f = wrench_polytope(
            &strong.contacts[..3],
            strong.friction,
            WrenchSet::Feasible,
            Backend::Auto,
        );
        let cf = vertex_mean(&f.vertices);
        let s = factor_from_vertices(&f.vertices, &cf, &w, Backend::Auto).unwrap();
        let gap = (s - s_cwc).abs();
        assert!(gap <= prev_gap + 1e-12, "scale {scale}: {s} vs CWC {s_cwc}");
        prev_gap = gap;
    }
    assert!(prev_gap < 1e-9, "{prev_gap}");
}

/// The AWP's summands are the legs' force polytopes, whose vertices for a square Jacobian are
/// `J⁻ᵀ(g − τ)` at the torque box corners (Eq. 4-17, computed independently by
/// `LegActuation::vertices`); every FWP vertex lies in the AWP (FWP ⊆ AWP); the CWC
/// generators are the pyramid edges (two faces active each) and every other vertex of a
/// capped cone lies on one of them.
#[test]
fn awp_summands_and_cwc_generators() {
    let st = hyq();
    let awp = wrench_polytope(
        &st.contacts[..3],
        st.friction,
        WrenchSet::Actuation,
        Backend::Auto,
    );
    assert_eq!(awp.status, WrenchStatus::Ok);
    for (c, b) in st.contacts.iter().zip(&awp.cones) {
        let want = c.actuation.as_ref().unwrap().vertices().unwrap();
        assert_eq!(b.vertices.len(), want.len());
        for w in &want {
            assert!(b
                .vertices
                .iter()
                .any(|v| norm3(sub3(*v, *w)) < 1e-6 * (1.0 + norm3(*w))));
        }
    }
    let fwp = wrench_polytope(
        &st.contacts[..3],
        st.friction,
        WrenchSet::Feasible,
        Backend::Auto,
    );
    let ca = vertex_mean(&awp.vertices);
    for v in &fwp.vertices {
        let s = factor_direct(&awp.cones, &ca, v, Backend::Auto).unwrap();
        assert!(s >= -1e-9, "an FWP vertex outside the AWP: s = {s}");
    }
    let gens = cwc_generators(&st.contacts[..3], st.friction);
    assert_eq!(gens.len(), 12);
    let mut capped = st.contacts[0].clone();
    capped.max_normal_force = Some(500.0);
    let cone = bounded_cone(&capped, st.friction, WrenchSet::Contact, Backend::Auto).unwrap();
    let rows = legfeas::feasibility::contact::pyramid_rows(capped.normal, capped.mu, st.friction);
    for g in &gens[..4] {
        let e = [g[0], g[1], g[2]];
        let active = rows.iter().filter(|r| dot3(**r, e).abs() < 1e-12).count();
        assert!(rows.iter().all(|r| dot3(*r, e) <= 1e-12));
        assert_eq!(active, 2);
        let t = cross3(capped.position, e);
        assert!((g[3] - t[0]).abs() + (g[4] - t[1]).abs() + (g[5] - t[2]).abs() < 1e-12);
    }
    for v in cone.vertices.iter().filter(|v| norm3(**v) > 1e-9) {
        assert!(gens[..4]
            .iter()
            .any(|g| norm3(cross3([g[0], g[1], g[2]], *v)) < 1e-9 * norm3(*v)));
    }
}

/// Face forms by double description. The CWC's: every generator satisfies every face, each
/// face is tight on at least five generators, and membership by the faces equals membership
/// by an LP over the generators on random wrenches. The FWP's (2 and 3 contacts): every
/// vertex satisfies every facet, each facet is tight on at least `dim` vertices, and the
/// facets agree with the sign of the feasibility factor on random wrenches; the Chebyshev
/// centre is inside with `s > 0`.
#[test]
fn face_forms_by_double_description() {
    let st = hyq();
    let gens = cwc_generators(&st.contacts[..3], st.friction);
    let h = cwc_face_form(&gens).unwrap();
    assert!(h.equalities.is_empty() && h.inequalities.len() >= 6);
    let sg = largest(&gens);
    for (a, _) in &h.inequalities {
        let tight = gens.iter().filter(|g| dot6(a, g).abs() < 1e-9 * sg).count();
        assert!(tight >= 5, "a face tight on {tight} generators");
        assert!(gens.iter().all(|g| dot6(a, g) <= 1e-9 * sg));
    }
    let mut rng = SplitMix64(17);
    let mut lp = Simplex::new();
    let (mut ins, mut outs) = (0, 0);
    for _ in 0..200 {
        // A conic combination of the generators, pushed a random amount in a random direction.
        let mut w = [0.0; 6];
        for g in &gens {
            let l = rng.uniform(0.0, 1.0);
            for k in 0..6 {
                w[k] += l * g[k];
            }
        }
        let d = rand_dir(&mut rng, 6);
        let e = rng.uniform(0.0, 0.6) * w.iter().map(|x| x * x).sum::<f64>().sqrt();
        for k in 0..6 {
            w[k] += e * d[k];
        }
        // LP: w = Σ λ_j g_j, λ ≥ 0.
        let mut p = Program::new(gens.len());
        p.lower.iter_mut().for_each(|l| *l = 0.0);
        for k in 0..6 {
            let row: Vec<f64> = gens.iter().map(|g| g[k]).collect();
            p.push_eq(&row, w[k]);
        }
        lp.load(&p);
        let by_lp = lp.maximize(&[]) == LpStatus::Optimal;
        let by_faces = h.violation(&w) <= 1e-9;
        assert_eq!(by_lp, by_faces, "{w:?}");
        if by_lp {
            ins += 1
        } else {
            outs += 1
        }
    }
    assert!(ins > 10 && outs > 10, "{ins} {outs}");
    for k in [2, 3] {
        let p = wrench_polytope(
            &st.contacts[..k],
            st.friction,
            WrenchSet::Feasible,
            Backend::Auto,
        );
        let f = polytope_face_form(&p.vertices, 1_000_000).unwrap();
        let dim = 6 - f.equalities.len();
        assert_eq!(dim, if k == 2 { 5 } else { 6 });
        let sc = largest(&p.vertices);
        for (a, b) in &f.inequalities {
            let tight = p
                .vertices
                .iter()
                .filter(|v| (dot6(a, v) - b).abs() < 1e-7 * sc)
                .count();
            assert!(
                tight >= dim,
                "{k} contacts: a facet tight on {tight} vertices"
            );
        }
        for v in &p.vertices {
            assert!(f.violation(v) <= 1e-7 * sc);
        }
        let c = vertex_mean(&p.vertices);
        for _ in 0..100 {
            let d = rand_dir(&mut rng, 6);
            let r = rng.uniform(0.0, 0.3) * sc;
            let mut w: Wrench = std::array::from_fn(|q| c[q] + r * d[q]);
            // Back into the affine hull for the flat case.
            for (e, b) in &f.equalities {
                let off = dot6(e, &w) - b;
                for q in 0..6 {
                    w[q] -= off * e[q];
                }
            }
            let s = factor_direct(&p.cones, &c, &w, Backend::Auto).unwrap();
            if s.abs() > 1e-6 {
                assert_eq!(
                    s > 0.0,
                    f.violation(&w) <= 1e-9 * sc,
                    "{k} contacts: s = {s}"
                );
            }
        }
        let cc = chebyshev_centre(&f, Backend::Auto).unwrap();
        assert!(f.inequalities.iter().all(|(a, b)| dot6(a, &cc) < *b));
        assert!(f.violation(&cc) <= 1e-9 * sc);
        assert!(factor_direct(&p.cones, &c, &cc, Backend::Auto).unwrap() > 0.0);
        println!("{k} contacts: {} facets", f.inequalities.len());
    }
}

/// The solver choice reaches every LP of the analysis: with `Backend::Clarabel` (interior
/// point, an independent algorithm) the FWP, AWP and capped CWC have the same vertex sets,
/// and the factors (from the vertices and from the H forms), the Chebyshev centre of the FWP
/// and the static factor of a job row agree with the simplex's.
#[test]
fn clarabel_backend_agrees_with_the_simplex() {
    use legfeas::analysis::wrench::{rate, static_factor, RateSettings};
    let st = hyq();
    let mut rng = SplitMix64(5);
    for k in [2, 3] {
        let contacts = &st.contacts[..k];
        let p = wrench_polytope(contacts, st.friction, WrenchSet::Feasible, Backend::Auto);
        let c = vertex_mean(&p.vertices);
        let sc = largest(&p.vertices);
        let wrenches: Vec<Wrench> = (0..12)
            .map(|_| {
                let d = rand_dir(&mut rng, 6);
                let r = rng.uniform(0.0, 0.3) * sc;
                std::array::from_fn(|j| c[j] + r * d[j])
            })
            .collect();
        let settings = |backend| RateSettings {
            centre: Centre::VertexMean,
            with_face_form: true,
            backend,
        };
        let a = rate(contacts, st.friction, &wrenches, &settings(Backend::Auto));
        let b = rate(
            contacts,
            st.friction,
            &wrenches,
            &settings(Backend::Clarabel),
        );
        for (pa, pb) in [(&a.fwp, &b.fwp), (&a.cwc, &b.cwc), (&a.awp, &b.awp)] {
            assert_eq!(pa.status, WrenchStatus::Ok);
            assert_eq!(pa.status, pb.status);
            assert_eq!(pa.vertices.len(), pb.vertices.len(), "{k} contacts");
            for (va, vb) in pa.vertices.iter().zip(&pb.vertices) {
                for j in 0..6 {
                    assert!((va[j] - vb[j]).abs() <= 1e-6 * sc, "{va:?} vs {vb:?}");
                }
            }
        }
        let close = |x: &[Option<f64>], y: &[Option<f64>], tol: f64| {
            assert_eq!(x.len(), y.len());
            for (u, v) in x.iter().zip(y) {
                match (u, v) {
                    (Some(u), Some(v)) => assert!((u - v).abs() <= tol, "{u} vs {v}"),
                    (None, None) => {}
                    _ => panic!("{u:?} vs {v:?}"),
                }
            }
        };
        close(&a.factors, &b.factors, 1e-5);
        close(&a.cwc_factors, &b.cwc_factors, 1e-5);
        close(&a.awp_factors, &b.awp_factors, 1e-5);
        // The Chebyshev centre need not be unique: compare the inscribed radius it gives.
        let h = a.face_forms[0].as_ref().unwrap();
        let radius = |x: &Wrench| {
            h.inequalities
                .iter()
                .map(|(n, b)| b - dot6(n, x))
                .fold(f64::INFINITY, f64::min)
        };
        let (ca, cb) = (
            chebyshev_centre(h, Backend::Auto).unwrap(),
            chebyshev_centre(h, Backend::Clarabel).unwrap(),
        );
        let (ra, rb) = (radius(&ca), radius(&cb));
        assert!(ra > 0.0 && (ra - rb).abs() <= 1e-6 * sc, "{ra} vs {rb}");
        for w in &wrenches {
            let sa = factor_direct(&p.cones, &c, w, Backend::Auto);
            let sb = factor_direct(&p.cones, &c, w, Backend::Clarabel);
            close(&[sa], &[sb], 1e-5);
        }
    }
    let sub = Stance {
        contacts: st.contacts[..3].to_vec(),
        ..st.clone()
    };
    let com = [0.05, 0.02, 0.6];
    let fa = static_factor(&sub, com, Backend::Auto);
    let fb = static_factor(&sub, com, Backend::Clarabel);
    assert_eq!((fa.status, fa.vertices), (fb.status, fb.vertices));
    assert!((fa.factor.unwrap() - fb.factor.unwrap()).abs() < 1e-5);
    assert!((fa.cwc_factor.unwrap() - fb.cwc_factor.unwrap()).abs() < 1e-5);
    // The region's Chebyshev disc on either backend.
    let r = compute_region(
        &st,
        RegionKind::Feasible,
        &RegionConfig::default(),
        &mut RegionWorkspace::default(),
    );
    let (da, db) = (
        r.polygon.chebyshev(Backend::Auto).unwrap(),
        r.polygon.chebyshev(Backend::Clarabel).unwrap(),
    );
    assert!((da.radius - db.radius).abs() < 1e-7, "{da:?} vs {db:?}");
    assert!(da.radius > 0.05);
}
