//! Layer 4 (eval) — may use: math, lp, geometry, feasibility, serde, serde_json.
//!
//! The `legfeas eval` contract (SPEC §4): a JSON problem in, a JSON result out. This module
//! takes text and returns values; reading files, timing and printing are the binary's.
//!
//! * [`parse`] — JSON text → [`Problem`]: the spec structs mirror the JSON with unknown keys
//!   rejected, then [`resolve`]-style validation applies every default and checks every value
//!   before any work, with errors that name the field path and the fix.
//! * [`solve`] — [`Problem`] → [`Solution`].
//! * [`to_json`] — [`Solution`] → the result JSON of SPEC §4.1.

mod spec;

use crate::feasibility::{
    compute_region, RegionConfig, RegionKind, RegionOutcome, RegionStatus, RegionWorkspace, Stance,
};
use crate::math::Vec2;
use serde_json::{json, Value};

pub use spec::parse;

/// Bad input: the field (a JSON path such as `contacts[2].normal`) and what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct InputError {
    pub path: String,
    pub message: String,
}

impl InputError {
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        InputError {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// A resolved, validated problem.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    Region(RegionProblem),
}

/// A region problem from raw limb data (SPEC §4.1).
#[derive(Clone, Debug, PartialEq)]
pub struct RegionProblem {
    pub kind: RegionKind,
    pub stance: Stance,
    pub config: RegionConfig,
    /// The CoM whose margin is reported.
    pub com: Option<Vec2>,
}

/// The answer to a [`Problem`].
#[derive(Clone, Debug, PartialEq)]
pub enum Solution {
    Region {
        kind: RegionKind,
        outcome: RegionOutcome,
        com: Option<Vec2>,
    },
}

/// Per-thread scratch for [`solve`].
#[derive(Default)]
pub struct Workspace {
    region: RegionWorkspace,
}

/// Solves a problem. Numerical outcomes are in the solution's status.
pub fn solve(problem: &Problem, ws: &mut Workspace) -> Solution {
    match problem {
        Problem::Region(p) => Solution::Region {
            kind: p.kind,
            outcome: compute_region(&p.stance, p.kind, &p.config, &mut ws.region),
            com: p.com,
        },
    }
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// The result JSON (SPEC §4.1).
pub fn to_json(solution: &Solution) -> Value {
    match solution {
        Solution::Region { kind, outcome, com } => {
            let poly = &outcome.polygon;
            let empty = outcome.status == RegionStatus::Empty;
            let mut m = serde_json::Map::new();
            m.insert("kind".into(), json!(kind.name()));
            m.insert("status".into(), json!(outcome.status.name()));
            m.insert("vertices".into(), json!(poly.vertices()));
            m.insert("area".into(), json!(outcome.area));
            m.insert("outer_vertices".into(), json!(outcome.outer.vertices()));
            m.insert("outer_area".into(), finite_or_null(outcome.outer_area));
            m.insert("solves".into(), json!(outcome.solves));
            m.insert(
                "centroid".into(),
                poly.centroid()
                    .filter(|_| !empty)
                    .map_or(Value::Null, |c| json!(c)),
            );
            m.insert(
                "chebyshev".into(),
                poly.chebyshev().filter(|_| !empty).map_or(
                    Value::Null,
                    |c| json!({"center": c.center, "radius": c.radius}),
                ),
            );
            if let Some(c) = com {
                m.insert(
                    "margin".into(),
                    poly.signed_distance(*c).map_or(Value::Null, |d| json!(d)),
                );
            }
            if outcome.status == RegionStatus::Unbounded {
                m.insert("rays".into(), json!(outcome.rays));
            }
            Value::Object(m)
        }
    }
}
