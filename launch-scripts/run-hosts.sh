#!/usr/bin/env bash
# Launch one multi-process swarm run over N hosts on this machine. Each host is a Linux
# network namespace this script makes (with a veth pair on a bridge of its own), holding its
# own iceoryx2 namespace, its place agents and UAVs, and one gateway; the gateways talk
# Zenoh over the namespaces' own addresses, nothing outside the machine. Everything is
# removed at exit, also on failure or Ctrl-C.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT

usage() {
    cat <<EOF
Usage: ${0##*/} [--hosts N] [OPTIONS]

Start 'orchestrator run --hosts N' in host 0's network namespace; it starts every gateway,
place agent and UAV in its host's namespace ('ip netns exec'), and replaces any that dies.
The tile columns are cut into N blocks, one per host. Waits for the run, removes the
namespaces and the run's iceoryx2 files, prints a summary. Exits with the orchestrator's
status (0 ok, 1 run error, 2 bad input). Needs root (network namespaces) and iproute2.

  --hosts N          hosts (network namespaces), 2 to 16               [2]
  --watch PORT       also serve the live view on http://127.0.0.1:PORT/ (as run.sh)
Every other option is passed on to 'orchestrator run' as it is, as with run.sh
(--scenario, --seed, --steps, --tiles, --out, --dump-fields, --run-name, --chaos-every ...);
the tiling needs at least N columns. A gateway can be killed like any agent:
  launch-scripts/kill-agent.sh RUN_DIR gateway H
EOF
}

hosts=2 watch="" args=()
while (($#)); do
    case "$1" in
        -h | --help) usage; exit 0 ;;
        --watch) (($# >= 2)) || usage_error "option --watch needs a value"; watch="$2"; shift 2 ;;
        --watch=*) watch="${1#*=}"; shift ;;
        --hosts) (($# >= 2)) || usage_error "option --hosts needs a value"; hosts="$2"; shift 2 ;;
        --hosts=*) hosts="${1#*=}"; shift ;;
        --host-netns | --host-netns=* | --router-addr | --router-addr=*) usage_error "$1 is set by this script" ;;
        *) args+=("$1"); shift ;;
    esac
done
[[ "$hosts" =~ ^[0-9]+$ && "$hosts" -ge 2 && "$hosts" -le 16 ]] || usage_error "--hosts '$hosts': expected 2 to 16"
[[ -z "$watch" || "$watch" =~ ^[0-9]+$ && "$watch" -le 65535 ]] || usage_error "--watch '$watch': expected a port number (0-65535)"
has_opt --runs-dir "${args[@]+"${args[@]}"}" || args=(--runs-dir "$ROOT/runs" "${args[@]+"${args[@]}"}")
has_opt --run-name "${args[@]}" || args=(--run-name "sh$$" "${args[@]}")
[[ "$(id -u)" == 0 ]] || die "network namespaces need root (ip netns add)"
command -v ip >/dev/null || die "needs iproute2's ip (apt-get install iproute2)"

ensure_built gateway
cd "$ORIG_PWD" # relative --out and --scenario paths are the caller's

# Bad input fails here, before any namespace exists (exit 2).
plan="$("$BIN/orchestrator" plan-agents "${args[@]}" --hosts "$hosts")" || exit $?
run_name="" out=""
while read -r key val; do
    case "$key" in
        run_name) run_name="$val" ;;
        out) out="$val" ;;
    esac
done <<<"$plan"
[[ -n "$run_name" && -n "$out" ]] || die "orchestrator plan-agents printed no run name or folder"

# Names and addresses of this invocation only: namespaces sw<pid>h<H>, a bridge sw<pid>br,
# and 10.A.B.0/24 with A.B from the pid (two scripts never share one).
NS="sw$$h" BR="sw$$br"
NET="10.$((($$ >> 8) & 255)).$(($$ & 255))"
TMP="$(mktemp -d "${TMPDIR:-/tmp}/swarm-hosts.XXXXXX")"
ORCH_PID="" WATCH_PID="" MADE=()

cleanup() {
    [[ -n "$WATCH_PID" ]] && kill_reap "$WATCH_PID" 2>/dev/null
    [[ -n "$ORCH_PID" ]] && stop_child "$ORCH_PID" 10 2>/dev/null
    # the orchestrator ends its agents; a namespace still holding a process is emptied first
    for ns in "${MADE[@]+"${MADE[@]}"}"; do
        for p in $(ip netns pids "$ns" 2>/dev/null); do kill -KILL "$p" 2>/dev/null || true; done
        ip link del "${ns}a" 2>/dev/null || true # both ends of the pair
        ip netns del "$ns" 2>/dev/null || true
    done
    ip link del "$BR" 2>/dev/null || true
    remove_run_files "$run_name"
    [[ -f "$TMP/orchestrator.out" ]] && cat "$TMP/orchestrator.out"
    rm -rf "$TMP"
}
trap cleanup EXIT
trap 'echo "${0##*/}: interrupted; stopping run $run_name" >&2; exit 130' INT
trap 'echo "${0##*/}: terminated; stopping run $run_name" >&2; exit 143' TERM

ip link add "$BR" type bridge
ip link set "$BR" up
for ((h = 0; h < hosts; h++)); do
    ns="$NS$h"
    ip netns add "$ns"
    MADE+=("$ns")
    ip -n "$ns" link set lo up
    ip link add "${ns}a" type veth peer name "${ns}b"
    ip link set "${ns}b" netns "$ns"
    ip link set "${ns}a" master "$BR" up
    ip -n "$ns" addr add "$NET.$((h + 1))/24" dev "${ns}b"
    ip -n "$ns" link set "${ns}b" up
done
echo "${0##*/}: run $run_name on $hosts hosts: namespaces ${NS}0..${NS}$((hosts - 1)) on $NET.0/24 -> $out" >&2

# The live view reads host 0's iceoryx2 namespace (shared memory is not per network
# namespace) and serves on this namespace's loopback.
if [[ -n "$watch" ]]; then
    "$BIN/orchestrator" watch "$run_name" --port "$watch" </dev/null &
    WATCH_PID=$!
fi

ip netns exec "${NS}0" "$BIN/orchestrator" run "${args[@]}" --bin-dir "$BIN" --hosts "$hosts" \
    --host-netns "$NS" --router-addr "$NET.1" </dev/null >"$TMP/orchestrator.out" &
ORCH_PID=$!
rc=0
wait "$ORCH_PID" || rc=$?
ORCH_PID=""
if [[ -n "$WATCH_PID" ]]; then
    await_child "$WATCH_PID" 2>/dev/null
    WATCH_PID=""
fi
cat "$TMP/orchestrator.out"
rm -f "$TMP/orchestrator.out"
if [[ -f "$out/summary.json" ]]; then
    "$BIN/orchestrator" summary "$out" || true
fi
exit "$rc"
