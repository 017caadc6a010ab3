//! Layer 1 (lp) — may use: math, lp.
//!
//! A dense bounded-variable primal simplex on the full tableau, warm-started across
//! objectives, with a parametric objective sweep ([`Simplex::parametric`]) for projections
//! onto two variables.
//!
//! The program `max cᵀz, E z = e, A z ≤ b, l ≤ z ≤ u` is put in computational form with one
//! slack per inequality row (`A z + s = b, s ≥ 0`) and, where the starting point violates a
//! row, one artificial variable; an equality row with a column of its own (a variable in no
//! other row, like the joint torques of the equilibrium programs) starts with that variable
//! basic instead, when the value that satisfies the row is within its bounds. Nonbasic variables sit at a finite bound, or at zero when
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
use crate::math::{dot2 as dot, Vec2};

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

/// The outcome of one primal step.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    /// A pivot, by this step length.
    Moved(f64),
    /// The entering variable went to its other bound.
    Flipped,
    Unbounded,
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
    csr_col: Vec<u32>,
    csr_val: Vec<f64>,
    /// Pass 1 of the ratio test: the rows that block the entering variable, with their
    /// ratios.
    blocking: Vec<(usize, f64)>,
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
            csr_col: Vec::new(),
            csr_val: Vec::new(),
            blocking: Vec::new(),
            pivots: 0,
            max_iterations: 5000,
        }
    }

    #[inline]
    /// The current basic solution's value of variable `v`.
    fn value(&self, v: usize) -> f64 {
        if self.state[v] == State::Basic {
            self.beta[self.pos[v]]
        } else {
            self.value_nonbasic(v)
        }
    }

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
        // A column that appears in one equality row only (and in no inequality row) starts
        // basic in that row, as a slack does, when the value that satisfies the row lies
        // within its bounds: the row then needs no artificial.
        let mut own = vec![usize::MAX; ne];
        {
            let mut count = vec![0u32; n];
            let mut first = vec![usize::MAX; n];
            for i in 0..self.rows {
                let src = if i < ne {
                    p.eq_row(i)
                } else {
                    p.le_row(i - ne)
                };
                for (j, &a) in src.iter().enumerate() {
                    if a != 0.0 {
                        count[j] += 1;
                        first[j] = i;
                    }
                }
            }
            for j in 0..n {
                let i = first[j];
                if count[j] == 1 && i < ne && own[i] == usize::MAX {
                    let v = x0[j] + resid[i] / p.eq_row(i)[j];
                    if p.lower[j] <= v && v <= p.upper[j] {
                        own[i] = j;
                    }
                }
            }
        }
        let needs_art = |i: usize| (i < ne && own[i] == usize::MAX) || (i >= ne && resid[i] < 0.0);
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
                self.beta.push(resid[i].abs());
            } else if i < ne {
                let j = own[i];
                self.basis.push(j);
                self.state[j] = State::Basic;
                self.beta.push(x0[j] + resid[i] / p.eq_row(i)[j]);
            } else {
                self.basis.push(n + i - ne);
                self.state[n + i - ne] = State::Basic;
                self.beta.push(resid[i]);
            }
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
        // row by sigma; a slack-basic row is taken as is; a row whose own column is basic is
        // divided by that column's coefficient.
        self.tab.clear();
        self.tab.resize(self.rows * self.stride, 0.0);
        for i in 0..self.rows {
            let src = if i < ne {
                p.eq_row(i)
            } else {
                p.le_row(i - ne)
            };
            let scale = if needs_art(i) {
                if resid[i] < 0.0 {
                    -1.0
                } else {
                    1.0
                }
            } else if i < ne {
                1.0 / src[own[i]]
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
            let sigma = if self.d[q] > 0.0 { 1.0 } else { -1.0 };
            match self.step(q, sigma, bland) {
                Step::Unbounded => return LpStatus::Unbounded,
                Step::Moved(theta) if theta <= 1e-12 => degenerate += 1,
                Step::Moved(_) | Step::Flipped => degenerate = 0,
            }
        }
        LpStatus::IterationLimit
    }

    /// Moves the nonbasic variable of column `q` in direction `sigma` (±1) until a basic
    /// variable or its own other bound blocks it: a pivot or a bound flip.
    fn step(&mut self, q: usize, sigma: f64, bland: bool) -> Step {
        let ev = self.nonbasic[q];
        let s = self.stride;
        // Ratio test, pass 1 (Harris): the largest step keeping every basic variable
        // within its bounds relaxed by FEAS_TOL; the rows that block are kept for pass 2.
        let mut relaxed = f64::INFINITY;
        self.blocking.clear();
        self.blocking.reserve(self.rows);
        let rows = self.tab.chunks_exact(s).zip(&self.beta).zip(&self.basis);
        for (i, ((row, &beta), &b)) in rows.enumerate() {
            let a = row[q];
            if a.abs() <= PIVOT_TOL {
                continue;
            }
            let delta = -sigma * a;
            let (room, rate) = if delta < 0.0 {
                (beta - self.lo[b], -delta)
            } else {
                (self.hi[b] - beta, delta)
            };
            if room.is_finite() {
                relaxed = relaxed.min((room + FEAS_TOL) / rate);
                self.blocking.push((i, room / rate));
            }
        }
        let flip = if self.state[ev] == State::Zero {
            f64::INFINITY
        } else {
            self.hi[ev] - self.lo[ev]
        };
        if relaxed == f64::INFINITY && flip == f64::INFINITY {
            return Step::Unbounded;
        }
        // Pass 2: among the rows blocking within `relaxed`, the largest pivot (Bland:
        // the smallest ratio, then the smallest variable index).
        let mut p = usize::MAX;
        let mut theta = f64::INFINITY;
        let mut best_piv = 0.0;
        for &(i, r) in &self.blocking {
            if r <= relaxed {
                let a = self.tab[i * s + q].abs();
                let better = if bland {
                    p == usize::MAX || r < theta || (r == theta && self.basis[i] < self.basis[p])
                } else {
                    a > best_piv
                };
                if better {
                    p = i;
                    theta = r.max(0.0);
                    best_piv = a;
                }
            }
        }
        if flip <= theta || p == usize::MAX {
            // Bound flip: the entering variable crosses to its other bound.
            for (beta, row) in self.beta.iter_mut().zip(self.tab.chunks_exact(s)) {
                *beta -= sigma * row[q] * flip;
            }
            self.state[ev] = if self.state[ev] == State::Lower {
                State::Upper
            } else {
                State::Lower
            };
            self.pivots += 1;
            return Step::Flipped;
        }
        let entering = self.value_nonbasic(ev) + sigma * theta;
        for (beta, row) in self.beta.iter_mut().zip(self.tab.chunks_exact(s)) {
            *beta -= sigma * row[q] * theta;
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
        Step::Moved(theta)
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
            let v = self.value(j);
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

    /// The parametric objective sweep: the support points of the projection of the feasible
    /// set onto the variables `(ci, cj)`, for every direction `a(φ)` counter-clockwise from
    /// `a0` round the full turn, appended to `points` in that order (consecutive duplicates
    /// dropped). Returns the status and the number of optimal bases visited.
    ///
    /// The program is solved once for `a0`; then the objective rotates. For the objective
    /// `a(φ)·(z_ci, z_cj)` every nonbasic column's reduced cost is `w_k·a(φ)` with `w_k` the
    /// column's entries in the rows of `z_ci` and `z_cj` (a unit when the variable itself is
    /// nonbasic), so the angle at which each column turns attractive is read off `w_k`. The
    /// first column to turn enters at that angle by a primal step (a pivot or a bound flip);
    /// the new basis is optimal from there on, and its solution is the next support point.
    /// Each basis thus answers the support query for a whole range of directions, and the
    /// sweep visits every vertex of the projection, one step per vertex on a nondegenerate
    /// program: the exact polygon, where the iterative projection needs about two solves of a
    /// few pivots each per vertex.
    ///
    /// A point that the sweep passes along an edge (a step at an unchanged direction) is
    /// dropped; every other point is verified against the original rows, like every solve
    /// (the iterative projection verifies every one of its solves). Anything but
    /// [`LpStatus::Optimal`] (a failed verification, more than `max_steps` steps, a long run
    /// of steps at one angle) leaves the caller to fall back to separate solves.
    pub fn parametric(
        &mut self,
        ci: usize,
        cj: usize,
        a0: Vec2,
        max_steps: usize,
        points: &mut Vec<Vec2>,
    ) -> (LpStatus, usize) {
        let st = self.maximize(&[(ci, a0[0]), (cj, a0[1])]);
        if st != LpStatus::Optimal {
            return (st, 1);
        }
        points.push([self.x[ci], self.x[cj]]);
        let first = points.len() - 1;
        let mut a = a0;
        let mut swept = 0.0;
        let mut stalled = 0usize;
        // Whether the last point is still to be verified (the first one was, by maximize).
        let mut pending = false;
        let s = self.stride;
        for steps in 1..=max_steps {
            let row_of = |v: usize| (self.state[v] == State::Basic).then(|| self.pos[v] * s);
            let (ri, rj) = (row_of(ci), row_of(cj));
            // The entering column: the smallest angle ahead at which a column turns
            // attractive, as the key 1 − cos(angle) (0 for a column attractive now).
            let mut q = usize::MAX;
            let mut key = f64::INFINITY;
            let mut next = a;
            let mut sigma = 0.0;
            for k in 0..self.cols {
                let v = self.nonbasic[k];
                let unit = |j: usize, r: Option<usize>| {
                    let own = if v == j { 1.0 } else { 0.0 };
                    r.map_or(own, |r| own - self.tab[r + k])
                };
                let d = [unit(ci, ri), unit(cj, rj)];
                let sign = match self.state[v] {
                    State::Lower if self.hi[v] > self.lo[v] => 1.0,
                    State::Upper if self.hi[v] > self.lo[v] => -1.0,
                    State::Zero => 0.0,
                    _ => continue,
                };
                let (kk, dir, sg) = if sign == 0.0 {
                    // A free nonbasic column must have a zero reduced cost: it enters now,
                    // in the direction its cost takes as the objective turns on.
                    if d[0].abs().max(d[1].abs()) <= OPT_TOL {
                        continue;
                    }
                    let g = dot(d, a);
                    let g = if g.abs() > OPT_TOL {
                        g
                    } else {
                        dot(d, [-a[1], a[0]])
                    };
                    (0.0, a, if g > 0.0 { 1.0 } else { -1.0 })
                } else {
                    let w = [sign * d[0], sign * d[1]];
                    let len = (w[0] * w[0] + w[1] * w[1]).sqrt();
                    if len <= OPT_TOL {
                        continue;
                    }
                    // The column turns attractive when a(φ) passes e = w rotated by −90°.
                    let e = [w[1] / len, -w[0] / len];
                    let (c, sn) = (dot(a, e), a[0] * e[1] - a[1] * e[0]);
                    if sn >= 0.0 {
                        (1.0 - c, e, sign)
                    } else if c < 0.0 && dot(w, a) <= OPT_TOL {
                        // Just short of the half turn: attractive only within tolerance.
                        (2.0, e, sign)
                    } else {
                        (0.0, a, sign)
                    }
                };
                if kk < key || (kk == key && v < self.nonbasic[q]) {
                    q = k;
                    key = kk;
                    next = dir;
                    sigma = sg;
                }
            }
            let turn = if q == usize::MAX {
                // No column ever turns attractive: one basis for every direction — unless a
                // non-finite reduced cost lost every comparison.
                let finite = |r: Option<usize>| {
                    r.is_none_or(|r| self.tab[r..r + self.cols].iter().all(|t| t.is_finite()))
                };
                if !(finite(ri) && finite(rj)) {
                    return (LpStatus::NumericalError, steps);
                }
                std::f64::consts::TAU
            } else {
                let t = (a[0] * next[1] - a[1] * next[0]).atan2(dot(a, next));
                if t < 0.0 {
                    t + std::f64::consts::TAU
                } else {
                    t
                }
            };
            if turn > 0.0 && pending {
                // The last point is where this direction leaves it: a vertex, verified.
                self.extract();
                if self.violation() > VERIFY_TOL {
                    return (LpStatus::NumericalError, steps);
                }
                pending = false;
            }
            if swept + turn >= std::f64::consts::TAU {
                // This basis stays optimal up to a0: the turn is complete.
                if points.len() - first > 1 && points[points.len() - 1] == points[first] {
                    points.pop();
                }
                return (LpStatus::Optimal, steps);
            }
            swept += turn;
            a = next;
            stalled = if turn == 0.0 { stalled + 1 } else { 0 };
            if stalled > 2 * DEGENERATE_RUN {
                return (LpStatus::IterationLimit, steps);
            }
            if self.step(q, sigma, stalled >= DEGENERATE_RUN) == Step::Unbounded {
                return (LpStatus::Unbounded, steps);
            }
            // Only the two projected coordinates; the whole solution when it is verified.
            let p = [self.value(ci), self.value(cj)];
            if points.last() != Some(&p) {
                if pending {
                    // A step along the edge of normal `a`: the last point lies inside it.
                    points.pop();
                }
                points.push(p);
                pending = true;
            }
        }
        (LpStatus::IterationLimit, max_steps)
    }

    /// [`Program::max_violation`] of the current solution, on the sparse rows.
    fn violation(&self) -> f64 {
        let p = &self.program;
        let ne = p.n_eq();
        let x = &self.x[..p.n];
        if !x.iter().all(|x| x.is_finite()) {
            // `f64::max` would pass a NaN over.
            return f64::INFINITY;
        }
        let mut v: f64 = 0.0;
        for (i, w) in self.csr_start.windows(2).enumerate() {
            let mut ax = 0.0;
            for (a, &j) in self.csr_val[w[0]..w[1]]
                .iter()
                .zip(&self.csr_col[w[0]..w[1]])
            {
                ax += a * x[j as usize];
            }
            v = if i < ne {
                v.max((ax - p.eq_rhs[i]).abs())
            } else {
                v.max(ax - p.le_rhs[i - ne])
            };
        }
        for ((l, u), xj) in p.lower.iter().zip(&p.upper).zip(x) {
            v = v.max(l - xj).max(xj - u);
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
        self.csr_col.clear();
        self.csr_val.clear();
        self.csr_start.push(0);
        let rows = (0..program.n_eq())
            .map(|i| program.eq_row(i))
            .chain((0..program.n_le()).map(|i| program.le_row(i)));
        for row in rows {
            for (j, &a) in row.iter().enumerate() {
                if a != 0.0 {
                    // Programs have far fewer than u32::MAX variables: their contacts and
                    // wrenches are bounded (bounds::MAX_CONTACTS, bounds::MAX_WRENCHES).
                    self.csr_col.push(j as u32);
                    self.csr_val.push(a);
                }
            }
            self.csr_start.push(self.csr_val.len());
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
    fn singleton_columns_start_basic() {
        // x − s = 0 with s ∈ [lo, 2], x free: max x = 2, min x = lo. With lo = 0 the row's
        // own column s starts basic at 0 (no artificial, no phase 1); with lo = 1 it cannot
        // and an artificial is used.
        for lo in [0.0, 1.0] {
            let mut p = Program::new(2);
            p.lower[1] = lo;
            p.upper[1] = 2.0;
            p.push_eq(&[1.0, -1.0], 0.0);
            let mut s = Simplex::new();
            s.load(&p);
            assert_eq!(s.maximize(&[(0, 1.0)]), LpStatus::Optimal);
            assert!((s.solution()[0] - 2.0).abs() < 1e-12);
            assert_eq!(s.maximize(&[(0, -1.0)]), LpStatus::Optimal);
            assert!((s.solution()[0] - lo).abs() < 1e-12);
        }
    }

    /// Runs the sweep from the default start and returns its points.
    fn swept(p: &Program) -> Vec<Vec2> {
        let mut s = Simplex::new();
        s.load(p);
        let mut pts = Vec::new();
        let (st, bases) =
            s.parametric(0, 1, [0.8775825618903728, 0.479425538604203], 100, &mut pts);
        assert_eq!(st, LpStatus::Optimal);
        assert!(bases >= pts.len());
        pts
    }

    /// `pts` are `want` (exactly, up to 1e-12) in counter-clockwise order from some start.
    fn assert_cycle(pts: &[Vec2], want: &[Vec2]) {
        assert_eq!(pts.len(), want.len(), "{pts:?}");
        let close = |a: Vec2, b: Vec2| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()) < 1e-12;
        let k = want.iter().position(|&w| close(w, pts[0])).expect("start");
        for (i, p) in pts.iter().enumerate() {
            assert!(close(*p, want[(k + i) % want.len()]), "{pts:?}");
        }
    }

    #[test]
    fn parametric_sweep_of_a_box_cut_by_a_row() {
        // 0 ≤ x ≤ 2, 0 ≤ y ≤ 1, x + y ≤ 2.5: a pentagon, reached by bound flips and pivots.
        let mut p = Program::new(2);
        p.lower = vec![0.0, 0.0];
        p.upper = vec![2.0, 1.0];
        p.push_le(&[1.0, 1.0], 2.5);
        let want = [[0.0, 0.0], [2.0, 0.0], [2.0, 0.5], [1.5, 1.0], [0.0, 1.0]];
        assert_cycle(&swept(&p), &want);
    }

    #[test]
    fn parametric_sweep_projects_a_section_of_the_octahedron() {
        // |x| + |y| + |z| ≤ 1 (eight rows) cut by z = x + y, projected onto (x, y):
        // |x| + |y| + |x + y| ≤ 1, a hexagon; z is free and eliminated by the equality.
        let mut p = Program::new(3);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    p.push_le(&[sx, sy, sz], 1.0);
                }
            }
        }
        p.push_eq(&[1.0, 1.0, -1.0], 0.0);
        let want = [
            [0.5, 0.0],
            [0.0, 0.5],
            [-0.5, 0.5],
            [-0.5, 0.0],
            [0.0, -0.5],
            [0.5, -0.5],
        ];
        assert_cycle(&swept(&p), &want);
    }

    #[test]
    fn parametric_sweep_of_a_point_and_of_an_empty_set() {
        let mut p = Program::new(2);
        p.push_eq(&[1.0, 0.0], 0.25);
        p.push_eq(&[0.0, 1.0], -0.5);
        assert_cycle(&swept(&p), &[[0.25, -0.5]]);
        p.push_le(&[1.0, 0.0], 0.0);
        let mut s = Simplex::new();
        s.load(&p);
        let mut pts = Vec::new();
        assert_eq!(
            s.parametric(0, 1, [1.0, 0.0], 100, &mut pts).0,
            LpStatus::Infeasible
        );
        assert!(pts.is_empty());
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
