//! Layer 6 (analysis) — local regions (`friction`, `actuation`, `feasible`; thesis Alg. 1, 2)
//! of a task's stance: the region, its area and the whole-body CoM's margin in it, the
//! centroid and Chebyshev disc.

use super::Row;
use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::robot::stance::ModelStance;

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
