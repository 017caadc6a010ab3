//! `legfeas plan`: the plan in words.

use super::*;

impl Plan {
    /// The human-readable plan (`legfeas plan`).
    pub fn describe(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!("job        {}\n", self.name));
        match &self.work {
            Work::Regions(r) => {
                s.push_str(&format!(
                    "model      {} ({}, sha256 {})\n",
                    self.model_name,
                    r.model.file,
                    &self.model_hash[..16]
                ));
                let t = r.base.trunk;
                s.push_str(&format!(
                    "stance     legs {}, μ {}, friction {}, trunk at ({}, {}, {}) m, roll/pitch/yaw ({}, {}, {}) rad\n",
                    self.legs_text(&r.base.legs),
                    r.base.mu,
                    r.base.friction.name(),
                    t[0], t[1], t[2], t[3], t[4], t[5]
                ));
            }
            Work::Cycles(c) => {
                let p = &c.params;
                let units = PARAMETER_UNITS;
                let scalars: Vec<String> = (0..SCALAR_PARAMETERS.len())
                    .map(|i| format!("{} {}{}", SCALAR_PARAMETERS[i], p.get(i), units[i]))
                    .collect();
                s.push_str(&format!(
                    "model      bounding: {}, bezier {:?}\n",
                    scalars.join(", "),
                    p.bezier
                ));
                let times: Vec<String> = c.stance_times.iter().map(|t| t.to_string()).collect();
                s.push_str(&format!("stance     times {} s\n", times.join(", ")));
            }
        }
        s.push_str(&format!("points     {}\n", self.points.len()));
        for a in &self.axes {
            let col = match &self.work {
                Work::Regions(r) => column_of(&a.param, &r.base_model),
                Work::Cycles(_) => column_of_cycle(&a.param),
            };
            s.push_str(&format!(
                "axis       {} × {}  (column {col})\n",
                a.key,
                a.values.len()
            ));
        }
        if let Some(smp) = &self.samples {
            let dims: Vec<String> = smp
                .dims
                .iter()
                .map(|d| format!("{} [{}, {}]", d.key, d.range[0], d.range[1]))
                .collect();
            s.push_str(&format!(
                "samples    {} by {} (seed {}) over {}\n",
                smp.n,
                smp.method.name(),
                smp.seed,
                dims.join(", ")
            ));
            if let Some(c) = &smp.cvt {
                s.push_str(&format!(
                    "           CVT: last Lloyd step moved the samples {:.2e} of the box on average\n",
                    c.last_move
                ));
            }
        }
        let rows = match &self.work {
            Work::Regions(r) => {
                for a in &r.analyses {
                    s.push_str(&format!("analysis   {} ({})\n", a.name(), a.describe()));
                }
                r.analyses.iter().map(|a| a.rows()).sum()
            }
            Work::Cycles(_) => {
                s.push_str(
                    "analysis   limit_cycle (periodic orbit, exact Poincaré Jacobian, spectrum)\n",
                );
                1
            }
        };
        match self.samples.as_ref().and_then(|x| x.adaptive.as_ref().map(|a| (x.n, a))) {
            Some((n, a)) => s.push_str(&format!(
                "tasks      up to {} ({rows} row{} per task): {} grid task(s) × (a CVT of {n}, then {} round(s) of up to {} samples in the cells where the answer ({} of the {} rows) changes); task ids {} with padding, each round from a chunk boundary\n",
                self.grid_tasks() * (n + a.rounds * a.per_round) as u64,
                if rows == 1 { "" } else { "s" },
                self.grid_tasks(),
                a.rounds,
                a.per_round,
                a.criterion.name(),
                a.analysis,
                self.n_tasks,
            )),
            None => s.push_str(&format!(
                "tasks      {} ({rows} row{} per task)\n",
                self.n_tasks,
                if rows == 1 { "" } else { "s" }
            )),
        }
        s.push_str(&format!(
            "chunks     {} (up to {} tasks each; the unit of resume; each thread writes one Parquet part, synced and with one manifest line, per 0.5 s of measured work and one at the end)\n",
            self.n_chunks(),
            self.chunk_size
        ));
        s.push_str(&format!("output     {}/{}/\n", self.output, self.table()));
        s.push_str(&format!(
            "job id     {} (fingerprint)\n",
            &self.fingerprint[..16]
        ));
        s
    }
}
