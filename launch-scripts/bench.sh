#!/usr/bin/env bash
# Compare the multi-process run (one process per agent, iceoryx2) with the in-process
# reference run of the same scenario: speed, messages, wake-ups, memory, and identity.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT

usage() {
    cat <<EOF
Usage: ${0##*/} [OPTIONS]

Run 'orchestrator run' multi-process (it starts the agents) and '--in-process' with
the same scenario, seed, steps and tiling into a temporary folder, then print steps/s
of both, their ratio, messages and agent context switches per step, peak RSS per
agent, shared memory, and whether the two run folders are identical (apart from
agents.json and the 'runtime' object of summary.json).

Options:
  --scenario S   preset or TOML file     [paper-100]
  --steps N      steps                   [2000]
  --tiles AxB    tiling of both runs     [4x4]
  --seed N       seed                    [the scenario's]
  --full         also time a whole 10,000-step in-process paper-100 run
  --keep         keep the run folders (their path is printed)
  -h, --help     this text

Exits 1 if the two run folders differ, else with a failed run's status (2: bad input).
EOF
}

scenario=paper-100 steps=2000 tiles=4x4 seed="" full=0 keep=0
while (($#)); do
    opt="$1" val="" has_eq=0
    if [[ "$opt" == --*=* ]]; then
        val="${opt#*=}" opt="${opt%%=*}" has_eq=1
    fi
    case "$opt" in
        -h | --help) usage; exit 0 ;;
        --full | --keep)
            ((has_eq)) && usage_error "option $opt takes no value"
            [[ "$opt" == --full ]] && full=1 || keep=1
            shift; continue ;;
        --scenario | --steps | --tiles | --seed)
            if ((!has_eq)); then
                (($# >= 2)) || usage_error "option $opt needs a value"
                val="$2"; shift
            fi
            shift ;;
        *) usage_error "unknown option '$1'" ;;
    esac
    case "$opt" in
        --scenario) scenario="$val" ;;
        --steps) steps="$val" ;;
        --tiles) tiles="$val" ;;
        --seed) seed="$val" ;;
    esac
done
[[ "$steps" =~ ^[0-9]+$ ]] || usage_error "--steps wants a number, not '$steps'"
[[ "$scenario" != /* && -f "$ORIG_PWD/$scenario" ]] && scenario="$ORIG_PWD/$scenario"

ensure_built

TMP="$(mktemp -d "${TMPDIR:-/tmp}/swarm-bench.XXXXXX")"
RUN_NAME="bench$$_m"
ORCH_PID=""

# Pids of the agents of run $RUN_NAME (found by their unique --run argument).
run_agents() {
    local f p cmd
    for f in /proc/[0-9]*/cmdline; do
        cmd="$(tr '\0' ' ' <"$f" 2>/dev/null)" || continue
        p="${f#/proc/}" p="${p%/cmdline}"
        if [[ "$cmd" == *"-agent --run $RUN_NAME "* ]]; then echo "$p"; fi
    done
}

# Stop whatever is still running (the orchestrator, then the agents it started), remove
# the multi-process run's files, and the temporary folder unless --keep.
cleanup() {
    local p i
    if [[ -n "$ORCH_PID" ]]; then
        kill_reap "$ORCH_PID" 2>/dev/null
        ORCH_PID=""
        for i in $(seq 50); do # the agents are the orchestrator's children, not ours
            p="$(run_agents)"
            [[ -z "$p" ]] && break
            kill -KILL $p 2>/dev/null || true
            sleep 0.1
        done
        remove_run_files "$RUN_NAME"
    fi
    if ((keep)); then
        echo "run folders kept in $TMP" >&2
    else
        rm -rf "$TMP"
    fi
}
trap cleanup EXIT
trap 'echo "${0##*/}: interrupted" >&2; exit 130' INT
trap 'echo "${0##*/}: terminated" >&2; exit 143' TERM

common=(--scenario "$scenario" --steps "$steps" --tiles "$tiles" --quiet)
[[ -n "$seed" ]] && common+=(--seed "$seed")

# run LABEL ARGS...: one orchestrator run in the background (so signals reach the trap);
# prints its whole wall time in seconds to $TMP/LABEL.wall.
run_one() {
    local label="$1" rc=0 t0 t1
    shift
    echo "${0##*/}: $label run: orchestrator run $*" >&2
    t0="$(now_ns)"
    "$BIN/orchestrator" run "$@" </dev/null >"$TMP/$label.out" &
    ORCH_PID=$!
    wait "$ORCH_PID" || rc=$?
    ORCH_PID=""
    t1="$(now_ns)"
    echo "$(((t1 - t0) / 1000000))" >"$TMP/$label.wall_ms"
    if ((rc)); then
        cat "$TMP/$label.out"
        echo "${0##*/}: the $label run failed with status $rc" >&2
        exit "$rc"
    fi
}

run_one multi "${common[@]}" --run-name "$RUN_NAME" --out "$TMP/multi"
left="$(count_run_files "$RUN_NAME")"
((left)) && echo "${0##*/}: warning: $left iceoryx2 file(s) of run $RUN_NAME remain" >&2
run_one inproc "${common[@]}" --in-process --out "$TMP/inproc"

# Identity: every file but agents.json and summary.json byte for byte, summary.json
# without its runtime object.
diffs=()
while IFS= read -r f; do
    case "$f" in
        agents.json) continue ;;
        summary.json)
            python3 - "$TMP/multi/$f" "$TMP/inproc/$f" <<'EOF' || diffs+=("$f")
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
a.pop("runtime", None); b.pop("runtime", None)
sys.exit(0 if a == b else 1)
EOF
            ;;
        *) cmp -s "$TMP/multi/$f" "$TMP/inproc/$f" || diffs+=("$f") ;;
    esac
done < <( (cd "$TMP/multi" && find . -type f; cd "$TMP/inproc" && find . -type f) | sed 's|^\./||' | sort -u)

if ((${#diffs[@]})); then
    identical="NO: ${diffs[*]}"
else
    identical="yes ($(cd "$TMP/inproc" && find . -type f | wc -l) files; agents.json and summary.json runtime ignored)"
fi

python3 - "$TMP/multi/summary.json" "$TMP/inproc/summary.json" "$identical" \
    "$(cat "$TMP/multi.wall_ms")" "$(cat "$TMP/inproc.wall_ms")" <<'EOF'
import json, statistics, sys
m = json.load(open(sys.argv[1]))
i = json.load(open(sys.argv[2]))
mr, ir = m["runtime"], i["runtime"]
rss = [a["peak_rss_kib"] / 1024 for a in mr.get("agents", []) if a.get("peak_rss_kib") is not None]
ms, ips = mr["steps_per_s"], ir["steps_per_s"]
rows = [
    ("scenario", f"{m['scenario']} seed {m['seed']}, {m['steps']} steps, tiles {mr['tiles']}, {mr.get('processes', '?')} processes"),
    ("steps/s multi-process", f"{ms:.1f}  (run wall {int(sys.argv[4]) / 1000:.2f} s)"),
    ("steps/s in-process", f"{ips:.1f}  (run wall {int(sys.argv[5]) / 1000:.2f} s)"),
    ("ratio multi / in-process", f"{ms / ips:.3f}  (in-process is {ips / ms:.1f}x faster)" if ms and ips else "n/a"),
    ("messages per step", f"{mr.get('messages_per_step', 0):.1f}"),
    ("agent ctx switches per step", f"{mr.get('agent_context_switches_per_step', 0):.1f}"),
    ("peak RSS per agent (MiB)", f"max {max(rss):.1f}, median {statistics.median(rss):.1f}  ({len(rss)} agents)" if rss else "n/a"),
    ("shared memory", f"{mr.get('shm_bytes', 0) / 2**20:.1f} MiB in {mr.get('shm_files', 0)} files"),
    ("dropped messages", f"{mr.get('dropped_messages', 0)}"),
    ("run folders identical", sys.argv[3]),
]
w = max(len(k) for k, _ in rows)
for k, v in rows:
    print(f"{k:<{w}}  {v}")
EOF

if ((full)); then
    run_one full --scenario paper-100 --steps 10000 --in-process --quiet --out "$TMP/full"
    python3 - "$TMP/full/summary.json" "$(cat "$TMP/full.wall_ms")" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
rt = s["runtime"]
print(f"{'full paper-100, 10000 steps':<28}  in-process (tiles {rt['tiles']}): whole run {int(sys.argv[2]) / 1000:.2f} s wall, "
      f"stepping {rt['wall_clock_s']:.2f} s ({rt['steps_per_s']:.0f} steps/s)")
EOF
fi

[[ ${#diffs[@]} -eq 0 ]]
