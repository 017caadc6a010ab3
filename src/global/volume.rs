//! Layer 5 (global) — may use: math, bounds, lp, geometry, feasibility, robot, nalgebra.
//!
//! The 3D feasible volume (thesis §5-4, Fig. 5-10): the global region at each of a list of
//! trunk heights and the volume they enclose — the slices' true areas (and their inner and
//! outer bounds) integrated over the height by the trapezoid rule — with the thesis's convex
//! hull of the stacked slices (points `(x, y, height)`) and its volume alongside. The bounds
//! bound the slices; between two heights the area is taken as linear. A height where the region vanishes is reported with the reason: the footholds out
//! of reach (`ik_failure`), a limb at a singular configuration (`singular`: the smallest
//! singular value of a stance limb's Jacobian, relative to its largest, below
//! [`SINGULAR_RATIO`] at the default configuration), no feasible CoM (`empty`), or SIP not
//! converging (`not_converged`).

use super::{global_region, GlobalMethod, GlobalRegion, GlobalStatus};
use crate::feasibility::{RegionConfig, RegionKind, RegionWorkspace};
use crate::geometry::{convex_hull_3d, Hull3};
use crate::robot::stance::{build_stance, ModelStanceSpec, StanceOutcome};
use crate::robot::RobotModel;
use nalgebra::Matrix3;

/// A stance limb's Jacobian is singular when `σ_min / σ_max` is below this.
pub const SINGULAR_RATIO: f64 = 1e-3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SliceStatus {
    Ok,
    Empty,
    IkFailure,
    Singular,
    NotConverged,
    /// The grid's lattice, or the volume's sample budget
    /// ([`crate::bounds::MAX_GLOBAL_SAMPLES`]), is exceeded: not computed.
    TooManySamples,
}

impl SliceStatus {
    pub fn name(self) -> &'static str {
        match self {
            SliceStatus::Ok => "ok",
            SliceStatus::Empty => "empty",
            SliceStatus::IkFailure => "ik_failure",
            SliceStatus::Singular => "singular",
            SliceStatus::NotConverged => "not_converged",
            SliceStatus::TooManySamples => "too_many_samples",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    /// Trunk height (m, world z of the trunk frame).
    pub height: f64,
    pub status: SliceStatus,
    /// The smallest `σ_min / σ_max` over the stance limbs' Jacobians at the default
    /// configuration; `None` when the trunk cannot be placed there.
    pub singular_ratio: Option<f64>,
    pub region: GlobalRegion,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    pub slices: Vec<Slice>,
    /// Hull of the slices' hulls' vertices lifted to their heights (the thesis's volume).
    pub hull: Hull3,
    pub hull_volume: f64,
    /// The trapezoid rule over the sorted heights of the slices' areas, inner and outer
    /// bounds (a slice that was not computed counts 0).
    pub volume: f64,
    pub volume_inner: f64,
    pub volume_outer: f64,
}

/// `∫ f dz` by the trapezoid rule over `(z, f)` sorted by `z`.
fn trapezoid(mut v: Vec<(f64, f64)>) -> f64 {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.windows(2)
        .map(|w| 0.5 * (w[1].0 - w[0].0) * (w[0].1 + w[1].1))
        .sum()
}

/// `σ_min / σ_max` of a 3 × n Jacobian given by its columns.
fn singular_ratio(columns: &[[f64; 3]]) -> f64 {
    let mut jjt = Matrix3::zeros();
    for c in columns {
        let v = nalgebra::Vector3::from(*c);
        jjt += v * v.transpose();
    }
    let ev = jjt.symmetric_eigenvalues();
    let (mn, mx) = ev
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
    if mx <= 0.0 {
        0.0
    } else {
        (mn.max(0.0) / mx).sqrt()
    }
}

/// The volume of `kind` over `heights` (trunk z) by `method`; `spec`'s trunk xy is each
/// slice's default position.
pub fn volume(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    method: &GlobalMethod,
    heights: &[f64],
    ws: &mut RegionWorkspace,
) -> Volume {
    let mut slices = Vec::with_capacity(heights.len());
    let mut pts = Vec::new();
    // Grid slices have no sample count up front: their samples are counted as they go, and
    // once the budget is spent the remaining slices are not computed.
    let mut samples_used = 0.0;
    for &h in heights {
        if samples_used >= crate::bounds::MAX_GLOBAL_SAMPLES {
            slices.push(Slice {
                height: h,
                status: SliceStatus::TooManySamples,
                singular_ratio: None,
                region: GlobalRegion::failed(*method, GlobalStatus::TooManySamples),
            });
            continue;
        }
        let mut s = spec.clone();
        s.trunk.position[2] = h;
        let singular = match build_stance(model, &s) {
            StanceOutcome::Ready(ms) => Some(
                ms.limbs
                    .iter()
                    .map(|a| singular_ratio(&a.columns))
                    .fold(f64::INFINITY, f64::min),
            ),
            StanceOutcome::IkFailed { .. } => None,
        };
        let region = global_region(model, &s, kind, cfg, method, ws);
        samples_used += region.counts.total as f64;
        let status = match region.status {
            GlobalStatus::IkFailure => SliceStatus::IkFailure,
            GlobalStatus::TooManySamples => SliceStatus::TooManySamples,
            _ if singular.is_some_and(|r| r < SINGULAR_RATIO) => SliceStatus::Singular,
            GlobalStatus::Empty => SliceStatus::Empty,
            GlobalStatus::NotConverged => SliceStatus::NotConverged,
            GlobalStatus::Ok => SliceStatus::Ok,
        };
        pts.extend(region.hull.vertices().iter().map(|v| [v[0], v[1], h]));
        slices.push(Slice {
            height: h,
            status,
            singular_ratio: singular,
            region,
        });
    }
    let hull = convex_hull_3d(&pts, 1e-9);
    let integrate = |f: fn(&GlobalRegion) -> f64| {
        trapezoid(slices.iter().map(|s| (s.height, f(&s.region))).collect())
    };
    Volume {
        volume: integrate(|r| r.area),
        volume_inner: integrate(|r| r.bounds.area_inner),
        volume_outer: integrate(|r| r.bounds.area_outer),
        hull_volume: hull.volume,
        hull,
        slices,
    }
}
