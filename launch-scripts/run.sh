#!/usr/bin/env bash
# Launch one multi-process swarm run: the orchestrator plus one process per place agent
# and per UAV, all started (and, if need be, killed) by this script.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT

usage() {
    cat <<EOF
Usage: ${0##*/} [OPTIONS]

Start 'orchestrator run --external-agents' and every place agent and UAV as its own
process, wait for the run, clean up its processes and iceoryx2 files, print a summary.
Exits with the orchestrator's status (0 ok, 1 run error, 2 bad input).

Every option of 'orchestrator run' is passed on as it is ('orchestrator run --help'
lists them all); the usual ones:
  --scenario S       preset (paper-50, paper-100, nav-100) or TOML file   [paper-50]
  --seed N           seed                                         [the scenario's]
  --steps N          number of steps                              [the scenario's]
  --tiles AxB        tiling: A*B place agents                     [2x2]
  --out DIR          run folder                     [runs/<scenario>-seed<seed>]
  --dump-fields L    steps whose fields to dump, e.g. 1,50,185
  --strategy S       pheromone or exhaustive
  --leader L         navigation (nav-100): vector or scalar leader
  --param k=v        override a scalar scenario key (repeatable)
  --lookahead N      steps place agents may run ahead of the recorder
  --force            overwrite a non-empty run folder
  --run-name NAME    iceoryx2 namespace of the run                [sh<pid>]
  --quiet            no progress bar
Options of this script:
  --watch PORT       also serve the live view on http://127.0.0.1:PORT/
                     ('orchestrator watch'; PORT 0 picks a free port)
  -h, --help         this text

Relative --out and --scenario paths are taken from the current directory; the
default run folder is under the repository root ($ROOT).
EOF
}

# The script's own options (--watch, --help); everything else goes to the orchestrator as
# it is, which checks it ('orchestrator plan-agents' below) exactly as 'orchestrator run'.
watch="" args=()
while (($#)); do
    case "$1" in
        -h | --help) usage; exit 0 ;;
        --watch) (($# >= 2)) || usage_error "option --watch needs a value"; watch="$2"; shift 2 ;;
        --watch=*) watch="${1#*=}"; shift ;;
        *) args+=("$1"); shift ;;
    esac
done
[[ -z "$watch" || "$watch" =~ ^[0-9]+$ && "$watch" -le 65535 ]] || usage_error "--watch '$watch': expected a port number (0-65535)"
# Defaults of this script: the run folder under the repository root, a run name of its own.
has_opt --runs-dir "${args[@]+"${args[@]}"}" || args=(--runs-dir "$ROOT/runs" "${args[@]+"${args[@]}"}")
has_opt --run-name "${args[@]}" || args=(--run-name "sh$$" "${args[@]}")

ensure_built
cd "$ORIG_PWD" # relative --out and --scenario paths are the caller's

# What to start: the run name, the folder, every tile and UAV (bad input: exit 2 here).
plan="$("$BIN/orchestrator" plan-agents "${args[@]}")" || exit $?
run_name="" out="" tiles=() uavs=()
while read -r key val; do
    case "$key" in
        run_name) run_name="$val" ;;
        out) out="$val" ;;
        place) tiles+=("$val") ;;
        uav) uavs+=("$val") ;;
    esac
done <<<"$plan"
[[ -n "$run_name" && -n "$out" ]] || die "orchestrator plan-agents printed no run name or folder"

PIDS=()     # every process this script started
ORCH_PID=""
TMP="$(mktemp -d "${TMPDIR:-/tmp}/swarm-run.XXXXXX")"
CLEANED=0

# Kill (SIGKILL) every process of ours still alive, reap them, then remove the run's files.
# The orchestrator is first asked to stop (SIGTERM) and given a few seconds: it ends its run
# cleanly, with whole lines in every file, and says where it stopped.
cleanup() {
    if [[ -n "$ORCH_PID" ]] && alive_child "$ORCH_PID"; then
        kill -TERM "$ORCH_PID" 2>/dev/null || true
        for _ in $(seq 100); do
            alive_child "$ORCH_PID" || break
            sleep 0.05
        done
        [[ -f "$TMP/orchestrator.out" ]] && cat "$TMP/orchestrator.out" >&2
    fi
    kill_reap "${PIDS[@]}" 2>/dev/null
    PIDS=()
    if ((!CLEANED)); then
        remove_run_files "$run_name"
        CLEANED=1
    fi
    rm -rf "$TMP"
}
trap cleanup EXIT
trap 'echo "${0##*/}: interrupted; stopping run $run_name" >&2; exit 130' INT
trap 'echo "${0##*/}: terminated; stopping run $run_name" >&2; exit 143' TERM

# The run's secret: the orchestrator accepts a hello only from agents that carry it, so a
# process started by hand with this --run is ignored.
SWARM_RUN_TOKEN="$(od -An -N8 -tu8 /dev/urandom | tr -d ' ')"
export SWARM_RUN_TOKEN
# The orchestrator takes the run name's lock first; a name in use by a live run is refused
# (status 2) before anything is touched.
oargs=(run --external-agents "${args[@]}")

# The live view first, so that it sees the run from its first step; it exits with the run.
WATCH_PID=""
if [[ -n "$watch" ]]; then
    "$BIN/orchestrator" watch "$run_name" --port "$watch" </dev/null &
    WATCH_PID=$!
    PIDS+=("$WATCH_PID")
fi

"$BIN/orchestrator" "${oargs[@]}" </dev/null >"$TMP/orchestrator.out" &
ORCH_PID=$!
PIDS+=("$ORCH_PID")

# Let bad input fail first: the orchestrator checks its options before anything else and
# then exits 2 (or 1, e.g. a non-empty run folder without --force) without a run folder.
for _ in $(seq 20); do
    alive_child "$ORCH_PID" || break
    sleep 0.05
done
if ! alive_child "$ORCH_PID"; then
    rc=0
    wait "$ORCH_PID" || rc=$?
    [[ -n "$WATCH_PID" ]] && kill_reap "$WATCH_PID" 2>/dev/null
    PIDS=()
    CLEANED=1 # the run's files may belong to a live run of the same name: leave them
    cat "$TMP/orchestrator.out"
    echo "${0##*/}: the orchestrator exited at once with status $rc; no agents started" >&2
    exit "$rc"
fi

for t in "${tiles[@]}"; do
    "$BIN/place-agent" --run "$run_name" --tile "$t" </dev/null &
    PIDS+=("$!")
done
for k in "${uavs[@]}"; do
    "$BIN/uav-agent" --run "$run_name" --id "$k" </dev/null &
    PIDS+=("$!")
done
echo "${0##*/}: run $run_name: orchestrator pid $ORCH_PID, ${#tiles[@]} place agents, ${#uavs[@]} UAVs -> $out" >&2

rc=0
# bash tells of a background job that a signal ended ("line N: PID Killed ...") when it
# reaps it, which happens in here: an agent killed on purpose (kill-agent.sh, chaos) is
# replaced by the orchestrator, which says so itself in one line
{ wait "$ORCH_PID"; } 2>/dev/null || rc=$?

# The orchestrator told the agents to stop; give them a moment, then kill the rest.
agents=()
for p in "${PIDS[@]}"; do
    [[ "$p" == "$ORCH_PID" || "$p" == "$WATCH_PID" ]] || agents+=("$p")
done
{
    for _ in $(seq 60); do
        any=0
        for p in "${agents[@]}"; do
            if alive_child "$p"; then any=1; break; fi
        done
        ((any)) || break
        sleep 0.05
    done
} 2>/dev/null
killed=0 failed=0 signalled=0
for p in "${agents[@]}"; do
    if alive_child "$p"; then
        killed=$((killed + 1))
    else
        # exited by itself: its status (bash's own "Killed" notice of a job is not wanted:
        # an agent killed on purpose was replaced, and the orchestrator said so)
        st=0
        { wait "$p"; } 2>/dev/null || st=$?
        if ((st > 128)); then
            signalled=$((signalled + 1))
        elif ((st)); then
            failed=$((failed + 1))
        fi
    fi
done
kill_reap "${agents[@]}" 2>/dev/null
[[ -n "$WATCH_PID" ]] && await_child "$WATCH_PID" 2>/dev/null
PIDS=()
remove_run_files "$run_name"
CLEANED=1
((killed)) && echo "${0##*/}: killed $killed agent(s) that had not exited" >&2
((failed)) && echo "${0##*/}: $failed agent(s) exited with an error" >&2
# killed agents are replaced by the orchestrator; only a failed run makes them news
((signalled && rc)) && echo "${0##*/}: $signalled agent(s) were killed by a signal" >&2
left="$(count_run_files "$run_name")"
((left)) && echo "${0##*/}: warning: $left iceoryx2 file(s) of run $run_name remain" >&2

cat "$TMP/orchestrator.out"
if [[ -f "$out/summary.json" ]]; then
    "$BIN/orchestrator" summary "$out" --pids "$(IFS=,; echo "${agents[*]}")" || true
fi
exit "$rc"
