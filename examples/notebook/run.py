#!/usr/bin/env python3
"""Executes examples/notebook/design_study.ipynb headless (nbclient) against the example
job's dataset, fails if a cell fails, and checks the notebook's answer against a direct
DuckDB query written independently here.

    python3 examples/notebook/run.py          # from the repository root, after the example jobs
                                              # (hyq_payload_knee, hyq_stance_space)
"""
import json
import os
import sys

import duckdb
import nbformat
from nbclient import NotebookClient

root = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
os.environ["LEGFEAS_ROOT"] = root
nb = nbformat.read(os.path.join(root, "examples", "notebook", "design_study.ipynb"), as_version=4)
NotebookClient(nb, timeout=120, kernel_name="python3",
               resources={"metadata": {"path": os.path.join(root, "examples", "notebook")}}).execute()
got = json.load(open(os.path.join(root, "out", "notebook", "answer.json")))

# The direct query: for each payload and knee scale, both stances' margins side by side.
data = os.path.join(root, "out", "hyq_payload_knee", "regions", "*.parquet")
rows = duckdb.sql(f"""
    select payload_kg, torque_scale_kfe,
           max(margin_m) filter (where stance_legs = 'lf,rf,lh,rh') as m4,
           max(margin_m) filter (where stance_legs = 'lf,rf,lh') as m3
    from '{data}' where analysis = 'feasible' and status = 'ok'
    group by all""").fetchall()
want = {}
for kg, scale, m4, m3 in rows:
    if m4 is not None and m3 is not None and m4 >= 0.10 and m3 >= 0.0:
        want[str(kg)] = min(want.get(str(kg), 9.9), scale)
if got != want:
    sys.exit(f"notebook answer {got} differs from the direct query {want}")
for png in ("margin_vs_knee.png", "region_30kg.png"):
    if not os.path.getsize(os.path.join(root, "out", "notebook", png)) > 10000:
        sys.exit(f"the chart {png} was not drawn")
print(f"notebook: ran, answer {got} matches the direct query")

# The stance-space notebook (after `legfeas run jobs/hyq_stance_space.toml`): its feasible
# fraction against pyarrow's own volume-weighted mean of the same files.
import pyarrow.dataset as pads
import pyarrow.parquet as pq
nb = nbformat.read(os.path.join(root, "examples", "notebook", "stance_space.ipynb"), as_version=4)
NotebookClient(nb, timeout=120, kernel_name="python3",
               resources={"metadata": {"path": os.path.join(root, "examples", "notebook")}}).execute()
got = json.load(open(os.path.join(root, "out", "notebook", "stance_space.json")))
out = os.path.join(root, "out", "hyq_stance_space")
vol = dict(zip(*pq.read_table(os.path.join(out, "samples.parquet"), columns=["sample_id", "cell_volume"]).to_pydict().values()))
rows = pads.dataset(os.path.join(out, "regions")).to_table(columns=["sample_id", "analysis", "status", "margin_m"]).to_pylist()
num = sum(vol[r["sample_id"]] for r in rows if r["analysis"] == "feasible" and r["status"] == "ok" and r["margin_m"] is not None and r["margin_m"] >= 0)
want = num / sum(vol.values())
if abs(got["feasible_fraction"] - want) > 1e-12:
    sys.exit(f"stance-space notebook: {got['feasible_fraction']} differs from pyarrow's {want}")
if not os.path.getsize(os.path.join(root, "out", "notebook", "stance_space.png")) > 10000:
    sys.exit("the chart stance_space.png was not drawn")
print(f"stance-space notebook: ran, feasible fraction {want:.4f} matches pyarrow")
