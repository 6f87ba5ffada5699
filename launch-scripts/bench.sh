#!/usr/bin/env bash
# The multi-process run against the in-process reference: `orchestrator bench` (median of
# --runs multi-process runs per case; steps/s, wake-ups, messages, memory, shared memory,
# healed wake-ups, identity of the folders). Builds the release binaries if needed.
#   launch-scripts/bench.sh                       paper-100 on 4x4 tiles, 2000 steps, 3 runs
#   launch-scripts/bench.sh --suite               the three cases with targets
#   launch-scripts/bench.sh --scale               swarm-200 on 2x2, 4x4, 8x8, then the wake-up ceiling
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
        "$BIN/orchestrator" bench "$@"
        # The same processes and wake-ups per step with no model: the fastest any run of
        # these sizes can be on this machine (msgs/examples/wake_ceiling.rs); `ports` also
        # sends a step's data over the run's own iceoryx2 services, at swarm-200's sizes.
        cargo build --release -q -p msgs --features ipc --example wake_ceiling || die "building the wake_ceiling example failed"
        echo
        echo "wake-up ceiling (no model; 100 UAVs, 2000 steps), without payloads, then with ports:"
        for t in 2x2 4x4 8x8; do
            for mode in "" ports; do
                printf '%s %-5s  ' "$t" "$mode"
                # shellcheck disable=SC2086 # an empty mode is no argument
                "$ROOT/target/release/examples/wake_ceiling" "$t" 100 2000 $mode | sed -n '2,4p' | tr -s ' ' | paste -sd';'
            done
        done
        ;;
    # The runs end their own agents and remove their iceoryx2 files; exec keeps signals direct.
    *) exec "$BIN/orchestrator" bench "$@" ;;
esac
