#!/usr/bin/env python3
"""Executes examples/notebook/design_study.ipynb headless (nbclient) against the example
job's dataset, fails if a cell fails, and checks the notebook's answer against a direct
DuckDB query written independently here.

    python3 examples/notebook/run.py          # from the repository root, after the example job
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
