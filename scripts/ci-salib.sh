#!/usr/bin/env bash
# `bumpsweep sensitivity` against SALib on the same points (the bundled
# saltelli example): the indices to 1e-9, the intervals within a factor 2.
# Installs SALib and pyarrow from PyPI. Run by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --disable-pip-version-check 'SALib>=1.5' 'pyarrow>=20' 2>&1 | grep -v "WARNING: Running pip as the 'root' user" || true
cargo build --release -q --bin bumpsweep
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
target/release/bumpsweep run sweeps/tbeam-saltelli.toml --out "$tmp/out" --quiet >/dev/null
target/release/bumpsweep sensitivity "$tmp/out" >/dev/null
python3 scripts/check_salib.py "$tmp/out"
