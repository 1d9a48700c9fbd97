#!/usr/bin/env bash
# The query recipes of scripts/recipes/ (DuckDB SQL and Polars) against the
# bundled limit study, with pinned duckdb, polars (and pyarrow, which duckdb
# hands results to polars through) in a virtual environment
# and the expected row counts asserted (48 configurations, 16 heights, 4
# lateral positions). Run by .ci/run.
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
target/release/bumpsweep run sweeps/limit-study.toml --out "$out" --quiet >/dev/null
target/release/bumpsweep limit sweeps/limit-study.toml --out "$out" >/dev/null
"$venv/bin/python" scripts/recipes/recipes.py "$out" 48 16 4
