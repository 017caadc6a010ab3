#!/usr/bin/env python3
"""Cost against area error of the three global-region methods (issue #4's table).

Runs `legfeas eval --repeat` on variants of a global-region problem (default: the HyQ
4-stance of jobs/hyq_global_sip.json, or a 3-stance with --legs 3) on ONE thread
(RAYON_NUM_THREADS=1) and compares each area with a fine grid (h = 2 mm, computed once,
on all threads). Prints a Markdown table for benches/README.md.

    python3 benches/global_accuracy.py target/release/legfeas [--legs 3]
"""
import json
import os
import subprocess
import sys
import tempfile

binary = sys.argv[1]
legs = 3 if "--legs" in sys.argv and sys.argv[sys.argv.index("--legs") + 1] == "3" else 4
base = json.load(open(os.path.join(os.path.dirname(__file__), "..", "jobs", "hyq_global_sip.json")))
for k in ("directions",):
    base.pop(k, None)
if legs == 3:
    base["contacts"] = base["contacts"][:3]
    base.pop("overrides", None)
    base.pop("payload", None)


def run(extra, repeat, threads):
    p = dict(base)
    p.update(extra)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(p, f)
    env = dict(os.environ)
    if threads:
        env["RAYON_NUM_THREADS"] = str(threads)
    out = subprocess.run([binary, "eval", "--repeat", str(repeat), f.name], env=env,
                         capture_output=True, text=True, check=True).stdout
    os.unlink(f.name)
    return json.loads(out)


ref = run({"method": "grid", "resolution": 0.002}, 1, None)["area"]
rows = []
for d in (16, 32, 64, 128, 256):
    r = run({"method": "sip", "directions": d}, 5, 1)
    rows.append((f"SIP, {d} directions", r))
for n in (100, 200, 300, 600):
    errs, times, last = [], [], None
    for seed in range(5):
        r = run({"method": "voronoi", "samples": n, "seed": seed}, 3, 1)
        errs.append(r["area"] / ref - 1)
        times.append(r["timing"]["median_us"])
        last = r
    last["area_errors"] = errs
    last["timing"]["median_us"] = sorted(times)[2]
    rows.append((f"Voronoi, {n} samples (5 seeds)", last))
for h in (0.04, 0.02, 0.01, 0.005):
    r = run({"method": "grid", "resolution": h}, 1, 1)
    rows.append((f"grid, h = {h * 100:g} cm", r))

print(f"HyQ {legs}-stance; reference: grid h = 2 mm, area {ref:.5f} m²\n")
print("| method | local configurations | LP solves | time (1 thread) | area error |")
print("|---|---|---|---|---|")
for name, r in rows:
    if "area_errors" in r:
        e = r["area_errors"]
        err = f"{100 * sum(e) / len(e):+.2f} % (from {100 * min(e):+.2f} to {100 * max(e):+.2f})"
    else:
        err = f"{100 * (r['area'] / ref - 1):+.2f} %"
    t = r["timing"]["median_us"] / 1000
    print(f"| {name} | {r['local_regions']} | {r['solves']} | {t:.1f} ms | {err} |")
