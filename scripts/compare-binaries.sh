#!/usr/bin/env bash
# Runs every bundled sweep (`run`, and `limit` where the file has a [limit]
# table) and every bundled file through `simulate --json` and `simulate
# --history`, with two bumpsweep binaries, and requires every result to be
# the same bit for bit: every column of summary/, girders/ and
# limits.parquet (scripts/compare_runs.py --tol 0, with no column listed as
# differing), the JSON text and the history files. How a change that must
# not move results (a refactor, a new crate) is checked against the binary
# before it.
#
#     scripts/compare-binaries.sh OLD_BINARY NEW_BINARY [WORK_DIR]
#
# sweeps/overnight-1m.toml is left out (a million scenarios: 45 s per
# binary); set WITH_1M=1 to include it. Needs pyarrow. Exit status 1 when
# anything differs.
set -uo pipefail
cd "$(dirname "$0")/.."
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
mkdir -p "$work"
status=0
fail() { echo "DIFFERS: $*"; status=1; }
for f in sweeps/*.toml; do
    name=$(basename "$f" .toml)
    [[ $name == overnight-1m && -z ${WITH_1M:-} ]] && continue
    for side in old new; do
        bin=${!side}
        "$bin" simulate "$f" --json >"$work/$name.$side.json" 2>"$work/$name.$side.err"
        echo $? >>"$work/$name.$side.json"
        "$bin" simulate "$f" --history "$work/$name.$side.history.parquet" >/dev/null 2>&1
        if grep -q '^\[sweep\]' "$f"; then
            rm -rf "$work/$name.$side"
            "$bin" run "$f" --out "$work/$name.$side" -q >/dev/null 2>"$work/$name.$side.run.err" || echo "run failed: $f ($side)"
            if grep -q '^\[limit\]' "$f"; then
                "$bin" limit "$f" --out "$work/$name.$side" >"$work/$name.$side.limit.txt" 2>&1 || echo "limit failed: $f ($side)"
            fi
        fi
    done
    cmp -s "$work/$name.old.json" "$work/$name.new.json" || fail "simulate --json $f"
    if [[ -e $work/$name.old.history.parquet || -e $work/$name.new.history.parquet ]]; then
        python3 - "$work/$name.old.history.parquet" "$work/$name.new.history.parquet" <<'EOF' || fail "simulate --history $f"
import sys, pyarrow.parquet as pq
a, b = (pq.read_table(p) for p in sys.argv[1:3])
sys.exit(0 if a.equals(b) else 1)
EOF
    fi
    if [[ -d $work/$name.old ]]; then
        out=$(python3 scripts/compare_runs.py "$work/$name.old" "$work/$name.new" --tol 0)
        rc=$?
        echo "$name: ${out//$'\n'/ | }"
        if [[ $rc != 0 || $out == *differing* || $out == *differ* ]]; then fail "run/limit $f"; fi
        if [[ -e $work/$name.old.limit.txt ]]; then
            # The printed table, without the wall-clock line.
            diff <(grep -v -i ' s\b.*solves\|elapsed\|scenarios/s' "$work/$name.old.limit.txt") \
                <(grep -v -i ' s\b.*solves\|elapsed\|scenarios/s' "$work/$name.new.limit.txt") >/dev/null ||
                fail "limit table $f (see $work/$name.{old,new}.limit.txt)"
        fi
    fi
done
[[ $status == 0 ]] && echo "all bit for bit ($work)"
exit $status
