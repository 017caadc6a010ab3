//! Layer 3 (feasibility) — may use: math, lp, geometry.
//!
//! Contacts and friction models (SPEC §2.1).
//!
//! A contact has a position `p`, a unit normal `n` pointing from the surface into the robot,
//! a friction coefficient `μ` and a kind: unilateral (pushes only, friction-limited) or
//! bilateral (can pull, no friction limit). Friction models are built around the contact's
//! own normal with the tangent basis `t = normalize(e_x − (e_x·n) n)` (`e_y` when that is
//! shorter than 1e-6), `b = n × t`, and face normals `a_k = cos(2πk/n_e) t + sin(2πk/n_e) b`:
//! * `pyramid_outer`: `a_k·f ≤ μ n·f` (circumscribes the cone);
//! * `pyramid_inner`: `a_k·f ≤ μ cos(π/n_e) n·f` (inscribed, conservative);
//! * `cone`: `‖f − (n·f) n‖ ≤ μ n·f`.

use super::polytope::LegActuation;
use crate::math::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactKind {
    Unilateral,
    Bilateral,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrictionModel {
    PyramidOuter { edges: usize },
    PyramidInner { edges: usize },
    Cone,
}

impl Default for FrictionModel {
    fn default() -> Self {
        FrictionModel::PyramidOuter { edges: 4 }
    }
}

/// The accepted friction model names, for messages.
pub(crate) const FRICTION_MODELS: &str = "\"pyramid_outer\", \"pyramid_inner\" or \"cone\"";

impl FrictionModel {
    /// The model of this name with `edges` pyramid edges; `None` for an unknown name.
    pub fn parse(name: &str, edges: usize) -> Option<FrictionModel> {
        match name {
            "pyramid_outer" => Some(FrictionModel::PyramidOuter { edges }),
            "pyramid_inner" => Some(FrictionModel::PyramidInner { edges }),
            "cone" => Some(FrictionModel::Cone),
            _ => None,
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            FrictionModel::PyramidOuter { .. } => "pyramid_outer",
            FrictionModel::PyramidInner { .. } => "pyramid_inner",
            FrictionModel::Cone => "cone",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    pub position: Vec3,
    /// Unit normal, from the surface into the robot.
    pub normal: Vec3,
    pub mu: f64,
    pub kind: ContactKind,
    /// Optional cap on the normal force `n·f` (N).
    pub max_normal_force: Option<f64>,
    /// The limb's Jacobian, gravity torques and limits (needed by the actuation and
    /// feasible regions).
    pub actuation: Option<LegActuation>,
}

impl Contact {
    /// A unilateral contact with normal +z and no actuation data.
    pub fn flat(position: Vec3, mu: f64) -> Self {
        Contact {
            position,
            normal: [0.0, 0.0, 1.0],
            mu,
            kind: ContactKind::Unilateral,
            max_normal_force: None,
            actuation: None,
        }
    }
}

/// The tangent basis `(t, b)` of a unit normal (SPEC §2.1).
pub(crate) fn tangent_basis(n: Vec3) -> (Vec3, Vec3) {
    let proj = |e: Vec3| sub3(e, scale3(n, dot3(e, n)));
    let mut t = proj([1.0, 0.0, 0.0]);
    if norm3(t) < 1e-6 {
        t = proj([0.0, 1.0, 0.0]);
    }
    let t = scale3(t, 1.0 / norm3(t));
    (t, cross3(n, t))
}

/// A pyramid's edge count and the factor `s` of its rows' `μ s` (1 for the outer pyramid,
/// `cos(π/edges)` for the inner one); `None` for the cone.
fn pyramid_shape(model: FrictionModel) -> Option<(usize, f64)> {
    match model {
        FrictionModel::PyramidOuter { edges } => Some((edges, 1.0)),
        FrictionModel::PyramidInner { edges } => {
            Some((edges, (std::f64::consts::PI / edges as f64).cos()))
        }
        FrictionModel::Cone => None,
    }
}

/// The rows `r_k` of the linearised friction constraint `r_k · f ≤ 0` of a contact (empty for
/// the cone model, which is not linear).
pub fn pyramid_rows(normal: Vec3, mu: f64, model: FrictionModel) -> Vec<Vec3> {
    let Some((edges, s)) = pyramid_shape(model) else {
        return Vec::new();
    };
    let (t, b) = tangent_basis(normal);
    (0..edges)
        .map(|k| {
            let th = std::f64::consts::TAU * k as f64 / edges as f64;
            let (sn, cs) = th.sin_cos();
            let a = [
                cs * t[0] + sn * b[0],
                cs * t[1] + sn * b[1],
                cs * t[2] + sn * b[2],
            ];
            sub3(a, scale3(normal, mu * s))
        })
        .collect()
}

/// The generators (extreme rays) of the pyramid of [`pyramid_rows`]: `f` is in the pyramid
/// iff `f = Σ λ_k g_k` with `λ ≥ 0`. Its cross-section at `n·f = 1` is the regular polygon
/// whose edges are the rows', so the generators are `n + R u_k` with `u_k` the tangent
/// direction half-way between consecutive row directions and `R = μ s / cos(π/edges)`. With
/// μ = 0 the pyramid is the ray of `n`: one generator. Empty for the cone.
pub(crate) fn pyramid_generators(normal: Vec3, mu: f64, model: FrictionModel) -> Vec<Vec3> {
    let Some((edges, s)) = pyramid_shape(model) else {
        return Vec::new();
    };
    if mu * s <= 1e-12 {
        return vec![normal];
    }
    let half = std::f64::consts::PI / edges as f64;
    let r = mu * s / half.cos();
    let (t, b) = tangent_basis(normal);
    (0..edges)
        .map(|k| {
            let (sn, cs) = (half * (2 * k + 1) as f64).sin_cos();
            add3(normal, scale3(add3(scale3(t, cs), scale3(b, sn)), r))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each generator lies on exactly two facets of the H form (consecutive rows) and
    /// strictly inside the others; together they span the pyramid (a point inside, given by
    /// the rows, is a non-negative combination: checked by an LP elsewhere, by the regions
    /// agreeing with the reference supports).
    #[test]
    fn generators_are_the_edges_of_the_rows() {
        for (n, mu) in [
            ([0.0, 0.0, 1.0], 0.7),
            ([0.0, -0.6, 0.8], 0.3),
            ([1.0, 0.0, 0.0], 1.5),
        ] {
            for model in [
                FrictionModel::PyramidOuter { edges: 4 },
                FrictionModel::PyramidInner { edges: 8 },
                FrictionModel::PyramidOuter { edges: 3 },
            ] {
                let rows = pyramid_rows(n, mu, model);
                let gens = pyramid_generators(n, mu, model);
                assert_eq!(gens.len(), rows.len());
                for (k, g) in gens.iter().enumerate() {
                    assert!((dot3(*g, n) - 1.0).abs() < 1e-12);
                    for (j, r) in rows.iter().enumerate() {
                        let tight = j == k || j == (k + 1) % rows.len();
                        let v = dot3(*r, *g);
                        if tight {
                            assert!(v.abs() < 1e-12, "{model:?} g{k} row {j}: {v}");
                        } else {
                            assert!(v < -1e-3, "{model:?} g{k} row {j}: {v}");
                        }
                    }
                }
            }
        }
        assert_eq!(
            pyramid_generators([0.0, 0.0, 1.0], 0.0, FrictionModel::default()),
            vec![[0.0, 0.0, 1.0]]
        );
    }

    #[test]
    fn basis_is_orthonormal_and_follows_the_spec() {
        for n in [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -0.6, 0.8]] {
            let (t, b) = tangent_basis(n);
            assert!((norm3(t) - 1.0).abs() < 1e-15 && (norm3(b) - 1.0).abs() < 1e-15);
            assert!(dot3(t, n).abs() < 1e-15 && dot3(b, n).abs() < 1e-15);
            assert!((dot3(cross3(t, b), n) - 1.0).abs() < 1e-15);
        }
        // e_x is parallel to n = x, so e_y is projected instead.
        assert_eq!(tangent_basis([1.0, 0.0, 0.0]).0, [0.0, 1.0, 0.0]);
        assert_eq!(
            tangent_basis([0.0, 0.0, 1.0]),
            ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        );
    }

    #[test]
    fn four_edge_pyramids() {
        // Outer: |f_x| ≤ μ f_z, |f_y| ≤ μ f_z; inner uses μ/√2.
        let rows = pyramid_rows(
            [0.0, 0.0, 1.0],
            0.5,
            FrictionModel::PyramidOuter { edges: 4 },
        );
        let f_edge = [0.5, 0.0, 1.0];
        assert!(rows.iter().all(|r| dot3(*r, f_edge) <= 1e-15));
        assert!(rows.iter().any(|r| dot3(*r, f_edge).abs() <= 1e-15));
        let rows = pyramid_rows(
            [0.0, 0.0, 1.0],
            0.5,
            FrictionModel::PyramidInner { edges: 4 },
        );
        assert!(rows.iter().any(|r| dot3(*r, f_edge) > 0.1));
        let f_in = [0.5 / 2f64.sqrt(), 0.0, 1.0];
        assert!(rows.iter().all(|r| dot3(*r, f_in) <= 1e-15));
    }
}
