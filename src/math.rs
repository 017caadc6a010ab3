//! Layer 0 (math) — may use: nothing but `std` and `nalgebra`.
//!
//! The one vocabulary module: the plain 2-D and 3-D point types used by the geometry and the
//! physics, small vector helpers and the physical constants.
//!
//! Conventions (SPEC §1): SI units (m, kg, N, N·m, rad) everywhere; the world frame has z up;
//! a contact force is the force the environment applies on the robot. Inside the core no name
//! carries a unit suffix; user-facing keys do where they could be ambiguous.

/// A point or a vector of the horizontal plane, `[x, y]` in metres.
pub type Vec2 = [f64; 2];
/// A point or a vector of space, `[x, y, z]`.
pub type Vec3 = [f64; 3];

/// Standard gravity (m/s²), the default of SPEC §1.
pub const STANDARD_GRAVITY: f64 = 9.81;

#[inline]
pub fn sub2(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
pub fn add2(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline]
pub fn scale2(a: Vec2, s: f64) -> Vec2 {
    [a[0] * s, a[1] * s]
}
#[inline]
pub fn dot2(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
/// z-component of the 3-D cross product of two plane vectors (positive: `b` is CCW of `a`).
#[inline]
pub(crate) fn cross2(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
#[inline]
pub(crate) fn norm2(a: Vec2) -> f64 {
    a[0].hypot(a[1])
}
#[inline]
pub fn dist2(a: Vec2, b: Vec2) -> f64 {
    norm2(sub2(a, b))
}
/// The vector rotated by −90°: for an edge `b − a` of a CCW polygon, its outward normal.
#[inline]
pub(crate) fn right_normal(a: Vec2) -> Vec2 {
    [a[1], -a[0]]
}
/// Unit vector at angle `theta` (rad) from +x, counter-clockwise.
#[inline]
pub fn unit_at(theta: f64) -> Vec2 {
    [theta.cos(), theta.sin()]
}
/// Normalised copy, or `None` for a vector shorter than `min_norm`.
#[inline]
pub fn normalize2(a: Vec2, min_norm: f64) -> Option<Vec2> {
    let n = norm2(a);
    (n > min_norm).then(|| [a[0] / n, a[1] / n])
}

#[inline]
pub fn dot3(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub fn cross3(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
pub fn norm3(a: Vec3) -> f64 {
    dot3(a, a).sqrt()
}
#[inline]
pub fn scale3(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub(crate) fn add3(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub fn sub3(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// A deterministic generator (SplitMix64) for the seeded samples: no global state, the same
/// sequence on every platform.
pub struct SplitMix64(pub u64);
impl SplitMix64 {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// The generator of `seed` after `draws` draws, in O(1): the state only counts.
    pub fn skipped(seed: u64, draws: u64) -> SplitMix64 {
        SplitMix64(seed.wrapping_add(draws.wrapping_mul(0x9E37_79B9_7F4A_7C15)))
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}
