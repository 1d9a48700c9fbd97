#!/usr/bin/env bash
# The query recipes of scripts/recipes/ (DuckDB SQL and Polars) against runs
# that vary different axes, with pinned duckdb, polars (and pyarrow, which
# duckdb hands results to polars through) in a virtual environment, and the
# expected row counts (configurations, heights, lateral positions) and swept
# parameters asserted:
#   limit-study           lateral × body mass × span (zipped): 48, 16, 4; "vehicle" basis
#   slab13m-3axle-damped  lateral alone: 5, 31, 5; "total" basis
#   tbeam-height          the height alone: 1, 26, 1
#   slab16m-hinge-deck    lateral × bump.sides (a text axis), the space model: 6, 16, 3
# and a run without its `limit` (only the DAF recipe applies). Run by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${RECIPES_VENV:-/tmp/bumpsweep-recipes-venv}
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check duckdb==2.0.1 polars==2.2.0 pyarrow==26.0.1
cargo build --release -q --bin bumpsweep
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
check() {
    local sweep=$1
    shift
    target/release/bumpsweep run "sweeps/$sweep.toml" --out "$out/$sweep" --quiet >/dev/null
    target/release/bumpsweep limit "sweeps/$sweep.toml" --out "$out/$sweep" >/dev/null
    echo "== recipes on sweeps/$sweep.toml"
    "$venv/bin/python" scripts/recipes/recipes.py "$out/$sweep" "$@"
}
check limit-study 48 16 4 "bump.lateral,vehicle.body_mass,bridge.span,bridge.EI,bridge.mass_per_length,bridge.design_moment"
check slab13m-3axle-damped 5 31 5 "bump.lateral"
check tbeam-height 1 26 1 ""
check slab16m-hinge-deck 6 16 3 "bump.lateral,bump.sides"
# A run without `limit`: the DAF recipe alone, and it says why.
target/release/bumpsweep run sweeps/tbeam-height.toml --out "$out/run-only" --quiet >/dev/null
"$venv/bin/python" scripts/recipes/recipes.py "$out/run-only" | tee "$out/run-only.log"
grep -q "has no limits.parquet" "$out/run-only.log"
