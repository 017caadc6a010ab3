#!/usr/bin/env bash
# Instructions per region (callgrind) for each case of the region bench's stance set
# (`hyq_set/<kind>/<stance>`): the inclusive cost of `compute_region` called from criterion's
# timing loop, divided by its calls — deterministic, unlike wall time on a shared VM.
# Usage: bash benches/region/instructions.sh [filter]   (needs valgrind)
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo bench --bench region --no-run 2>/dev/null
bin=$(ls -t target/release/deps/region-* | grep -v '\.d$' | head -1)
cg=$(mktemp)
printf '| case | instructions / region |\n|---|---|\n'
for c in $("$bin" --bench --list 2>/dev/null | sed -n 's/^\(hyq_set\/.*\): benchmark$/\1/p' | grep -- "${1:-}"); do
  valgrind --tool=callgrind --callgrind-out-file="$cg" "$bin" --bench "^$c\$" --profile-time 1 >/dev/null 2>&1
  callgrind_annotate --tree=caller "$cg" 2>/dev/null | grep -B4 '\* .*feasibility::region::compute_region \[' |
    sed -n 's/^ *\([0-9,]*\) .*< .*Bencher.*iter (\([0-9,]*\)x).*/\1 \2/p' | tr -d , |
    awk -v c="$c" '{ printf "| %s | %.0f k |\n", c, $1 / $2 / 1000 }'
done
rm -f "$cg"
