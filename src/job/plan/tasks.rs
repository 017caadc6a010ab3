//! A task id decoded into its parameters ([`TaskParams`]) and its stance: the mixed-radix
//! arithmetic of the task grid.

use super::*;

impl Plan {
    /// Point, axis and innermost indices of task `t`, the innermost radix being `inner`.
    pub(super) fn decode(&self, t: u64, inner: u64) -> (usize, Vec<usize>, u64) {
        let mut idx = vec![0usize; self.axes.len()];
        let (p, i) = self.decode_into(t, inner, &mut idx);
        (p, idx, i)
    }

    /// [`Plan::decode`] with the axes' indices into `idx` (one per axis).
    pub(super) fn decode_into(&self, t: u64, inner: u64, idx: &mut [usize]) -> (usize, u64) {
        let mut rem = t;
        let i_idx = rem % inner;
        rem /= inner;
        for (k, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len() as u64;
            idx[k] = (rem % n) as usize;
            rem /= n;
        }
        (rem as usize, i_idx)
    }

    /// The inputs of task `t` of a limit-cycle job (stance times innermost).
    pub fn cycle_task(&self, t: u64) -> CycleTask {
        let Work::Cycles(c) = &self.work else {
            panic!("not a limit-cycle job")
        };
        let (p_idx, idx, st) = self.decode(t, c.stance_times.len() as u64);
        let mut params = c.params;
        let sets = self.points[p_idx].iter().cloned().chain(
            self.axes
                .iter()
                .zip(&idx)
                .map(|(a, &i)| (a.param.clone(), a.values[i].clone())),
        );
        for (p, v) in sets {
            if let (Param::Cycle(i), Value::Num(x)) = (p, v) {
                params.set(i, x);
            }
        }
        CycleTask {
            task_id: t,
            params,
            stance_time: c.stance_times[st as usize],
        }
    }

    /// The inputs of task `t` (for an id that holds no task, [`Plan::has_task`], those of
    /// its grid task without a sample).
    pub fn task(&self, t: u64) -> TaskParams {
        let mut tp = TaskParams::default();
        self.task_into(t, &mut tp);
        tp
    }

    /// [`Plan::task`] into `tp`, reusing its buffers (a thread decodes every task of its
    /// chunks into one).
    pub fn task_into(&self, t: u64, tp: &mut TaskParams) {
        let r = self.regions();
        // The axes' indices, on the stack for up to 16 axes.
        let (mut on_stack, mut on_heap) = ([0usize; 16], Vec::new());
        let idx: &mut [usize] = match self.axes.len() {
            n if n <= on_stack.len() => &mut on_stack[..n],
            n => {
                on_heap.resize(n, 0);
                &mut on_heap
            }
        };
        let (p_idx, s_idx) = match self.round_of(t) {
            // Adaptive: round-major, the grid innermost within a sample.
            Some((round, local)) => {
                let grid = self.grid_tasks();
                let (p, _) = self.decode_into(local % grid, 1, idx);
                let base = self.samples.as_ref().map_or(0, |s| s.round_base(round));
                (p, base as u64 + local / grid)
            }
            None => {
                let n_s = self.samples.as_ref().map_or(1, |s| s.n as u64);
                self.decode_into(t, n_s, idx)
            }
        };
        let idx = &*idx;
        let b = &r.base;
        tp.task_id = t;
        tp.trunk = b.trunk;
        tp.legs.clone_from(&b.legs);
        tp.mu = b.mu;
        tp.friction = b.friction;
        tp.payload_kg = b.payload_kg;
        tp.payload_position = b.payload_position;
        tp.terrain = b.terrain;
        tp.feet_offset.clear();
        tp.feet_offset.resize(r.base_model.limbs.len(), [0.0; 3]);
        // (Compared before cloned: most jobs have no override axis, and the maps hold
        // strings.)
        if tp.overrides != r.base_overrides {
            tp.overrides.clone_from(&r.base_overrides);
        }
        tp.sample_id = None;
        tp.sample_round = None;
        tp.refines = None;
        tp.cell_volume = None;
        let mut extra = std::mem::take(&mut tp.extra);
        extra.clear();
        extra.extend(
            self.extra_params
                .iter()
                .map(|p| match p {
                    Param::Override(k, n) => override_value(&r.base_overrides, *k, n),
                    _ => None,
                })
                .map(|v| v.unwrap_or(f64::NAN)),
        );
        let sets = self.points[p_idx].iter().map(|(p, v)| (p, v)).chain(
            self.axes
                .iter()
                .zip(idx)
                .map(|(a, &i)| (&a.param, &a.values[i])),
        );
        let mut feet_all = [0.0; 3];
        for (p, v) in sets {
            let x = if let Value::Num(x) = v { *x } else { f64::NAN };
            match (p, v) {
                (Param::PayloadKg, _) => tp.payload_kg = x,
                (Param::PayloadPosition(i), _) => tp.payload_position[*i] = x,
                (Param::Mu, _) => tp.mu = x,
                (Param::Trunk(i), _) => tp.trunk[*i] = x,
                (Param::Terrain(i), _) => tp.terrain[*i] = x,
                (Param::FeetOffset(i), _) => feet_all[*i] = x,
                (Param::FootOffset(l, i), _) => tp.feet_offset[*l][*i] += x,
                (Param::Override(k, n), _) => set_override(&mut tp.overrides, *k, n, x),
                (Param::Friction, Value::Friction(f)) => tp.friction = *f,
                (Param::Legs, Value::Legs(l)) => tp.legs.clone_from(l),
                _ => {}
            }
            if is_extra(p) {
                if let Some(k) = self.extra_params.iter().position(|e| e == p) {
                    extra[k] = x;
                }
            }
        }
        for off in &mut tp.feet_offset {
            for i in 0..3 {
                off[i] += feet_all[i];
            }
        }
        // An id that holds no task (adaptive padding, a round not planned yet) is the grid
        // task without a sample.
        if let Some(s) = self.samples.as_ref().filter(|_| self.has_task(t)) {
            let i = s_idx as usize;
            for (dim, x) in s.dims.iter().zip(s.get(i)) {
                match (&dim.param, dim.offset) {
                    (None, Some(k)) => tp.trunk[k] += x,
                    (Some(p), _) => {
                        match p {
                            Param::PayloadKg => tp.payload_kg = x,
                            Param::PayloadPosition(k) => tp.payload_position[*k] = x,
                            Param::Mu => tp.mu = x,
                            Param::Trunk(k) => tp.trunk[*k] = x,
                            Param::Terrain(k) => tp.terrain[*k] = x,
                            Param::FeetOffset(k) => {
                                for off in &mut tp.feet_offset {
                                    off[*k] += x;
                                }
                            }
                            Param::FootOffset(l, k) => tp.feet_offset[*l][*k] += x,
                            _ => {}
                        }
                        if let Some(k) = self.extra_params.iter().position(|e| e == p) {
                            extra[k] = x;
                        }
                    }
                    _ => {}
                }
            }
            tp.sample_id = Some(s_idx as u32);
            tp.sample_round = Some(s.round(i));
            tp.refines = s.refines(i);
            tp.cell_volume = s.cell_volume(i);
        }
        tp.extra = extra;
    }

    /// The model-based stance of a task (footholds offset, normals tilted by the terrain).
    pub fn stance_spec(&self, tp: &TaskParams) -> ModelStanceSpec {
        let mut spec = ModelStanceSpec::flat([0.0; 3], [], 0.0);
        self.stance_spec_into(tp, &mut spec);
        spec
    }

    /// [`Plan::stance_spec`] into `spec`, reusing its contact list.
    pub fn stance_spec_into(&self, tp: &TaskParams, spec: &mut ModelStanceSpec) {
        let r = self.regions();
        let tilt = Rotation3::from_euler_angles(tp.terrain[0], tp.terrain[1], 0.0);
        let n = tilt * nalgebra::Vector3::z();
        spec.trunk = TrunkPose {
            position: [tp.trunk[0], tp.trunk[1], tp.trunk[2]],
            rpy: [tp.trunk[3], tp.trunk[4], tp.trunk[5]],
        };
        spec.contacts.clear();
        spec.contacts.extend(tp.legs.iter().map(|&l| {
            let f = r.base.feet[l].expect("validated: stance legs have footholds");
            let o = tp.feet_offset[l];
            LimbContact {
                limb: l,
                position: [f[0] + o[0], f[1] + o[1], f[2] + o[2]],
                normal: [n.x, n.y, n.z],
                mu: tp.mu,
                kind: ContactKind::Unilateral,
                max_normal_force: None,
            }
        }));
        spec.payload = (tp.payload_kg > 0.0).then_some(Payload {
            mass: tp.payload_kg,
            position: tp.payload_position,
        });
        spec.gravity = [0.0, 0.0, -STANDARD_GRAVITY];
        spec.external_force = [0.0; 3];
        spec.external_torque = [0.0; 3];
        spec.friction = tp.friction;
    }

    /// Stance legs as text, e.g. `"lf,rf,lh"`.
    pub(crate) fn legs_text(&self, legs: &[usize]) -> String {
        legs.iter()
            .map(|&l| self.regions().base_model.limbs[l].name.as_str())
            .collect::<Vec<_>>()
            .join(",")
    }
}
