#!/usr/bin/env bash
# Sweep throughput on this machine: scenarios/s of `bumpsweep run` on the
# 10,000-scenario T-beam height benchmark (10 modes, t_end = 5 s, summary
# only, Parquet written), with and without the per-group reuse of the
# eigendecompositions, and with rk4 at dt = 1e-4 s on a 100-scenario subset;
# then the space model: sweeps/bench-deck-heights.toml (five girders, 8
# harmonics, the 3-D truck, two 1,000-height groups).
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${THREADS:-2}
cargo build --release -q
bin=target/release/bumpsweep
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "== exact, reuse across heights"
# The first line of each run's report is the throughput; read it from the
# whole output (`| head -1` under pipefail killed the run and the script).
first() { "$@" | sed -n 1p; }
first $bin run sweeps/bench-tbeam-heights.toml --out "$tmp/reuse" --threads "$threads" -q
echo "== exact, no reuse"
first $bin run sweeps/bench-tbeam-heights.toml --out "$tmp/noreuse" --threads "$threads" --no-reuse -q
echo "== rk4, dt = 1e-4 s (100 scenarios)"
sed -e 's/^count = 2000/count = 20/' -e 's/"bump.height" = { from = 0.0, to = 0.25, count = 2000 }/"bump.height" = { from = 0.0, to = 0.25, count = 20 }/' \
    -e 's/^method = "exact"/method = "rk4"\ndt = 1.0e-4/' sweeps/bench-tbeam-heights.toml > "$tmp/rk4.toml"
first $bin run "$tmp/rk4.toml" --out "$tmp/rk4" --threads "$threads" -q
echo "== space model, exact, reuse across heights (2,000 scenarios)"
first $bin run sweeps/bench-deck-heights.toml --out "$tmp/deck" --threads "$threads" -q
