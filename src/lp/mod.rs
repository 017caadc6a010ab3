//! Layer 1 (lp) — may use: math.
//!
//! The solvers behind the support oracle, behind one small trait.
//!
//! A [`Program`] is `max cᵀz` over `z ∈ Rⁿ` subject to
//! * equality rows `E z = e`,
//! * inequality rows `A z ≤ b`,
//! * variable bounds `lower ≤ z ≤ upper` (either side may be infinite),
//! * second-order cones `‖(t·z, b·z)‖ ≤ u·z` (only the conic backend accepts these).
//!
//! Rows are stored dense and row-major: the programs of this crate have 10–40 variables and a
//! few dozen rows, where dense kernels beat any sparse bookkeeping.
//!
//! Backends:
//! * [`simplex::Simplex`] — a dense bounded-variable primal simplex that keeps its tableau
//!   between calls. The projection loop changes only the objective from one call to the next,
//!   so the previous optimal basis stays primal feasible and a re-solve takes a few pivots;
//!   [`simplex::Simplex::parametric`] turns the objective through the full circle in one
//!   call, one pivot per vertex of the projection.
//! * [`conic::Conic`] — Clarabel's interior point, for second-order cones and as the
//!   independent reference every other backend is tested against.
//!
//! A solve that ends in anything but [`LpStatus::Optimal`] is reported as such; callers never
//! read a solution after a non-optimal status.

pub mod conic;
pub mod simplex;

/// The outcome of one solve. Numerical outcomes are data, never panics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LpStatus {
    Optimal,
    Infeasible,
    Unbounded,
    IterationLimit,
    NumericalError,
}

/// A second-order cone `‖(t·z, b·z)‖₂ ≤ u·z`, each of `u, t, b` a dense row of length `n`.
#[derive(Clone, Debug, PartialEq)]
pub struct SocBlock {
    pub u: Vec<f64>,
    pub t: Vec<f64>,
    pub b: Vec<f64>,
}

/// A linear (or second-order-cone) program in the form described in the module doc.
#[derive(Debug, Default, PartialEq)]
pub struct Program {
    pub n: usize,
    /// Equality rows, `n_eq × n`, row-major.
    pub eq: Vec<f64>,
    pub eq_rhs: Vec<f64>,
    /// Inequality rows `A z ≤ b`, `n_le × n`, row-major.
    pub le: Vec<f64>,
    pub le_rhs: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub socs: Vec<SocBlock>,
}

impl Clone for Program {
    fn clone(&self) -> Self {
        Program {
            n: self.n,
            eq: self.eq.clone(),
            eq_rhs: self.eq_rhs.clone(),
            le: self.le.clone(),
            le_rhs: self.le_rhs.clone(),
            lower: self.lower.clone(),
            upper: self.upper.clone(),
            socs: self.socs.clone(),
        }
    }
    /// Field by field, so that a solver reloaded with a program of similar size (every
    /// region's load) keeps its buffers instead of allocating new ones.
    fn clone_from(&mut self, src: &Self) {
        self.n = src.n;
        self.eq.clone_from(&src.eq);
        self.eq_rhs.clone_from(&src.eq_rhs);
        self.le.clone_from(&src.le);
        self.le_rhs.clone_from(&src.le_rhs);
        self.lower.clone_from(&src.lower);
        self.upper.clone_from(&src.upper);
        self.socs.clone_from(&src.socs);
    }
}

impl Program {
    /// A program in `n` free variables with no constraints.
    pub fn new(n: usize) -> Self {
        Program {
            n,
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            ..Default::default()
        }
    }
    /// Makes this the program of [`Program::new`]`(n)`, keeping its buffers.
    pub(crate) fn reset(&mut self, n: usize) {
        self.n = n;
        for v in [
            &mut self.eq,
            &mut self.eq_rhs,
            &mut self.le,
            &mut self.le_rhs,
        ] {
            v.clear();
        }
        self.socs.clear();
        self.lower.clear();
        self.lower.resize(n, f64::NEG_INFINITY);
        self.upper.clear();
        self.upper.resize(n, f64::INFINITY);
    }
    pub(crate) fn n_eq(&self) -> usize {
        self.eq_rhs.len()
    }
    pub(crate) fn n_le(&self) -> usize {
        self.le_rhs.len()
    }
    /// Appends the equality `row · z = rhs`.
    pub fn push_eq(&mut self, row: &[f64], rhs: f64) {
        debug_assert_eq!(row.len(), self.n);
        self.eq.extend_from_slice(row);
        self.eq_rhs.push(rhs);
    }
    /// Appends the inequality `row · z ≤ rhs`.
    pub fn push_le(&mut self, row: &[f64], rhs: f64) {
        debug_assert_eq!(row.len(), self.n);
        self.le.extend_from_slice(row);
        self.le_rhs.push(rhs);
    }
    pub(crate) fn eq_row(&self, i: usize) -> &[f64] {
        &self.eq[i * self.n..(i + 1) * self.n]
    }
    pub(crate) fn le_row(&self, i: usize) -> &[f64] {
        &self.le[i * self.n..(i + 1) * self.n]
    }
    /// True when the program has cones and so needs the conic backend.
    pub(crate) fn is_conic(&self) -> bool {
        !self.socs.is_empty()
    }

    /// The largest violation of any constraint at `z` (0 when feasible): equalities in
    /// absolute value, inequalities, bounds and cones by their positive excess.
    pub fn max_violation(&self, z: &[f64]) -> f64 {
        let dot = |r: &[f64]| r.iter().zip(z).map(|(a, b)| a * b).sum::<f64>();
        let mut v: f64 = 0.0;
        for i in 0..self.n_eq() {
            v = v.max((dot(self.eq_row(i)) - self.eq_rhs[i]).abs());
        }
        for i in 0..self.n_le() {
            v = v.max(dot(self.le_row(i)) - self.le_rhs[i]);
        }
        for j in 0..self.n {
            v = v.max(self.lower[j] - z[j]).max(z[j] - self.upper[j]);
        }
        for s in &self.socs {
            v = v.max(dot(&s.t).hypot(dot(&s.b)) - dot(&s.u));
        }
        v
    }
}

/// Which solver answers a program: the caller's choice, carried from the problem's `solver`
/// key to every LP of an analysis (support queries, wrench factors, Chebyshev centres).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Backend {
    /// The simplex for polyhedral programs, Clarabel for cones (default).
    #[default]
    Auto,
    /// Clarabel for everything (the reference path).
    Clarabel,
}

impl Backend {
    /// `"auto"` or `"clarabel"`; `None` otherwise.
    pub fn parse(name: &str) -> Option<Backend> {
        match name {
            "auto" => Some(Backend::Auto),
            "clarabel" => Some(Backend::Clarabel),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Backend::Auto => "auto",
            Backend::Clarabel => "clarabel",
        }
    }
    /// True when `program` goes to Clarabel under this choice.
    pub(crate) fn is_conic_for(self, program: &Program) -> bool {
        self == Backend::Clarabel || program.is_conic()
    }
    /// A solver loaded with `program`, of the kind this choice gives it.
    pub fn load(self, program: &Program) -> Solver {
        let mut s = if self.is_conic_for(program) {
            Solver::Conic(conic::Conic::new())
        } else {
            Solver::Simplex(simplex::Simplex::new())
        };
        s.load(program);
        s
    }
}

/// Either backend, for the one-off programs of an analysis (see [`Backend::load`]).
#[allow(clippy::large_enum_variant)] // one per program, on the stack for its life: boxing buys nothing
pub enum Solver {
    Simplex(simplex::Simplex),
    Conic(conic::Conic),
}

impl LpSolver for Solver {
    fn load(&mut self, program: &Program) {
        match self {
            Solver::Simplex(s) => s.load(program),
            Solver::Conic(s) => s.load(program),
        }
    }
    fn maximize(&mut self, objective: &[(usize, f64)]) -> LpStatus {
        match self {
            Solver::Simplex(s) => s.maximize(objective),
            Solver::Conic(s) => s.maximize(objective),
        }
    }
    fn solution(&self) -> &[f64] {
        match self {
            Solver::Simplex(s) => s.solution(),
            Solver::Conic(s) => s.solution(),
        }
    }
}

/// What the support oracle needs of a solver: maximise a sparse objective over a loaded
/// program, then read the solution.
pub trait LpSolver {
    /// Replaces the program. The next [`LpSolver::maximize`] starts from scratch.
    fn load(&mut self, program: &Program);
    /// Maximises `Σ c_j z_j` for the `(j, c_j)` pairs given.
    fn maximize(&mut self, objective: &[(usize, f64)]) -> LpStatus;
    /// The solution of the last optimal solve (length `n`).
    fn solution(&self) -> &[f64];
}
