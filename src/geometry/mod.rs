//! Layer 2 (geometry) — may use: math, lp, rayon.
//!
//! Pure 2-D geometry (convex polygons, and simple ones that need not be convex), the iterative projection, a 3-D convex hull (for volumes) and
//! centroidal Voronoi tessellations of boxes in any dimension (for the jobs' stance samples).
//! Everything here works on plain points and an abstract [`SupportOracle`]; no robot, no
//! physics.

pub mod cvt;
pub mod hull3;
pub mod polygon;
pub mod projection;
pub mod simple;

pub use hull3::{convex_hull_3d, Hull3};
pub use polygon::{Chebyshev, ConvexPolygon};
pub use projection::{
    project, Projection, ProjectionConfig, ProjectionMethod, ProjectionStatus, RefineOrder,
    Support, SupportOracle,
};
pub use simple::{star_polygon, trace_union, SimplePolygon};
