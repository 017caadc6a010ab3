#!/usr/bin/env bash
# Engine benchmark: throughput on 1 and 2 threads, and the engine's overhead (planning,
# Parquet writing, manifest) as wall time beyond the summed per-row compute time.
#   bash benches/engine/run.sh        (needs python3 with duckdb)
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
exe=target/release/legfeas
job=benches/engine/hyq_feasible_4k.toml
for t in 1 2; do
  out=$(mktemp -d)
  start=$(date +%s.%N)
  $exe run "$job" --threads $t --quiet --output "$out/ds"
  end=$(date +%s.%N)
  python3 - "$out/ds" "$start" "$end" "$t" <<'PY'
import sys, duckdb
ds, start, end, t = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
n, comp = duckdb.sql(f"select count(*), sum(compute_time_us) from read_parquet('{ds}/regions/*.parquet')").fetchall()[0]
wall = end - start
print(f"threads {t}: {n} regions in {wall:.3f} s = {n / wall:.0f} regions/s; "
      f"compute {comp / 1e6:.3f} s of thread time; overhead {(wall * t - comp / 1e6) / (comp / 1e6) * 100:.1f} % of compute")
PY
  rm -rf "$out"
done
