#!/usr/bin/env bash
# Run a scenario multi-process while a randomly chosen place agent or UAV is SIGKILLed every
# N steps, then the same scenario uninterrupted (in-process, the reference), and compare the
# two run folders. Prints the kills, each recovery time, and whether the folders are identical.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT

usage() {
    cat <<EOF2
Usage: ${0##*/} [--scenario S] [--seed N] [--steps N] [--tiles AxB] [--dump-fields L] --every N [--chaos-seed S] [--keep]

Kills one random agent (place agent or UAV) every N recorded steps of a multi-process run
(the orchestrator does the killing, so it hits agents at any moment of a step), then runs the
same scenario in-process and compares every file of the two run folders, the fault events
of events.jsonl, agents.json and summary.json's runtime figures aside.
Exits 0 if identical, 1 if not, 2 on bad input.
EOF2
}

scenario=paper-50 seed=1 steps="" tiles=2x2 every="" chaos_seed=1 dump="" keep=0
while (($#)); do
    case "$1" in
        -h | --help) usage; exit 0 ;;
        --scenario) scenario="$2"; shift 2 ;;
        --seed) seed="$2"; shift 2 ;;
        --steps) steps="$2"; shift 2 ;;
        --tiles) tiles="$2"; shift 2 ;;
        --dump-fields) dump="$2"; shift 2 ;;
        --every) every="$2"; shift 2 ;;
        --chaos-seed) chaos_seed="$2"; shift 2 ;;
        --keep) keep=1; shift ;;
        *) usage_error "unknown option '$1'" ;;
    esac
done
[[ "$every" =~ ^[1-9][0-9]*$ ]] || usage_error "--every N is required (a positive number of steps), got '${every}'"
ensure_built

TMP="$(mktemp -d "${TMPDIR:-/tmp}/swarm-chaos.XXXXXX")"
name="chaos$$_${seed}"
cleanup() {
    remove_run_files "$name" 2>/dev/null || true
    ((keep)) || rm -rf "$TMP"
}
trap cleanup EXIT
args=(--scenario "$(abs_path_if_file "$scenario")" --seed "$seed" --quiet)
[[ -n "$steps" ]] && args+=(--steps "$steps")
[[ -n "$dump" ]] && args+=(--dump-fields "$dump")

set +e
"$BIN/orchestrator" run "${args[@]}" --tiles "$tiles" --run-name "$name" --chaos-every "$every" --chaos-seed "$chaos_seed" --out "$TMP/chaos" 2>"$TMP/chaos.log"
st=$?
set -e
if ((st != 0)); then
    tail -5 "$TMP/chaos.log" >&2
    exit "$st"
fi
"$BIN/orchestrator" run "${args[@]}" --in-process --out "$TMP/reference" >/dev/null

"$BIN/orchestrator" chaos-report "$TMP/chaos" "$TMP/reference"
