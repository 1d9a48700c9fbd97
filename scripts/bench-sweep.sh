#!/usr/bin/env bash
# Sweep throughput on this machine, scenarios/s of `bumpsweep run` (summary
# only, Parquet written), each benchmark run ROUNDS times (default 3), the
# median and the best printed:
#   tbeam    sweeps/bench-tbeam-heights.toml: 5 laterals x 2,000 heights, 10 modes, t_end 5 s
#   mixed    sweeps/bench-mixed.toml: lateral x body mass x span x contact law x 400 heights
#   fresh    the tbeam benchmark cut to 200 heights (1,000 scenarios) with --no-reuse:
#            every scenario diagonalises its contact configurations afresh, but the
#            model itself is still assembled once per work unit of up to 256 heights
#            (here once per lateral): the cost of fresh diagonalisations, not of assembly
#   rk4      100 scenarios with rk4 at dt = 1e-4 s
#   deck     sweeps/bench-deck-heights.toml: the space model, 2 x 1,000 heights
#   rolloff  the tbeam benchmark with bump.release = "roll-off" at 1 m/s (compare with tbeam)
#   deckroll the deck benchmark with bump.release = "roll-off" at 1 m/s (compare with deck)
#   fresh-sample  sweeps/bench-fresh-sample.toml: the sampled T-beam, 5,000 samples x 1
#            height: every scenario a new model (a new truck), so each assembles its
#            model and diagonalises its contact configurations, nothing shared
#            (issue 24's "one fresh single-girder scenario"; 1 / (scenarios/s) x THREADS
#            is the time per scenario-core)
#   robust   `bumpsweep limit sweeps/tbeam-robust.toml`: a robust-height study of the
#            20 m T-beam, 512 sampled trucks x 2 laterals = 1,024 limit searches, each
#            on a fresh model; prints seconds (the issue's target: <= 12 s on 2 threads)
#   deckfresh sweeps/bench-deck-fresh.toml: the deck under 16 sampled trucks, one height
#            each: every scenario a new model (its assembly and every diagonalisation)
#
#   scripts/bench-sweep.sh                      this checkout, 2 threads
#   BASE=/path/to/old/bumpsweep scripts/bench-sweep.sh
#                                               before/after in one run: the two
#                                               binaries alternate, round by round
#   THREADS=1 ROUNDS=5 ONLY="tbeam mixed" scripts/bench-sweep.sh
#
# The machines are shared VMs whose speed drifts by 15-30 % within minutes:
# compare only numbers from one run of this script, and prefer instruction
# counts (valgrind --tool=callgrind, see docs/dev/measuring.md) for small changes.
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${THREADS:-2}
rounds=${ROUNDS:-3}
only=${ONLY:-"tbeam rolloff mixed fresh fresh-sample rk4 deck deckroll deckfresh robust"}
cargo build --release -q
bins=(target/release/bumpsweep)
if [ -n "${BASE:-}" ]; then
    bins=("$BASE" target/release/bumpsweep)
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed -e 's/count = 2000 }/count = 200 }/' sweeps/bench-tbeam-heights.toml > "$tmp/fresh.toml"
sed -e 's/"bump.height" = { from = 0.0, to = 0.25, count = 2000 }/"bump.height" = { from = 0.0, to = 0.25, count = 20 }/' \
    -e 's/^method = "exact"/method = "rk4"\ndt = 1.0e-4/' sweeps/bench-tbeam-heights.toml > "$tmp/rk4.toml"

roll='s/^axles = \[2\] .*/axles = [2]\nrelease = "roll-off"\nspeed = 1.0/; s/^axles = \[2\]$/axles = [2]\nrelease = "roll-off"\nspeed = 1.0/'
sed -e "$roll" sweeps/bench-tbeam-heights.toml > "$tmp/rolloff.toml"
sed -e "$roll" sweeps/bench-deck-heights.toml > "$tmp/deckroll.toml"
grep -q 'release = "roll-off"' "$tmp/rolloff.toml" "$tmp/deckroll.toml"
# One run's throughput, read from the first line of its report (the whole
# output is read: `| head -1` under pipefail killed the run and the script).
rate() {
    rm -rf "$tmp/out"
    "$@" --out "$tmp/out" --threads "$threads" -q | sed -n 1p | sed -E 's/.*\(([0-9]+)\/s.*/\1/'
}
bench() {
    local name=$1
    shift
    declare -A all=()
    for _ in $(seq "$rounds"); do
        for b in "${bins[@]}"; do
            all[$b]="${all[$b]:-} $(rate "$b" run "$@")"
        done
    done
    for b in "${bins[@]}"; do
        echo "$name  $b: $(echo ${all[$b]} | tr ' ' '\n' | sort -n |
            awk '{a[NR]=$1} END {printf "median %d/s, best %d/s (%d runs)", a[int((NR+1)/2)], a[NR], NR}')"
    done
}
# A limit search's wall time in seconds, from its last line ("... searched in 5.42 s ...").
seconds() {
    local name=$1
    shift
    declare -A all=()
    for _ in $(seq "$rounds"); do
        for b in "${bins[@]}"; do
            rm -rf "$tmp/lim"
            # A binary from before robust heights refuses a sampled sweep: no figure, no stop.
            all[$b]="${all[$b]:-} $({ "$b" limit "$@" --out "$tmp/lim" --threads "$threads" 2>/dev/null || true; } |
                sed -n 's/.* searched in \([0-9.]*\) s .*/\1/p')"
        done
    done
    for b in "${bins[@]}"; do
        echo "$name  $b: $(echo ${all[$b]} | tr ' ' '\n' | grep . | sort -n |
            awk '{a[NR]=$1} END {if (NR == 0) print "no figure (refused)"; else printf "median %.2f s, best %.2f s (%d runs)", a[int((NR+1)/2)], a[1], NR}')"
    done
}
for b in $only; do
    case $b in
        tbeam) bench "tbeam " sweeps/bench-tbeam-heights.toml ;;
        mixed) bench "mixed " sweeps/bench-mixed.toml ;;
        fresh) bench "fresh " "$tmp/fresh.toml" --no-reuse ;;
        rk4) bench "rk4   " "$tmp/rk4.toml" ;;
        deck) bench "deck  " sweeps/bench-deck-heights.toml ;;
        rolloff) bench "rolloff" "$tmp/rolloff.toml" ;;
        deckroll) bench "deckroll" "$tmp/deckroll.toml" ;;
        fresh-sample) bench "fresh-sample" sweeps/bench-fresh-sample.toml ;;
        robust) seconds "robust" sweeps/tbeam-robust.toml ;;
        deckfresh) bench "deckfresh" sweeps/bench-deck-fresh.toml ;;
        *) echo "unknown benchmark $b" >&2; exit 2 ;;
    esac
done
echo "($threads threads; $(nproc) CPUs; $(date -u +%FT%TZ))"
