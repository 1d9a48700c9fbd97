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
#   2. the T-beam deck across its width (15 configurations of the space model).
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

# check NAME SWEEP ROWS [--by COL] [--space]: run, limit, report, render, check.
check() {
    local name=$1 sweep=$2 rows=$3
    shift 3
    local by=() space=()
    while [ $# -gt 0 ]; do
        case $1 in
            --by) by=(--by "$2"); shift 2 ;;
            --space) space=(--space); shift ;;
        esac
    done
    local dir="$out/$name"
    target/release/bumpsweep run "$sweep" --out "$dir" --quiet >/dev/null
    target/release/bumpsweep limit "$sweep" --out "$dir" >/dev/null
    target/release/bumpsweep report "$dir" "${by[@]}"
    timeout 120 "$browser" "${flags[@]}" --window-size=1300,8000 --screenshot="$dir/report.png" \
        "file://$dir/report.html" 2>/dev/null
    timeout 120 "$browser" "${flags[@]}" --dump-dom "file://$dir/report.html" 2>/dev/null >"$dir/dom.html"
    python3 scripts/check_report.py "$dir/report.png" "$dir/dom.html" "$rows" "${space[@]}"
}
check limit-study sweeps/limit-study.toml 48 --by bridge.span
check deck-lateral sweeps/tbeam-deck-lateral.toml 15 --space
