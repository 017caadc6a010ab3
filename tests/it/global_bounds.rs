//! Global regions against a 2 mm membership lattice (issue #17): each point's CoM placed by
//! moving the trunk, and checked inside its own local region by one LP. The lattice is
//! independent of every method: it is the grid method's membership at 2 mm, without cells,
//! pieces or hulls.

use legfeas::eval::{parse, Problem};
use legfeas::feasibility::{is_feasible, RegionConfig, RegionKind};
use legfeas::global::*;
use legfeas::math::*;
use legfeas::robot::stance::ModelStanceSpec;
use legfeas::robot::RobotModel;
use rayon::prelude::*;

pub struct Case {
    pub name: &'static str,
    pub model: RobotModel,
    pub spec: ModelStanceSpec,
    pub kind: RegionKind,
    pub config: RegionConfig,
}

impl Case {
    /// The case's global region by `m`.
    pub fn region(
        &self,
        m: &GlobalMethod,
        ws: &mut legfeas::feasibility::RegionWorkspace,
    ) -> GlobalRegion {
        global_region(&self.model, &self.spec, self.kind, &self.config, m, ws)
    }
}

/// A global-region problem's model and default configuration.
pub fn case(name: &'static str, json: &str) -> Case {
    let Problem::GlobalRegion(p) = parse(json).unwrap() else {
        panic!("{name}: not a global region problem")
    };
    Case {
        name,
        model: (*p.base.model).clone(),
        spec: p.base.spec.clone(),
        kind: p.base.kind,
        config: p.base.config,
    }
}

/// HyQ 4-stance, weak knees and hips, 30 kg (`jobs/hyq_global_sip.json`).
pub fn hyq4() -> Case {
    case(
        "hyq 4-stance",
        include_str!("../../jobs/hyq_global_sip.json"),
    )
}

/// The cases of the issue: HyQ 4- and 3-stance, ANYmal B, Go1 three-leg.
pub fn cases() -> Vec<Case> {
    vec![
        hyq4(),
        case(
            "hyq 3-stance",
            r#"{"kind": "global_region", "method": "sip", "model": "hyq",
            "trunk": {"height": 0.58},
            "contacts": [
              {"limb": "lf", "position": [0.37, 0.33, 0.0], "mu": 0.7},
              {"limb": "rf", "position": [0.37, -0.33, 0.0], "mu": 0.7},
              {"limb": "lh", "position": [-0.37, 0.33, 0.0], "mu": 0.7}]}"#,
        ),
        case(
            "anymal_b 4-stance",
            r#"{"kind": "global_region", "method": "sip", "model": "anymal_b",
            "trunk": {"height": 0.45}, "payload": {"mass": 10.0},
            "contacts": [
              {"limb": "lf", "position": [0.34, 0.2, 0.0], "mu": 0.6},
              {"limb": "rf", "position": [0.34, -0.2, 0.0], "mu": 0.6},
              {"limb": "lh", "position": [-0.34, 0.2, 0.0], "mu": 0.6},
              {"limb": "rh", "position": [-0.34, -0.2, 0.0], "mu": 0.6}]}"#,
        ),
        case(
            "go1 3-stance",
            r#"{"kind": "global_region", "method": "sip", "model": "go1",
            "trunk": {"height": 0.254}, "payload": {"mass": 12.0, "position": [0.0, 0.0, 0.05]},
            "contacts": [
              {"limb": "lf", "position": [0.22, 0.127, 0.0], "mu": 0.7},
              {"limb": "rf", "position": [0.22, -0.127, 0.0], "mu": 0.7},
              {"limb": "lh", "position": [-0.156, 0.127, 0.0], "mu": 0.7}]}"#,
        ),
    ]
}

/// Membership of each lattice point `(i h + δx, j h + δy)` of `lo..hi`, in parallel. The
/// offsets are not round, so that a region edge along a round coordinate (a foothold's y,
/// say) does not hold a whole row of points on the boundary.
pub fn lattice(c: &Case, h: f64, lo: Vec2, hi: Vec2) -> Vec<(Vec2, bool)> {
    let (i0, i1) = ((lo[0] / h).floor() as i64, (hi[0] / h).ceil() as i64);
    let (j0, j1) = ((lo[1] / h).floor() as i64, (hi[1] / h).ceil() as i64);
    // Rows in parallel; along a row each placement starts where the last one ended.
    let rows: Vec<Vec<(Vec2, bool)>> = (j0..=j1)
        .into_par_iter()
        .map(|j| {
            let mut ws = legfeas::feasibility::RegionWorkspace::new();
            let mut warm: Option<Warm> = None;
            (i0..=i1)
                .map(|i| {
                    let p = [i as f64 * h + 0.37e-3, j as f64 * h + 0.61e-3];
                    let placed = place_trunk_from(&c.model, &c.spec, p, warm.as_ref());
                    let ok = match placed {
                        Some((ms, w)) => {
                            warm = Some(w);
                            is_feasible(&ms.stance, c.kind, p, &c.config, &mut ws).unwrap_or(false)
                        }
                        None => {
                            warm = None;
                            false
                        }
                    };
                    (p, ok)
                })
                .collect()
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// The lattice over the region's outer bound grown by 1 cm; its area, and the points on the
/// wrong side of either bound by more than `tol`.
pub struct LatticeCheck {
    pub area: f64,
    pub points: usize,
    pub outside_outer_feasible: usize,
    pub inside_inner_infeasible: usize,
}

/// The lattice over `g`'s outer bound grown by 1 cm.
pub fn lattice_around(c: &Case, g: &GlobalRegion, h: f64) -> Vec<(Vec2, bool)> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in g.bounds.outer.vertices() {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k] - 0.01);
            hi[k] = hi[k].max(v[k] + 0.01);
        }
    }
    lattice(c, h, lo, hi)
}

pub fn check(l: &[(Vec2, bool)], g: &GlobalRegion, h: f64, tol: f64) -> LatticeCheck {
    let mut r = LatticeCheck {
        area: 0.0,
        points: l.len(),
        outside_outer_feasible: 0,
        inside_inner_infeasible: 0,
    };
    for (p, ok) in l {
        if *ok {
            r.area += h * h;
            let d = g
                .bounds
                .outer
                .signed_distance(*p)
                .unwrap_or(f64::NEG_INFINITY);
            if d < -tol {
                r.outside_outer_feasible += 1;
            }
        } else if g
            .bounds
            .inner
            .signed_distance(*p)
            .unwrap_or(f64::NEG_INFINITY)
            > tol
        {
            r.inside_inner_infeasible += 1;
        }
    }
    r
}

/// The G1 humanoid on the ladder (`jobs/g1_ladder_volume.json`) at one trunk height.
pub fn g1_ladder() -> Case {
    case(
        "g1 ladder, trunk 0.65 m",
        r#"{"kind": "global_region", "method": "sip", "region": "feasible", "model": "g1",
        "trunk": {"height": 0.65, "rpy": [0.0, 0.0, 0.0], "start": [0.0, 0.0]},
        "contacts": [
          {"limb": "left_foot", "position": [0.2, 0.1, 0.0], "mu": 0.5},
          {"limb": "right_foot", "position": [0.2, -0.1, 0.0], "mu": 0.5},
          {"limb": "left_hand", "position": [0.35, 0.2, 1.0], "mu": 0.5, "kind": "bilateral"},
          {"limb": "right_hand", "position": [0.35, -0.2, 1.0], "mu": 0.5, "kind": "bilateral"}]}"#,
    )
}

/// The methods the lattice checks, at settings that aim at 0.5 %.
fn methods() -> [GlobalMethod; 4] {
    [
        GlobalMethod::Sip(SipConfig::default()),
        GlobalMethod::Grid { resolution: 0.005 },
        GlobalMethod::Voronoi {
            samples: 100,
            seed: 0,
            refine: 0.7,
        },
        GlobalMethod::Trace {
            resolution: 0.005,
            epsilon: 1e-4,
        },
    ]
}

/// One method on one case against the lattice: `(area error, lattice noise)` as fractions
/// of the lattice area, after asserting the bounds.
fn against_lattice(c: &Case, g: &GlobalRegion, l: &[(Vec2, bool)], h: f64) -> (f64, f64) {
    let name = format!("{} {}", c.name, g.method.name());
    assert_eq!(g.status, GlobalStatus::Ok, "{name}");
    let b = &g.bounds;
    assert!(
        b.area_inner <= g.area * (1.0 + 1e-12) && g.area <= b.area_outer,
        "{name}: {} not in [{}, {}]",
        g.area,
        b.area_inner,
        b.area_outer
    );
    // The lattice's own error: its count inside the region polygon against that polygon's
    // area.
    let inside = l.iter().filter(|(p, _)| g.region.contains(*p)).count() as f64 * h * h;
    let sip = matches!(g.method, GlobalMethod::Sip(_));
    // Within twice SIP's bracket of the bounds, a point is on them.
    let lc = check(l, g, h, 2e-4);
    let noise = (inside - g.region.area()).abs() / lc.area;
    let err = (g.area - lc.area) / lc.area;
    assert_eq!(
        lc.inside_inner_infeasible, 0,
        "{name}: infeasible points inside the inner bound"
    );
    if sip {
        assert_eq!(
            lc.outside_outer_feasible, 0,
            "{name}: feasible points outside the outer bound"
        );
    } else {
        // Cells and traced lattices bound what their samples resolve: a sliver thinner than
        // a cell may escape.
        assert!(
            lc.outside_outer_feasible * 1000 <= lc.points,
            "{name}: {} feasible points outside the outer bound",
            lc.outside_outer_feasible
        );
    }
    let slack = noise * lc.area;
    assert!(
        b.area_inner - slack <= lc.area && lc.area <= b.area_outer + slack,
        "{name}: lattice {} not in [{}, {}] ± {slack}",
        lc.area,
        b.area_inner,
        b.area_outer
    );
    assert!(
        err.abs() <= 0.005 + noise,
        "{name}: area {} vs lattice {} ({:+.2} %, lattice noise {:.2} %)",
        g.area,
        lc.area,
        100.0 * err,
        100.0 * noise
    );
    (err, noise)
}

/// Every method's area within 0.5 % of a 2 mm membership lattice (plus the lattice's own
/// counting error), the lattice area inside every method's bounds, no lattice point on the
/// wrong side of a bound (SIP: none; cells: at most 0.1 % of the points), on HyQ 4- and
/// 3-stance, ANYmal B and Go1 three-leg; on Go1 three-leg every SIP ray converges.
#[test]
fn methods_against_a_2mm_lattice() {
    let h = 0.002;
    for c in cases() {
        let mut ws = legfeas::feasibility::RegionWorkspace::new();
        let gs: Vec<GlobalRegion> = methods()
            .iter()
            .map(|m| global_region(&c.model, &c.spec, c.kind, &c.config, m, &mut ws))
            .collect();
        let l = lattice_around(&c, &gs[0], h);
        for g in &gs {
            against_lattice(&c, g, &l, h);
        }
        if c.name.starts_with("go1") {
            for d in &gs[0].directions {
                assert_eq!(d.status, SipStatus::Converged, "{d:?}");
            }
        }
    }
}

/// The cost-accuracy table of `benches/README.md` (run by hand: `cargo test --release --test
/// it global_bounds::table -- --ignored --nocapture`).
#[test]
#[ignore]
fn table() {
    let h = 0.002;
    let mut all = cases();
    all.push(g1_ladder());
    for c in all {
        let mut ws = legfeas::feasibility::RegionWorkspace::new();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let settings = [
            GlobalMethod::Sip(SipConfig::default()),
            GlobalMethod::Sip(SipConfig {
                area_rel: 0.01,
                ..Default::default()
            }),
            GlobalMethod::Sip(SipConfig {
                directions: 32,
                max_directions: 32,
                area_rel: 0.0,
                ..Default::default()
            }),
            GlobalMethod::Sip(SipConfig {
                directions: 128,
                max_directions: 128,
                area_rel: 0.0,
                ..Default::default()
            }),
            GlobalMethod::Grid { resolution: 0.01 },
            GlobalMethod::Grid { resolution: 0.005 },
            GlobalMethod::Voronoi {
                samples: 100,
                seed: 0,
                refine: 0.7,
            },
            GlobalMethod::Voronoi {
                samples: 200,
                seed: 0,
                refine: 0.5,
            },
            GlobalMethod::Voronoi {
                samples: 200,
                seed: 0,
                refine: 0.0,
            },
            GlobalMethod::Trace {
                resolution: 0.01,
                epsilon: 1e-4,
            },
            GlobalMethod::Trace {
                resolution: 0.005,
                epsilon: 1e-4,
            },
        ];
        let g1 = c.name.starts_with("g1");
        // The G1 ladder's domain is large (bilateral hands): the grid at 1 cm only (72 000
        // samples, ~45 s); its lattice is the flood fill of the start's component.
        let mut lat: Option<Vec<(Vec2, bool)>> = g1.then(|| {
            let st = start_point(&c.model, &c.spec, c.kind, &c.config, &mut ws).unwrap();
            component(&c, h, st.center, &st.warm).0
        });
        for m in settings.iter().filter(|m| {
            !g1 || !matches!(m, GlobalMethod::Grid { resolution } if *resolution < 0.01)
        }) {
            // One core: the sampled methods' samples run in this one-thread pool.
            let t = std::time::Instant::now();
            let g =
                pool.install(|| global_region(&c.model, &c.spec, c.kind, &c.config, m, &mut ws));
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let l = lat.get_or_insert_with(|| lattice_around(&c, &g, h));
            let lc = check(l, &g, h, 2e-4);
            let desc = match m {
                GlobalMethod::Sip(s) if s.max_directions == s.directions => {
                    format!("SIP, {} fixed directions", s.directions)
                }
                GlobalMethod::Sip(s) => format!(
                    "SIP adaptive, area_rel {} ({} rays)",
                    s.area_rel,
                    g.directions.len()
                ),
                GlobalMethod::Grid { resolution } => format!("grid {} mm", resolution * 1e3),
                GlobalMethod::Voronoi {
                    samples, refine, ..
                } => format!("Voronoi {samples}, refine {refine}"),
                GlobalMethod::Trace { resolution, .. } => format!("trace {} mm", resolution * 1e3),
            };
            println!(
                "| {} | {desc} | {} | {ms:.1} ms | {:.5} | {:+.2} % | {:.5} … {:.5} | {:.5} | {} / {} |",
                c.name, g.status.name(), g.area, 100.0 * (g.area - lc.area) / lc.area,
                g.bounds.area_inner, g.bounds.area_outer, lc.area,
                lc.outside_outer_feasible, lc.inside_inner_infeasible
            );
        }
    }
}

/// The 4-connected component of feasible lattice points `(i h + δx, j h + δy)` that holds
/// the start, by flood fill: each point placed from the feasible neighbour that reached it,
/// so that the configuration moves continuously (the region of a robot whose placement
/// depends on the path, as a redundant humanoid's does). Breadth first, a level at a time
/// in parallel, each point's parent the first in the level's order: the same whatever the
/// thread count. Returns every evaluated point (the component and its infeasible rim), and
/// those of them where the trunk could not be placed.
pub fn component(c: &Case, h: f64, start: Vec2, warm: &Warm) -> (Vec<(Vec2, bool)>, Vec<Vec2>) {
    use std::collections::BTreeMap;
    let at = |n: (i64, i64)| [n.0 as f64 * h + 0.37e-3, n.1 as f64 * h + 0.61e-3];
    let s = ((start[0] / h).round() as i64, (start[1] / h).round() as i64);
    let mut seen: BTreeMap<(i64, i64), bool> = BTreeMap::new();
    let mut unplaced = Vec::new();
    let first = place_trunk_from(&c.model, &c.spec, at(s), Some(warm)).expect("start placed");
    let mut level: Vec<((i64, i64), Warm)> = vec![(s, first.1)];
    seen.insert(s, true);
    while !level.is_empty() {
        let mut cand: Vec<((i64, i64), usize)> = Vec::new();
        for (k, (n, _)) in level.iter().enumerate() {
            for d in [(1, 0), (0, 1), (-1, 0), (0, -1)] {
                let m = (n.0 + d.0, n.1 + d.1);
                if !seen.contains_key(&m) && !cand.iter().any(|(x, _)| *x == m) {
                    cand.push((m, k));
                }
            }
        }
        // `None`: not placed; `Some(None)`: placed, outside its own region.
        type Placed = Option<Option<Warm>>;
        let out: Vec<((i64, i64), Placed)> = cand
            .par_iter()
            .map_init(legfeas::feasibility::RegionWorkspace::new, |ws, &(m, k)| {
                let p = at(m);
                let w = place_trunk_from(&c.model, &c.spec, p, Some(&level[k].1)).map(|(ms, w)| {
                    is_feasible(&ms.stance, c.kind, p, &c.config, ws)
                        .unwrap_or(false)
                        .then_some(w)
                });
                (m, w)
            })
            .collect();
        level = Vec::new();
        for (m, w) in out {
            match w {
                Some(Some(w)) => {
                    seen.insert(m, true);
                    level.push((m, w));
                }
                Some(None) => {
                    seen.insert(m, false);
                }
                None => {
                    seen.insert(m, false);
                    unplaced.push(at(m));
                }
            }
        }
    }
    (
        seen.into_iter().map(|(n, ok)| (at(n), ok)).collect(),
        unplaced,
    )
}

/// The G1 ladder's region is not star-shaped (a tongue that no ray from the start sees
/// whole): SIP says so (`not_converged`), the trace follows it and the refined Voronoi's
/// loops bound it. Against the 2 mm flood fill of the start's component: each area within
/// 0.5 % plus the lattice points inside it where the trunk cannot be placed (thin bands where
/// an arm's IK from the default pose changes branch: the CoM jumps across them); every
/// infeasible lattice point inside the inner bound is such a band point; for the trace, at
/// most 0.1 % of the points feasible outside the outer bound.
#[test]
fn g1_ladder_against_its_component() {
    let h = 0.002;
    let c = g1_ladder();
    let mut ws = legfeas::feasibility::RegionWorkspace::new();
    let st = start_point(&c.model, &c.spec, c.kind, &c.config, &mut ws).unwrap();
    let (l, unplaced) = component(&c, h, st.center, &st.warm);
    let methods = [
        GlobalMethod::Trace {
            resolution: 0.005,
            epsilon: 1e-4,
        },
        GlobalMethod::Voronoi {
            samples: 200,
            seed: 0,
            refine: 0.5,
        },
    ];
    for m in &methods {
        let g = global_region(&c.model, &c.spec, c.kind, &c.config, m, &mut ws);
        let name = m.name();
        assert_eq!(g.status, GlobalStatus::Ok, "{name}");
        let lc = check(&l, &g, h, 2e-4);
        let bands = unplaced.iter().filter(|p| g.region.contains(**p)).count() as f64 * h * h;
        let err = (g.area - lc.area) / lc.area;
        println!(
            "g1 {name}: area {:.5} [{:.5}, {:.5}], lattice {:.5} ({:+.2} %), bands {:.5}, {} of {} points: {} feasible outside outer, {} infeasible inside inner",
            g.area, g.bounds.area_inner, g.bounds.area_outer, lc.area, 100.0 * err, bands,
            l.len(), lc.points, lc.outside_outer_feasible, lc.inside_inner_infeasible
        );
        assert!(
            (g.area - lc.area).abs() <= 0.005 * lc.area + bands,
            "{name}: {} vs lattice {} (bands {bands})",
            g.area,
            lc.area
        );
        assert!(g.bounds.area_inner <= g.area && g.area <= g.bounds.area_outer);
        // The trace's polygon is the whole loop; Voronoi's `outer` is its largest loop, and
        // the bands cut the region into several (their areas are all counted).
        if matches!(m, GlobalMethod::Trace { .. }) {
            assert!(lc.outside_outer_feasible * 1000 <= lc.points);
        }
        for (p, ok) in &l {
            let inside = g
                .bounds
                .inner
                .signed_distance(*p)
                .unwrap_or(f64::NEG_INFINITY)
                > 2e-4;
            assert!(
                *ok || !inside || unplaced.contains(p),
                "{name} {p:?}: placed, outside its own region, inside the inner bound"
            );
        }
    }
    let sip = c.region(&GlobalMethod::Sip(SipConfig::default()), &mut ws);
    assert_eq!(sip.status, GlobalStatus::NotConverged);
}

/// Voronoi's spread over seeds on HyQ 4-stance, one thread, against the 2 mm lattice (run by
/// hand: `cargo test --release --test it global_bounds::voronoi_seeds -- --ignored
/// --nocapture`; figures in `benches/README.md`).
#[test]
#[ignore]
fn voronoi_seeds() {
    let h = 0.002;
    let c = hyq4();
    let mut ws = legfeas::feasibility::RegionWorkspace::new();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let g0 = c.region(&GlobalMethod::Sip(SipConfig::default()), &mut ws);
    let l = lattice_around(&c, &g0, h);
    let lc = check(&l, &g0, h, 2e-4);
    for (samples, refine) in [(80, 0.5), (100, 0.5), (100, 0.7), (150, 0.7), (200, 0.7)] {
        let mut errs = Vec::new();
        let mut ms = Vec::new();
        let mut wrong = Vec::new();
        for seed in 0..5 {
            let m = GlobalMethod::Voronoi {
                samples,
                seed,
                refine,
            };
            let t = std::time::Instant::now();
            let g =
                pool.install(|| global_region(&c.model, &c.spec, c.kind, &c.config, &m, &mut ws));
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            errs.push(100.0 * (g.area - lc.area) / lc.area);
            let gc = check(&l, &g, h, 2e-4);
            wrong.push(format!(
                "{}/{}",
                gc.outside_outer_feasible, gc.inside_inner_infeasible
            ));
        }
        println!(
            "voronoi {samples} refine {refine}: errors {:?} ms {:?} wrong side (outer/inner) {:?}",
            errs.iter().map(|e| format!("{e:+.2}")).collect::<Vec<_>>(),
            ms.iter().map(|e| format!("{e:.0}")).collect::<Vec<_>>(),
            wrong
        );
    }
}
