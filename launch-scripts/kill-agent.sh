#!/usr/bin/env bash
# Send SIGKILL to one process of a running run, by its role, using the pids the
# orchestrator wrote into the run folder (agents.json).
#   kill-agent.sh RUN_DIR place TX,TY | uav K | orchestrator
set -euo pipefail

usage() {
    cat <<EOF2
Usage: ${0##*/} RUN_DIR place TX,TY | uav K | gateway H | orchestrator

Sends SIGKILL to that process of a running run; pids come from RUN_DIR/agents.json.
Only a pid whose executable is the expected agent binary is killed (guards against pid reuse).
EOF2
}

[[ "${1:-}" == -h || "${1:-}" == --help ]] && { usage; exit 0; }
(($# >= 2)) || { usage >&2; exit 2; }
dir="$1" role="$2" which="${3:-}"
[[ -f "$dir/agents.json" ]] || { echo "${0##*/}: $dir/agents.json not found (is the run multi-process and started?)" >&2; exit 2; }

case "$role" in
    place) [[ "$which" =~ ^[0-9]+,[0-9]+$ ]] || { echo "${0##*/}: place needs TX,TY, got '$which'" >&2; exit 2; }; exe=place-agent ;;
    uav) [[ "$which" =~ ^[0-9]+$ ]] || { echo "${0##*/}: uav needs an id, got '$which'" >&2; exit 2; }; exe=uav-agent ;;
    gateway) [[ "$which" =~ ^[0-9]+$ ]] || { echo "${0##*/}: gateway needs a host, got '$which'" >&2; exit 2; }; exe=gateway ;;
    orchestrator) exe=orchestrator ;;
    *) echo "${0##*/}: unknown role '$role' (place, uav, gateway, orchestrator)" >&2; exit 2 ;;
esac

pid="$(python3 - "$dir/agents.json" "$role" "$which" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))
role, which = sys.argv[2], sys.argv[3]
if role == "orchestrator":
    print(a["orchestrator"])
else:
    for x in a["agents"]:
        if x["kind"] == role and ((role == "place" and x["tile"] == which) or (role in ("uav", "gateway") and str(x["id"]) == which)):
            print(x["pid"])
            break
PY
)"
[[ -n "$pid" ]] || { echo "${0##*/}: no $role $which in $dir/agents.json" >&2; exit 2; }
actual="$(readlink "/proc/$pid/exe" 2>/dev/null || true)"
[[ "${actual##*/}" == "$exe" ]] || { echo "${0##*/}: pid $pid is not a running $exe (found '${actual##*/}')" >&2; exit 1; }
kill -KILL "$pid"
echo "killed $role ${which:+$which }(pid $pid)"
