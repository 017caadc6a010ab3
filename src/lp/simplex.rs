//! Layer 1 (lp) — may use: math, lp.
//!
//! A dense bounded-variable primal simplex on the full tableau, warm-started across
//! objectives.
//!
//! The program `max cᵀz, E z = e, A z ≤ b, l ≤ z ≤ u` is put in computational form with one
//! slack per inequality row (`A z + s = b, s ≥ 0`) and, where the starting point violates a
//! row, one artificial variable. Nonbasic variables sit at a finite bound, or at zero when
//! they are free. Phase 1 maximises minus the sum of the artificials; then the artificial
//! columns are dropped (a row whose artificial cannot be pivoted out is linearly dependent and
//! is deleted) and the tableau is kept. Every later [`Simplex::maximize`] only recomputes the
//! reduced-cost row — `O(columns)` for the two-variable objectives of the projection — and
//! pivots from the previous optimal basis, which is still primal feasible.
//!
//! Robustness:
//! * Harris's two-pass ratio test picks, among the rows that block within a feasibility
//!   tolerance, the one with the largest pivot;
//! * Dantzig pricing, switching to Bland's rule after a run of degenerate pivots, so the
//!   method cannot cycle;
//! * every optimum is verified against the original rows; a solution that fails
//!   (accumulated round-off) triggers a fresh start, and a second failure is reported as
//!   [`LpStatus::NumericalError`], never returned as a solution.
//!
//! Tolerances assume a well-scaled program (entries and solutions of order one): the
//! feasibility assembly scales forces to body-weight units for this reason.

use super::{LpSolver, LpStatus, Program};

/// Pivot elements smaller than this are never used.
const PIVOT_TOL: f64 = 1e-9;
/// Primal feasibility tolerance of the ratio test.
const FEAS_TOL: f64 = 1e-9;
/// Reduced costs smaller than this count as zero (dual feasibility).
const OPT_TOL: f64 = 1e-9;
/// Phase 1 ends infeasible when the artificials sum to more than this.
const INFEAS_TOL: f64 = 1e-8;
/// A verified optimum may violate the original rows by at most this.
const VERIFY_TOL: f64 = 1e-7;
/// Degenerate pivots in a row before pricing switches to Bland's rule.
const DEGENERATE_RUN: usize = 25;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Basic,
    Lower,
    Upper,
    /// A free nonbasic variable, at zero.
    Zero,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// No basis yet: the next solve runs phase 1.
    Cold,
    /// Phase 1 proved the program infeasible.
    Infeasible,
    /// A primal feasible basis is in the tableau.
    Warm,
}

/// Solver workspace: one per thread, reused across programs of any size.
///
/// The tableau is kept in condensed (Tucker) form: only the nonbasic columns are stored,
/// `x_B = β − T (x_N − x̄_N)`, so a pivot costs `rows × nonbasic` instead of
/// `rows × (rows + nonbasic)`. In the equilibrium programs every free force variable is basic
/// after phase 1, which leaves a handful of nonbasic columns.
#[derive(Clone, Debug)]
pub struct Simplex {
    program: Program,
    n: usize,
    rows: usize,
    /// Number of nonbasic columns stored.
    cols: usize,
    stride: usize,
    tab: Vec<f64>,
    /// Values of the basic variables, by row.
    beta: Vec<f64>,
    /// Basic variable of each row.
    basis: Vec<usize>,
    /// Nonbasic variable of each tableau column.
    nonbasic: Vec<usize>,
    /// Row (when basic) or column (when nonbasic) of each variable.
    pos: Vec<usize>,
    state: Vec<State>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    cost: Vec<f64>,
    /// Reduced costs of the nonbasic columns.
    d: Vec<f64>,
    x: Vec<f64>,
    phase: Phase,
    /// Number of variables that are not artificial.
    n_real: usize,
    /// The program's rows in compressed sparse form (equalities, then inequalities), for
    /// verifying solutions: most rows touch three of the variables.
    csr_start: Vec<usize>,
    csr: Vec<(usize, f64)>,
    /// Pivots (and bound flips) done since the program was loaded, for statistics.
    pub pivots: usize,
    /// Iteration cap per solve.
    pub max_iterations: usize,
}

impl Default for Simplex {
    fn default() -> Self {
        Self::new()
    }
}

impl Simplex {
    pub fn new() -> Self {
        Simplex {
            program: Program::default(),
            n: 0,
            rows: 0,
            cols: 0,
            stride: 0,
            tab: Vec::new(),
            beta: Vec::new(),
            basis: Vec::new(),
            nonbasic: Vec::new(),
            pos: Vec::new(),
            state: Vec::new(),
            lo: Vec::new(),
            hi: Vec::new(),
            cost: Vec::new(),
            d: Vec::new(),
            x: Vec::new(),
            phase: Phase::Cold,
            n_real: 0,
            csr_start: Vec::new(),
            csr: Vec::new(),
            pivots: 0,
            max_iterations: 5000,
        }
    }

    #[inline]
    fn value_nonbasic(&self, v: usize) -> f64 {
        match self.state[v] {
            State::Lower => self.lo[v],
            State::Upper => self.hi[v],
            _ => 0.0,
        }
    }

    /// Builds the starting tableau (slack or artificial basis) for phase 1.
    fn setup(&mut self) {
        let p = &self.program;
        let (n, ne, nl) = (p.n, p.n_eq(), p.n_le());
        self.n = n;
        self.rows = ne + nl;
        self.n_real = n + nl;
        let mut x0 = vec![0.0; n];
        self.state.clear();
        self.lo.clear();
        self.hi.clear();
        self.lo.extend_from_slice(&p.lower);
        self.hi.extend_from_slice(&p.upper);
        for j in 0..n {
            let (l, u) = (p.lower[j], p.upper[j]);
            if l.is_finite() {
                x0[j] = l;
                self.state.push(State::Lower);
            } else if u.is_finite() {
                x0[j] = u;
                self.state.push(State::Upper);
            } else {
                self.state.push(State::Zero);
            }
        }
        for _ in 0..nl {
            self.lo.push(0.0);
            self.hi.push(f64::INFINITY);
            self.state.push(State::Lower);
        }
        let dot = |r: &[f64]| r.iter().zip(&x0).map(|(a, b)| a * b).sum::<f64>();
        // Residual of each row at the starting point; a row whose slack cannot absorb it
        // gets an artificial variable with coefficient sigma, starting at |residual|.
        let mut resid = Vec::with_capacity(self.rows);
        for i in 0..ne {
            resid.push(p.eq_rhs[i] - dot(p.eq_row(i)));
        }
        for k in 0..nl {
            resid.push(p.le_rhs[k] - dot(p.le_row(k)));
        }
        let needs_art = |i: usize| i < ne || resid[i] < 0.0;
        self.basis.clear();
        self.beta.clear();
        let mut art = n + nl;
        for i in 0..self.rows {
            if needs_art(i) {
                self.basis.push(art);
                self.lo.push(0.0);
                self.hi.push(f64::INFINITY);
                self.state.push(State::Basic);
                art += 1;
            } else {
                self.basis.push(n + i - ne);
                self.state[n + i - ne] = State::Basic;
            }
            self.beta.push(resid[i].abs());
        }
        let n_vars = art;
        self.nonbasic.clear();
        self.nonbasic
            .extend((0..n_vars).filter(|&v| self.state[v] != State::Basic));
        self.cols = self.nonbasic.len();
        self.stride = self.cols;
        self.pos.clear();
        self.pos.resize(n_vars, 0);
        for (i, &b) in self.basis.iter().enumerate() {
            self.pos[b] = i;
        }
        for (k, &v) in self.nonbasic.iter().enumerate() {
            self.pos[v] = k;
        }
        // T[i][k]: with an artificial the basis entry of row i is sigma, so B⁻¹ scales the
        // row by sigma; a slack-basic row is taken as is.
        self.tab.clear();
        self.tab.resize(self.rows * self.stride, 0.0);
        for i in 0..self.rows {
            let src = if i < ne {
                p.eq_row(i)
            } else {
                p.le_row(i - ne)
            };
            let scale = if needs_art(i) && resid[i] < 0.0 {
                -1.0
            } else {
                1.0
            };
            let row = &mut self.tab[i * self.stride..(i + 1) * self.stride];
            for (k, &v) in self.nonbasic.iter().enumerate() {
                if v < n {
                    row[k] = scale * src[v];
                } else if i >= ne && v == n + i - ne {
                    row[k] = scale; // this row's own slack, nonbasic because of its artificial
                }
            }
        }
        self.cost.clear();
        self.cost.resize(n_vars, 0.0);
        for c in &mut self.cost[n + nl..] {
            *c = -1.0;
        }
        self.reduced_costs();
    }

    /// `d_k = c_{N_k} − Σ_i c_{B_i} T[i][k]`.
    fn reduced_costs(&mut self) {
        self.d.clear();
        self.d.extend(self.nonbasic.iter().map(|&v| self.cost[v]));
        for i in 0..self.rows {
            let cb = self.cost[self.basis[i]];
            if cb != 0.0 {
                let row = &self.tab[i * self.stride..i * self.stride + self.cols];
                for (dk, tk) in self.d.iter_mut().zip(row) {
                    *dk -= cb * tk;
                }
            }
        }
    }

    /// Exchanges the basic variable of row `p` with the nonbasic variable of column `k`.
    fn pivot(&mut self, p: usize, k: usize) {
        let s = self.stride;
        let cols = self.cols;
        let inv = 1.0 / self.tab[p * s + k];
        {
            let row = &mut self.tab[p * s..p * s + cols];
            for v in row.iter_mut() {
                *v *= inv;
            }
            row[k] = inv;
        }
        let (before, rest) = self.tab.split_at_mut(p * s);
        let (prow, after) = rest.split_at_mut(s);
        let prow = &prow[..cols];
        let eliminate = |row: &mut [f64]| {
            let f = row[k];
            if f != 0.0 {
                for (v, pv) in row[..cols].iter_mut().zip(prow) {
                    *v -= f * pv;
                }
                row[k] = -f * inv;
            }
        };
        for row in before.chunks_exact_mut(s) {
            eliminate(row);
        }
        for row in after.chunks_exact_mut(s) {
            eliminate(row);
        }
        let f = self.d[k];
        if f != 0.0 {
            for (v, pv) in self.d.iter_mut().zip(prow) {
                *v -= f * pv;
            }
            self.d[k] = -f * inv;
        }
        let (e, l) = (self.nonbasic[k], self.basis[p]);
        self.basis[p] = e;
        self.nonbasic[k] = l;
        self.pos[e] = p;
        self.pos[l] = k;
        self.pivots += 1;
    }

    /// Primal simplex iterations on the current reduced costs until optimal.
    fn iterate(&mut self) -> LpStatus {
        let mut degenerate = 0usize;
        for _ in 0..self.max_iterations {
            let bland = degenerate >= DEGENERATE_RUN;
            // Pricing (Dantzig; Bland's smallest index after a degenerate run).
            let mut q = usize::MAX;
            let mut best = OPT_TOL;
            for k in 0..self.cols {
                let v = self.nonbasic[k];
                let dk = self.d[k];
                let score = match self.state[v] {
                    State::Lower if self.hi[v] > self.lo[v] => dk,
                    State::Upper if self.hi[v] > self.lo[v] => -dk,
                    State::Zero => dk.abs(),
                    _ => continue,
                };
                if score > best {
                    if bland {
                        if q == usize::MAX || v < self.nonbasic[q] {
                            q = k;
                        }
                    } else {
                        q = k;
                        best = score;
                    }
                }
            }
            if q == usize::MAX {
                return LpStatus::Optimal;
            }
            let ev = self.nonbasic[q];
            let sigma = if self.d[q] > 0.0 { 1.0 } else { -1.0 };
            let s = self.stride;
            // Ratio test, pass 1 (Harris): the largest step keeping every basic variable
            // within its bounds relaxed by FEAS_TOL.
            let mut relaxed = f64::INFINITY;
            for i in 0..self.rows {
                let a = self.tab[i * s + q];
                if a.abs() <= PIVOT_TOL {
                    continue;
                }
                let delta = -sigma * a;
                let b = self.basis[i];
                let r = if delta < 0.0 {
                    if !self.lo[b].is_finite() {
                        continue;
                    }
                    (self.beta[i] - self.lo[b] + FEAS_TOL) / -delta
                } else {
                    if !self.hi[b].is_finite() {
                        continue;
                    }
                    (self.hi[b] - self.beta[i] + FEAS_TOL) / delta
                };
                relaxed = relaxed.min(r);
            }
            let flip = if self.state[ev] == State::Zero {
                f64::INFINITY
            } else {
                self.hi[ev] - self.lo[ev]
            };
            if relaxed == f64::INFINITY && flip == f64::INFINITY {
                return LpStatus::Unbounded;
            }
            // Pass 2: among the rows blocking within `relaxed`, the largest pivot (Bland:
            // the smallest ratio, then the smallest variable index).
            let mut p = usize::MAX;
            let mut theta = f64::INFINITY;
            let mut best_piv = 0.0;
            for i in 0..self.rows {
                let a = self.tab[i * s + q];
                if a.abs() <= PIVOT_TOL {
                    continue;
                }
                let delta = -sigma * a;
                let b = self.basis[i];
                let r = if delta < 0.0 {
                    if !self.lo[b].is_finite() {
                        continue;
                    }
                    (self.beta[i] - self.lo[b]) / -delta
                } else {
                    if !self.hi[b].is_finite() {
                        continue;
                    }
                    (self.hi[b] - self.beta[i]) / delta
                };
                if r <= relaxed {
                    let better = if bland {
                        p == usize::MAX || r < theta || (r == theta && b < self.basis[p])
                    } else {
                        a.abs() > best_piv
                    };
                    if better {
                        p = i;
                        theta = r.max(0.0);
                        best_piv = a.abs();
                    }
                }
            }
            if flip <= theta || p == usize::MAX {
                // Bound flip: the entering variable crosses to its other bound.
                for i in 0..self.rows {
                    self.beta[i] -= sigma * self.tab[i * s + q] * flip;
                }
                self.state[ev] = if self.state[ev] == State::Lower {
                    State::Upper
                } else {
                    State::Lower
                };
                self.pivots += 1;
                degenerate = 0;
                continue;
            }
            let entering = self.value_nonbasic(ev) + sigma * theta;
            for i in 0..self.rows {
                self.beta[i] -= sigma * self.tab[i * s + q] * theta;
            }
            let leaving = self.basis[p];
            let delta_p = -sigma * self.tab[p * s + q];
            self.state[leaving] = if delta_p < 0.0 || self.hi[leaving] == self.lo[leaving] {
                State::Lower
            } else {
                State::Upper
            };
            self.beta[p] = entering;
            self.state[ev] = State::Basic;
            self.pivot(p, q);
            if theta <= 1e-12 {
                degenerate += 1;
            } else {
                degenerate = 0;
            }
        }
        LpStatus::IterationLimit
    }

    /// Phase 1, then the removal of the artificial variables.
    fn phase1(&mut self) -> LpStatus {
        self.setup();
        let n_real = self.n_real;
        if self.basis.iter().all(|&b| b < n_real) {
            return LpStatus::Optimal;
        }
        match self.iterate() {
            LpStatus::Optimal => {}
            LpStatus::Unbounded => return LpStatus::NumericalError,
            other => return other,
        }
        let infeas: f64 = (0..self.rows)
            .filter(|&i| self.basis[i] >= n_real)
            .map(|i| self.beta[i])
            .sum();
        if infeas > INFEAS_TOL {
            return LpStatus::Infeasible;
        }
        // Pivot the remaining (zero) artificials out of the basis; delete the rows where
        // that is impossible (linearly dependent rows).
        let mut i = 0;
        while i < self.rows {
            if self.basis[i] < n_real {
                i += 1;
                continue;
            }
            let s = self.stride;
            let mut q = usize::MAX;
            let mut best = 1e-7;
            for k in 0..self.cols {
                if self.nonbasic[k] < n_real && self.tab[i * s + k].abs() > best {
                    best = self.tab[i * s + k].abs();
                    q = k;
                }
            }
            if q != usize::MAX {
                let ev = self.nonbasic[q];
                let v = self.value_nonbasic(ev);
                let art = self.basis[i];
                self.state[art] = State::Lower;
                self.state[ev] = State::Basic;
                self.pivot(i, q);
                self.beta[i] = v;
                i += 1;
            } else {
                self.delete_row(i);
            }
        }
        // Drop the (now nonbasic) artificial columns.
        let mut k = 0;
        while k < self.cols {
            if self.nonbasic[k] >= n_real {
                self.delete_col(k);
            } else {
                k += 1;
            }
        }
        LpStatus::Optimal
    }

    fn delete_row(&mut self, i: usize) {
        let last = self.rows - 1;
        if i != last {
            let s = self.stride;
            let (a, b) = self.tab.split_at_mut(last * s);
            a[i * s..(i + 1) * s].copy_from_slice(&b[..s]);
            self.basis[i] = self.basis[last];
            self.beta[i] = self.beta[last];
            self.pos[self.basis[i]] = i;
        }
        self.rows = last;
        self.basis.truncate(last);
        self.beta.truncate(last);
    }

    fn delete_col(&mut self, k: usize) {
        let last = self.cols - 1;
        if k != last {
            let s = self.stride;
            for i in 0..self.rows {
                self.tab[i * s + k] = self.tab[i * s + last];
            }
            self.nonbasic[k] = self.nonbasic[last];
            self.d[k] = self.d[last];
            self.pos[self.nonbasic[k]] = k;
        }
        self.cols = last;
        self.nonbasic.truncate(last);
        self.d.truncate(last);
    }

    fn extract(&mut self) {
        self.x.clear();
        for j in 0..self.n {
            let v = if self.state[j] == State::Basic {
                self.beta[self.pos[j]]
            } else {
                self.value_nonbasic(j)
            };
            self.x.push(v);
        }
    }

    fn solve_once(&mut self, objective: &[(usize, f64)]) -> LpStatus {
        if self.phase == Phase::Cold {
            match self.phase1() {
                LpStatus::Optimal => self.phase = Phase::Warm,
                LpStatus::Infeasible => {
                    self.phase = Phase::Infeasible;
                    return LpStatus::Infeasible;
                }
                other => return other,
            }
        }
        if self.phase == Phase::Infeasible {
            return LpStatus::Infeasible;
        }
        // Phase 2 reduced costs from the sparse objective: only the rows of basic
        // variables with a cost contribute.
        self.cost.fill(0.0);
        for &(j, c) in objective {
            self.cost[j] += c;
        }
        self.d.clear();
        self.d.extend(self.nonbasic.iter().map(|&v| self.cost[v]));
        for (idx, &(j, _)) in objective.iter().enumerate() {
            // A variable named twice in the objective counts once here (its cost is summed).
            if objective[..idx].iter().any(|&(jj, _)| jj == j) {
                continue;
            }
            if self.state[j] == State::Basic {
                let i = self.pos[j];
                let cb = self.cost[j];
                if cb == 0.0 {
                    continue;
                }
                let row = &self.tab[i * self.stride..i * self.stride + self.cols];
                for (dk, tk) in self.d.iter_mut().zip(row) {
                    *dk -= cb * tk;
                }
            }
        }
        let st = self.iterate();
        if st != LpStatus::Optimal {
            return st;
        }
        self.extract();
        if self.violation() > VERIFY_TOL {
            return LpStatus::NumericalError;
        }
        LpStatus::Optimal
    }

    /// [`Program::max_violation`] of the current solution, on the sparse rows.
    fn violation(&self) -> f64 {
        let p = &self.program;
        let ne = p.n_eq();
        let mut v: f64 = 0.0;
        for i in 0..self.csr_start.len() - 1 {
            let row = &self.csr[self.csr_start[i]..self.csr_start[i + 1]];
            let ax: f64 = row.iter().map(|&(j, a)| a * self.x[j]).sum();
            v = if i < ne {
                v.max((ax - p.eq_rhs[i]).abs())
            } else {
                v.max(ax - p.le_rhs[i - ne])
            };
        }
        for j in 0..p.n {
            v = v.max(p.lower[j] - self.x[j]).max(self.x[j] - p.upper[j]);
        }
        v
    }
}

impl LpSolver for Simplex {
    fn load(&mut self, program: &Program) {
        assert!(
            !program.is_conic(),
            "the simplex backend takes linear programs only"
        );
        self.program.clone_from(program);
        self.csr_start.clear();
        self.csr.clear();
        self.csr_start.push(0);
        let rows = (0..program.n_eq())
            .map(|i| program.eq_row(i))
            .chain((0..program.n_le()).map(|i| program.le_row(i)));
        for row in rows {
            self.csr.extend(
                row.iter()
                    .enumerate()
                    .filter(|(_, a)| **a != 0.0)
                    .map(|(j, a)| (j, *a)),
            );
            self.csr_start.push(self.csr.len());
        }
        self.phase = Phase::Cold;
        self.pivots = 0;
    }

    fn maximize(&mut self, objective: &[(usize, f64)]) -> LpStatus {
        match self.solve_once(objective) {
            LpStatus::NumericalError | LpStatus::IterationLimit | LpStatus::Unbounded
                if self.phase == Phase::Warm =>
            {
                // Round-off accumulated over many warm starts, or a stalled basis: start
                // again from the original data once before reporting.
                self.phase = Phase::Cold;
                self.solve_once(objective)
            }
            st => st,
        }
    }

    fn solution(&self) -> &[f64] {
        &self.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textbook_lp() {
        // max 3x + 5y, x ≤ 4, 2y ≤ 12, 3x + 2y ≤ 18, x, y ≥ 0: optimum (2, 6), value 36.
        let mut p = Program::new(2);
        p.lower = vec![0.0, 0.0];
        p.push_le(&[1.0, 0.0], 4.0);
        p.push_le(&[0.0, 2.0], 12.0);
        p.push_le(&[3.0, 2.0], 18.0);
        let mut s = Simplex::new();
        s.load(&p);
        assert_eq!(s.maximize(&[(0, 3.0), (1, 5.0)]), LpStatus::Optimal);
        let x = s.solution();
        assert!((x[0] - 2.0).abs() < 1e-12 && (x[1] - 6.0).abs() < 1e-12);
        // Warm re-solve with another objective: max x → x = 4, y ∈ [0, 3].
        assert_eq!(s.maximize(&[(0, 1.0)]), LpStatus::Optimal);
        assert!((s.solution()[0] - 4.0).abs() < 1e-12);
    }

    #[test]
    fn infeasible_and_unbounded() {
        let mut p = Program::new(1);
        p.push_le(&[1.0], -1.0);
        p.push_le(&[-1.0], -1.0);
        let mut s = Simplex::new();
        s.load(&p);
        assert_eq!(s.maximize(&[(0, 1.0)]), LpStatus::Infeasible);
        let mut p = Program::new(1);
        p.push_le(&[-1.0], 0.0);
        s.load(&p);
        assert_eq!(s.maximize(&[(0, 1.0)]), LpStatus::Unbounded);
        assert_eq!(s.maximize(&[(0, -1.0)]), LpStatus::Optimal);
        assert!(s.solution()[0].abs() < 1e-12);
    }

    #[test]
    fn free_variables_equalities_and_dependent_rows() {
        // x + y = 1 twice (dependent), x − y ≤ 0.5, free x, y: max x → (0.75, 0.25).
        let mut p = Program::new(2);
        p.push_eq(&[1.0, 1.0], 1.0);
        p.push_eq(&[2.0, 2.0], 2.0);
        p.push_le(&[1.0, -1.0], 0.5);
        let mut s = Simplex::new();
        s.load(&p);
        assert_eq!(s.maximize(&[(0, 1.0)]), LpStatus::Optimal);
        let x = s.solution();
        assert!((x[0] - 0.75).abs() < 1e-12 && (x[1] - 0.25).abs() < 1e-12);
        assert_eq!(s.maximize(&[(0, -1.0)]), LpStatus::Unbounded);
    }
}
