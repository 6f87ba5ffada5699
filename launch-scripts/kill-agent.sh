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
# `orchestrator pid` reads agents.json and checks that the pid still runs the role's
# binary (exit 2 for a bad name or folder, 1 for a pid that is gone or reused)
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
[[ -x "$BIN/orchestrator" ]] || die "$BIN/orchestrator not found: build it first (cargo build --release)"
dir="$(abs_path "$dir")"
pid="$("$BIN/orchestrator" pid "$dir" "$role" ${which:+"$which"})" || exit $?
kill -KILL "$pid"
echo "killed $role ${which:+$which }(pid $pid)"
