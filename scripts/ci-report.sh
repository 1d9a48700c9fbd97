#!/usr/bin/env bash
# `bumpsweep report` checked in a real browser: installs Debian's headless
# Chromium, renders two reports and checks each screenshot is not blank
# (pixels, over its first 8,000 px: the table and the first figures) and that
# the DOM holds what the page promises (scripts/check_report.py): the
# height-selection table with one row per configuration, every figure drawn,
# the signal figure with its threshold lines, the recommended/useful/
# lift-off/limit markers on the curves, the provenance in the input's words
# (no Rust debug names) and, on a space-model run, the per-girder section.
# Run by .ci/run.
#   1. the limit study (48 configurations of the η model), panels by span;
#   2. the T-beam deck across its width (15 configurations of the space model);
#   3. the robust T-beam study (512 sampled trucks at 2 lateral positions):
#      the robust section, its statements and distributions (--sampled);
#   4. the saltelli T-beam example with a [limit] table added: the robust
#      section of its A and B samples and the Sobol' bars (--sensitivity).
set -euo pipefail
cd "$(dirname "$0")/.."
browser=$(command -v chromium-headless-shell || command -v chromium || true)
if [ -z "$browser" ]; then
    sudo=""
    [ "$(id -u)" = 0 ] || sudo=sudo
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        chromium-headless-shell fonts-dejavu-core >/dev/null
    browser=$(command -v chromium-headless-shell)
fi
headless=()
[ "$(basename "$browser")" = chromium ] && headless=(--headless)
cargo build --release -q --bin bumpsweep
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
flags=("${headless[@]}" --no-sandbox --disable-gpu --hide-scrollbars --disable-background-networking
    --disable-component-update --disable-sync --no-first-run --virtual-time-budget=5000 --user-data-dir="$out/chrome")

# check NAME SWEEP ROWS [--by COL] [--space] [--sampled] [--sensitivity]: run, limit, (sensitivity,)
# report, render, check. ROWS: configurations (with --sampled: rows of robust.parquet).
check() {
    local name=$1 sweep=$2 rows=$3
    shift 3
    local by=() space=() flags_check=() sens=0
    while [ $# -gt 0 ]; do
        case $1 in
            --by) by=(--by "$2"); shift 2 ;;
            --space) space=(--space); shift ;;
            --sampled) flags_check+=(--sampled); shift ;;
            --sensitivity) flags_check+=(--sensitivity); sens=1; shift ;;
        esac
    done
    local dir="$out/$name"
    target/release/bumpsweep run "$sweep" --out "$dir" --quiet >/dev/null
    target/release/bumpsweep limit "$sweep" --out "$dir" >/dev/null
    [ "$sens" = 1 ] && target/release/bumpsweep sensitivity "$dir" >/dev/null
    target/release/bumpsweep report "$dir" "${by[@]}"
    timeout 120 "$browser" "${flags[@]}" --window-size=1300,8000 --screenshot="$dir/report.png" \
        "file://$dir/report.html" 2>/dev/null
    timeout 120 "$browser" "${flags[@]}" --dump-dom "file://$dir/report.html" 2>/dev/null >"$dir/dom.html"
    python3 scripts/check_report.py "$dir/report.png" "$dir/dom.html" "$rows" "${space[@]}" "${flags_check[@]}"
}
check limit-study sweeps/limit-study.toml 48 --by bridge.span
check deck-lateral sweeps/tbeam-deck-lateral.toml 15 --space
check tbeam-robust sweeps/tbeam-robust.toml 2 --sampled
# The saltelli example has no [limit] table: the robust study's, appended.
{ cat sweeps/tbeam-saltelli.toml; sed -n '/^\[limit\]/,$p' sweeps/tbeam-robust.toml; } >"$out/tbeam-saltelli-limit.toml"
check tbeam-saltelli "$out/tbeam-saltelli-limit.toml" 1 --sampled --sensitivity
