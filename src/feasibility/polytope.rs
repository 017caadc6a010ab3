//! Layer 3 (feasibility) — may use: math, lp, geometry.
//!
//! Leg force polytopes (Eq. 4-16, 5-5 … 5-9).
//!
//! The static torques of a limb in contact are `τ = g(q) − Jᵀ f` (SPEC §1), with `J` the
//! 3 × n_l translational Jacobian of the contact point in world axes and `g` the gravity
//! torques of the limb's own links. With limits `τ_min ≤ τ ≤ τ_max` the admissible contact
//! forces form the polytope
//!
//! `A = { f | Jᵀ f ≤ g − τ_min,  −Jᵀ f ≤ τ_max − g }`  (H form, any n_l),
//!
//! and for a square, non-singular `J` its vertices are `f = J⁻ᵀ (g − τ)` for the `2^n_l`
//! corners `τ` of the torque box (V form, Eq. 4-17).

use crate::math::*;
use nalgebra::{Matrix3, Vector3};

/// A limb that touches at several points (a sole's corners): its torques are
/// `τ = g(q) − Σ_k J_kᵀ f_k` over the contacts `contacts[k]` of the stance, `J_k` the
/// translational Jacobian of point `k` (`columns[k][j]`, world axes).
#[derive(Clone, Debug, PartialEq)]
pub struct SharedActuation {
    /// Indices into the stance's contacts (which carry no actuation of their own).
    pub contacts: Vec<usize>,
    pub columns: Vec<Vec<Vec3>>,
    pub gravity_torque: Vec<f64>,
    pub torque_max: Vec<f64>,
    pub torque_min: Vec<f64>,
}

impl SharedActuation {
    /// The limb of actuation `a` (of the point `reference`) touching at `points` (world), the
    /// stance's contacts `contacts`: point k moves with `a.columns[j] + angular[j] × (p_k −
    /// reference)` per unit rate of joint j (`angular[j]`: the joint's angular velocity, zero
    /// for a prismatic joint).
    pub(crate) fn at_points(
        a: &LegActuation,
        angular: &[Vec3],
        reference: Vec3,
        points: &[Vec3],
        contacts: Vec<usize>,
    ) -> Self {
        let columns = points
            .iter()
            .map(|p| {
                let r = sub3(*p, reference);
                a.columns
                    .iter()
                    .zip(angular)
                    .map(|(c, w)| add3(*c, cross3(*w, r)))
                    .collect()
            })
            .collect();
        SharedActuation {
            contacts,
            columns,
            gravity_torque: a.gravity_torque.clone(),
            torque_max: a.torque_max.clone(),
            torque_min: a.torque_min.clone(),
        }
    }

    /// The rows `Σ_k r_k · f_k ≤ h` of the torque limits: per joint, `(r_k per contact, h)`
    /// (rows for infinite limits are left out).
    pub(crate) fn h_form(&self) -> Vec<(Vec<Vec3>, f64)> {
        let n = self.gravity_torque.len();
        let mut out = Vec::with_capacity(2 * n);
        for j in 0..n {
            let cols: Vec<Vec3> = self.columns.iter().map(|c| c[j]).collect();
            let g = self.gravity_torque[j];
            if self.torque_min[j].is_finite() {
                out.push((cols.clone(), g - self.torque_min[j]));
            }
            if self.torque_max[j].is_finite() {
                out.push((
                    cols.iter().map(|c| scale3(*c, -1.0)).collect(),
                    self.torque_max[j] - g,
                ));
            }
        }
        out
    }
}

/// A limb's actuation data at one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct LegActuation {
    /// Columns of `J` (3 × n_l): `columns[j]` is the contact-point velocity per unit rate of
    /// joint `j`, world axes.
    pub columns: Vec<Vec3>,
    pub gravity_torque: Vec<f64>,
    pub torque_max: Vec<f64>,
    pub torque_min: Vec<f64>,
}

impl LegActuation {
    pub fn joints(&self) -> usize {
        self.columns.len()
    }

    /// The half-spaces `r · f ≤ h` of the force polytope (rows for infinite limits are left
    /// out).
    pub(crate) fn h_form(&self) -> Vec<(Vec3, f64)> {
        let mut out = Vec::with_capacity(2 * self.joints());
        for j in 0..self.joints() {
            let c = self.columns[j];
            let g = self.gravity_torque[j];
            if self.torque_min[j].is_finite() {
                out.push((c, g - self.torque_min[j]));
            }
            if self.torque_max[j].is_finite() {
                out.push((scale3(c, -1.0), self.torque_max[j] - g));
            }
        }
        out
    }

    /// The joints with at least one finite torque limit (the others constrain nothing).
    pub(crate) fn limited_joints(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.joints())
            .filter(|&j| self.torque_min[j].is_finite() || self.torque_max[j].is_finite())
    }

    /// The joint torques that hold the contact force `f`.
    pub fn torques(&self, f: Vec3) -> Vec<f64> {
        (0..self.joints())
            .map(|j| self.gravity_torque[j] - dot3(self.columns[j], f))
            .collect()
    }

    /// The vertices of the force polytope, for a square (3-joint) non-singular Jacobian with
    /// finite limits; `None` otherwise (use the H form).
    pub fn vertices(&self) -> Option<Vec<Vec3>> {
        if self.joints() != 3
            || self
                .torque_max
                .iter()
                .chain(&self.torque_min)
                .any(|t| !t.is_finite())
        {
            return None;
        }
        let c = &self.columns;
        let j = Matrix3::new(
            c[0][0], c[1][0], c[2][0], c[0][1], c[1][1], c[2][1], c[0][2], c[1][2], c[2][2],
        );
        let jt_inv = j.transpose().try_inverse()?;
        let mut out = Vec::with_capacity(8);
        for corner in 0..8u32 {
            let tau = Vector3::from_fn(|i, _| {
                if corner & (1 << i) != 0 {
                    self.torque_max[i]
                } else {
                    self.torque_min[i]
                }
            });
            let g = Vector3::from_column_slice(&self.gravity_torque);
            let f = jt_inv * (g - tau);
            out.push([f[0], f[1], f[2]]);
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertices_satisfy_the_h_form_with_three_active_limits() {
        let leg = LegActuation {
            columns: vec![
                [0.0, -0.5, 0.007],
                [-0.42, 0.001, 0.073],
                [-0.25, -0.003, -0.232],
            ],
            gravity_torque: vec![1.0, -2.0, 0.5],
            torque_max: vec![50.0, 100.0, 100.0],
            torque_min: vec![-40.0, -100.0, -90.0],
        };
        let h = leg.h_form();
        for f in leg.vertices().unwrap() {
            let slack: Vec<f64> = h.iter().map(|(r, b)| b - dot3(*r, f)).collect();
            let scale = 100.0;
            assert!(slack.iter().all(|s| *s >= -1e-9 * scale));
            assert_eq!(slack.iter().filter(|s| s.abs() <= 1e-9 * scale).count(), 3);
            // The torques are at a corner of the box.
            for (j, t) in leg.torques(f).iter().enumerate() {
                assert!(
                    (t - leg.torque_max[j]).abs() < 1e-9 || (t - leg.torque_min[j]).abs() < 1e-9
                );
            }
        }
    }
}
