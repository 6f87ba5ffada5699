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

Options (as for 'orchestrator run'):
  --scenario S       preset (paper-50, paper-100) or TOML file   [paper-50]
  --seed N           seed                                         [1]
  --steps N          number of steps                              [the scenario's]
  --tiles AxB        tiling: A*B place agents                     [2x2]
  --out DIR          run folder                     [runs/<scenario>-seed<seed>]
  --dump-fields L    steps whose fields to dump, e.g. 1,50,185
  --strategy S       pheromone or exhaustive
  --leader L         navigation (nav-100): vector or scalar leader
  --param k=v        override a scalar scenario key (repeatable)
  --lookahead N      steps place agents may run ahead of the recorder
  --force            overwrite a non-empty run folder
  --run-name NAME    iceoryx2 namespace of the run                [sh<pid>_<seed>]
  --quiet            no progress bar
  --watch PORT       also serve the live view on http://127.0.0.1:PORT/
                     ('orchestrator watch'; PORT 0 picks a free port)
  -h, --help         this text

Relative --out and --scenario paths are taken from the current directory; the
default run folder is under the repository root ($ROOT).
EOF
}

scenario=paper-50 seed=1 tiles=2x2 out="" steps="" dump="" strategy="" leader="" lookahead="" run_name=""
force=0 quiet=0 watch=""
params=()

while (($#)); do
    opt="$1" val="" has_eq=0
    if [[ "$opt" == --*=* ]]; then
        val="${opt#*=}" opt="${opt%%=*}" has_eq=1
    fi
    case "$opt" in
        -h | --help) usage; exit 0 ;;
        --force | --quiet)
            ((has_eq)) && usage_error "option $opt takes no value"
            [[ "$opt" == --force ]] && force=1 || quiet=1
            shift; continue ;;
        --scenario | --seed | --steps | --tiles | --out | --dump-fields | --strategy | --leader | --param | --lookahead | --run-name | --watch)
            if ((!has_eq)); then
                (($# >= 2)) || usage_error "option $opt needs a value"
                val="$2"; shift
            fi
            shift ;;
        *) usage_error "unknown option '$1'" ;;
    esac
    case "$opt" in
        --scenario) scenario="$val" ;;
        --seed) seed="$val" ;;
        --steps) steps="$val" ;;
        --tiles) tiles="$val" ;;
        --out) out="$(abs_path "$val")" ;;
        --dump-fields) dump="$val" ;;
        --strategy) strategy="$val" ;;
        --leader) leader="$val" ;;
        --param) params+=("$val") ;;
        --lookahead) lookahead="$val" ;;
        --run-name) run_name="$val" ;;
        --watch) watch="$val" ;;
    esac
done

# A scenario file given relative to the caller's directory.
if [[ "$scenario" != /* && -f "$ORIG_PWD/$scenario" ]]; then
    scenario="$ORIG_PWD/$scenario"
fi
if [[ -z "$out" ]]; then
    base="${scenario##*/}"
    out="$ROOT/runs/${base%.toml}-seed${seed}"
fi
if [[ -z "$run_name" ]]; then
    run_name="sh$$_${seed//[^A-Za-z0-9]/_}"
fi
[[ "$run_name" =~ ^[A-Za-z0-9_-]+$ ]] || usage_error "--run-name may only hold letters, digits, '_' and '-'"
[[ -z "$watch" || "$watch" =~ ^[0-9]+$ && "$watch" -le 65535 ]] || usage_error "--watch '$watch': expected a port number (0-65535)"

ensure_built

PIDS=()     # every process this script started
ORCH_PID=""
TMP="$(mktemp -d "${TMPDIR:-/tmp}/swarm-run.XXXXXX")"
CLEANED=0

# Kill (SIGKILL) every process of ours still alive, reap them, then remove the run's files.
cleanup() {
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

# Files of an earlier, dead holder of this name (our pid is in it, so nobody alive uses it).
# The run's secret: the orchestrator accepts a hello only from agents that carry it, so a
# process started by hand with this --run is ignored.
SWARM_RUN_TOKEN="$(od -An -N8 -tu8 /dev/urandom | tr -d ' ')"
export SWARM_RUN_TOKEN
# The orchestrator takes the run name's lock first; a name in use by a live run is refused
# (status 2) before anything is touched.
oargs=(run --external-agents --run-name "$run_name" --scenario "$scenario" --seed "$seed" --tiles "$tiles" --out "$out")
[[ -n "$steps" ]] && oargs+=(--steps "$steps")
[[ -n "$dump" ]] && oargs+=(--dump-fields "$dump")
[[ -n "$strategy" ]] && oargs+=(--strategy "$strategy")
[[ -n "$leader" ]] && oargs+=(--leader "$leader")
[[ -n "$lookahead" ]] && oargs+=(--lookahead "$lookahead")
for p in "${params[@]+"${params[@]}"}"; do oargs+=(--param "$p"); done
((force)) && oargs+=(--force)
((quiet)) && oargs+=(--quiet)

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

fail_early() { # the orchestrator lives but we cannot start the agents
    echo "${0##*/}: $*" >&2
    exit 2
}
t="${tiles//[[:space:]]/}"
t="${t/X/x}"
[[ "$t" =~ ^([0-9]+)x([0-9]+)$ ]] || fail_early "bad --tiles '$tiles' (want AxB)"
ta=$((10#${BASH_REMATCH[1]})) tb=$((10#${BASH_REMATCH[2]}))
n_uavs="$(count_uavs "$scenario")" || fail_early "cannot read scenario '$scenario'"
((n_uavs >= 1)) || fail_early "scenario '$scenario' has no UAVs"

for ((ty = 0; ty < tb; ty++)); do
    for ((tx = 0; tx < ta; tx++)); do
        "$BIN/place-agent" --run "$run_name" --tile "$tx,$ty" </dev/null &
        PIDS+=("$!")
    done
done
for ((k = 0; k < n_uavs; k++)); do
    "$BIN/uav-agent" --run "$run_name" --id "$k" </dev/null &
    PIDS+=("$!")
done
echo "${0##*/}: run $run_name: orchestrator pid $ORCH_PID, $((ta * tb)) place agents, $n_uavs UAVs -> $out" >&2

rc=0
wait "$ORCH_PID" || rc=$?

# The orchestrator told the agents to stop; give them a moment, then kill the rest.
agents=()
for p in "${PIDS[@]}"; do
    [[ "$p" == "$ORCH_PID" || "$p" == "$WATCH_PID" ]] || agents+=("$p")
done
for _ in $(seq 60); do
    any=0
    for p in "${agents[@]}"; do
        if alive_child "$p"; then any=1; break; fi
    done
    ((any)) || break
    sleep 0.05
done
killed=0 failed=0
for p in "${agents[@]}"; do
    if alive_child "$p"; then
        killed=$((killed + 1))
    else
        wait "$p" || failed=$((failed + 1)) # exited by itself: its status
    fi
done
kill_reap "${agents[@]}" 2>/dev/null
if [[ -n "$WATCH_PID" ]]; then # it ends by itself within a second of the run's end
    for _ in $(seq 40); do
        alive_child "$WATCH_PID" || break
        sleep 0.05
    done
    kill_reap "$WATCH_PID" 2>/dev/null
fi
PIDS=()
remove_run_files "$run_name"
CLEANED=1
((killed)) && echo "${0##*/}: killed $killed agent(s) that had not exited" >&2
((failed)) && echo "${0##*/}: $failed agent(s) exited with an error" >&2
left="$(count_run_files "$run_name")"
((left)) && echo "${0##*/}: warning: $left iceoryx2 file(s) of run $run_name remain" >&2

cat "$TMP/orchestrator.out"
if [[ -f "$out/summary.json" ]]; then
    python3 - "$out" "${agents[@]}" <<'EOF'
import json, sys, os
out = sys.argv[1]
ours = {int(p) for p in sys.argv[2:]}
s = json.load(open(os.path.join(out, "summary.json")))
rt = s.get("runtime", {})
print(f"  {rt.get('steps_per_s', 0):.1f} steps/s ({rt.get('mode', '?')}, tiles {rt.get('tiles', '?')}, "
      f"{rt.get('processes', '?')} processes), targets found {s.get('targets_found')}/{s.get('targets')}, "
      f"coverage {s.get('coverage', 0):.3f}")
try:
    a = json.load(open(os.path.join(out, "agents.json")))
    theirs = {x["pid"] for x in a["agents"]}
    if theirs != ours:
        print(f"  warning: agents.json pids differ from the ones started here "
              f"({len(theirs - ours)} foreign, {len(ours - theirs)} missing)", file=sys.stderr)
except (OSError, KeyError, ValueError):
    pass
EOF
fi
exit "$rc"
