//! Layer 1 (lp) — may use: math, lp. The only file that touches `clarabel`.
//!
//! Clarabel's interior point behind [`LpSolver`]: linear programs, and programs with
//! second-order cones (the exact friction cone of SPEC §2.1). The solver is built once per
//! program and re-solved with `update_q` for each new objective (presolve off so that the
//! update is allowed). Settings are fixed in [`settings`], pinned by a unit test.
//!
//! Clarabel has no warm start (homogeneous self-dual embedding), so each solve costs its
//! full ~10 iterations; the simplex backend is the fast path for polyhedral programs, and
//! this one the reference it is tested against.

use super::{LpSolver, LpStatus, Program};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// The Clarabel settings of every solve: silent, single-threaded, no presolve (so `update_q`
/// is allowed), explicit zeros kept, tolerances at Clarabel's defaults.
pub fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_threads(1)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .direct_solve_method("qdldl".to_string())
        .tol_gap_abs(1e-9)
        .tol_gap_rel(1e-9)
        .tol_feas(1e-9)
        .max_iter(200)
        .build()
        .expect("static Clarabel settings are valid")
}

/// Clarabel-backed solver. Build once per program with [`LpSolver::load`].
#[derive(Default)]
pub struct Conic {
    n: usize,
    solver: Option<DefaultSolver<f64>>,
    x: Vec<f64>,
    /// The last Clarabel status, for diagnostics.
    pub last_status: Option<SolverStatus>,
}

impl Conic {
    pub fn new() -> Self {
        Self::default()
    }
}

/// Maps Clarabel's status to ours. `AlmostSolved` is accepted: its solution meets the
/// reduced tolerances (1e-5 relative), which the caller's verification then checks.
fn map_status(s: SolverStatus) -> LpStatus {
    match s {
        SolverStatus::Solved | SolverStatus::AlmostSolved => LpStatus::Optimal,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            LpStatus::Infeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => LpStatus::Unbounded,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => LpStatus::IterationLimit,
        _ => LpStatus::NumericalError,
    }
}

impl LpSolver for Conic {
    #[allow(non_snake_case)]
    fn load(&mut self, p: &Program) {
        let n = p.n;
        self.n = n;
        let (mut I, mut J, mut V) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        let mut row = 0usize;
        let push_row = |r: &[f64],
                        sign: f64,
                        I: &mut Vec<usize>,
                        J: &mut Vec<usize>,
                        V: &mut Vec<f64>,
                        row: &mut usize| {
            for (j, &v) in r.iter().enumerate() {
                if v != 0.0 {
                    I.push(*row);
                    J.push(j);
                    V.push(sign * v);
                }
            }
            *row += 1;
        };
        for i in 0..p.n_eq() {
            push_row(p.eq_row(i), 1.0, &mut I, &mut J, &mut V, &mut row);
            b.push(p.eq_rhs[i]);
        }
        // A fixed variable is an equality: two opposite inequalities would leave the
        // interior point no strictly feasible interior.
        for j in 0..n {
            if p.lower[j] == p.upper[j] {
                I.push(row);
                J.push(j);
                V.push(1.0);
                row += 1;
                b.push(p.upper[j]);
            }
        }
        let n_zero = row;
        for i in 0..p.n_le() {
            push_row(p.le_row(i), 1.0, &mut I, &mut J, &mut V, &mut row);
            b.push(p.le_rhs[i]);
        }
        for j in 0..n {
            if p.lower[j] == p.upper[j] {
                continue;
            }
            if p.upper[j].is_finite() {
                I.push(row);
                J.push(j);
                V.push(1.0);
                row += 1;
                b.push(p.upper[j]);
            }
            if p.lower[j].is_finite() {
                I.push(row);
                J.push(j);
                V.push(-1.0);
                row += 1;
                b.push(-p.lower[j]);
            }
        }
        let n_nonneg = row - n_zero;
        for s in &p.socs {
            for r in [&s.u, &s.t, &s.b] {
                push_row(r, -1.0, &mut I, &mut J, &mut V, &mut row);
                b.push(0.0);
            }
        }
        let A = CscMatrix::new_from_triplets(row, n, I, J, V);
        let P = CscMatrix::zeros((n, n));
        let q = vec![0.0; n];
        let mut cones = Vec::new();
        if n_zero > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_zero));
        }
        if n_nonneg > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_nonneg));
        }
        for _ in &p.socs {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        self.solver = DefaultSolver::new(&P, &q, &A, &b, &cones, settings()).ok();
        self.x.clear();
        self.last_status = None;
    }

    fn maximize(&mut self, objective: &[(usize, f64)]) -> LpStatus {
        let Some(solver) = self.solver.as_mut() else {
            return LpStatus::NumericalError;
        };
        let mut q = vec![0.0; self.n];
        for &(j, c) in objective {
            q[j] -= c;
        }
        if solver.update_q(&q).is_err() {
            return LpStatus::NumericalError;
        }
        solver.solve();
        let st = solver.solution.status;
        self.last_status = Some(st);
        let mapped = map_status(st);
        if mapped == LpStatus::Optimal {
            self.x.clear();
            self.x.extend_from_slice(&solver.solution.x);
        }
        mapped
    }

    fn solution(&self) -> &[f64] {
        &self.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_pinned() {
        let s = settings();
        assert!(!s.verbose);
        assert_eq!(s.max_threads, 1);
        assert!(!s.presolve_enable);
        assert!(!s.input_sparse_dropzeros);
        assert_eq!(s.direct_solve_method, "qdldl");
    }

    #[test]
    fn cone_support_of_a_disc() {
        // max x s.t. ‖(x, y)‖ ≤ 1 written as the cone (u·z = 1·w, ...) with w fixed to 1.
        let mut p = Program::new(3);
        p.push_eq(&[0.0, 0.0, 1.0], 1.0);
        p.socs.push(super::super::SocBlock {
            u: vec![0.0, 0.0, 1.0],
            t: vec![1.0, 0.0, 0.0],
            b: vec![0.0, 1.0, 0.0],
        });
        let mut s = Conic::new();
        s.load(&p);
        let a = [0.6, 0.8];
        assert_eq!(s.maximize(&[(0, a[0]), (1, a[1])]), LpStatus::Optimal);
        let x = s.solution();
        assert!(
            (x[0] - 0.6).abs() < 1e-7 && (x[1] - 0.8).abs() < 1e-7,
            "{x:?}"
        );
    }
}
