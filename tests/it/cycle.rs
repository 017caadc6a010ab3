//! Limit cycles of the bounding model: checks from the model's own structure and from the
//! numbers the specification states (`shared/specs/limit-cycle.md` §3, §5–§8).

use legfeas::cycle::*;

fn stance_times() -> Vec<f64> {
    (0..11).map(|k| 0.05 + 0.025 * k as f64).collect()
}

#[test]
fn schedule_and_impulse_follow_the_spec() {
    let p = BoundingParams::default();
    assert!((p.swing_time() - 0.238923853022931).abs() < 1e-12);
    assert_eq!(Schedule::new(&p, 0.05).steps, 289);
    assert_eq!(Schedule::new(&p, 0.1).steps, 339);
    let s = Schedule::new(&p, 0.1);
    for (x, want) in [
        (0.1, 5.4762),
        (0.25, 11.2680),
        (0.5, 14.9038),
        (0.0, 0.0),
        (1.0, 0.0),
    ] {
        assert!(
            (s.impulse(x * 0.1) - want).abs() < 5e-5,
            "i({x}) = {}",
            s.impulse(x * 0.1)
        );
    }
    // Unit integral (Simpson on a fine grid).
    let n = 10_000;
    let h = 0.1 / n as f64;
    let integral: f64 = (0..n)
        .map(|k| {
            (s.impulse(k as f64 * h)
                + 4.0 * s.impulse((k as f64 + 0.5) * h)
                + s.impulse((k + 1) as f64 * h))
                * h
                / 6.0
        })
        .sum();
    assert!((integral - 1.0).abs() < 1e-12);
    // Overlapping stances: both legs on the ground around the section.
    let s = Schedule::new(&p, 0.3);
    assert!(s.flight < 0.0);
    let both = s.profiles(0.0);
    assert!(both[0] > 0.0 && both[1] > 0.0);
}

/// The structure of the solution (§6, §7, §8) at every stance time of the sweep.
#[test]
fn solutions_have_the_model_structure() {
    let p = BoundingParams::default();
    for t in stance_times() {
        let s = solve(&p, t);
        assert_eq!(s.status, CycleStatus::Converged, "{t}");
        assert!(s.residual < 1e-12, "{t}: residual {}", s.residual);
        let a = s.amplitudes;
        let half = p.mass * p.gravity * Schedule::new(&p, t).period / 2.0;
        assert!(
            (a.fz - a.hz).abs() / a.fz < 1e-4,
            "{t}: a_fz {} a_hz {}",
            a.fz,
            a.hz
        );
        assert!(
            (a.fz - half).abs() / half < 1e-4,
            "{t}: a_fz {} vs m g T / 2 {half}",
            a.fz
        );
        assert!((a.hx + a.fx).abs() < 1e-12, "{t}");
        // a_fx small and negative (the cost's u'u term dominates).
        assert!(a.fx < 0.0 && a.fx > -0.05, "{t}: a_fx {}", a.fx);
        // Spectrum {λ, 1/λ, 1, 1}, λ > 1: a saddle; det Φ_θ = 1.
        let ev = &s.eigenvalues;
        assert_eq!(ev.len(), 4);
        let ones = ev
            .iter()
            .filter(|e| (e.re - 1.0).abs() < 1e-9 && e.im.abs() < 1e-9)
            .count();
        assert_eq!(ones, 2, "{t}: {ev:?}");
        assert!(ev[0].im.abs() < 1e-12 && ev[0].re > 1.0);
        assert!((ev[0].re * ev[3].re - 1.0).abs() < 1e-9, "{t}: {ev:?}");
        assert!(
            (s.pitch_determinant - 1.0).abs() < 1e-9,
            "{t}: det {}",
            s.pitch_determinant
        );
        assert_eq!(s.max_abs_eigenvalue, ev[0].norm());
        assert!(!s.stable, "{t}: open-loop unstable");
        // Conservation (Eq. 3-8, 3-9): with the impulses the integrator applies the residual
        // is round-off; with J = a it is the quadrature error (~1e-5 relative).
        assert!(s.conservation_vertical_applied.abs() < 1e-9 * 2.0 * half);
        assert!(s.conservation_vertical_relative.abs() < 1e-4);
        assert!(s.conservation_horizontal.abs() < 1e-12);
    }
}

/// The exact Jacobian of the RK4 map agrees with central finite differences.
#[test]
fn exact_and_finite_difference_jacobians_agree() {
    let p = BoundingParams::default();
    for t in [0.05, 0.15, 0.3] {
        let s = solve(&p, t);
        let fd = section_jacobian_fd(&p, &s, 1e-6);
        let scale = s.dp4.amax();
        let diff = (s.dp4 - fd).amax();
        assert!(diff < 1e-6 * scale, "{t}: {diff} of {scale}");
        let (ev_fd, max_fd) = spectrum(&fd);
        assert!((max_fd - s.max_abs_eigenvalue).abs() < 1e-6 * max_fd);
        assert_eq!(ev_fd.len(), 4);
    }
}

/// Halving the step changes max |λ| by less than 1e-4 relative.
#[test]
fn converged_in_the_step() {
    let p = BoundingParams::default();
    let fine = BoundingParams {
        dt: p.dt / 2.0,
        ..p
    };
    for t in [0.05, 0.175, 0.3] {
        let (a, b) = (
            solve(&p, t).max_abs_eigenvalue,
            solve(&fine, t).max_abs_eigenvalue,
        );
        assert!((a - b).abs() / a < 1e-4, "{t}: {a} vs {b}");
    }
}

/// The sweep over stance times in parallel: every stance time unstable, and the same bits
/// as one by one.
#[test]
fn parallel_sweep_is_deterministic_and_unstable() {
    let p = BoundingParams::default();
    let ts = stance_times();
    let par = sweep(&p, &ts);
    for (t, s) in ts.iter().zip(&par) {
        assert!(s.max_abs_eigenvalue > 1.0);
        assert_eq!(*s, solve(&p, *t));
    }
    // max |λ| grows with the stance time (longer stances, more time to diverge).
    assert!(par
        .windows(2)
        .all(|w| w[1].max_abs_eigenvalue > w[0].max_abs_eigenvalue));
}

/// A design question: a larger radius of gyration (more pitch inertia) slows the divergence.
#[test]
fn inertia_slows_the_pitch_divergence() {
    let p = BoundingParams::default();
    let heavy = BoundingParams {
        radius_of_gyration: 0.5,
        ..p
    };
    let (a, b) = (
        solve(&p, 0.1).max_abs_eigenvalue,
        solve(&heavy, 0.1).max_abs_eigenvalue,
    );
    assert!(b < a, "{a} {b}");
}
