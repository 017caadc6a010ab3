//! Layer 4 (wrench) — may use: math, lp, feasibility.
//!
//! The double-description method (Motzkin et al.; Fukuda & Prodon's variant): the extreme
//! rays of a polyhedral cone `{y ∈ R^d | a_i · y ≤ 0}`. Constraints are added one at a time;
//! the lineality space (initially all of `R^d`) is cut first, then the rays are split by the
//! sign of `a · r` and every adjacent pair across the hyperplane (combinatorial test: no third
//! ray is tight on all the constraints the pair shares) gives a new ray. Rays are kept unit
//! length; a value within `tol` of zero counts as tight.
//!
//! Used for the face forms: the facets of `cone(G)` are the extreme rays of its polar
//! `{u | u · g ≤ 0 ∀ g ∈ G}`, and the facets of a polytope `conv(V)` around an interior point
//! are the vertices of its polar, the extreme rays of a homogenised cone.

/// The result: extreme rays and a basis of the lineality space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rays {
    pub rays: Vec<Vec<f64>>,
    pub lineality: Vec<Vec<f64>>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn normalize(v: &mut [f64]) {
    let n = dot(v, v).sqrt();
    if n > 0.0 {
        v.iter_mut().for_each(|x| *x /= n);
    }
}

/// Extreme rays of `{y | a · y ≤ 0 for every a in constraints}` in `R^d`; `None` when more
/// than `max_rays` rays appear on the way.
pub(crate) fn extreme_rays(
    d: usize,
    constraints: &[Vec<f64>],
    tol: f64,
    max_rays: usize,
) -> Option<Rays> {
    let mut lin: Vec<Vec<f64>> = (0..d)
        .map(|i| {
            let mut e = vec![0.0; d];
            e[i] = 1.0;
            e
        })
        .collect();
    let mut rays: Vec<Vec<f64>> = Vec::new();
    // Tight sets: for each ray, the processed constraint indices it is tight on.
    let mut tight: Vec<Vec<usize>> = Vec::new();
    let mut done: Vec<usize> = Vec::new();
    for (ci, a0) in constraints.iter().enumerate() {
        let mut a = a0.clone();
        normalize(&mut a);
        // Cut the lineality space first.
        if let Some(k) = (0..lin.len())
            .max_by(|&i, &j| dot(&a, &lin[i]).abs().total_cmp(&dot(&a, &lin[j]).abs()))
        {
            let ak = dot(&a, &lin[k]);
            if ak.abs() > tol {
                let lk = lin.remove(k);
                for l in &mut lin {
                    let f = dot(&a, l) / ak;
                    for (x, y) in l.iter_mut().zip(&lk) {
                        *x -= f * y;
                    }
                    normalize(l);
                }
                for r in &mut rays {
                    let f = dot(&a, r) / ak;
                    for (x, y) in r.iter_mut().zip(&lk) {
                        *x -= f * y;
                    }
                    normalize(r);
                }
                // Every old ray is now tight on the new constraint.
                for t in &mut tight {
                    t.push(ci);
                }
                let mut nr: Vec<f64> = lk.iter().map(|x| -x * ak.signum()).collect();
                normalize(&mut nr);
                // The new ray is tight on every processed constraint (they vanish on lk).
                let mut t = done.clone();
                t.sort_unstable();
                rays.push(nr);
                tight.push(t);
                done.push(ci);
                continue;
            }
        }
        let vals: Vec<f64> = rays.iter().map(|r| dot(&a, r)).collect();
        let pos: Vec<usize> = (0..rays.len()).filter(|&i| vals[i] > tol).collect();
        let neg: Vec<usize> = (0..rays.len()).filter(|&i| vals[i] < -tol).collect();
        if pos.is_empty() {
            for (i, t) in tight.iter_mut().enumerate() {
                if vals[i].abs() <= tol {
                    t.push(ci);
                }
            }
            done.push(ci);
            continue;
        }
        let mut new_rays = Vec::new();
        let mut new_tight = Vec::new();
        let need = d.saturating_sub(lin.len() + 2);
        for &p in &pos {
            for &n in &neg {
                let common: Vec<usize> = tight[p]
                    .iter()
                    .filter(|x| tight[n].binary_search(x).is_ok())
                    .copied()
                    .collect();
                if common.len() < need {
                    continue;
                }
                let adjacent = !(0..rays.len()).any(|q| {
                    q != p && q != n && common.iter().all(|c| tight[q].binary_search(c).is_ok())
                });
                if !adjacent {
                    continue;
                }
                let mut r: Vec<f64> = rays[n]
                    .iter()
                    .zip(&rays[p])
                    .map(|(x, y)| vals[p] * x - vals[n] * y)
                    .collect();
                normalize(&mut r);
                let mut t = common;
                t.push(ci);
                new_rays.push(r);
                new_tight.push(t);
            }
        }
        let mut keep_r = Vec::with_capacity(rays.len() - pos.len() + new_rays.len());
        let mut keep_t = Vec::with_capacity(keep_r.capacity());
        for i in 0..rays.len() {
            if vals[i] <= tol {
                let mut t = std::mem::take(&mut tight[i]);
                if vals[i].abs() <= tol {
                    t.push(ci);
                }
                keep_r.push(std::mem::take(&mut rays[i]));
                keep_t.push(t);
            }
        }
        keep_r.extend(new_rays);
        keep_t.extend(new_tight);
        rays = keep_r;
        tight = keep_t;
        for t in &mut tight {
            t.sort_unstable();
            t.dedup();
        }
        done.push(ci);
        if rays.len() > max_rays {
            return None;
        }
    }
    Some(Rays {
        rays,
        lineality: lin,
    })
}
