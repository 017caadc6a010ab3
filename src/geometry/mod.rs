//! Layer 2 (geometry) — may use: math, lp.
//!
//! Pure convex 2-D geometry and the iterative projection. Everything here works on plain
//! points and an abstract [`SupportOracle`]; no robot, no physics.

pub mod polygon;
pub mod projection;

pub use polygon::{Chebyshev, ConvexPolygon};
pub use projection::{
    project, Projection, ProjectionConfig, ProjectionStatus, RefineOrder, Support, SupportOracle,
};
