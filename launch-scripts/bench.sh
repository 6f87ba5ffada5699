#!/usr/bin/env bash
# The multi-process run against the in-process reference: `orchestrator bench` (median of
# --runs multi-process runs per case; steps/s, wake-ups, messages, memory, shared memory,
# healed wake-ups, identity of the folders). Builds the release binaries if needed.
#   launch-scripts/bench.sh                       paper-100 on 4x4 tiles, 2000 steps, 3 runs
#   launch-scripts/bench.sh --suite               the three cases with targets
#   launch-scripts/bench.sh --scale               swarm-200 on 2x2, 4x4, 8x8, each run against its own wake-up ceiling, the 8x8 CPU budget
#   launch-scripts/bench.sh --scenario paper-50 --tiles 2x2 --steps 3000 --runs 5
#   launch-scripts/bench.sh --compare-sched --runs 5   one case under each scheduling policy
# Every option is the orchestrator's: see `target/release/orchestrator bench --help`.
# Exits 1 if a multi-process folder differs from the in-process one, 2 for bad input.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT
# --hosts needs the gateway, which the default build leaves out
case " $* " in
    *" --hosts"*) ensure_built gateway ;;
    *) ensure_built ;;
esac
case " $* " in
    *" --scale "*)
        out=$(mktemp)
        trap 'rm -f "$out"' EXIT
        # The same processes and wake-ups per step with no model: the fastest any run of
        # these sizes can be on this machine (msgs/examples/wake_ceiling.rs); `ports` also
        # sends a step's data over the run's own iceoryx2 services, at swarm-200's sizes.
        cargo build --release -p msgs --features ipc --example wake_ceiling || die "building the wake_ceiling example failed"
        ceiling="$ROOT/target/release/examples/wake_ceiling"
        # each multi-process run is followed by its own ceiling with ports (same minute of
        # the machine): the run / ceiling table is the median of those pairs
        "$BIN/orchestrator" bench "$@" --ceiling "$ceiling" | tee "$out"
        echo
        echo "wake-up ceiling (no model; 100 UAVs, 2000 steps), without payloads, then with ports:"
        for t in 2x2 4x4 8x8; do
            for mode in "" ports; do
                printf '%s %-5s  ' "$t" "$mode"
                # shellcheck disable=SC2086 # an empty mode is no argument
                line=$("$ceiling" "$t" 100 2000 $mode | sed -n '2,4p' | tr -s ' ' | paste -sd';')
                echo "$line"
                if [ "$t $mode" = "8x8 ports" ]; then ports8=$line; fi
            done
        done
        # No run is faster than its own wake-ups and payloads plus its model: the 8x8 target
        # (200 steps/s) against this machine's CPU budget, from the ceiling with ports (CPU a
        # step, no model) and the in-process 8x8 case above (the model alone, warm).
        inproc=$(grep 'steps/s in-process' "$out" | tail -1 | awk '{print $3}')
        ports_us=$(echo "$ports8" | sed -n 's/.*CPU per step \([0-9]*\) us.*/\1/p')
        if [ -n "$inproc" ] && [ -n "$ports_us" ]; then
            awk -v cpus="$(nproc)" -v p="$ports_us" -v i="$inproc" 'BEGIN {
                budget = cpus * 1000 / 200; t = p / 1000; m = 1000 / i; left = budget - t - m
                printf "8x8 at 200 steps/s: %d CPUs give %.1f ms of CPU a step; the transport alone takes %.1f, the model alone %.1f: ", cpus, budget, t, m
                if (left > 0) printf "%.1f ms left for all the agents\047 other work\n", left
                else print "beyond this machine before any of the agents\047 other work"
            }'
        fi
        ;;
    # The runs end their own agents and remove their iceoryx2 files; exec keeps signals direct.
    *) exec "$BIN/orchestrator" bench "$@" ;;
esac
