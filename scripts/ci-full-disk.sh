#!/usr/bin/env bash
# A full disk while writing parts: a 256 KiB tmpfs as the output directory.
# The run must fail with an error naming the path (exit 1), leave no torn or
# half-named file, and a --resume after the disk is enlarged must complete
# the sweep exactly as an undisturbed run. Needs root (mount). Run by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q --bin bumpsweep --example compare_runs
bin=target/release/bumpsweep
tmp=$(mktemp -d /tmp/bumpsweep-disk.XXXXXX)
cleanup() { umount "$tmp/disk" 2>/dev/null || true; rm -rf "$tmp"; }
trap cleanup EXIT
cp sweeps/tbeam-20m.toml "$tmp/s.toml"
cat >>"$tmp/s.toml" <<'TOML'

[sweep]
"bump.lateral" = { from = 1.1, to = 3.5, count = 10 }
"vehicle.body_mass" = [20000.0, 28000.0, 36000.0]
"bump.height" = { from = 0.0, to = 0.25, count = 100 }
TOML
"$bin" run "$tmp/s.toml" --out "$tmp/whole" --threads 2 --quiet >/dev/null
mkdir -p "$tmp/disk"
mount -t tmpfs -o size=256k tmpfs "$tmp/disk"
set +e
"$bin" run "$tmp/s.toml" --out "$tmp/disk/out" --threads 2 --part-rows 300 --quiet >"$tmp/run.out" 2>"$tmp/run.err"
rc=$?
set -e
cat "$tmp/run.err"
[ "$rc" -eq 1 ] || { echo "expected exit 1 on a full disk, got $rc" >&2; exit 1; }
grep -q "$tmp/disk/out" "$tmp/run.err" || { echo "the error does not name the path" >&2; exit 1; }
grep -qi "no space left" "$tmp/run.err" || { echo "the error does not say the disk is full" >&2; exit 1; }
if find "$tmp/disk/out" -name '*.tmp' | grep -q .; then echo "temporary files left behind" >&2; exit 1; fi
echo "== full disk: clean error, $(find "$tmp/disk/out/summary" -name 'part-*.parquet' | wc -l) complete part(s) kept"
mount -o remount,size=64m "$tmp/disk"
"$bin" run "$tmp/s.toml" --out "$tmp/disk/out" --threads 2 --part-rows 300 --quiet --resume >/dev/null
target/release/examples/compare_runs "$tmp/whole" "$tmp/disk/out"
echo "== full disk: resumed to the undisturbed result"
