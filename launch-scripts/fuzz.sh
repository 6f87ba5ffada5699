#!/usr/bin/env bash
# The long fuzz: libFuzzer (cargo fuzz, stable toolchain, `--sanitizer none`) on every
# decoder and reader, a fixed number of inputs per target, zero panics expected.
#   launch-scripts/fuzz.sh                      1,000,000 inputs to each of decode, scenario, folder
#   launch-scripts/fuzz.sh --runs 20000         a short run
#   launch-scripts/fuzz.sh --runs 0 decode      one target until stopped (Ctrl-C)
# Targets (fuzz/src/lib.rs): decode (msgs::decode, every message type), scenario (the TOML
# scenario parser and --param), folder (orchestrator/src/analysis/folder.rs readers).
# Installs cargo-fuzz into fuzz/tools/ if it is not on PATH. Prints one line per target:
# `fuzz <target>: <N> inputs, 0 panics`; a panic stops the run with the input saved under
# fuzz/artifacts/<target>/ (replay: cargo fuzz run -s none <target> <file>). Exits 1 then.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT/fuzz"
RUNS=1000000
TARGETS=()
while [ $# -gt 0 ]; do
    case "$1" in
        --runs) RUNS="$2"; shift 2 ;;
        -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
        -*) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
        *) TARGETS+=("$1"); shift ;;
    esac
done
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(decode scenario folder)
case "$RUNS" in ''|*[!0-9]*) echo "fuzz.sh: --runs $RUNS: expected a number" >&2; exit 2 ;; esac
for t in "${TARGETS[@]}"; do
    [ -f "fuzz_targets/$t.rs" ] || { echo "fuzz.sh: no target $t (decode, scenario, folder)" >&2; exit 2; }
done

CARGO_FUZZ_VERSION=0.13.2
export PATH="$ROOT/fuzz/tools/bin:$PATH"
if ! cargo fuzz --version 2>/dev/null | grep -q "$CARGO_FUZZ_VERSION"; then
    echo "fuzz.sh: installing cargo-fuzz $CARGO_FUZZ_VERSION into fuzz/tools" >&2
    cargo install --locked --root "$ROOT/fuzz/tools" cargo-fuzz --version "$CARGO_FUZZ_VERSION"
fi

# -s none: sanitizers need nightly, and safe Rust needs none to find panics; -a: debug
# assertions and overflow checks on, so an overflow is a finding, not a wrap.
FLAGS=(-s none -a)
# the folder target's scratch folders (fuzz/src/lib.rs `scratch`) go when the script ends
trap 'rm -rf /dev/shm/swarm-fuzz-* "${TMPDIR:-/tmp}"/swarm-fuzz-*' EXIT
cargo fuzz build "${FLAGS[@]}"
for t in "${TARGETS[@]}"; do
    mkdir -p "corpus/$t" "artifacts/$t"
    log="$(mktemp)"
    # -runs=0 means "until stopped" for this script (libFuzzer's -runs=-1)
    n=$RUNS; [ "$n" -eq 0 ] && n=-1
    # new inputs go to corpus/ (not committed); seeds/ holds a few valid files to start from
    seeds=(); [ -d "seeds/$t" ] && seeds=("seeds/$t")
    if ! cargo fuzz run "${FLAGS[@]}" "$t" "corpus/$t" "${seeds[@]}" -- -runs="$n" -max_len=4096 -timeout=10 -rss_limit_mb=4096 \
        -artifact_prefix="artifacts/$t/" -print_final_stats=1 >"$log" 2>&1; then
        tail -n 40 "$log" >&2
        echo "fuzz $t: FAILED (input saved under fuzz/artifacts/$t/)" >&2
        rm -f "$log"
        exit 1
    fi
    done_runs="$(grep -o 'Done [0-9]* runs' "$log" | grep -o '[0-9]*' | tail -n 1)"
    secs="$(grep -o 'in [0-9]* second' "$log" | grep -o '[0-9]*' | tail -n 1)"
    echo "fuzz $t: ${done_runs:-?} inputs in ${secs:-?} s, 0 panics (corpus fuzz/corpus/$t: $(ls "corpus/$t" | wc -l) files)"
    rm -f "$log"
done
