"""The engine's overhead on a job (issue #18): what a `legfeas run` process costs beyond the
computation of its rows.

    cargo build --release
    python3 benches/overhead.py [--job benches/jobs/sweep_2000.toml] [--runs 10]
                                [--threads 1 2] [BINARY ...]

Runs the job `--runs` times per binary and thread count, interleaved (binary A, B, then B,
A, ...) so that a drift of the machine's speed falls on each alike; each run writes into a
fresh temporary output. Per run: the process's wall time, its CPU time (user + system), and
Σ `compute_time_us` of the rows written (read back with pyarrow): the time the rows' stance
builds and regions took. Reported per binary and thread count, as medians over the runs:

* regions/s: rows over wall time, start-up and Parquet included;
* overhead by wall: (wall × threads − Σ compute) / Σ compute — what the process spends on
  anything but its rows, counting an idle thread as spent;
* overhead by CPU: (CPU − Σ compute) / Σ compute;
* of which system: the kernel's CPU time (page faults, file system, fsyncs, thread and
  process start) over Σ compute;
* page faults: the process's minor faults, each a fresh page the kernel allocates and zeroes
  (~2.5 µs in this VM: benches/README, session 16);
* steal: the hypervisor's steal time during the run (Linux `/proc/stat`, all CPUs) over
  wall × threads. The rows' times are wall-clock and include it, the CPU time does not: a
  run with steal reads a lower overhead by CPU than it has (below zero when steal is large),
  so compare figures of runs with little of it. "by CPU, steal out" takes the steal that fell
  in the rows (its share of the run in the rows, Σ compute / (wall × threads)) out of
  Σ compute before the same ratio: an upper estimate, as it counts all of the machine's
  steal as the run's threads'. The overhead lies between the two.

With `--fixed-job` (e.g. benches/jobs/sweep_1.toml, one task of the sweep), that job runs
interleaved too, and a second table splits the overhead: the fixed cost of a process (the
small job's wall and CPU time) and the overhead beyond it, ((time − fixed time) − (Σ compute
− its Σ compute)) / (Σ compute − its Σ compute): what the engine adds per row and per chunk.

Several binaries (e.g. a build of an earlier commit) are compared in one run; by default
target/release/legfeas alone. Needs pyarrow (`pip install pyarrow`).
"""

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import tempfile
import time

import pyarrow.dataset as ds


def one_run(binary, job, threads, out):
    shutil.rmtree(out, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    steal0 = steal_seconds()
    t0 = time.perf_counter()
    subprocess.run(
        [binary, "run", job, "--threads", str(threads), "--output", out, "--quiet"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    steal = steal_seconds() - steal0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    system = after.ru_stime - before.ru_stime
    faults = after.ru_minflt - before.ru_minflt
    cpu = (after.ru_utime - before.ru_utime) + system
    table = None
    for name in ("regions", "limit_cycles"):
        if os.path.isdir(os.path.join(out, name)):
            table = ds.dataset(os.path.join(out, name), format="parquet").to_table(
                columns=["compute_time_us"]
            )
    if table is None or table.num_rows == 0:
        raise SystemExit(f"{job}: the run wrote no rows to measure")
    compute = sum(table.column(0).to_pylist()) * 1e-6
    return wall, cpu, compute, table.num_rows, system, faults, steal


def steal_seconds():
    """The machine's steal time so far (all CPUs), in seconds; 0 where unknown."""
    try:
        with open("/proc/stat") as f:
            ticks = int(f.readline().split()[8])
        return ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def without_steal(x, threads):
    """Σ compute with the steal that fell in the rows taken out (see the module doc)."""
    wall, compute, steal = x[0], x[2], x[6]
    return compute - steal * min(1.0, compute / (wall * threads))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--job", default="benches/jobs/sweep_2000.toml")
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--fixed-job", help="a one-task job whose cost is the process's fixed cost")
    p.add_argument("binaries", nargs="*", default=["target/release/legfeas"])
    a = p.parse_args()
    if a.runs < 1 or any(t < 1 for t in a.threads):
        p.error("--runs and --threads take positive counts")
    figures, fixed = {}, {}
    with tempfile.TemporaryDirectory(prefix="legfeas-overhead-") as tmp:
        out = os.path.join(tmp, "out")
        for r in range(a.runs):
            for t in a.threads:
                order = a.binaries if r % 2 == 0 else a.binaries[::-1]
                for b in order:
                    figures.setdefault((b, t), []).append(one_run(b, a.job, t, out))
                    if a.fixed_job:
                        fixed.setdefault((b, t), []).append(one_run(b, a.fixed_job, t, out))
    print(f"{a.job}, {a.runs} runs each (medians)")
    print(
        "| binary | threads | rows | wall | regions/s | Σ compute | overhead by wall | by CPU "
        "| of which system | page faults | steal | by CPU, steal out |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for b in a.binaries:
        for t in a.threads:
            v = figures[(b, t)]
            med = lambda f: statistics.median(f(x) for x in v)
            rows = v[0][3]
            print(
                f"| {b} | {t} | {rows} | {med(lambda x: x[0]) * 1e3:.1f} ms "
                f"| {med(lambda x: x[3] / x[0]):.0f} | {med(lambda x: x[2]) * 1e3:.1f} ms "
                f"| {med(lambda x: (x[0] * t - x[2]) / x[2]) * 100:.1f} % "
                f"| {med(lambda x: (x[1] - x[2]) / x[2]) * 100:.1f} % "
                f"| {med(lambda x: x[4] / x[2]) * 100:.1f} % | {med(lambda x: x[5]):.0f} "
                f"| {med(lambda x: x[6] / (x[0] * t)) * 100:.1f} % "
                f"| {med(lambda x: (x[1] - without_steal(x, t)) / without_steal(x, t)) * 100:.1f} % |"
            )
    if not a.fixed_job:
        return
    print(f"\nthe fixed cost ({a.fixed_job}) and the overhead beyond it (medians over run pairs)")
    print(
        "| binary | threads | fixed wall | fixed CPU | fixed page faults | beyond it: by wall "
        "| by CPU | of which system | page faults | steal | by CPU, steal out |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for b in a.binaries:
        for t in a.threads:
            pairs = list(zip(figures[(b, t)], fixed[(b, t)]))
            med = lambda f: statistics.median(f(x, y) for x, y in pairs)
            net = lambda x, y: x[2] - y[2]
            net_out = lambda x, y: without_steal(x, t) - without_steal(y, t)
            print(
                f"| {b} | {t} | {med(lambda x, y: y[0]) * 1e3:.1f} ms "
                f"| {med(lambda x, y: y[1]) * 1e3:.1f} ms | {med(lambda x, y: y[5]):.0f} "
                f"| {med(lambda x, y: ((x[0] - y[0]) * t - net(x, y)) / net(x, y)) * 100:.1f} % "
                f"| {med(lambda x, y: ((x[1] - y[1]) - net(x, y)) / net(x, y)) * 100:.1f} % "
                f"| {med(lambda x, y: (x[4] - y[4]) / net(x, y)) * 100:.1f} % "
                f"| {med(lambda x, y: x[5] - y[5]):.0f} "
                f"| {med(lambda x, y: x[6] / (x[0] * t)) * 100:.1f} % "
                f"| {med(lambda x, y: ((x[1] - y[1]) - net_out(x, y)) / net_out(x, y)) * 100:.1f} % |"
            )


if __name__ == "__main__":
    main()
