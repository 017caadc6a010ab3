//! Layer 0 (bounds) — may use: nothing but `std`.
//!
//! The one table of what input the engine accepts: the physical range of every kind of
//! numeric input ([`Range`]: finite, within documented limits, with its unit) and the upper
//! bound of every size ([`MAX_SAMPLES`], [`MAX_CHUNK_SIZE`], …), checked before anything is
//! allocated. The front ends (`eval`, `job`, the model sidecar) check each value under its own
//! key with [`Range::check`]; the message says the range and the unit, so the user knows the fix.
//! [`echo`] shortens what an error quotes back of the input.
//!
//! The ranges are wide — they refuse what cannot be a robot (a 1e300 kg trunk, a gravity of
//! 1e-300 m/s²) and what would make the numerics meaningless, never a real design.

/// A closed (or half-open) range of a physical quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
    /// `lo` itself is excluded (a mass must be positive).
    pub lo_open: bool,
    /// The unit, as written in messages (`"m"`, `"kg"`, `""` for a pure number).
    pub unit: &'static str,
}

const fn closed(lo: f64, hi: f64, unit: &'static str) -> Range {
    Range {
        lo,
        hi,
        lo_open: false,
        unit,
    }
}

const fn positive(hi: f64, unit: &'static str) -> Range {
    Range {
        lo: 0.0,
        hi,
        lo_open: true,
        unit,
    }
}

/// A coordinate of a position (m): footholds, trunk positions, payload positions, heights.
pub const POSITION: Range = closed(-1e3, 1e3, "m");
/// A sole's length or width (m).
pub const SOLE: Range = positive(2.0, "m");
/// An orientation angle (rad): trunk roll, pitch, yaw.
pub const ANGLE: Range = closed(-10.0, 10.0, "rad");
/// A terrain tilt (rad): the ground's roll or pitch, less than a right angle.
pub const TILT: Range = closed(-1.5, 1.5, "rad");
/// A friction coefficient.
pub const MU: Range = closed(0.0, 100.0, "");
/// A body mass (kg).
pub const MASS: Range = positive(1e5, "kg");
/// A payload mass (kg).
pub const PAYLOAD: Range = closed(0.0, 1e5, "kg");
/// A component of the gravity vector (m/s²).
pub const GRAVITY: Range = closed(-1e3, 1e3, "m/s²");
/// A component of an external force (N) or a force cap.
pub const FORCE: Range = closed(-1e7, 1e7, "N");
/// A normal-force cap (N).
pub const FORCE_CAP: Range = closed(0.0, 1e7, "N");
/// A component of an external torque (N·m), a torque limit or a gravity torque.
pub const TORQUE: Range = closed(-1e7, 1e7, "N·m");
/// An entry of a contact Jacobian (m per unit joint motion).
pub const JACOBIAN: Range = closed(-1e3, 1e3, "m");
/// A component of a contact normal (normalised after the check).
pub const NORMAL: Range = closed(-1e3, 1e3, "");
/// A design factor (torque, link or mass scale).
pub const FACTOR: Range = closed(0.0, 1e3, "");
/// A joint position (rad, or m for a prismatic joint).
pub const JOINT_POSITION: Range = closed(-100.0, 100.0, "rad or m");
/// A component of a wrench to rate (N, N·m).
pub const WRENCH: Range = closed(-1e9, 1e9, "N or N·m");
/// A stance time of the bounding model (s).
pub const STANCE_TIME: Range = closed(1e-3, 10.0, "s");
/// A finite-difference step.
pub const FD_EPSILON: Range = closed(1e-12, 1.0, "");

/// A number as messages write it: plain for everyday magnitudes, scientific otherwise
/// (`1e300`, `1e-5`), never three hundred digits.
pub fn show(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() || (1e-4..1e7).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

impl Range {
    /// `Ok` when `x` is finite and inside the range; else the reason, with the range.
    pub fn check(&self, x: f64) -> Result<(), String> {
        if !x.is_finite() {
            return Err(format!(
                "{} is not a finite number; give a value in {}",
                show(x),
                self.describe()
            ));
        }
        let low = if self.lo_open {
            x <= self.lo
        } else {
            x < self.lo
        };
        if low || x > self.hi {
            return Err(format!(
                "{} is out of range; give a value in {}",
                show(x),
                self.describe()
            ));
        }
        Ok(())
    }

    /// Checks every value; the error names the index of the first bad one.
    pub(crate) fn check_all(&self, xs: &[f64]) -> Result<(), (usize, String)> {
        for (i, x) in xs.iter().enumerate() {
            self.check(*x).map_err(|m| (i, m))?;
        }
        Ok(())
    }

    /// The range as written in messages, e.g. `(0, 100000] kg`.
    pub fn describe(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "{}{}, {}]{unit}",
            if self.lo_open { "(" } else { "[" },
            show(self.lo),
            show(self.hi)
        )
    }
}

/// The most bytes of a job, problem or model file read into memory.
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// The most worker threads of a run.
pub(crate) const MAX_THREADS: usize = 1024;
/// The most tasks of one job (`run.max_tasks` may raise the default up to this).
pub const MAX_TASKS: u64 = 1_000_000_000;
/// The most chunks (part files) of one job.
pub const MAX_CHUNKS: u64 = 2_000_000;
/// The most tasks of one chunk.
pub const MAX_CHUNK_SIZE: usize = 100_000;
/// The most seeded samples of a job's `[samples]`.
pub const MAX_JOB_SAMPLES: usize = 10_000_000;
/// Most samples of a CVT (`[samples] method = "cvt"`): it is computed when the job is
/// planned, in O(n log n) per Lloyd iteration with 40 probes a sample.
pub(crate) const MAX_CVT_SAMPLES: usize = 20_000;
/// The margin tolerance of adaptive samples refined on the margin (m).
pub(crate) const MARGIN_TOLERANCE: Range = closed(1e-6, 10.0, "m");
/// Most refinement rounds of adaptive samples.
pub(crate) const MAX_SAMPLE_ROUNDS: usize = 50;
/// Most work of a CVT and its rounds (samples × probe rounds × query cost): under a minute
/// of planning on one core ([`CVT_SECONDS_PER_WORK`]).
pub(crate) const MAX_CVT_WORK: f64 = 2e8;
/// Planning time of one unit of CVT work on one core (s): measured 0.15–0.26 µs (2 000
/// samples in 8 and 16 dimensions, the example study; benches/README, session 13).
pub(crate) const CVT_SECONDS_PER_WORK: f64 = 0.25e-6;
/// Most Lloyd iterations of a CVT.
pub(crate) const MAX_CVT_ITERATIONS: usize = 500;
/// The most values of one axis.
pub(crate) const MAX_AXIS_VALUES: usize = 1_000_000;
/// The most `[[points]]` of a job.
pub(crate) const MAX_POINTS: usize = 1_000_000;
/// The most edges of a friction pyramid.
pub const MAX_FRICTION_EDGES: usize = 64;
/// The most contacts of one region problem or stance.
pub const MAX_CONTACTS: usize = 64;
/// The most joints of one raw limb (columns of its Jacobian).
pub const MAX_LIMB_DOF: usize = 64;
/// The most wrenches rated in one FWP problem.
pub const MAX_WRENCHES: usize = 1_000_000;
/// The most samples (grid points or Voronoi samples) of one global region.
pub const MAX_SAMPLES: usize = 100_000;
/// The most SIP directions of one global region.
pub const MAX_DIRECTIONS: usize = 100_000;
/// The most LP/SOCP solves of one region's projection (`tolerance.max_solves`).
pub const MAX_SOLVES: usize = 100_000;
/// The most iterations of one SIP direction.
pub const MAX_SIP_ITERATIONS: usize = 10_000;
/// The most local configurations one global region or volume may evaluate: Voronoi samples
/// or grid points, times the heights of a volume.
pub const MAX_GLOBAL_SAMPLES: f64 = 1e6;
/// The most SIP steps one global region or volume may take at its caps: directions ×
/// max_iterations × heights.
pub const MAX_SIP_WORK: f64 = 1e7;
/// The most candidate vertex tests (one LP each) of one wrench polytope's Minkowski sum.
pub const MAX_WRENCH_CANDIDATES: usize = 1_000_000;
/// The most contacts of one FWP (the Minkowski sum grows fast).
pub const MAX_FWP_CONTACTS: usize = 6;
/// The double description of a face form gives up beyond this many rays (`null` face form).
pub const MAX_DD_RAYS: usize = 2_000_000;
/// The most points of one raw contact's sole.
pub const MAX_SOLE_POINTS: usize = 16;
/// The most limbs of one model.
pub const MAX_LIMBS: usize = 16;
/// The most joints of one model limb (humanoid arms have 7).
pub const MAX_LIMB_JOINTS: usize = 8;
/// The most slices of one volume.
pub const MAX_HEIGHTS: usize = 1000;
/// The most stance times of one limit-cycle problem or job.
pub const MAX_STANCE_TIMES: usize = 10_000;
/// The most integration steps of one bounding cycle (period / dt).
pub const MAX_CYCLE_STEPS: f64 = 2e5;
/// The most cycles the periodic-orbit search of one stance time integrates (a converged
/// search takes about 100; each is `steps` RK4 steps of ~0.5 µs).
pub const MAX_CYCLE_INTEGRATIONS: usize = 300;
/// The most integration steps of one limit-cycle problem, summed over its stance times'
/// cycles (with [`MAX_CYCLE_INTEGRATIONS`], at most ~30 s on one core; about 590 stance
/// times at the default dt — a job has no such sum, each task is one stance time).
pub const MAX_CYCLE_WORK: f64 = 2e5;
/// The most XML nodes of one model file (a real URDF has a few thousand).
pub const MAX_XML_NODES: u32 = 2_000_000;
/// The deepest element nesting of one model file (URDF and SRDF are 3–4 deep, MJCF body
/// trees a few dozen).
pub const MAX_XML_DEPTH: usize = 256;
/// The most characters of the input an error message quotes back.
pub const ECHO_CHARS: usize = 80;

/// `s` as an error quotes it: at most [`ECHO_CHARS`] characters, the rest counted.
pub fn echo(s: &str) -> String {
    let n = s.chars().count();
    if n <= ECHO_CHARS {
        s.to_string()
    } else {
        let head: String = s.chars().take(ECHO_CHARS).collect();
        format!("{head}… ({n} characters)")
    }
}
