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
#[derive(Clone, Debug)]
pub struct Simplex {
    program: Program,
    n: usize,
    rows: usize,
    cols: usize,
    stride: usize,
    tab: Vec<f64>,
    beta: Vec<f64>,
    basis: Vec<usize>,
    state: Vec<State>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    cost: Vec<f64>,
    d: Vec<f64>,
    x: Vec<f64>,
    phase: Phase,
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
            state: Vec::new(),
            lo: Vec::new(),
            hi: Vec::new(),
            cost: Vec::new(),
            d: Vec::new(),
            x: Vec::new(),
            phase: Phase::Cold,
            pivots: 0,
            max_iterations: 5000,
        }
    }

    #[inline]
    fn value_nonbasic(&self, j: usize) -> f64 {
        match self.state[j] {
            State::Lower => self.lo[j],
            State::Upper => self.hi[j],
            _ => 0.0,
        }
    }

    /// Builds the starting tableau (slack or artificial basis) for phase 1.
    fn setup(&mut self) {
        let p = &self.program;
        let (n, ne, nl) = (p.n, p.n_eq(), p.n_le());
        self.n = n;
        self.rows = ne + nl;
        // Columns: structural, one slack per inequality, then artificials (counted below).
        let mut x0 = vec![0.0; n];
        let mut st = Vec::with_capacity(n + nl + self.rows);
        for j in 0..n {
            let (l, u) = (p.lower[j], p.upper[j]);
            if l.is_finite() {
                x0[j] = l;
                st.push(State::Lower);
            } else if u.is_finite() {
                x0[j] = u;
                st.push(State::Upper);
            } else {
                st.push(State::Zero);
            }
        }
        let dot = |r: &[f64]| r.iter().zip(&x0).map(|(a, b)| a * b).sum::<f64>();
        // Residual of each row at the starting point; rows that the slack cannot absorb
        // get an artificial with coefficient sigma so that it starts at |residual|.
        let mut resid = Vec::with_capacity(self.rows);
        let mut needs_art = Vec::with_capacity(self.rows);
        for i in 0..ne {
            resid.push(p.eq_rhs[i] - dot(p.eq_row(i)));
            needs_art.push(true);
        }
        for k in 0..nl {
            let r = p.le_rhs[k] - dot(p.le_row(k));
            resid.push(r);
            needs_art.push(r < 0.0);
        }
        let n_art = needs_art.iter().filter(|&&a| a).count();
        self.cols = n + nl + n_art;
        self.stride = self.cols;
        self.tab.clear();
        self.tab.resize(self.rows * self.stride, 0.0);
        self.beta.clear();
        self.basis.clear();
        self.lo.clear();
        self.hi.clear();
        self.lo.extend_from_slice(&p.lower);
        self.hi.extend_from_slice(&p.upper);
        for _ in 0..nl {
            self.lo.push(0.0);
            self.hi.push(f64::INFINITY);
            st.push(State::Lower);
        }
        let mut art = n + nl;
        for i in 0..self.rows {
            let src = if i < ne { p.eq_row(i) } else { p.le_row(i - ne) };
            let sigma = if resid[i] < 0.0 { -1.0 } else { 1.0 };
            // With an artificial, the basis entry of row i is sigma, so B⁻¹ scales the row
            // by 1/sigma = sigma; without, the basis entry is the slack's +1.
            let scale = if needs_art[i] { sigma } else { 1.0 };
            let row = &mut self.tab[i * self.stride..(i + 1) * self.stride];
            for j in 0..n {
                row[j] = scale * src[j];
            }
            if i >= ne {
                row[n + i - ne] = scale;
            }
            if needs_art[i] {
                row[art] = 1.0;
                self.basis.push(art);
                self.lo.push(0.0);
                self.hi.push(f64::INFINITY);
                st.push(State::Basic);
                art += 1;
            } else {
                self.basis.push(n + i - ne);
                st[n + i - ne] = State::Basic;
            }
            self.beta.push(resid[i].abs());
        }
        self.state = st;
        self.cost.clear();
        self.cost.resize(self.cols, 0.0);
        for c in &mut self.cost[n + nl..] {
            *c = -1.0;
        }
        self.reduced_costs_dense();
    }

    /// `d = c − c_Bᵀ T` for the dense cost vector.
    fn reduced_costs_dense(&mut self) {
        self.d.clear();
        self.d.extend_from_slice(&self.cost[..self.cols]);
        for i in 0..self.rows {
            let cb = self.cost[self.basis[i]];
            if cb != 0.0 {
                let row = &self.tab[i * self.stride..i * self.stride + self.cols];
                for (dj, tj) in self.d.iter_mut().zip(row) {
                    *dj -= cb * tj;
                }
            }
        }
        for i in 0..self.rows {
            self.d[self.basis[i]] = 0.0;
        }
    }

    fn pivot(&mut self, p: usize, q: usize) {
        let s = self.stride;
        let cols = self.cols;
        let inv = 1.0 / self.tab[p * s + q];
        {
            let row = &mut self.tab[p * s..p * s + cols];
            for v in row.iter_mut() {
                *v *= inv;
            }
            row[q] = 1.0;
        }
        let (before, rest) = self.tab.split_at_mut(p * s);
        let (prow, after) = rest.split_at_mut(s);
        let prow = &prow[..cols];
        let eliminate = |row: &mut [f64]| {
            let f = row[q];
            if f != 0.0 {
                for (v, pv) in row[..cols].iter_mut().zip(prow) {
                    *v -= f * pv;
                }
                row[q] = 0.0;
            }
        };
        for row in before.chunks_exact_mut(s) {
            eliminate(row);
        }
        for row in after.chunks_exact_mut(s) {
            eliminate(row);
        }
        let f = self.d[q];
        if f != 0.0 {
            for (v, pv) in self.d.iter_mut().zip(prow) {
                *v -= f * pv;
            }
            self.d[q] = 0.0;
        }
        self.pivots += 1;
    }

    /// Primal simplex iterations on the current cost row until optimal.
    fn iterate(&mut self) -> LpStatus {
        let mut degenerate = 0usize;
        for _ in 0..self.max_iterations {
            let bland = degenerate >= DEGENERATE_RUN;
            // Pricing.
            let mut q = usize::MAX;
            let mut best = OPT_TOL;
            for j in 0..self.cols {
                let dj = self.d[j];
                let score = match self.state[j] {
                    State::Basic => continue,
                    State::Lower if self.hi[j] > self.lo[j] => dj,
                    State::Upper if self.hi[j] > self.lo[j] => -dj,
                    State::Zero => dj.abs(),
                    _ => continue,
                };
                if score > best {
                    q = j;
                    best = score;
                    if bland {
                        break;
                    }
                }
            }
            if q == usize::MAX {
                return LpStatus::Optimal;
            }
            let sigma = if self.d[q] > 0.0 { 1.0 } else { -1.0 };
            // Ratio test, pass 1: the largest step with every basic variable within its
            // bounds relaxed by FEAS_TOL.
            let s = self.stride;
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
            let flip = if self.state[q] == State::Zero {
                f64::INFINITY
            } else {
                self.hi[q] - self.lo[q]
            };
            if relaxed == f64::INFINITY && flip == f64::INFINITY {
                return LpStatus::Unbounded;
            }
            // Pass 2: among the rows blocking within `relaxed`, the largest pivot.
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
                    let a = self.tab[i * s + q];
                    self.beta[i] -= sigma * a * flip;
                }
                self.state[q] = if self.state[q] == State::Lower {
                    State::Upper
                } else {
                    State::Lower
                };
                self.pivots += 1;
                degenerate = 0;
                continue;
            }
            let entering = self.value_nonbasic(q) + sigma * theta;
            for i in 0..self.rows {
                let a = self.tab[i * s + q];
                self.beta[i] -= sigma * a * theta;
            }
            let leaving = self.basis[p];
            let delta_p = -sigma * self.tab[p * s + q];
            self.state[leaving] = if delta_p < 0.0 || self.hi[leaving] == self.lo[leaving] {
                State::Lower
            } else {
                State::Upper
            };
            self.beta[p] = entering;
            self.pivot(p, q);
            self.basis[p] = q;
            self.state[q] = State::Basic;
            if theta <= 1e-12 {
                degenerate += 1;
            } else {
                degenerate = 0;
            }
        }
        LpStatus::IterationLimit
    }

    /// Phase 1, then the removal of the artificial columns.
    fn phase1(&mut self) -> LpStatus {
        self.setup();
        let n_real = self.n + self.program.n_le();
        if self.cols > n_real {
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
                for j in 0..n_real {
                    if self.state[j] != State::Basic && self.tab[i * s + j].abs() > best {
                        best = self.tab[i * s + j].abs();
                        q = j;
                    }
                }
                if q != usize::MAX {
                    let v = self.value_nonbasic(q);
                    let art = self.basis[i];
                    self.state[art] = State::Lower;
                    self.pivot(i, q);
                    self.basis[i] = q;
                    self.state[q] = State::Basic;
                    self.beta[i] = v;
                    i += 1;
                } else {
                    self.delete_row(i);
                }
            }
            self.cols = n_real;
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
        }
        self.rows = last;
        self.basis.truncate(last);
        self.beta.truncate(last);
    }

    fn extract(&mut self) {
        self.x.clear();
        for j in 0..self.n {
            self.x.push(self.value_nonbasic(j));
        }
        for i in 0..self.rows {
            let b = self.basis[i];
            if b < self.n {
                self.x[b] = self.beta[i];
            }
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
        // Phase 2 cost row from the sparse objective.
        self.cost.clear();
        self.cost.resize(self.cols, 0.0);
        for &(j, c) in objective {
            self.cost[j] += c;
        }
        self.d.clear();
        self.d.extend_from_slice(&self.cost);
        for &(j, _) in objective {
            if self.state[j] == State::Basic {
                let i = self.basis.iter().position(|&b| b == j).unwrap_or(usize::MAX);
                if i == usize::MAX {
                    continue;
                }
                let cb = self.cost[j];
                let row = &self.tab[i * self.stride..i * self.stride + self.cols];
                for (dj, tj) in self.d.iter_mut().zip(row) {
                    *dj -= cb * tj;
                }
            }
        }
        for i in 0..self.rows {
            self.d[self.basis[i]] = 0.0;
        }
        let st = self.iterate();
        if st != LpStatus::Optimal {
            return st;
        }
        self.extract();
        if self.program.max_violation(&self.x) > VERIFY_TOL {
            return LpStatus::NumericalError;
        }
        LpStatus::Optimal
    }
}

impl LpSolver for Simplex {
    fn load(&mut self, program: &Program) {
        assert!(
            !program.is_conic(),
            "the simplex backend takes linear programs only"
        );
        self.program.clone_from(program);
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
