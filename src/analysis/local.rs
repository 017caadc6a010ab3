//! Layer 6 (analysis) — local regions (`friction`, `actuation`, `feasible`; thesis Alg. 1, 2)
//! of a task's stance: the region, its area and the whole-body CoM's margin in it, the
//! centroid and Chebyshev disc.

use super::registry::{fields_of, typed, Kind};
use super::{backend, projection, Analysis, InputError, Row, ToleranceSpec};
use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::robot::stance::ModelStance;
use serde::Deserialize;

/// The settings of a local region: the projection's tolerances and the solver.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalSettings {
    pub tolerance: Option<ToleranceSpec>,
    /// `"auto"` (default) or `"clarabel"`.
    pub solver: Option<String>,
}

impl LocalSettings {
    /// The region config of the settings (the defaults where they are absent).
    pub fn config(&self) -> Result<RegionConfig, InputError> {
        Ok(RegionConfig {
            projection: projection(self.tolerance.as_ref())?,
            backend: backend(self.solver.as_deref())?,
            ..RegionConfig::default()
        })
    }
}

fn local(kind: RegionKind, v: serde_json::Value) -> Result<Analysis, InputError> {
    let config = typed::<LocalSettings>(v)?.config()?;
    Ok(Analysis::Local { kind, config })
}

/// The kind: the friction region Y_f (thesis Alg. 1): friction cones only.
pub(crate) const FRICTION: Kind = Kind {
    name: "friction",
    keys: fields_of::<LocalSettings>,
    resolve: |v| local(RegionKind::Friction, v),
};

/// The kind: the actuation region Y_a: joint-torque limits only.
pub(crate) const ACTUATION: Kind = Kind {
    name: "actuation",
    keys: fields_of::<LocalSettings>,
    resolve: |v| local(RegionKind::Actuation, v),
};

/// The kind: the feasible region Y_fa (thesis Alg. 2): friction and torque limits.
pub(crate) const FEASIBLE: Kind = Kind {
    name: "feasible",
    keys: fields_of::<LocalSettings>,
    resolve: |v| local(RegionKind::Feasible, v),
};

/// The row of a local region of the stance `ms`.
pub fn row(
    ms: &ModelStance,
    kind: RegionKind,
    config: &RegionConfig,
    ws: &mut RegionWorkspace,
) -> Row {
    let r = compute_region(&ms.stance, kind, config, ws);
    let mut row = Row {
        status: r.status.name().into(),
        com: Some(ms.com),
        mass: Some(ms.stance.mass),
        solves: r.solves as u32,
        ..Row::default()
    };
    if r.status != RegionStatus::Empty {
        // The derived quantities are part of the analysis (and of its time).
        row.area = r.area.is_finite().then_some(r.area);
        row.margin = r.polygon.signed_distance([ms.com[0], ms.com[1]]);
        row.centroid = r.polygon.centroid();
        row.chebyshev = r
            .polygon
            .chebyshev_with(config.backend, &mut ws.chebyshev)
            .map(|c| (c.center, c.radius));
        row.vertices = r.polygon.into_vertices();
    }
    row
}
