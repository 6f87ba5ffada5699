#!/usr/bin/env bash
# Every preset to its full length over 2 and 4 hosts (loopback; no network namespaces), each
# compared with its in-process run. One line a run:
#   soak-hosts.sh               paper-50, nav-100, paper-100, swarm-200 over 2 and 4 hosts
#   soak-hosts.sh --hosts 4     over 4 hosts only
# Prints `PRESET hosts=H tiles=AxB steps=N identical|DIFFERENT Ts`; exits 1 if a run fails or
# differs from the in-process one, 2 for bad options. Folders go to a temporary directory,
# removed at the end (--keep DIR keeps them there).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
HOSTS=(2 4)
KEEP=""
while [ $# -gt 0 ]; do
    case "$1" in
        --hosts) [[ "${2:-}" =~ ^[0-9]+$ ]] || usage_error "--hosts needs a number, got '${2:-}'"; HOSTS=("$2"); shift 2 ;;
        --keep) [ -n "${2:-}" ] || usage_error "--keep needs a folder"; KEEP="$(abs_path "$2")"; shift 2 ;;
        -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
        *) usage_error "unknown option $1" ;;
    esac
done
ensure_built gateway
work="${KEEP:-$(mktemp -d)}"
mkdir -p "$work"
[ -n "$KEEP" ] || trap 'rm -rf "$work"' EXIT
failed=0
for spec in "paper-50 4x1" "nav-100 4x2" "paper-100 4x4" "swarm-200 4x4"; do
    read -r preset tiles <<<"$spec"
    "$BIN/orchestrator" run --in-process --scenario "$preset" --quiet --out "$work/$preset-in" --force >/dev/null
    for h in "${HOSTS[@]}"; do
        name="soak$$_h${h}_${preset//-/_}"
        t0=$(date +%s)
        if "$BIN/orchestrator" run --scenario "$preset" --tiles "$tiles" --hosts "$h" --run-name "$name" --quiet \
            --bin-dir "$BIN" --out "$work/$preset-h$h" --force >"$work/$preset-h$h.log" 2>&1; then
            steps=$(($(wc -l <"$work/$preset-h$h/metrics.csv") - 1))
            if "$BIN/orchestrator" chaos-report "$work/$preset-h$h" "$work/$preset-in" >/dev/null 2>&1; then same=identical; else same=DIFFERENT; failed=1; fi
            echo "$preset hosts=$h tiles=$tiles steps=$steps $same $(($(date +%s) - t0))s"
        else
            echo "$preset hosts=$h tiles=$tiles FAILED ($(tail -1 "$work/$preset-h$h.log"))"
            failed=1
        fi
        remove_run_files "$name"
    done
done
exit "$failed"
