"""Opens an example job's dataset with pyarrow, DuckDB and polars, unchanged, and checks row
counts and values against `legfeas eval` on the same stance. Run by .ci/run:

    pip install pyarrow duckdb polars
    python3 tests/readers.py target/release/legfeas
"""
import json, os, subprocess, sys, tempfile

exe = sys.argv[1] if len(sys.argv) > 1 else 'target/release/legfeas'
out = tempfile.mkdtemp(prefix='legfeas-readers-')
subprocess.run([exe, 'run', 'jobs/hyq_payload_knee.toml', '--quiet', '--output', out], check=True)
parts = os.path.join(out, 'regions')

import pyarrow.dataset as ds
import pyarrow.parquet as pq
t = ds.dataset(parts, format='parquet').to_table()
assert t.num_rows == 120, t.num_rows
meta = pq.read_metadata(os.path.join(parts, sorted(os.listdir(parts))[0])).metadata
assert b'legfeas.job' in meta and b'legfeas.schema_version' in meta, meta.keys()
assert meta[b'legfeas.job'].decode().startswith('# HyQ design study')

import duckdb
n, ok = duckdb.sql(f"select count(*), count(*) filter (where status = 'ok') from read_parquet('{parts}/*.parquet')").fetchall()[0]
assert n == 120 and ok >= 100, (n, ok)
area_duck = duckdb.sql(f"""select area_m2 from read_parquet('{parts}/*.parquet')
    where analysis = 'feasible' and stance_legs = 'lf,rf,lh,rh' and payload_kg = 30 and torque_scale_kfe = 0.6""").fetchall()[0][0]

import polars as pl
df = pl.read_parquet(f'{parts}/*.parquet')
assert df.height == 120
assert df.schema['vertices'] == pl.List(pl.Struct({'x_m': pl.Float64, 'y_m': pl.Float64}))
row = df.filter((pl.col('analysis') == 'feasible') & (pl.col('stance_legs') == 'lf,rf,lh,rh')
                & (pl.col('payload_kg') == 30) & (pl.col('torque_scale_kfe') == 0.6))
assert row.height == 1
import pyarrow.compute as pc
mask = pc.and_(pc.and_(pc.equal(t['analysis'], 'feasible'), pc.equal(t['payload_kg'], 30.0)),
               pc.and_(pc.equal(t['torque_scale_kfe'], 0.6), pc.equal(t['stance_legs'], 'lf,rf,lh,rh')))
area_arrow = t.filter(mask)['area_m2'][0].as_py()
assert row['area_m2'][0] == area_duck == area_arrow, (row['area_m2'][0], area_duck, area_arrow)
assert row['n_vertices'][0] == len(row['vertices'][0])

# The same stance through `legfeas eval`.
problem = {
    'kind': 'feasible', 'model': 'hyq', 'overrides': {'torque_scale': {'hfe': 0.6, 'kfe': 0.6}},
    'trunk': {'position': [0.0, 0.0, 0.58]}, 'payload': {'mass': 30.0, 'position': [0.1, 0.0, 0.1]},
    'contacts': [{'limb': l, 'position': p, 'mu': 0.7} for l, p in
                 [('lf', [0.37, 0.33, 0.0]), ('rf', [0.37, -0.33, 0.0]), ('lh', [-0.37, 0.33, 0.0]), ('rh', [-0.37, -0.33, 0.0])]],
}
pf = os.path.join(out, 'p.json')
json.dump(problem, open(pf, 'w'))
ev = json.loads(subprocess.run([exe, 'eval', pf], check=True, capture_output=True).stdout)
assert ev['area'] == area_duck, (ev['area'], area_duck)
print('readers: 3 passed, 0 failed')
