//! Layer 3 (cycle) — may use: math, bounds, nalgebra, serde, toml, rayon (for [`sweep`] only).
//!
//! Limit cycles of the planar asymmetric bounding model (thesis Ch. 3; the complete
//! specification is `shared/specs/limit-cycle.md`, whose section numbers are cited here):
//! the gait timing and Bézier unit impulse (§3), the equations of motion with both legs'
//! lever arms rotating with the trunk (§4), RK4 with the forces evaluated at the stage times
//! (§5), the periodic orbit (§6: vertical amplitudes and `a_hx` from periodicity, `θ0, θ̇0` by
//! Newton on `Φ_θ − I`, `a_fx` by a 1-D Newton on the cost), the Poincaré map on
//! `y = (z, θ, ẋ, θ̇)` with its exact Jacobian (variational equations through the same RK4
//! stages) and by central finite differences, the spectrum, the pitch determinant and the
//! conservation checks (§7, §8).
//!
//! [`sweep`] solves stance times in parallel with rayon: a departure from "rayon only in
//! `exec`", because a sweep over stance times is this module's own unit of work and each
//! stance time is solved sequentially inside.

use crate::bounds::Range;
use nalgebra::{Complex, Matrix4, Matrix6, Vector6};
use serde::Deserialize;

/// Model parameters (§2). Defaults: the HyQ bounding set of `models/hyq_bounding.toml`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundingParams {
    pub mass: f64,
    pub gravity: f64,
    pub radius_of_gyration: f64,
    pub hip_spacing: f64,
    pub com_offset: f64,
    pub foot_depth: f64,
    pub apex_height: f64,
    pub bezier: [f64; 5],
    pub dt: f64,
}

/// The shipped HyQ parameter set (TOML with sources).
pub(crate) const HYQ_BOUNDING: &str = include_str!("../../models/hyq_bounding.toml");

#[derive(Deserialize)]
struct ParamFile {
    #[serde(rename = "name")]
    _name: String,
    parameters: BoundingParams,
}

impl Default for BoundingParams {
    fn default() -> Self {
        let f: ParamFile = toml::from_str(HYQ_BOUNDING).expect("the shipped parameter file parses");
        f.parameters
    }
}

/// The scalar parameters, by name (`bezier` is the only non-scalar one).
pub const SCALAR_PARAMETERS: [&str; 8] = [
    "mass",
    "gravity",
    "radius_of_gyration",
    "hip_spacing",
    "com_offset",
    "foot_depth",
    "apex_height",
    "dt",
];

const fn range(lo: f64, hi: f64, unit: &'static str) -> Range {
    Range {
        lo,
        hi,
        lo_open: false,
        unit,
    }
}

/// The unit of each of [`SCALAR_PARAMETERS`], as `plan` prints it after the value.
pub(crate) const PARAMETER_UNITS: [&str; 8] = [" kg", " m/s²", " m", " m", " m", " m", " m", " s"];

/// The physical range of each of [`SCALAR_PARAMETERS`], in order: wide enough for any
/// legged robot, narrow enough that a cycle is a bounded computation (with `dt` and the swing
/// time from `apex_height` and `gravity` they set the steps per cycle, bounded again by
/// [`crate::bounds::MAX_CYCLE_STEPS`]).
pub const PARAMETER_RANGES: [Range; 8] = [
    range(0.1, 1e4, "kg"),
    range(0.1, 100.0, "m/s²"),
    range(1e-3, 10.0, "m"),
    range(1e-2, 10.0, "m"),
    range(-10.0, 10.0, "m"),
    range(1e-3, 10.0, "m"),
    range(1e-4, 10.0, "m"),
    range(1e-5, 1e-2, "s"),
];

/// The range of each Bézier control point (the profile is normalised by their mean).
pub const BEZIER_RANGE: Range = range(0.0, 1e3, "");

impl BoundingParams {
    /// Sets the scalar parameter `i` of [`SCALAR_PARAMETERS`].
    pub fn set(&mut self, i: usize, v: f64) {
        match i {
            0 => self.mass = v,
            1 => self.gravity = v,
            2 => self.radius_of_gyration = v,
            3 => self.hip_spacing = v,
            4 => self.com_offset = v,
            5 => self.foot_depth = v,
            6 => self.apex_height = v,
            _ => self.dt = v,
        }
    }
    /// The scalar parameter `i` of [`SCALAR_PARAMETERS`].
    pub fn get(&self, i: usize) -> f64 {
        [
            self.mass,
            self.gravity,
            self.radius_of_gyration,
            self.hip_spacing,
            self.com_offset,
            self.foot_depth,
            self.apex_height,
            self.dt,
        ][i]
    }

    /// Checks every value against [`PARAMETER_RANGES`] and [`BEZIER_RANGE`]; returns the
    /// key of the first bad one (`bezier[i]` for a control point) with the reason.
    pub(crate) fn validate(&self) -> Result<(), (String, String)> {
        for (i, r) in PARAMETER_RANGES.iter().enumerate() {
            r.check(self.get(i))
                .map_err(|m| (SCALAR_PARAMETERS[i].to_string(), m))?;
        }
        BEZIER_RANGE
            .check_all(&self.bezier)
            .map_err(|(i, m)| (format!("bezier[{i}]"), m))?;
        let max = self.bezier.iter().fold(0.0, |a: f64, b| a.max(*b));
        if self.bezier.iter().sum::<f64>() < 1e-3 * max.max(1.0) {
            return Err((
                "bezier".into(),
                "the control points sum to (nearly) zero: the impulse profile has no shape; give points with a sum of at least 1e-3".into(),
            ));
        }
        Ok(())
    }

    /// Integration steps of one cycle of stance time `stance` (period / dt).
    pub fn steps(&self, stance: f64) -> f64 {
        ((self.swing_time() + stance) / self.dt).round().max(1.0)
    }
    pub fn inertia(&self) -> f64 {
        self.mass * self.radius_of_gyration * self.radius_of_gyration
    }
    /// Swing time `T_sw = 2 sqrt(2 z_apex / g)`.
    pub fn swing_time(&self) -> f64 {
        2.0 * (2.0 * self.apex_height / self.gravity).sqrt()
    }
    /// Foot points in the body frame, front then hind (§2).
    fn feet(&self) -> [[f64; 2]; 2] {
        let (l, d, h) = (self.hip_spacing, self.com_offset, self.foot_depth);
        [[l / 2.0 - d, -h], [-l / 2.0 - d, -h]]
    }
}

/// The gait timing of one stance time (§3).
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    pub stance: f64,
    pub period: f64,
    pub flight: f64,
    /// Touchdown times of the front and hind stances in `[0, T)`.
    pub on: [f64; 2],
    pub steps: usize,
    pub h: f64,
    beta: f64,
    bezier: [f64; 5],
}

impl Schedule {
    pub fn new(p: &BoundingParams, stance: f64) -> Schedule {
        let t_sw = p.swing_time();
        let period = t_sw + stance;
        let flight = (period - 2.0 * stance) / 2.0;
        let on_f = (flight / 2.0).rem_euclid(period);
        let on_h = (on_f + period / 2.0).rem_euclid(period);
        let steps = ((period / p.dt).round() as usize).max(1);
        Schedule {
            stance,
            period,
            flight,
            on: [on_f, on_h],
            steps,
            h: period / steps as f64,
            beta: p.bezier.iter().sum::<f64>() / 5.0,
            bezier: p.bezier,
        }
    }

    /// The unit impulse profile `i(τ)` (1/s).
    pub fn impulse(&self, tau: f64) -> f64 {
        if !(0.0..=self.stance).contains(&tau) {
            return 0.0;
        }
        let s = tau / self.stance;
        let c = [1.0, 4.0, 6.0, 4.0, 1.0];
        let b: f64 = (0..5)
            .map(|k| c[k] * s.powi(k as i32) * (1.0 - s).powi(4 - k as i32) * self.bezier[k])
            .sum();
        b / (self.beta * self.stance)
    }

    /// `(i_f, i_h)` at time `t`.
    #[inline]
    pub fn profiles(&self, t: f64) -> [f64; 2] {
        [0, 1].map(|i| self.impulse((t - self.on[i]).rem_euclid(self.period)))
    }
}

/// Impulse amplitudes (N·s): front x, front z, hind x, hind z.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Amplitudes {
    pub fx: f64,
    pub fz: f64,
    pub hx: f64,
    pub hz: f64,
}

struct Model<'a> {
    p: &'a BoundingParams,
    s: &'a Schedule,
    a: Amplitudes,
    feet: [[f64; 2]; 2],
    inertia: f64,
    /// Small-angle model (`sin θ ≈ θ`, `cos θ ≈ 1`): only for the initial guess.
    linear: bool,
}

impl Model<'_> {
    /// `ṡ` and `∂θ̈/∂θ` at time `t`.
    #[inline]
    fn rhs(&self, t: f64, s: &Vector6<f64>) -> (Vector6<f64>, f64) {
        let [i_f, i_h] = self.s.profiles(t);
        let f = [
            [self.a.fx * i_f, self.a.fz * i_f],
            [self.a.hx * i_h, self.a.hz * i_h],
        ];
        let (sn, cs) = if self.linear {
            (s[2], 1.0)
        } else {
            s[2].sin_cos()
        };
        let mut tau = 0.0;
        let mut dtau = 0.0;
        for k in 0..2 {
            let b = self.feet[k];
            let r = [cs * b[0] - sn * b[1], sn * b[0] + cs * b[1]];
            tau += r[0] * f[k][1] - r[1] * f[k][0];
            let r0 = if self.linear { b } else { r };
            dtau -= r0[0] * f[k][0] + r0[1] * f[k][1];
        }
        let m = self.p.mass;
        let ds = Vector6::new(
            s[3],
            s[4],
            s[5],
            (f[0][0] + f[1][0]) / m,
            (f[0][1] + f[1][1]) / m - self.p.gravity,
            tau / self.inertia,
        );
        (ds, dtau / self.inertia)
    }

    /// The variational right-hand side `A Φ`: A has ones at (0,3), (1,4), (2,5) and
    /// `∂θ̈/∂θ` at (5,2).
    #[inline]
    fn var(phi: &Matrix6<f64>, dth: f64) -> Matrix6<f64> {
        let mut k = Matrix6::zeros();
        for c in 0..6 {
            k[(0, c)] = phi[(3, c)];
            k[(1, c)] = phi[(4, c)];
            k[(2, c)] = phi[(5, c)];
            k[(5, c)] = dth * phi[(2, c)];
        }
        k
    }
}

/// The result of integrating one cycle.
pub struct CycleRun {
    pub end: Vector6<f64>,
    /// `∂s_N / ∂s_0` of the RK4 map, when asked.
    pub jacobian: Option<Matrix6<f64>>,
    /// `Σ_{k=1..N} (θ_k² + θ̇_k²)`.
    pub pitch_sum: f64,
}

/// Integrates one period from `s0` with amplitudes `a` (§5), optionally with the exact
/// Jacobian of the discrete map (the variational equations through the same stages).
pub(crate) fn one_cycle(
    p: &BoundingParams,
    sch: &Schedule,
    a: Amplitudes,
    s0: &Vector6<f64>,
    with_jacobian: bool,
) -> CycleRun {
    integrate(p, sch, a, s0, with_jacobian, false)
}

fn integrate(
    p: &BoundingParams,
    sch: &Schedule,
    a: Amplitudes,
    s0: &Vector6<f64>,
    with_jacobian: bool,
    linear: bool,
) -> CycleRun {
    let m = Model {
        p,
        s: sch,
        a,
        feet: p.feet(),
        inertia: p.inertia(),
        linear,
    };
    let h = sch.h;
    let mut s = *s0;
    let mut phi = Matrix6::identity();
    let mut pitch_sum = 0.0;
    for k in 0..sch.steps {
        let t = k as f64 * h;
        let (k1, d1) = m.rhs(t, &s);
        let s2 = s + k1 * (h / 2.0);
        let (k2, d2) = m.rhs(t + h / 2.0, &s2);
        let s3 = s + k2 * (h / 2.0);
        let (k3, d3) = m.rhs(t + h / 2.0, &s3);
        let s4 = s + k3 * h;
        let (k4, d4) = m.rhs(t + h, &s4);
        if with_jacobian {
            let p1 = Model::var(&phi, d1);
            let p2 = Model::var(&(phi + p1 * (h / 2.0)), d2);
            let p3 = Model::var(&(phi + p2 * (h / 2.0)), d3);
            let p4 = Model::var(&(phi + p3 * h), d4);
            phi += (p1 + p2 * 2.0 + p3 * 2.0 + p4) * (h / 6.0);
        }
        s += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        pitch_sum += s[2] * s[2] + s[5] * s[5];
        if !pitch_sum.is_finite() {
            // Diverged: the rest of the cycle cannot bring it back.
            s.fill(f64::NAN);
            phi.fill(f64::NAN);
            pitch_sum = f64::NAN;
            break;
        }
    }
    CycleRun {
        end: s,
        jacobian: with_jacobian.then_some(phi),
        pitch_sum,
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CycleStatus {
    Converged,
    NotConverged,
    /// The state or the Jacobian became non-finite (the model blew up).
    Diverged,
    /// One cycle needs more than [`crate::bounds::MAX_CYCLE_STEPS`] integration steps.
    TooManySteps,
}

impl CycleStatus {
    pub fn name(self) -> &'static str {
        match self {
            CycleStatus::Converged => "converged",
            CycleStatus::NotConverged => "not_converged",
            CycleStatus::Diverged => "diverged",
            CycleStatus::TooManySteps => "too_many_steps",
        }
    }
}

/// A periodic orbit and its stability (§6–§8).
#[derive(Clone, Debug, PartialEq)]
pub struct CycleSolution {
    pub stance_time: f64,
    pub status: CycleStatus,
    pub theta0: f64,
    pub theta_dot0: f64,
    pub amplitudes: Amplitudes,
    /// ‖r(p)‖∞ of the five periodicity residuals.
    pub residual: f64,
    pub cost: f64,
    /// Outer (a_fx) and inner (θ0, θ̇0) Newton iterations.
    pub iterations: (usize, usize),
    /// `DP4` on `(z, θ, ẋ, θ̇)`, exact.
    pub dp4: Matrix4<f64>,
    /// Eigenvalues of `DP4`, by decreasing modulus.
    pub eigenvalues: Vec<Complex<f64>>,
    pub max_abs_eigenvalue: f64,
    /// `det Φ_θ`.
    pub pitch_determinant: f64,
    /// `J_fz + J_hz − m g T` (N·s), with `J = a`; its value relative to `m g T`; the same with
    /// the impulse the integrator applies; `J_fx + J_hx`.
    pub conservation_vertical: f64,
    pub conservation_vertical_relative: f64,
    pub conservation_vertical_applied: f64,
    pub conservation_horizontal: f64,
    /// No eigenvalue outside the unit circle (beyond 1e-6).
    pub stable: bool,
}

/// Quadrature impulses `Ĩ_f, Ĩ_h` actually applied by RK4 over a cycle (x and z dynamics do
/// not depend on the pitch, so unit amplitudes give them directly).
fn applied_impulses(p: &BoundingParams, sch: &Schedule) -> ([f64; 2], [[f64; 2]; 2]) {
    // Returns (ẋ gained per unit x amplitude, and for z: (Δz, Δż) per unit z amplitude).
    let zero = Vector6::zeros();
    let mut ix = [0.0; 2];
    let mut iz = [[0.0; 2]; 2];
    let g0 = one_cycle(
        &BoundingParams { gravity: 0.0, ..*p },
        sch,
        Amplitudes::default(),
        &zero,
        false,
    )
    .end;
    for leg in 0..2 {
        let mut a = Amplitudes::default();
        if leg == 0 {
            a.fx = 1.0;
            a.fz = 1.0;
        } else {
            a.hx = 1.0;
            a.hz = 1.0;
        }
        let e = one_cycle(&BoundingParams { gravity: 0.0, ..*p }, sch, a, &zero, false).end;
        ix[leg] = p.mass * (e[3] - g0[3]);
        iz[leg] = [e[1] - g0[1], e[4] - g0[4]];
    }
    (ix, iz)
}

impl CycleSolution {
    /// A stance time with no orbit: every value NaN, no eigenvalue.
    fn failed(stance_time: f64, status: CycleStatus) -> CycleSolution {
        let nan = f64::NAN;
        CycleSolution {
            stance_time,
            status,
            theta0: nan,
            theta_dot0: nan,
            amplitudes: Amplitudes {
                fx: nan,
                fz: nan,
                hx: nan,
                hz: nan,
            },
            residual: nan,
            cost: nan,
            iterations: (0, 0),
            dp4: Matrix4::from_element(nan),
            eigenvalues: Vec::new(),
            max_abs_eigenvalue: nan,
            pitch_determinant: nan,
            conservation_vertical: nan,
            conservation_vertical_relative: nan,
            conservation_vertical_applied: nan,
            conservation_horizontal: nan,
            stable: false,
        }
    }
}

/// Solves the periodic orbit of one stance time and its spectrum. Bounded: at most
/// [`crate::bounds::MAX_CYCLE_STEPS`] steps per cycle (else `too_many_steps`), 20 outer and 40
/// inner Newton iterations with at most 21 halvings each, and at most
/// [`crate::bounds::MAX_CYCLE_INTEGRATIONS`] cycles integrated by the search (else
/// `not_converged`); a non-finite state ends it as `diverged`.
pub fn solve(p: &BoundingParams, stance_time: f64) -> CycleSolution {
    let steps = p.steps(stance_time);
    if steps.is_nan() || steps > crate::bounds::MAX_CYCLE_STEPS {
        return CycleSolution::failed(stance_time, CycleStatus::TooManySteps);
    }
    let sch = Schedule::new(p, stance_time);
    let (ix, iz) = applied_impulses(p, &sch);
    // 1. Vertical amplitudes from z- and ż-periodicity: gravity's contribution over a cycle
    //    from rest is (−g T²/2, −g T) exactly (RK4 is exact on polynomials of degree ≤ 3).
    let t = sch.period;
    let g = p.gravity;
    let rhs = [g * t * t / 2.0, g * t];
    // Unit amplitudes move z by iz[leg][0]/m-scaled values: iz holds Δz, Δż per unit
    // amplitude (from rest), so solve [iz_f iz_h] a = rhs.
    let (a11, a12, a21, a22) = (iz[0][0], iz[1][0], iz[0][1], iz[1][1]);
    let det = a11 * a22 - a12 * a21;
    let a_fz = (rhs[0] * a22 - a12 * rhs[1]) / det;
    let a_hz = (a11 * rhs[1] - a21 * rhs[0]) / det;
    let hx_per_fx = -ix[0] / ix[1];
    let amps = |a_fx: f64| Amplitudes {
        fx: a_fx,
        fz: a_fz,
        hx: hx_per_fx * a_fx,
        hz: a_hz,
    };
    let s0 = |th: f64, thd: f64| Vector6::new(0.0, p.apex_height, th, 0.0, 0.0, thd);
    // The search integrates at most MAX_CYCLE_INTEGRATIONS cycles; past that every cycle
    // reads NaN, which ends each Newton loop at once (status not_converged).
    let budget = std::cell::Cell::new(crate::bounds::MAX_CYCLE_INTEGRATIONS);
    let counted = |a: Amplitudes, s: &Vector6<f64>, jac: bool, linear: bool| {
        if budget.get() == 0 {
            return CycleRun {
                end: Vector6::from_element(f64::NAN),
                jacobian: jac.then(|| Matrix6::from_element(f64::NAN)),
                pitch_sum: f64::NAN,
            };
        }
        budget.set(budget.get() - 1);
        integrate(p, &sch, a, s, jac, linear)
    };
    // 2. Inner Newton on (θ0, θ̇0) for a given a_fx: from the fixed point of the small-angle
    //    model (an affine map, solved exactly), then Newton on the full model with the exact
    //    Jacobian Φ_θ − I and backtracking on the residual.
    let pitch_residual = |a: Amplitudes, th: f64, thd: f64, jac: bool| {
        let run = counted(a, &s0(th, thd), jac, false);
        ([run.end[2] - th, run.end[5] - thd], run.jacobian)
    };
    let newton_step = |r: [f64; 2], j: &Matrix6<f64>| {
        let (m11, m12, m21, m22) = (j[(2, 2)] - 1.0, j[(2, 5)], j[(5, 2)], j[(5, 5)] - 1.0);
        let det = m11 * m22 - m12 * m21;
        (
            -(m22 * r[0] - m12 * r[1]) / det,
            -(m11 * r[1] - m21 * r[0]) / det,
        )
    };
    let linear_guess = |a: Amplitudes| {
        let run = counted(a, &s0(0.0, 0.0), true, true);
        newton_step([run.end[2], run.end[5]], &run.jacobian.unwrap())
    };
    let norm = |r: [f64; 2]| r[0].abs().max(r[1].abs());
    let inner = |a: Amplitudes, start: Option<(f64, f64)>| -> (f64, f64, usize, bool) {
        let (mut th, mut thd) = start.unwrap_or_else(|| linear_guess(a));
        let (mut r, mut j) = pitch_residual(a, th, thd, true);
        for it in 0..40 {
            if norm(r) < 1e-14 {
                return (th, thd, it, true);
            }
            let Some(jm) = j else {
                return (th, thd, it, false);
            };
            let (dth, dthd) = newton_step(r, &jm);
            if !(dth.is_finite() && dthd.is_finite()) {
                return (th, thd, it, false);
            }
            let mut lambda = 1.0;
            loop {
                let (tn, tdn) = (th + lambda * dth, thd + lambda * dthd);
                let (rn, jn) = pitch_residual(a, tn, tdn, true);
                if norm(rn) < norm(r) || lambda < 1e-6 {
                    th = tn;
                    thd = tdn;
                    r = rn;
                    j = jn;
                    break;
                }
                lambda *= 0.5;
            }
            if (lambda * dth).abs().max((lambda * dthd).abs()) < 1e-15 {
                return (th, thd, it + 1, norm(r) < 1e-12);
            }
        }
        (th, thd, 40, norm(r) < 1e-12)
    };
    // The part of the cost that depends on a_fx (the vertical terms are constant): differenced
    // alone, it keeps its digits (the full cost is ~1e7, this part ~1e3).
    let cost_var = |a: Amplitudes, th: f64, thd: f64| {
        let run = counted(a, &s0(th, thd), false, false);
        run.pitch_sum + sch.steps as f64 * (a.fx * a.fx + a.hx * a.hx)
    };
    // 3. Outer 1-D Newton on a_fx, derivatives by central differences of the cost.
    let mut a_fx = 0.0;
    let mut start: Option<(f64, f64)> = None;
    let mut inner_its = 0;
    let mut outer_its = 0;
    let mut ok = true;
    let delta = 1e-3;
    for _ in 0..20 {
        outer_its += 1;
        let mut l = [0.0; 3];
        for (k, d) in [-delta, 0.0, delta].iter().enumerate() {
            let (th, thd, it, conv) = inner(amps(a_fx + d), start);
            inner_its += it;
            ok &= conv;
            if *d == 0.0 {
                start = Some((th, thd));
            }
            l[k] = cost_var(amps(a_fx + d), th, thd);
        }
        let d1 = (l[2] - l[0]) / (2.0 * delta);
        let d2 = (l[2] - 2.0 * l[1] + l[0]) / (delta * delta);
        if d2.is_nan() || d2 <= 0.0 {
            ok = false;
            break;
        }
        let step = -d1 / d2;
        a_fx += step;
        if step.abs() < 1e-11 {
            break;
        }
    }
    let a = amps(a_fx);
    let (th0, thd0, it, conv) = inner(a, start);
    inner_its += it;
    ok &= conv;
    let run = one_cycle(p, &sch, a, &s0(th0, thd0), true);
    let e = run.end;
    let init = s0(th0, thd0);
    let residual = [1, 2, 3, 4, 5]
        .iter()
        .map(|&i| (e[i] - init[i]).abs())
        .fold(0.0, f64::max);
    let cost =
        run.pitch_sum + sch.steps as f64 * (a.fx * a.fx + a.fz * a.fz + a.hx * a.hx + a.hz * a.hz);
    let phi = run.jacobian.unwrap();
    if !(phi.iter().all(|x| x.is_finite())
        && th0.is_finite()
        && thd0.is_finite()
        && a_fx.is_finite())
    {
        return CycleSolution::failed(stance_time, CycleStatus::Diverged);
    }
    let dp4 = section_jacobian(&phi);
    let (eigenvalues, max_abs) = spectrum(&dp4);
    let pitch_determinant = phi[(2, 2)] * phi[(5, 5)] - phi[(2, 5)] * phi[(5, 2)];
    let mgt = p.mass * g * t;
    CycleSolution {
        stance_time,
        status: if ok && residual < 1e-9 {
            CycleStatus::Converged
        } else {
            CycleStatus::NotConverged
        },
        theta0: th0,
        theta_dot0: thd0,
        amplitudes: a,
        residual,
        cost,
        iterations: (outer_its, inner_its),
        dp4,
        eigenvalues,
        max_abs_eigenvalue: max_abs,
        pitch_determinant,
        conservation_vertical: a.fz + a.hz - mgt,
        conservation_vertical_relative: (a.fz + a.hz - mgt) / mgt,
        conservation_vertical_applied: a.fz * ix[0] + a.hz * ix[1] - mgt,
        conservation_horizontal: a.fx + a.hx,
        stable: max_abs <= 1.0 + 1e-6,
    }
}

/// Checks the stance times of a problem or job: 1 to [`crate::bounds::MAX_STANCE_TIMES`] of
/// them, each in [`crate::bounds::STANCE_TIME`], each cycle at most
/// [`crate::bounds::MAX_CYCLE_STEPS`] steps and all of them together at most `max_work` steps.
/// The error is the key (`stance_times[i]`, `stance_times` or `parameters.dt`) and the reason.
pub(crate) fn check_stance_times(
    p: &BoundingParams,
    stance_times: &[f64],
    max_work: f64,
) -> Result<(), (String, String)> {
    use crate::bounds::{MAX_CYCLE_STEPS, MAX_STANCE_TIMES, STANCE_TIME};
    if stance_times.is_empty() || stance_times.len() > MAX_STANCE_TIMES {
        return Err((
            "stance_times".into(),
            format!(
                "{} stance times: give 1 to {MAX_STANCE_TIMES} (s)",
                stance_times.len()
            ),
        ));
    }
    let mut work = 0.0;
    for (i, t) in stance_times.iter().enumerate() {
        STANCE_TIME
            .check(*t)
            .map_err(|m| (format!("stance_times[{i}]"), m))?;
        let steps = p.steps(*t);
        if steps > MAX_CYCLE_STEPS {
            return Err((
                "parameters.dt".into(),
                format!(
                    "one cycle of stance time {t} s takes {steps:.0} steps of dt = {} s (swing time {:.3} s); at most {MAX_CYCLE_STEPS:.0}: give a larger dt, a lower apex_height or a larger gravity",
                    crate::bounds::show(p.dt),
                    p.swing_time()
                ),
            ));
        }
        work += steps;
    }
    if work > max_work {
        return Err((
            "stance_times".into(),
            format!(
                "{} stance times take {work:.0} integration steps in all; at most {max_work:.0}: give fewer stance times or a larger dt",
                stance_times.len()
            ),
        ));
    }
    Ok(())
}

/// Rows and columns (z, θ, ẋ, θ̇) of the full 6 × 6 cycle Jacobian.
fn section_jacobian(phi: &Matrix6<f64>) -> Matrix4<f64> {
    let idx = [1, 2, 3, 5];
    Matrix4::from_fn(|r, c| phi[(idx[r], idx[c])])
}

/// Eigenvalues by decreasing modulus (ties: by real, then imaginary part) and the largest
/// modulus.
pub fn spectrum(m: &Matrix4<f64>) -> (Vec<Complex<f64>>, f64) {
    if !m.iter().all(|x| x.is_finite()) {
        // The eigen-solver would not terminate on a non-finite matrix.
        return (Vec::new(), f64::NAN);
    }
    let mut ev: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|a, b| {
        b.norm()
            .total_cmp(&a.norm())
            .then(b.re.total_cmp(&a.re))
            .then(b.im.total_cmp(&a.im))
    });
    let max = ev.first().map_or(0.0, |e| e.norm());
    (ev, max)
}

/// `DP4` by central finite differences with step `eps` at the solution's fixed point.
pub fn section_jacobian_fd(p: &BoundingParams, sol: &CycleSolution, eps: f64) -> Matrix4<f64> {
    let sch = Schedule::new(p, sol.stance_time);
    let y = [p.apex_height, sol.theta0, 0.0, sol.theta_dot0];
    let map = |y: [f64; 4]| {
        let e = one_cycle(
            p,
            &sch,
            sol.amplitudes,
            &Vector6::new(0.0, y[0], y[1], y[2], 0.0, y[3]),
            false,
        )
        .end;
        [e[1], e[2], e[3], e[5]]
    };
    Matrix4::from_fn(|r, c| {
        let (mut yp, mut ym) = (y, y);
        yp[c] += eps;
        ym[c] -= eps;
        (map(yp)[r] - map(ym)[r]) / (2.0 * eps)
    })
}

/// Solves several stance times in parallel (rayon's current pool); results in input order.
pub fn sweep(p: &BoundingParams, stance_times: &[f64]) -> Vec<CycleSolution> {
    use rayon::prelude::*;
    stance_times.par_iter().map(|&t| solve(p, t)).collect()
}
