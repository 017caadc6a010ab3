"""The Python package's speed against the engine's own (issue #15's floors).

    pip install ./python && cargo build --release
    python3 benches/python.py [--legfeas target/release/legfeas] [--n 4000]

1. One HyQ 4-stance feasible region from Python (`legfeas.region`) against the same region
   computed in Rust in the same process (`_time_region`: the engine's loop, no Python):
   medians of single calls; floor: at most 5 µs more.
2. The batch form (`Robot.stances` + `regions`, 2 threads) against `legfeas run` on the same
   work (benches/jobs/sweep_2000.toml with its trunk over N positions and one payload), regions per second, whole wall
   time of each (the run's planning, IK and Parquet writing included); floor: ≥ 90 %. The
   areas are checked against the dataset's, bit for bit.
3. jet-leg's own Python call on the same stance, when jet-leg and its dependencies import
   (`pip install jet_leg numpy scipy cvxopt pycddlib`); otherwise the reason is printed.
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import legfeas
from legfeas import _legfeas

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FEET = {"lf": [0.37, 0.33, 0.0], "rf": [0.37, -0.33, 0.0],
        "lh": [-0.37, 0.33, 0.0], "rh": [-0.37, -0.33, 0.0]}

# The sweep of benches/jobs/sweep_2000.toml (hfe at 60 %, 20 kg at the trunk's (0.1, 0, 0.1)),
# its trunk.x axis over N positions and one payload.
SWEEP = os.path.join(ROOT, "benches", "jobs", "sweep_2000.toml")
PAYLOAD = {"mass": 20.0, "position": [0.1, 0.0, 0.1]}
OVERRIDES = {"torque_scale": {"hfe": 0.6}}


def sweep_job(xs):
    lines = []
    for line in open(SWEEP).read().splitlines():
        if line.startswith('"trunk.x"'):
            line = '"trunk.x" = [' + ", ".join(repr(float(x)) for x in xs) + "]"
        elif line.startswith("payload_kg"):
            line = f"payload_kg = [{PAYLOAD['mass']}]"
        elif line.startswith("output ="):
            continue
        lines.append(line)
    return "\n".join(lines) + "\n"


def single(repeats):
    hyq = legfeas.Robot.load("hyq")
    st = hyq.stance([0.0, 0.0, 0.58], FEET, 0.7)
    for _ in range(200):  # warm up both paths
        legfeas.region(st)
    # Interleaved rounds (the VM's speed drifts): each round times both paths, and the
    # overhead is the median of the rounds' differences of medians (paired).
    rust, py, diffs = [], [], []
    rounds = 20
    for _ in range(rounds):
        r = _legfeas._time_region(st, "feasible", max(1, repeats // rounds))
        p = []
        for _ in range(max(1, repeats // rounds)):
            t = time.perf_counter_ns()
            legfeas.region(st)
            p.append((time.perf_counter_ns() - t) / 1e3)
        rust += r
        py += p
        diffs.append(statistics.median(p) - statistics.median(r))
    rust, py = statistics.median(rust), statistics.median(py)
    over = statistics.median(diffs)
    print(f"1. one HyQ 4-stance feasible region: Rust {rust:.2f} µs, Python {py:.2f} µs, "
          f"overhead {over:+.2f} µs (median of {rounds} paired rounds; floor ≤ 5 µs: "
          f"{'PASS' if over <= 5 else 'FAIL'})")
    return st


def batch(exe, n, threads):
    xs = np.linspace(-0.15, 0.15, n)
    tmp = tempfile.mkdtemp(prefix="legfeas-pybench-")
    try:
        job = os.path.join(tmp, "job.toml")
        with open(job, "w") as f:
            f.write(sweep_job(xs))
        out = os.path.join(tmp, "out")
        t = time.perf_counter()
        subprocess.run([exe, "run", job, "--output", out, "--threads", str(threads), "--quiet"],
                       check=True)
        t_run = time.perf_counter() - t
        hyq = legfeas.Robot.load("hyq").with_overrides(OVERRIDES)
        pos = np.c_[xs, np.zeros(n), np.full(n, 0.58)]
        t = time.perf_counter()
        sts = hyq.stances([0.0, 0.0, 0.58], FEET, 0.7, trunk_positions=pos, payload=PAYLOAD)
        regs = legfeas.regions(sts, "feasible", threads=threads)
        t_py = time.perf_counter() - t
        try:
            table = legfeas.open_dataset(out).sort_by("task_id")
            same = table["area_m2"].to_pylist() == [r.area for r in regs]
        except legfeas.Error as e:  # pyarrow missing
            same = f"not checked ({e})"
        ratio = (n / t_py) / (n / t_run)
        print(f"2. {n} regions, {threads} threads: legfeas run {n / t_run:.0f} regions/s "
              f"({t_run:.3f} s), Python batch {n / t_py:.0f} regions/s ({t_py:.3f} s): "
              f"{100 * ratio:.0f} % (floor ≥ 90 %: {'PASS' if ratio >= 0.9 else 'FAIL'}); "
              f"areas identical to the dataset's: {same}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def jet_leg(st, repeats):
    """jet-leg's iterative projection (pypoman's Bretl) on HyQ with the same footholds, CoM,
    mass, friction and the same torque limits; jet-leg uses its own HyQ kinematics, so the
    polygons agree only roughly (both areas are printed)."""
    try:
        from jet_leg.dynamics.computational_dynamics import ComputationalDynamics
        from jet_leg.maths.iterative_projection_parameters import IterativeProjectionParameters
    except Exception as e:  # noqa: BLE001 - any import failure is the answer here
        print(f"3. jet-leg: not run: {type(e).__name__}: {e}")
        return
    hyq = legfeas.Robot.load("hyq")
    lim = hyq.limits
    tau = np.array([[lim[j]["torque_max"] for j in hyq.limb_info[l]["joints"]] for l in hyq.limbs])
    dyn = ComputationalDynamics("hyq")
    p = IterativeProjectionParameters()
    p.setContactsPosWF(np.array([FEET[l] for l in hyq.limbs]))
    p.setCoMPosWF(np.array(st.com))
    p.setTorqueLims(tau)
    p.setActiveContacts([1, 1, 1, 1])
    p.setContactNormals(np.tile([0.0, 0.0, 1.0], (4, 1)))
    p.setConstraintModes(["FRICTION_AND_ACTUATION"] * 4)
    p.setFrictionCoefficient(0.7)
    p.setNumberOfFrictionConesEdges(4)
    p.setTotalMass(hyq.mass)
    times, hull = [], None
    for _ in range(max(5, repeats // 100)):
        t = time.perf_counter()
        hull, _, _ = dyn.iterative_projection_bretl(p)
        times.append((time.perf_counter() - t) * 1e6)
    ours = []
    for _ in range(max(5, repeats // 100)):
        t = time.perf_counter()
        r = legfeas.region(st)
        ours.append((time.perf_counter() - t) * 1e6)
    jl, lf = statistics.median(times), statistics.median(ours)
    area = 0.0
    if hull is not False and hull is not None:
        x, y = np.asarray(hull)[:, 0], np.asarray(hull)[:, 1]
        area = 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))
    print(f"3. jet-leg iterative_projection_bretl {jl:.0f} µs, legfeas.region {lf:.1f} µs: "
          f"{jl / lf:.0f}× faster (areas: jet-leg {area:.4f} m², legfeas {r.area:.4f} m²)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--legfeas", default=os.path.join(ROOT, "target", "release", "legfeas"))
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3000)
    a = ap.parse_args()
    st = single(a.repeats)
    batch(a.legfeas, a.n, a.threads)
    jet_leg(st, a.repeats)


if __name__ == "__main__":
    sys.exit(main())
