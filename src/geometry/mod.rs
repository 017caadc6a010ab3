//! Layer 2 (geometry) — may use: math, lp.
//!
//! Pure convex 2-D geometry, the iterative projection and a 3-D convex hull (for volumes). Everything here works on plain
//! points and an abstract [`SupportOracle`]; no robot, no physics.

pub mod hull3;
pub mod polygon;
pub mod projection;

pub use hull3::{convex_hull_3d, Hull3};
pub use polygon::{Chebyshev, ConvexPolygon};
pub use projection::{
    project, Projection, ProjectionConfig, ProjectionMethod, ProjectionStatus, RefineOrder,
    Support, SupportOracle,
};
