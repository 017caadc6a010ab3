//! Layer 6 (analysis) — limit cycles of the planar bounding model (thesis Ch. 3): the
//! parameter table of `eval` problems and `[cycle]` jobs, mirrored one to one, and its one
//! validation. The numerics (periodic orbits, the Poincaré map's Jacobians, spectra) and the
//! ranges of every parameter are [`crate::cycle`]'s.

use super::InputError;
use crate::cycle::BoundingParams;
use serde::Deserialize;

/// The bounding-model parameters a problem or job sets (the rest keep their defaults).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParametersSpec {
    pub mass: Option<f64>,
    pub gravity: Option<f64>,
    pub radius_of_gyration: Option<f64>,
    pub hip_spacing: Option<f64>,
    pub com_offset: Option<f64>,
    pub foot_depth: Option<f64>,
    pub apex_height: Option<f64>,
    pub bezier: Option<[f64; 5]>,
    pub dt: Option<f64>,
}

impl ParametersSpec {
    /// The parameters with the defaults applied, each checked against its range; errors are
    /// keyed by the parameter's name.
    pub fn resolve(&self) -> Result<BoundingParams, InputError> {
        let mut p = BoundingParams::default();
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = self.$f { p.$f = v; } )* };
        }
        set!(
            mass,
            gravity,
            radius_of_gyration,
            hip_spacing,
            com_offset,
            foot_depth,
            apex_height,
            bezier,
            dt
        );
        p.validate().map_err(|(k, m)| InputError::new(k, m))?;
        Ok(p)
    }
}
