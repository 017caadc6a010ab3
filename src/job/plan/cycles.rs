//! The resolution of a limit-cycle job (`[cycle]` instead of `[model]` and `[stance]`): its
//! parameter axes and stance times.

use super::*;

/// A limit-cycle job: `[cycle]` (stance times, parameters), axes and points over the scalar
/// bounding parameters (`cycle.<name>`), `[[analysis]] kind = "limit_cycle"`.
pub(super) fn resolve_cycles(
    text: &str,
    file: &str,
    name: String,
    raw: toml::Table,
    spec: JobSpec,
) -> Result<Plan, JobError> {
    if spec.model.is_some() || spec.stance.is_some() || spec.samples.is_some() {
        return Err(err(file, "cycle", "a limit-cycle job has no [model], [stance] or [samples]: the bounding model is planar; remove them or split the job"));
    }
    if spec
        .analyses
        .iter()
        .any(|a| kind_of(a) != Some("limit_cycle"))
        || spec.analyses.is_empty()
    {
        return Err(err(file, "analysis", "a limit-cycle job has exactly the analysis kind = \"limit_cycle\"; put region analyses in another job"));
    }
    let settings = spec.analyses[0]
        .as_table()
        .map_or(0, |t| t.len().saturating_sub(1));
    if spec.analyses.len() > 1 || settings > 0 {
        return Err(err(
            file,
            "analysis[0]",
            "give one [[analysis]] kind = \"limit_cycle\" without settings (tolerance, solver, method, …)",
        ));
    }
    let Some(c) = &spec.cycle else {
        return Err(err(
            file,
            "cycle",
            "missing: give [cycle] stance_times = [0.05, 0.1, …] (s)",
        ));
    };
    let params = c
        .parameters
        .clone()
        .unwrap_or_default()
        .resolve()
        .map_err(|e| {
            let e = e.under("cycle.parameters");
            err(file, &e.path, e.message)
        })?;
    let cycle_param = |at: &str, key: &str| -> Result<Param, JobError> {
        key.strip_prefix("cycle.")
            .and_then(|n| SCALAR_PARAMETERS.iter().position(|p| *p == n))
            .map(Param::Cycle)
            .ok_or_else(|| {
                err(
                    file,
                    at,
                    format!(
                        "unknown parameter \"{}\" for a limit-cycle job; use cycle.<{}>",
                        echo(key),
                        SCALAR_PARAMETERS.join("|")
                    ),
                )
            })
    };
    let (axes, points) = parse_grid(file, &spec, &cycle_param, &|at, _, v| {
        num(file, at, v).map(Value::Num)
    })?;
    // Every value must give valid parameters, and the slowest combination of them (the
    // most steps per cycle: the highest apex, the lowest gravity, the smallest dt, the
    // longest stance) a bounded cycle.
    let values =
        axes.iter()
            .flat_map(|a| {
                a.values
                    .iter()
                    .map(move |v| (format!("axes.\"{}\"", a.key), &a.param, v))
            })
            .chain(
                points.iter().enumerate().flat_map(|(i, pt)| {
                    pt.iter().map(move |(p, v)| (format!("points[{i}]"), p, v))
                }),
            );
    let mut worst = params;
    for (key, p, v) in values {
        if let (Param::Cycle(i), Value::Num(x)) = (p, v) {
            let mut q = params;
            q.set(*i, *x);
            q.validate().map_err(|(_, m)| err(file, &key, m))?;
            match SCALAR_PARAMETERS[*i] {
                "gravity" => worst.gravity = worst.gravity.min(*x),
                "apex_height" => worst.apex_height = worst.apex_height.max(*x),
                "dt" => worst.dt = worst.dt.min(*x),
                _ => {}
            }
        }
    }
    let key = |k: String| format!("cycle.{k}");
    cycle::check_stance_times(&params, &c.stance_times, f64::INFINITY)
        .map_err(|(k, m)| err(file, &key(k), m))?;
    let longest = c.stance_times.iter().fold(0.0, |a: f64, t| a.max(*t));
    cycle::check_stance_times(&worst, &[longest], f64::INFINITY).map_err(|(k, m)| {
        err(
            file,
            &key(k),
            format!("{m} (with the axes' and points' most demanding values)"),
        )
    })?;
    let seed = spec.seed.unwrap_or(0);
    let work = Work::Cycles(CycleWork {
        params,
        stance_times: c.stance_times.clone(),
    });
    finish(
        text,
        file,
        name,
        raw,
        &spec,
        seed,
        points,
        axes,
        None,
        work,
        Vec::new(),
        Vec::new(),
    )
}
