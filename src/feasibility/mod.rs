//! Layer 3 (feasibility) — may use: math, lp, geometry.
//!
//! One stance → LP/SOCP → region. Contacts and friction models ([`contact`]), leg force
//! polytopes ([`polytope`]), the static-equilibrium program ([`stance`]) and the region
//! computation with its statuses ([`region`]).

pub mod contact;
pub mod polytope;
pub mod region;
pub mod stance;

pub use contact::{Contact, ContactKind, FrictionModel};
pub use polytope::{LegActuation, SharedActuation};
pub use region::{
    compute_region, is_feasible, ray_exit, Backend, RayExit, RegionConfig, RegionOutcome,
    RegionStatus, RegionWorkspace,
};
pub use stance::{ComBox, RegionKind, Stance};
