#!/usr/bin/env bash
# `bumpsweep report` checked in a real browser: installs Debian's headless
# Chromium, renders the limit study's report, and checks the screenshot is
# not blank (pixels), that the DOM holds the height-selection table with one
# row per configuration (48) and that every figure rendered. Run by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium-headless-shell >/dev/null; then
    sudo=""
    [ "$(id -u)" = 0 ] || sudo=sudo
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        chromium-headless-shell fonts-dejavu-core >/dev/null
fi
cargo build --release -q --bin bumpsweep
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
target/release/bumpsweep run sweeps/limit-study.toml --out "$out" --quiet >/dev/null
target/release/bumpsweep limit sweeps/limit-study.toml --out "$out" >/dev/null
target/release/bumpsweep report "$out" --by bridge.span
flags=(--no-sandbox --disable-gpu --hide-scrollbars --disable-background-networking --disable-component-update
    --disable-sync --no-first-run --virtual-time-budget=5000 --user-data-dir="$out/chrome")
timeout 120 chromium-headless-shell "${flags[@]}" --window-size=1300,2600 --screenshot="$out/report.png" \
    "file://$out/report.html" 2>/dev/null
timeout 120 chromium-headless-shell "${flags[@]}" --dump-dom "file://$out/report.html" 2>/dev/null >"$out/dom.html"
python3 scripts/check_report.py "$out/report.png" "$out/dom.html" 48
