#!/usr/bin/env bash
# The replay page of a long run: its size, and how fast headless Chromium opens and plays it.
# Runs paper-100 for 10,000 steps in-process (two dumped steps), writes view.html, then loads
# it with #bench=1: the page draws its first frame, then every step in turn, and prints
#   open_ms  (navigation start to the first frame drawn) and play_ms (all steps drawn).
# Usage: launch-scripts/view-bench.sh [--steps N] [--scenario S] [--out DIR]
# SWARM_BIN=DIR uses the binaries in DIR instead of building target/release.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT

scenario=paper-100 steps=10000 out=""
while (($#)); do
    case "$1" in
        --steps) steps="$2"; shift 2 ;;
        --scenario) scenario="$2"; shift 2 ;;
        --out) out="$(abs_path "$2")"; shift 2 ;;
        -h | --help) sed -n '2,8p' "$0"; exit 0 ;;
        *) usage_error "unknown option '$1'" ;;
    esac
done
if [[ -n "${SWARM_BIN:-}" ]]; then BIN="$SWARM_BIN"; else ensure_built; fi
chromium="$(command -v chromium || command -v chromium-browser || true)"
[[ -n "$chromium" ]] || die "no chromium on the PATH (Debian: apt-get install chromium)"

TMP="$(mktemp -d "${TMPDIR:-/tmp}/swarm-view-bench.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
[[ -n "$out" ]] || out="$TMP/run"

"$BIN/orchestrator" run --in-process --quiet --force --scenario "$scenario" --steps "$steps" --dump-fields 185,670 --out "$out" >/dev/null
t0=$(date +%s%N)
"$BIN/orchestrator" view "$out" >/dev/null
t1=$(date +%s%N)
size=$(stat -c %s "$out/view.html")

for i in 1 2 3; do
    s=$(date +%s%N)
    line=$("$chromium" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
        --disable-background-networking --disable-component-update --disable-sync \
        --user-data-dir="$TMP/profile$i" --window-size=1200,800 --dump-dom \
        "file://$out/view.html#bench=1" 2>/dev/null | grep -o '<pre id="bench">open_ms=[^<]*' | sed 's/.*">//' || true)
    e=$(date +%s%N)
    [[ -n "$line" ]] || die "the page printed no bench line"
    echo "chromium run $i: $line browser_total_ms=$(((e - s) / 1000000))"
done
echo "$scenario, $steps steps: view.html $size bytes ($((size / 1024)) KiB), written in $(((t1 - t0) / 1000000)) ms"
