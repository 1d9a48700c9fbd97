#!/usr/bin/env bash
# Runs every bundled sweep (`run`, and `limit` where the file has a [limit]
# table) and every bundled file through `simulate --json` and `simulate
# --history`, with two bumpsweep binaries, and requires every result to be
# the same bit for bit: every column of summary/, girders/ and
# limits.parquet (scripts/compare_runs.py --tol 0, with no column listed as
# differing), every key of the old binary's JSON (the new one may add
# keys: new columns) and the history files. How a change that must not move
# results (a refactor, a new crate) is checked against the binary before it.
# A file the old binary refuses and the new one runs (a new input key) is
# skipped, and said so.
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
    if [[ $(tail -1 "$work/$name.old.json") != 0 && $(tail -1 "$work/$name.new.json") == 0 ]]; then
        echo "$name: new input the old binary refuses: skipped"
        continue
    fi
    # The new binary may add keys (new columns); every key of the old must be equal.
    python3 - "$work/$name.old.json" "$work/$name.new.json" <<'EOF' || fail "simulate --json $f"
import json, sys
def rows(path):
    text, dec, i, out = open(path).read(), json.JSONDecoder(), 0, []
    while True:
        while i < len(text) and text[i].isspace():
            i += 1
        if i == len(text):
            return out
        o, i = dec.raw_decode(text, i)
        out.append(o)
def same(a, b):
    if isinstance(a, dict):
        return isinstance(b, dict) and all(k in b and same(v, b[k]) for k, v in a.items())
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b
sys.exit(0 if same(rows(sys.argv[1]), rows(sys.argv[2])) else 1)
EOF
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
