#!/usr/bin/env bash
# The results read well by the dashboards' libraries: pyarrow sees min/max on
# every float column and skips row groups on a filter. Installs pyarrow from
# PyPI. Run by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --disable-pip-version-check 'pyarrow>=20' 2>&1 | grep -v "WARNING: Running pip as the 'root' user" || true
cargo build --release -q --bin bumpsweep
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp sweeps/tbeam-20m.toml "$tmp/s.toml"
cat >>"$tmp/s.toml" <<'TOML'

[sweep]
"bump.lateral" = [1.1, 1.9, 2.7, 3.5]
"bump.height" = { from = 0.0, to = 0.25, count = 26 }
TOML
target/release/bumpsweep run "$tmp/s.toml" --out "$tmp/out" --part-rows 26 --quiet >/dev/null
python3 -c 'import pyarrow; print("pyarrow", pyarrow.__version__)'
python3 scripts/check_parquet_stats.py "$tmp/out"
# The space model: the summary and the per-girder dataset.
cp sweeps/tbeam-deck-20m.toml "$tmp/d.toml"
cat >>"$tmp/d.toml" <<'TOML'

[sweep]
"bump.lateral" = [1.1, 2.7]
"bump.height" = { from = 0.0, to = 0.25, count = 26 }
TOML
sed -i 's/^t_end = 5.0/t_end = 1.0/' "$tmp/d.toml"
target/release/bumpsweep run "$tmp/d.toml" --out "$tmp/deck" --part-rows 26 --quiet >/dev/null
python3 scripts/check_parquet_stats.py "$tmp/deck"
