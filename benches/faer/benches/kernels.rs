//! Issue #18 item 5: faer against the hand-written dense kernels of legfeas, in one run.
//!
//! * `pivot/<rows>x<cols>`: one Tucker-tableau pivot (every row minus its multiple of the
//!   pivot row) — legfeas's `Simplex::pivot` loop on a row-major tableau against faer's
//!   rank-1 `matmul` update of a column-major one, at the sizes of the region programs (18×12:
//!   four-leg feasible in generator form; 30×12 and 46×8: the earlier forms) and a large one.
//! * `dls/<m>x<n>`: one damped-least-squares step `Jᵀ (J Jᵀ + λ² I)⁻¹ e` — nalgebra (the
//!   robot code's library) against faer — for a leg (3×3), a humanoid's two feet (12×29) and
//!   a whole-body task stack (36×29).
//!
//! `cargo bench --manifest-path benches/faer/Cargo.toml`; figures in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, Par, Side};
use std::hint::black_box;
use std::time::Duration;

/// Deterministic entries in (−1, 1).
fn entries(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// legfeas's pivot loop: row-major `rows × cols`, pivot at (p, k).
fn pivot_loop(tab: &mut [f64], cols: usize, p: usize, k: usize) {
    let inv = 1.0 / tab[p * cols + k];
    for v in &mut tab[p * cols..(p + 1) * cols] {
        *v *= inv;
    }
    tab[p * cols + k] = inv;
    let (before, rest) = tab.split_at_mut(p * cols);
    let (prow, after) = rest.split_at_mut(cols);
    let eliminate = |row: &mut [f64]| {
        let f = row[k];
        if f != 0.0 {
            for (v, pv) in row.iter_mut().zip(prow.iter()) {
                *v -= f * pv;
            }
            row[k] = -f * inv;
        }
    };
    before.chunks_exact_mut(cols).for_each(eliminate);
    after.chunks_exact_mut(cols).for_each(eliminate);
}

/// The same pivot with faer: scale the pivot row, then one rank-1 update of the whole
/// column-major tableau by the pivot column (its pivot entry zeroed) and the pivot row.
fn pivot_faer(tab: &mut Mat<f64>, col: &mut Mat<f64>, row: &mut Mat<f64>, p: usize, k: usize) {
    let inv = 1.0 / tab[(p, k)];
    let c = tab.ncols();
    for j in 0..c {
        row[(0, j)] = tab[(p, j)] * inv;
    }
    row[(0, k)] = inv;
    for i in 0..tab.nrows() {
        col[(i, 0)] = if i == p { 0.0 } else { tab[(i, k)] };
    }
    for j in 0..c {
        tab[(p, j)] = row[(0, j)];
    }
    matmul(tab.as_mut(), Accum::Add, col.as_ref(), row.as_ref(), -1.0, Par::Seq);
    for i in 0..tab.nrows() {
        if i != p {
            tab[(i, k)] = -col[(i, 0)] * inv;
        }
    }
}

fn pivots(c: &mut Criterion) {
    for (r, cols) in [(18, 12), (30, 12), (46, 8), (400, 60)] {
        let data = entries(r * cols, 7);
        // The two agree (an independent check of the faer path against the loop).
        let mut a = data.clone();
        pivot_loop(&mut a, cols, 3, 5);
        let mut m = Mat::from_fn(r, cols, |i, j| data[i * cols + j]);
        let (mut col, mut row) = (Mat::zeros(r, 1), Mat::zeros(1, cols));
        pivot_faer(&mut m, &mut col, &mut row, 3, 5);
        for i in 0..r {
            for j in 0..cols {
                assert!((a[i * cols + j] - m[(i, j)]).abs() < 1e-12);
            }
        }
        // Pivot back and forth on (3, 5) so the entries stay bounded.
        c.bench_function(&format!("pivot/{r}x{cols}/loop"), |b| {
            let mut t = data.clone();
            b.iter(|| pivot_loop(black_box(&mut t), cols, 3, 5))
        });
        c.bench_function(&format!("pivot/{r}x{cols}/faer"), |b| {
            let mut t = Mat::from_fn(r, cols, |i, j| data[i * cols + j]);
            b.iter(|| pivot_faer(black_box(&mut t), &mut col, &mut row, 3, 5))
        });
    }
}

fn dls(c: &mut Criterion) {
    let lambda2 = 1e-4;
    for (m, n) in [(3, 3), (12, 29), (36, 29)] {
        let j = entries(m * n, 11);
        let e = entries(m, 13);
        let jn = nalgebra::DMatrix::from_row_slice(m, n, &j);
        let en = nalgebra::DVector::from_column_slice(&e);
        let nal = |jn: &nalgebra::DMatrix<f64>, en: &nalgebra::DVector<f64>| {
            let mut a = jn * jn.transpose();
            for i in 0..m {
                a[(i, i)] += lambda2;
            }
            let y = a.cholesky().expect("SPD").solve(en);
            jn.transpose() * y
        };
        let jf = Mat::from_fn(m, n, |r, s| j[r * n + s]);
        let ef = Mat::from_fn(m, 1, |r, _| e[r]);
        let fa = |jf: &Mat<f64>, ef: &Mat<f64>| {
            let mut a = jf * jf.transpose();
            for i in 0..m {
                a[(i, i)] += lambda2;
            }
            let mut y = ef.clone();
            a.llt(Side::Lower).expect("SPD").solve_in_place(y.as_mut());
            jf.transpose() * y
        };
        let (xn, xf) = (nal(&jn, &en), fa(&jf, &ef));
        for i in 0..n {
            assert!((xn[i] - xf[(i, 0)]).abs() < 1e-8 * (1.0 + xn[i].abs()));
        }
        c.bench_function(&format!("dls/{m}x{n}/nalgebra"), |b| {
            b.iter(|| nal(black_box(&jn), black_box(&en)))
        });
        c.bench_function(&format!("dls/{m}x{n}/faer"), |b| {
            b.iter(|| fa(black_box(&jf), black_box(&ef)))
        });
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(40)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
}

criterion_group! { name = kernels; config = config(); targets = pivots, dls }
criterion_main!(kernels);
