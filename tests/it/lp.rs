//! The simplex against Clarabel, the independent reference, on random programs.

use legfeas::lp::{conic::Conic, simplex::Simplex, LpSolver, LpStatus, Program};
use proptest::prelude::*;

/// A random program: `m` random rows around a known interior point `x0` (so it is feasible
/// when `feasible`), some equalities through `x0`, a box on part of the variables.
fn program(n: usize, m: usize, ne: usize, seed: &[f64], feasible: bool) -> Program {
    let mut it = seed.iter().cycle().copied();
    let mut next = move || it.next().unwrap();
    let mut p = Program::new(n);
    let x0: Vec<f64> = (0..n).map(|_| next()).collect();
    for _ in 0..ne {
        let r: Vec<f64> = (0..n).map(|_| next()).collect();
        let rhs = r.iter().zip(&x0).map(|(a, b)| a * b).sum();
        p.push_eq(&r, rhs);
    }
    for _ in 0..m {
        let r: Vec<f64> = (0..n).map(|_| next()).collect();
        let at: f64 = r.iter().zip(&x0).map(|(a, b)| a * b).sum();
        p.push_le(&r, at + 0.1 + next().abs());
    }
    for j in 0..n.min(3) {
        p.lower[j] = x0[j] - 1.0 - next().abs();
        p.upper[j] = x0[j] + 1.0 + next().abs();
    }
    if !feasible {
        // x_0 ≥ upper + 1: contradicts the box.
        let mut r = vec![0.0; n];
        r[0] = -1.0;
        p.push_le(&r, -(p.upper[0] + 1.0));
    }
    p
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(120))]

    /// Same optimal value (to 1e-6) and status for the warm-started simplex, a fresh simplex
    /// and Clarabel, over a sequence of objectives on one program.
    #[test]
    fn simplex_matches_clarabel(
        n in 2usize..10, extra in 0usize..30, ne in 0usize..3,
        seed in prop::collection::vec(-1.0..1.0f64, 64), feasible in prop::bool::weighted(0.85),
        objectives in prop::collection::vec(prop::collection::vec(-1.0..1.0f64, 10), 1..6),
    ) {
        let m = n + 2 + extra;
        let p = program(n, m, ne.min(n - 1), &seed, feasible);
        let mut warm = Simplex::new();
        warm.load(&p);
        let mut ip = Conic::new();
        ip.load(&p);
        for c in &objectives {
            let obj: Vec<(usize, f64)> = (0..n).map(|j| (j, c[j])).collect();
            let sw = warm.maximize(&obj);
            let mut fresh = Simplex::new();
            fresh.load(&p);
            let sf = fresh.maximize(&obj);
            let sc = ip.maximize(&obj);
            prop_assert_eq!(sw, sf);
            if sc == LpStatus::Optimal || sc == LpStatus::Infeasible {
                prop_assert_eq!(sw, sc);
            }
            if sw == LpStatus::Optimal {
                let val = |x: &[f64]| obj.iter().map(|&(j, cj)| cj * x[j]).sum::<f64>();
                prop_assert!(p.max_violation(warm.solution()) <= 1e-7);
                // Relative: an objective of 5724 differed by 1.2e-9 (2e-13 of it) after the
                // warm start's pivots (tests/proptest-regressions/lp.txt).
                let (w, f) = (val(warm.solution()), val(fresh.solution()));
                prop_assert!((w - f).abs() <= 1e-9 * (1.0 + f.abs()), "warm {w} fresh {f}");
                if sc == LpStatus::Optimal {
                    let (a, b) = (val(warm.solution()), val(ip.solution()));
                    prop_assert!((a - b).abs() <= 1e-6 * (1.0 + a.abs()), "simplex {a} clarabel {b}");
                }
            }
        }
    }
}

#[test]
fn degenerate_program_does_not_cycle() {
    // Many constraints through one vertex (the origin) — the classic cycling setup.
    let mut p = Program::new(4);
    p.lower = vec![0.0; 4];
    for k in 0..12 {
        let t = k as f64 * 0.5;
        p.push_le(&[t.cos(), t.sin(), (2.0 * t).cos(), -1.0], 0.0);
    }
    p.push_le(&[1.0, 1.0, 1.0, 1.0], 1.0);
    let mut s = Simplex::new();
    s.load(&p);
    let mut ip = Conic::new();
    ip.load(&p);
    for c in [
        [1.0, 0.0, 0.0, 0.0],
        [0.3, 0.2, 0.1, -0.5],
        [-1.0, 2.0, 0.5, 0.0],
    ] {
        let obj: Vec<(usize, f64)> = c.iter().copied().enumerate().collect();
        assert_eq!(s.maximize(&obj), LpStatus::Optimal);
        assert_eq!(ip.maximize(&obj), LpStatus::Optimal);
        let v = |x: &[f64]| c.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
        assert!((v(s.solution()) - v(ip.solution())).abs() < 1e-6);
    }
}
