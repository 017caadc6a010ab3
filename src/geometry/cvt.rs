//! Well-spread samples of a box in any dimension: centroidal Voronoi tessellations (CVT).
//!
//! A CVT of a box is a set of generators each of which is the centroid (the mean, for a
//! uniform density) of its own Voronoi cell: the samples spread evenly in every dimension,
//! with no holes and no clumps. [`cvt`] builds one by probabilistic Lloyd iterations
//! (MacQueen's method in batches): a seeded, scrambled Halton start, then per iteration a
//! seeded cloud of uniform probe points, each assigned to its nearest generator (a k-d tree),
//! and every generator moved to the mean of its probes. A final, denser cloud estimates each
//! cell's volume (its share of the probes times the box volume), which sums to the box
//! volume exactly.
//!
//! Everything is a pure function of the box, the count, the seed and the settings: the probe
//! clouds are drawn per fixed-size block from the seed, the blocks' sums are combined in
//! block order, and a tie between two generators goes to the lower index, so the result is
//! bit-identical on any number of threads.
//!
//! [`spread`] measures a point set (nearest-neighbour distances and the dispersion: the
//! radius of the largest empty ball about a point of the box), to compare samplers.
//!
//! The probe blocks are assigned in parallel with rayon (on the caller's pool) and summed in
//! block order, so that a CVT is the same on any number of threads.

use crate::math::SplitMix64;
use rayon::prelude::*;

/// Probe points per block (the unit of parallel work and of summation order).
const BLOCK: usize = 4096;

/// Settings of [`cvt`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CvtConfig {
    /// Lloyd iterations.
    pub iterations: usize,
    /// Probe points per generator in each iteration.
    pub probes_per_sample: usize,
    /// Probe points per generator for the final cell volumes.
    pub volume_probes_per_sample: usize,
}

impl Default for CvtConfig {
    fn default() -> Self {
        CvtConfig {
            iterations: 30,
            probes_per_sample: 40,
            volume_probes_per_sample: 200,
        }
    }
}

/// A tessellation: the generators (row-major, `n × d`, in the box's units) and their cells'
/// volumes (in the box's units, summing to its volume).
#[derive(Clone, Debug, PartialEq)]
pub struct Cvt {
    pub d: usize,
    pub points: Vec<f64>,
    pub cell_volume: Vec<f64>,
    /// Mean distance the generators moved in the last iteration, in box-normalised units
    /// (each side scaled to 1): how far from a fixed point the iterations stopped.
    pub last_move: f64,
}

impl Cvt {
    pub fn n(&self) -> usize {
        self.points.len() / self.d.max(1)
    }
    pub fn point(&self, i: usize) -> &[f64] {
        &self.points[i * self.d..(i + 1) * self.d]
    }
}

/// The first 16 primes: Halton bases, one per dimension.
const PRIMES: [u64; 16] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53];
/// Most dimensions a sampler takes.
pub const MAX_DIMENSIONS: usize = PRIMES.len();

/// The radical inverse of `i` in base `b` (the Halton coordinate).
fn radical_inverse(mut i: u64, b: u64) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    let inv = 1.0 / b as f64;
    while i > 0 {
        f *= inv;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// `n` points of the unit cube: the Halton sequence (skipping its first 20 points, which
/// line up) shifted by a seeded vector modulo 1 (a Cranley–Patterson rotation).
pub fn halton(n: usize, d: usize, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64(seed ^ 0x4841_4C54_4F4E);
    let shift: Vec<f64> = (0..d).map(|_| rng.uniform(0.0, 1.0)).collect();
    let mut out = Vec::with_capacity(n * d);
    for i in 0..n {
        for (k, s) in shift.iter().enumerate() {
            let u = radical_inverse(i as u64 + 20, PRIMES[k]) + s;
            out.push(u - u.floor());
        }
    }
    out
}

/// `n` seeded uniform points of the unit cube.
pub fn uniform(n: usize, d: usize, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64(seed);
    (0..n * d).map(|_| rng.uniform(0.0, 1.0)).collect()
}

/// Points a leaf of [`KdTree`] holds at most: its points are scanned in one tight loop.
const LEAF: usize = 16;

/// Relative slack of [`KdTree`]'s pruning: a subtree is skipped only if its lower bound
/// exceeds the best distance by more than rounding can account for (the incremental bound
/// carries at most a few ulps per level), so the search stays exact.
const PRUNE_SLACK: f64 = 1e-12;

/// A k-d tree over points of `d ≤` [`MAX_DIMENSIONS`] dimensions (row-major), for exact
/// nearest-neighbour queries: the answers (ties to the lower index, and the squared
/// distance summed over the coordinates in order) are those of a brute-force scan.
///
/// Leaves hold up to `LEAF` (16) points, stored contiguously in tree order; an inner node
/// splits its range at the median of its widest coordinate. A query descends to the
/// nearer child first and visits the farther one only if the distance from the query to
/// the child's cell (kept incrementally, one coordinate per split: Arya and Mount's
/// scheme) can still beat the best distance so far.
pub struct KdTree {
    d: usize,
    /// The points leaf by leaf, in blocks of `LEAF × d`, coordinate-major (the leaf's first
    /// coordinates, then its second, ...; slots past the leaf's points hold +∞): a leaf's
    /// distances are a fixed-length, vectorisable loop a coordinate.
    pts: Vec<f64>,
    /// The block of the leaf that starts at each tree position (at a leaf's start only).
    block: Vec<u32>,
    /// Whether the CPU has AVX2 (for the leaves' distances).
    #[cfg(target_arch = "x86_64")]
    avx2: bool,
    /// The caller's index of each point in tree order.
    ids: Vec<usize>,
    /// Per inner node, in heap order (node `i`'s children are `2i + 1` and `2i + 2`): the
    /// split coordinate and value. The left child's points have a coordinate ≤ the value,
    /// the right child's ≥ it.
    axis: Vec<usize>,
    split: Vec<f64>,
}

impl KdTree {
    pub fn new(points: &[f64], d: usize) -> Self {
        assert!((1..=MAX_DIMENSIONS).contains(&d) && points.len().is_multiple_of(d));
        let n = points.len() / d;
        let mut idx: Vec<usize> = (0..n).collect();
        // A heap big enough for the ranges' halving: depth ⌈log₂(n / LEAF)⌉ + 1.
        let mut nodes = 1;
        while n.div_ceil(nodes) > LEAF {
            nodes *= 2;
        }
        let mut axis = vec![0; 2 * nodes];
        let mut split = vec![0.0; 2 * nodes];
        Self::build(points, d, &mut idx, 0, &mut axis, &mut split);
        // Each leaf's block of coordinates: LEAF slots a coordinate, its points first and
        // +∞ after them (padding at an infinite distance from any query).
        let mut pts = Vec::new();
        let mut block = vec![0u32; n.max(1)];
        Self::leaves(0, n, &mut |lo, hi| {
            let start = pts.len();
            block[lo] = (start / (LEAF * d)) as u32;
            pts.resize(start + LEAF * d, f64::INFINITY);
            for (j, &i) in idx[lo..hi].iter().enumerate() {
                for k in 0..d {
                    pts[start + k * LEAF + j] = points[i * d + k];
                }
            }
        });
        KdTree {
            d,
            pts,
            block,
            #[cfg(target_arch = "x86_64")]
            avx2: std::arch::is_x86_feature_detected!("avx2"),
            ids: idx,
            axis,
            split,
        }
    }

    fn build(
        points: &[f64],
        d: usize,
        idx: &mut [usize],
        node: usize,
        axis: &mut [usize],
        split: &mut [f64],
    ) {
        if idx.len() <= LEAF {
            return;
        }
        let widest = (0..d)
            .map(|k| {
                let (lo, hi) = idx
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |m, &i| {
                        let x = points[i * d + k];
                        (m.0.min(x), m.1.max(x))
                    });
                hi - lo
            })
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |m, (k, w)| if w > m.1 { (k, w) } else { m },
            )
            .0;
        let mid = idx.len() / 2;
        idx.select_nth_unstable_by(mid, |&a, &b| {
            points[a * d + widest]
                .total_cmp(&points[b * d + widest])
                .then(a.cmp(&b))
        });
        axis[node] = widest;
        split[node] = points[idx[mid] * d + widest];
        let (lo, hi) = idx.split_at_mut(mid);
        Self::build(points, d, lo, 2 * node + 1, axis, split);
        Self::build(points, d, hi, 2 * node + 2, axis, split);
    }

    /// Calls `f` with each leaf's range of tree positions, in order.
    fn leaves(lo: usize, hi: usize, f: &mut impl FnMut(usize, usize)) {
        if hi - lo <= LEAF {
            f(lo, hi);
        } else {
            let mid = lo + (hi - lo) / 2;
            Self::leaves(lo, mid, f);
            Self::leaves(mid, hi, f);
        }
    }

    /// The squared distances from the points of the leaf that starts at tree position
    /// `lo` to `q`, each summed in coordinate order (as a brute-force scan sums them), into
    /// `out` (+∞ past the leaf's points); returns the smallest. With AVX2 where the CPU has
    /// it: the same operations in wider registers (no fused multiply-add), so the same bits.
    fn leaf_dist2(&self, lo: usize, q: &[f64], out: &mut [f64; LEAF]) -> f64 {
        let at = self.block[lo] as usize * LEAF * self.d;
        let block = &self.pts[at..at + LEAF * self.d];
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the CPU reports AVX2 (`KdTree::new`).
            return unsafe { leaf_dist2_avx2(block, q, out) };
        }
        leaf_dist2_generic(block, q, out)
    }

    /// The nearest point to `q` (the lower index on a tie) and its squared distance,
    /// skipping the point `skip` (e.g. the query itself); `None` if there is none.
    pub fn nearest(&self, q: &[f64], skip: Option<usize>) -> Option<(usize, f64)> {
        let mut best = Best {
            skip,
            found: (usize::MAX, f64::INFINITY),
        };
        self.search(q, &mut best);
        (best.found.0 != usize::MAX).then_some(best.found)
    }

    /// The `k` nearest points to `q` (skipping `skip`), nearest first, ties to the lower
    /// index, with their squared distances.
    pub(crate) fn k_nearest(&self, q: &[f64], k: usize, skip: Option<usize>) -> Vec<(usize, f64)> {
        let mut best = KBest {
            k,
            skip,
            found: Vec::with_capacity(k + 1),
        };
        if k > 0 {
            self.search(q, &mut best);
        }
        best.found
    }

    /// Offers `best` the points that may beat it, from the root (a cell at distance 0).
    fn search<B: Candidates>(&self, q: &[f64], best: &mut B) {
        let mut off = [0.0; MAX_DIMENSIONS];
        self.descend(0, 0, self.ids.len(), 0.0, &mut off, q, best);
    }

    /// Visits node `node` (tree positions `lo..hi`), whose cell is at squared distance `rd`
    /// from `q` (`off`: the per-coordinate offsets that make it up): a leaf offers each of
    /// its points to `best`; an inner node visits its nearer child, then the farther one if
    /// that child's cell may still hold a point as near as `best`'s bound.
    #[allow(clippy::too_many_arguments)]
    fn descend<B: Candidates>(
        &self,
        node: usize,
        lo: usize,
        hi: usize,
        rd: f64,
        off: &mut [f64; MAX_DIMENSIONS],
        q: &[f64],
        best: &mut B,
    ) {
        if hi - lo <= LEAF {
            let mut d2s = [0.0; LEAF];
            // Most leaves hold nothing as near as the best so far: their minimum says so.
            if self.leaf_dist2(lo, q, &mut d2s) <= best.bound() {
                for (&i, &d2) in self.ids[lo..hi].iter().zip(&d2s) {
                    best.offer(i, d2);
                }
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let a = self.axis[node];
        let diff = q[a] - self.split[node];
        let ((n1, l1, h1), (n2, l2, h2)) = if diff < 0.0 {
            ((2 * node + 1, lo, mid), (2 * node + 2, mid, hi))
        } else {
            ((2 * node + 2, mid, hi), (2 * node + 1, lo, mid))
        };
        self.descend(n1, l1, h1, rd, off, q, best);
        let old = off[a];
        let far = rd - old * old + diff * diff;
        // Ties matter: a point as far as the bound may have a lower index.
        if far * (1.0 - PRUNE_SLACK) <= best.bound() {
            off[a] = diff;
            self.descend(n2, l2, h2, far, off, q, best);
            off[a] = old;
        }
    }
}

/// [`KdTree::leaf_dist2`] over one leaf's block.
#[inline(always)]
fn leaf_dist2_generic(block: &[f64], q: &[f64], out: &mut [f64; LEAF]) -> f64 {
    let (first, rest) = block.split_at(LEAF);
    let mut acc = [0.0; LEAF];
    for j in 0..LEAF {
        acc[j] = (first[j] - q[0]) * (first[j] - q[0]);
    }
    for (x, &qk) in rest.chunks_exact(LEAF).zip(&q[1..]) {
        let x: &[f64; LEAF] = x.try_into().expect("a block row");
        for j in 0..LEAF {
            acc[j] += (x[j] - qk) * (x[j] - qk);
        }
    }
    *out = acc;
    // Four lanes of `if a < m { a } else { m }` (a vector minimum), then across them.
    let mut m = [f64::INFINITY; 4];
    for c in acc.chunks_exact(4) {
        for (ml, &a) in m.iter_mut().zip(c) {
            *ml = if a < *ml { a } else { *ml };
        }
    }
    m.iter()
        .fold(f64::INFINITY, |a, &b| if b < a { b } else { a })
}

/// [`leaf_dist2_generic`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn leaf_dist2_avx2(block: &[f64], q: &[f64], out: &mut [f64; LEAF]) -> f64 {
    leaf_dist2_generic(block, q, out)
}

/// What a [`KdTree`] search keeps of the points it is offered.
trait Candidates {
    /// Offers the point of index `i` at squared distance `d2`.
    fn offer(&mut self, i: usize, d2: f64);
    /// The squared distance a point must not exceed to be kept.
    fn bound(&self) -> f64;
}

/// The nearest point (ties to the lower index), skipping `skip`.
struct Best {
    skip: Option<usize>,
    found: (usize, f64),
}

impl Candidates for Best {
    fn offer(&mut self, i: usize, d2: f64) {
        let f = &mut self.found;
        if (d2 < f.1 || (d2 == f.1 && i < f.0)) && Some(i) != self.skip {
            *f = (i, d2);
        }
    }
    fn bound(&self) -> f64 {
        self.found.1
    }
}

/// The `k` nearest points, nearest first (ties to the lower index), skipping `skip`.
struct KBest {
    k: usize,
    skip: Option<usize>,
    found: Vec<(usize, f64)>,
}

impl Candidates for KBest {
    fn offer(&mut self, i: usize, d2: f64) {
        if Some(i) == self.skip {
            return;
        }
        let worse = |a: &(usize, f64)| a.1 > d2 || (a.1 == d2 && a.0 > i);
        if self.found.len() < self.k || self.found.last().is_some_and(worse) {
            let at = self
                .found
                .iter()
                .position(worse)
                .unwrap_or(self.found.len());
            self.found.insert(at, (i, d2));
            self.found.truncate(self.k);
        }
    }
    fn bound(&self) -> f64 {
        if self.found.len() < self.k {
            f64::INFINITY
        } else {
            self.found[self.k - 1].1
        }
    }
}

/// Sums over one block of probes: per generator, the count and the coordinate sums.
fn assign_block(
    tree: &KdTree,
    n: usize,
    d: usize,
    seed: u64,
    block: usize,
    len: usize,
) -> (Vec<u64>, Vec<f64>) {
    let mut count = vec![0u64; n];
    let mut sum = vec![0.0; n * d];
    let mut rng = SplitMix64::skipped(seed, (block * BLOCK * d) as u64);
    let mut q = vec![0.0; d];
    for _ in 0..len {
        for x in q.iter_mut() {
            *x = rng.uniform(0.0, 1.0);
        }
        if let Some((g, _)) = tree.nearest(&q, None) {
            count[g] += 1;
            for k in 0..d {
                sum[g * d + k] += q[k];
            }
        }
    }
    (count, sum)
}

/// Assigns `m` seeded probes of the unit cube to their nearest generators: per generator,
/// the count and the coordinate sums, combined in block order (deterministic).
fn assign(gen: &[f64], d: usize, m: usize, seed: u64) -> (Vec<u64>, Vec<f64>) {
    let n = gen.len() / d;
    let tree = KdTree::new(gen, d);
    let blocks = m.div_ceil(BLOCK);
    let parts: Vec<(Vec<u64>, Vec<f64>)> = (0..blocks)
        .into_par_iter()
        .map(|b| assign_block(&tree, n, d, seed, b, BLOCK.min(m - b * BLOCK)))
        .collect();
    let mut count = vec![0u64; n];
    let mut sum = vec![0.0; n * d];
    for (c, s) in parts {
        for (a, b) in count.iter_mut().zip(&c) {
            *a += b;
        }
        for (a, b) in sum.iter_mut().zip(&s) {
            *a += b;
        }
    }
    (count, sum)
}

/// A CVT of the box `lo..hi` (one range per dimension, each with `lo < hi`) with `n ≥ 1`
/// generators. The caller bounds `n`, the dimension count (≤ [`MAX_DIMENSIONS`]) and the
/// settings.
pub fn cvt(lo: &[f64], hi: &[f64], n: usize, seed: u64, cfg: &CvtConfig) -> Cvt {
    let d = lo.len();
    assert!((1..=MAX_DIMENSIONS).contains(&d) && hi.len() == d && n >= 1);
    let mut gen = halton(n, d, seed);
    let mut last_move = 0.0;
    for it in 0..cfg.iterations {
        let m = n * cfg.probes_per_sample.max(1);
        let (count, sum) = assign(&gen, d, m, seed.wrapping_add(0x5EED_0000 + it as u64));
        let mut moved = 0.0;
        for g in 0..n {
            if count[g] == 0 {
                continue; // no probe landed in the cell: the generator stays
            }
            let mut d2 = 0.0;
            for k in 0..d {
                let c = sum[g * d + k] / count[g] as f64;
                d2 += (c - gen[g * d + k]).powi(2);
                gen[g * d + k] = c;
            }
            moved += d2.sqrt();
        }
        last_move = moved / n as f64;
    }
    let m = n * cfg.volume_probes_per_sample.max(1);
    let (count, _) = assign(&gen, d, m, seed.wrapping_add(0x0C0F_FEE0));
    let volume: f64 = lo.iter().zip(hi).map(|(a, b)| b - a).product();
    let cell_volume = count
        .iter()
        .map(|&c| volume * c as f64 / m as f64)
        .collect();
    let points = gen
        .chunks(d)
        .flat_map(|p| {
            p.iter()
                .enumerate()
                .map(|(k, u)| lo[k] + u * (hi[k] - lo[k]))
        })
        .collect();
    Cvt {
        d,
        points,
        cell_volume,
        last_move,
    }
}

/// The volume of each point's Voronoi cell in the unit cube (fractions summing to 1),
/// estimated with `probes_per_sample` seeded probes a point.
pub fn cell_volumes(points: &[f64], d: usize, probes_per_sample: usize, seed: u64) -> Vec<f64> {
    let n = points.len() / d;
    let m = n * probes_per_sample.max(1);
    let (count, _) = assign(points, d, m, seed);
    count.iter().map(|&c| c as f64 / m as f64).collect()
}

/// One round of adaptive refinement ([`refine`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Refinement {
    /// The new points (unit cube, row-major).
    pub points: Vec<f64>,
    /// Per existing point, the neighbours whose class differs (empty: the cell is certain).
    pub disagreeing: Vec<Vec<usize>>,
}

impl Refinement {
    /// Points whose cell is uncertain (a neighbour of another class).
    #[cfg(test)]
    fn n_uncertain(&self) -> usize {
        self.disagreeing.iter().filter(|v| !v.is_empty()).count()
    }
}

/// Voronoi refinement toward a class boundary (the thesis's §5-3-3 idea, in any dimension):
/// each point's neighbours are its `4d` nearest points (an approximation of its Voronoi
/// neighbours that needs no Delaunay triangulation in `d` dimensions); a point with a
/// neighbour of another class has an uncertain cell. Each uncertain cell gets a new point at
/// the place of the cell farthest from its generator (found among `probes_per_sample`
/// seeded probes a point: an estimate of the cell's farthest Voronoi vertex), the largest
/// uncertain cells first (ties by index), up to `per_round`, skipping a place closer than
/// half its cell's radius to one already chosen this round. So the uncertain cells shrink
/// round by round, and with them the band where the tessellation can misclassify. No
/// uncertain cell: no new points. A pure function of its inputs (bit-identical on any
/// number of threads).
pub fn refine<C: PartialEq + Sync>(
    points: &[f64],
    d: usize,
    class: &[C],
    per_round: usize,
    probes_per_sample: usize,
    seed: u64,
) -> Refinement {
    assert_eq!(class.len(), points.len() / d);
    refine_by(
        points,
        d,
        &|i, j| class[i] != class[j],
        per_round,
        probes_per_sample,
        seed,
    )
}

/// [`refine`] with any test of whether two samples disagree (e.g. their margins differ by
/// more than a tolerance), called with the indices of two samples.
pub(crate) fn refine_by(
    points: &[f64],
    d: usize,
    disagree: &(dyn Fn(usize, usize) -> bool + Sync),
    per_round: usize,
    probes_per_sample: usize,
    seed: u64,
) -> Refinement {
    let n = points.len() / d;
    let tree = KdTree::new(points, d);
    let k = (4 * d).min(n.saturating_sub(1));
    let disagreeing: Vec<Vec<usize>> = (0..n)
        .into_par_iter()
        .map(|i| {
            tree.k_nearest(&points[i * d..(i + 1) * d], k, Some(i))
                .into_iter()
                .map(|(j, _)| j)
                .filter(|&j| disagree(i, j))
                .collect()
        })
        .collect();
    let uncertain: Vec<bool> = disagreeing.iter().map(|v| !v.is_empty()).collect();
    if per_round == 0 || !uncertain.iter().any(|&u| u) {
        return Refinement {
            points: Vec::new(),
            disagreeing,
        };
    }
    // The farthest probe of each uncertain cell, per block, merged in block order.
    let m = n * probes_per_sample.max(1);
    let blocks = m.div_ceil(BLOCK);
    let far = |b: usize| -> Vec<(f64, u64)> {
        let mut best = vec![(-1.0, 0u64); n];
        let mut rng = SplitMix64::skipped(seed, (b * BLOCK * d) as u64);
        let mut q = vec![0.0; d];
        for t in 0..BLOCK.min(m - b * BLOCK) {
            for x in q.iter_mut() {
                *x = rng.uniform(0.0, 1.0);
            }
            if let Some((g, d2)) = tree.nearest(&q, None) {
                if uncertain[g] && d2 > best[g].0 {
                    best[g] = (d2, (b * BLOCK + t) as u64);
                }
            }
        }
        best
    };
    let parts: Vec<Vec<(f64, u64)>> = (0..blocks).into_par_iter().map(far).collect();
    let mut best = vec![(-1.0, 0u64); n];
    for p in parts {
        for (a, b) in best.iter_mut().zip(p) {
            if b.0 > a.0 {
                *a = b;
            }
        }
    }
    let mut cells: Vec<(f64, usize)> = (0..n)
        .filter(|&g| best[g].0 > 0.0)
        .map(|g| (best[g].0, g))
        .collect();
    cells.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
    let probe = |t: u64| -> Vec<f64> {
        let mut rng = SplitMix64::skipped(seed, t * d as u64);
        (0..d).map(|_| rng.uniform(0.0, 1.0)).collect()
    };
    let mut out: Vec<f64> = Vec::new();
    for (r2, g) in cells {
        if out.len() / d >= per_round {
            break;
        }
        let p = probe(best[g].1);
        let crowded = out.chunks(d).any(|o| {
            o.iter()
                .zip(&p)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                < r2 / 4.0
        });
        if !crowded {
            out.extend(p);
        }
    }
    Refinement {
        points: out,
        disagreeing,
    }
}

/// How evenly a point set of the unit cube is spread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Smallest and largest distance from a point to its nearest neighbour.
    pub nn_min: f64,
    pub nn_max: f64,
    /// The dispersion: the largest distance from a probe of the cube to its nearest point
    /// (estimated with `probes` seeded uniform probes), the radius of the largest empty ball.
    pub dispersion: f64,
}

impl Spread {
    /// `nn_max / nn_min`: 1 for a perfect lattice, large for clumps.
    pub fn nn_ratio(&self) -> f64 {
        self.nn_max / self.nn_min
    }
}

/// Measures `points` (row-major, `d` dimensions, in the unit cube).
pub fn spread(points: &[f64], d: usize, probes: usize, seed: u64) -> Spread {
    let n = points.len() / d;
    let tree = KdTree::new(points, d);
    let (mut nn_min, mut nn_max) = (f64::INFINITY, 0.0f64);
    for i in 0..n {
        if let Some((_, d2)) = tree.nearest(&points[i * d..(i + 1) * d], Some(i)) {
            nn_min = nn_min.min(d2.sqrt());
            nn_max = nn_max.max(d2.sqrt());
        }
    }
    let mut rng = SplitMix64(seed);
    let mut q = vec![0.0; d];
    let mut dispersion = 0.0f64;
    for _ in 0..probes {
        for x in q.iter_mut() {
            *x = rng.uniform(0.0, 1.0);
        }
        if let Some((_, d2)) = tree.nearest(&q, None) {
            dispersion = dispersion.max(d2.sqrt());
        }
    }
    Spread {
        nn_min,
        nn_max,
        dispersion,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The brute-force `k` nearest points of `pts` to `q` (skipping `skip`), nearest
    /// first, ties to the lower index: the reference of the k-d tree's answers.
    fn brute(pts: &[f64], d: usize, q: &[f64], k: usize, skip: Option<usize>) -> Vec<(usize, f64)> {
        let mut all: Vec<(usize, f64)> = (0..pts.len() / d)
            .filter(|&j| Some(j) != skip)
            .map(|j| {
                let p = &pts[j * d..(j + 1) * d];
                (
                    j,
                    p.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum::<f64>(),
                )
            })
            .collect();
        all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        all.truncate(k);
        all
    }

    /// The k-d tree's nearest neighbour is the brute-force one (ties to the lower index),
    /// for uniform points, for lattices (many exact ties, points on the splitting planes)
    /// and for repeated points, from the empty set up to several levels of leaves.
    #[test]
    fn kd_tree_matches_brute_force() {
        let mut cases: Vec<(usize, Vec<f64>)> = Vec::new();
        for d in [1, 2, 3, 5, 8, 16] {
            for n in [0, 1, 2, LEAF, LEAF + 1, 300] {
                cases.push((d, uniform(n, d, 7 + d as u64)));
            }
        }
        // Lattices of 0.25 spacing, queried on the lattice and between its points.
        for (d, k) in [(2usize, 9usize), (3, 5), (4, 4)] {
            let mut g = Vec::new();
            for i in 0..k.pow(d as u32) {
                let mut r = i;
                for _ in 0..d {
                    g.push((r % k) as f64 * 0.25);
                    r /= k;
                }
            }
            cases.push((d, g));
        }
        // Every point five times over.
        let base = uniform(40, 3, 5);
        cases.push((3, (0..5).flat_map(|_| base.iter().copied()).collect()));
        for (d, pts) in &cases {
            let d = *d;
            let tree = KdTree::new(pts, d);
            let mut qs = uniform(100, d, 99);
            qs.extend(pts.iter().take(50 * d));
            // Queries on the lattice's half-steps: equidistant from 2^d points.
            qs.extend((0..20 * d).map(|i| (i % 5) as f64 * 0.125));
            for (t, q) in qs.chunks(d).enumerate() {
                let skip = (t % 3 == 0 && !pts.is_empty()).then(|| t % (pts.len() / d));
                let want = brute(pts, d, q, 1, skip);
                assert_eq!(
                    tree.nearest(q, skip),
                    want.first().copied(),
                    "d {d}, query {q:?}"
                );
                for k in [1, 2, 2 * d, 4 * d + 3] {
                    assert_eq!(tree.k_nearest(q, k, skip), brute(pts, d, q, k, skip));
                }
            }
        }
        // A tie: two points equally far; the lower index wins.
        let pts = [0.0, 1.0];
        assert_eq!(KdTree::new(&pts, 1).nearest(&[0.5], None).unwrap().0, 0);
    }

    /// The AVX2 leaf kernel gives the portable one's bits (where the CPU has AVX2), on
    /// every leaf of trees in 1 to 16 dimensions, padded leaves included.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn leaf_kernels_agree_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        for d in [1, 2, 3, 6, 16] {
            let pts = uniform(100, d, 3);
            let tree = KdTree::new(&pts, d);
            for q in uniform(20, d, 4).chunks(d) {
                for b in 0..tree.pts.len() / (LEAF * d) {
                    let block = &tree.pts[b * LEAF * d..(b + 1) * LEAF * d];
                    let (mut x, mut y) = ([0.0; LEAF], [0.0; LEAF]);
                    let mx = leaf_dist2_generic(block, q, &mut x);
                    // SAFETY: the CPU has AVX2 (checked above).
                    let my = unsafe { leaf_dist2_avx2(block, q, &mut y) };
                    assert_eq!(mx.to_bits(), my.to_bits());
                    assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
                }
            }
        }
    }

    /// In one dimension the CVT of a uniform density is the midpoint grid, `(i + ½)/n`, with
    /// every cell `1/n` long.
    #[test]
    fn one_dimensional_cvt_is_the_midpoint_grid() {
        let n = 10;
        let cfg = CvtConfig {
            iterations: 200,
            probes_per_sample: 2000,
            volume_probes_per_sample: 4000,
        };
        let c = cvt(&[0.0], &[1.0], n, 3, &cfg);
        let mut x: Vec<f64> = c.points.clone();
        x.sort_by(f64::total_cmp);
        for (i, xi) in x.iter().enumerate() {
            let want = (i as f64 + 0.5) / n as f64;
            assert!((xi - want).abs() < 0.01, "{i}: {xi} vs {want}");
        }
        for v in &c.cell_volume {
            assert!((v - 0.1).abs() < 0.01, "{v}");
        }
        let total: f64 = c.cell_volume.iter().sum();
        assert!((total - 1.0).abs() < 1e-12);
    }

    /// The worst and the mean distance (normalised units) from a generator to the centroid
    /// of its cell, the centroids from an independent, dense probe cloud.
    fn centroid_error(c: &Cvt, lo: &[f64], hi: &[f64]) -> (f64, f64) {
        let d = c.d;
        let unit: Vec<f64> = c
            .points
            .chunks(d)
            .flat_map(|p| (0..d).map(move |k| (p[k] - lo[k]) / (hi[k] - lo[k])))
            .collect();
        let n = c.n();
        let (count, sum) = assign(&unit, d, n * 20_000, 12345);
        let err: Vec<f64> = (0..n)
            .map(|g| {
                (0..d)
                    .map(|k| (sum[g * d + k] / count[g] as f64 - unit[g * d + k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect();
        let worst = err.iter().copied().fold(0.0, f64::max);
        (worst, err.iter().sum::<f64>() / n as f64)
    }

    /// In a box, the cell volumes sum to the box volume and the generators lie inside it.
    /// Each generator converges to the centroid of its cell (the defining property of a
    /// CVT), measured with an independent probe cloud: with many probes and iterations to
    /// well under the cells' size (~0.29 across for 40 cells of the unit cube), and with the
    /// default settings to within the Monte Carlo noise of their 40 probes a cell.
    #[test]
    fn generators_are_the_centroids_of_their_cells() {
        let (lo, hi) = ([-0.1, 0.5, -0.3], [0.1, 0.65, 0.3]);
        let c = cvt(&lo, &hi, 40, 11, &CvtConfig::default());
        let vol: f64 = (0..3).map(|k| hi[k] - lo[k]).product();
        let total: f64 = c.cell_volume.iter().sum();
        assert!((total - vol).abs() < 1e-12 * vol);
        for i in 0..c.n() {
            for k in 0..3 {
                assert!(lo[k] <= c.point(i)[k] && c.point(i)[k] <= hi[k]);
            }
        }
        let (worst, mean) = centroid_error(&c, &lo, &hi);
        assert!(worst < 0.05 && mean < 0.02, "default: {worst} {mean}");
        let fine = CvtConfig {
            iterations: 80,
            probes_per_sample: 1000,
            volume_probes_per_sample: 200,
        };
        let c = cvt(&lo, &hi, 40, 11, &fine);
        let (worst, mean) = centroid_error(&c, &lo, &hi);
        assert!(worst < 0.01 && mean < 0.005, "fine: {worst} {mean}");
    }

    /// Better spread than uniform sampling of the same count, in 2, 4 and 8 dimensions.
    #[test]
    fn cvt_spreads_better_than_uniform() {
        for d in [2, 4, 8] {
            let n = 128;
            let lo = vec![0.0; d];
            let hi = vec![1.0; d];
            let c = cvt(&lo, &hi, n, 5, &CvtConfig::default());
            let s_cvt = spread(&c.points, d, 20_000, 1);
            let s_uni = spread(&uniform(n, d, 5), d, 20_000, 1);
            assert!(
                s_cvt.nn_ratio() < s_uni.nn_ratio(),
                "{d}: {s_cvt:?} {s_uni:?}"
            );
            assert!(
                s_cvt.dispersion < s_uni.dispersion,
                "{d}: {s_cvt:?} {s_uni:?}"
            );
        }
    }

    /// Refinement toward a straight boundary in the unit square (class: x + y < 1): the
    /// disagreeing pairs straddle the line, every new point lies in an uncertain cell, the
    /// area the tessellation misclassifies (measured on a 600 × 600 lattice) shrinks round
    /// by round, and after eight rounds the cell-volume estimate of the class's area is
    /// within 1 % of ½.
    #[test]
    fn refinement_finds_a_straight_boundary() {
        let class_of = |p: &[f64]| p[0] + p[1] < 1.0;
        // The share of the square whose nearest point has the other class.
        let wrong = |pts: &[f64]| {
            let tree = KdTree::new(pts, 2);
            let g = 600;
            let mut bad = 0usize;
            for a in 0..g {
                for b in 0..g {
                    let q = [(a as f64 + 0.5) / g as f64, (b as f64 + 0.5) / g as f64];
                    let (i, _) = tree.nearest(&q, None).unwrap();
                    if class_of(&pts[i * 2..i * 2 + 2]) != class_of(&q) {
                        bad += 1;
                    }
                }
            }
            bad as f64 / (g * g) as f64
        };
        let mut pts = cvt(&[0.0; 2], &[1.0; 2], 64, 2, &CvtConfig::default()).points;
        let mut misclassified = vec![wrong(&pts)];
        for _ in 0..8 {
            let class: Vec<bool> = pts.chunks(2).map(class_of).collect();
            let r = refine(&pts, 2, &class, 32, 40, 100 + pts.len() as u64);
            for (i, js) in r.disagreeing.iter().enumerate() {
                for &j in js {
                    // A disagreeing pair straddles the line.
                    assert_ne!(
                        class_of(&pts[i * 2..i * 2 + 2]),
                        class_of(&pts[j * 2..j * 2 + 2])
                    );
                }
            }
            let tree = KdTree::new(&pts, 2);
            for p in r.points.chunks(2) {
                // New points lie in uncertain cells.
                let (g, _) = tree.nearest(p, None).unwrap();
                assert!(
                    !r.disagreeing[g].is_empty(),
                    "{p:?} in the certain cell of {g}"
                );
            }
            pts.extend(r.points);
            misclassified.push(wrong(&pts));
        }
        let class: Vec<bool> = pts.chunks(2).map(class_of).collect();
        let vol = cell_volumes(&pts, 2, 400, 9);
        let area: f64 = vol
            .iter()
            .zip(&class)
            .filter(|(_, &c)| c)
            .map(|(v, _)| v)
            .sum();
        assert!(
            (area - 0.5).abs() < 0.005,
            "area {area} from {} points",
            pts.len() / 2
        );
        assert!(
            misclassified.windows(2).filter(|w| w[1] < w[0]).count() >= 6
                && misclassified[8] < misclassified[0] / 3.0,
            "{misclassified:?}"
        );
        // No boundary: nothing to refine.
        let all = vec![true; 64];
        let pts = cvt(&[0.0; 2], &[1.0; 2], 64, 2, &CvtConfig::default()).points;
        let r = refine(&pts, 2, &all, 32, 40, 1);
        assert!(r.points.is_empty() && r.n_uncertain() == 0);
    }

    /// The same tessellation on 1 and 2 threads, bit for bit.
    #[test]
    fn deterministic_across_threads() {
        let run = |t: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| cvt(&[0.0; 4], &[1.0; 4], 200, 9, &CvtConfig::default()))
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.points, b.points);
        assert_eq!(a.cell_volume, b.cell_volume);
    }
}
