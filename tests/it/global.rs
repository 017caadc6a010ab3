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
    let g = sip(
        &m,
        &sp,
        RegionKind::Feasible,
        &cfg,
        &SipConfig::default(),
        &mut ws,
    );
    assert_eq!(g.status, SipStatus::Converged, "{:?}", g.directions);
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
    assert_eq!(a.status, SipStatus::Converged);
    assert_eq!(b.status, SipStatus::Converged);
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
    assert_eq!(t.status, SipStatus::Converged, "{:?}", t.directions);
    let tri = ConvexPolygon::hull(&FEET[..3]);
    for v in t.polygon.vertices() {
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
