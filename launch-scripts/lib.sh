# Shared helpers of the launch scripts. Source it, do not run it.
# Sets ROOT (the repository root) and BIN (target/release) and cds to ROOT.

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# SWARM_BIN: use the binaries in that folder as they are (tests point it at their own build).
BIN="${SWARM_BIN:-$ROOT/target/release}"
ORIG_PWD="$PWD"
cd "$ROOT"

die() {
    echo "${0##*/}: $*" >&2
    exit 1
}

usage_error() {
    echo "${0##*/}: $*" >&2
    echo "Try '${0##*/} --help'." >&2
    exit 2
}

# A path given on the command line, made absolute against the caller's working directory.
abs_path() {
    case "$1" in
        /*) printf '%s\n' "$1" ;;
        *) printf '%s\n' "$ORIG_PWD/$1" ;;
    esac
}

# Build the release binaries if one is missing or older than any source or manifest
# (`ensure_built gateway`: the gateway too, which the default build leaves out).
ensure_built() {
    local b why="" bins=(orchestrator place-agent uav-agent "$@") cargo_args=(--release)
    [[ -n "${SWARM_BIN:-}" ]] && return 0
    (($#)) && cargo_args+=(--workspace)
    for b in "${bins[@]}"; do
        if [[ ! -x "$BIN/$b" ]]; then
            why="no $BIN/$b yet (a first build takes minutes)"
            break
        fi
        if [[ -n "$(find msgs place-agent uav-agent orchestrator gateway vendor Cargo.toml Cargo.lock -type f \( -name '*.rs' -o -name '*.toml' -o -name '*.html' -o -name '*.js' -o -name '*.ttf' -o -name Cargo.lock \) -newer "$BIN/$b" -print -quit 2>/dev/null)" ]]; then
            why="sources newer than the binaries"
            break
        fi
    done
    if [[ -n "$why" ]]; then
        echo "${0##*/}: $why: cargo build ${cargo_args[*]}" >&2
        # cargo's own progress (on a terminal, its progress bar) goes to stderr
        cargo build "${cargo_args[@]}" || die "cargo build ${cargo_args[*]} failed"
        # cargo relinks only what changed (a test file changes no binary): mark them current
        for b in "${bins[@]}"; do touch "$BIN/$b"; done
    fi
}

# True if pid $1 is alive, not a zombie, and a child of this shell (guards against pid reuse).
alive_child() {
    local st rest
    local -a f
    st="$(cat "/proc/$1/stat" 2>/dev/null)" || return 1
    rest="${st##*) }" # fields after the command name: state ppid ...
    read -r -a f <<<"$rest"
    [[ "${f[0]}" != Z && "${f[1]}" == "$$" ]]
}

# Ask child $1 to stop (SIGTERM) and wait up to $2 seconds [5] for it to exit; whatever is
# left is SIGKILLed and reaped. Call it with 2>/dev/null, as kill_reap.
stop_child() {
    local pid="$1" secs="${2:-5}" i
    if alive_child "$pid"; then
        kill -TERM "$pid" 2>/dev/null || true
        for ((i = 0; i < secs * 20; i++)); do
            alive_child "$pid" || break
            sleep 0.05
        done
    fi
    kill_reap "$pid"
}

# Give child $1 up to $2 seconds [2] to exit by itself (a watcher ends within a second of
# its run's end), then SIGKILL and reap it. Call it with 2>/dev/null, as kill_reap.
await_child() {
    local pid="$1" secs="${2:-2}" i
    for ((i = 0; i < secs * 20; i++)); do
        alive_child "$pid" || break
        sleep 0.05
    done
    kill_reap "$pid"
}

# SIGKILL every pid given that is still a live child of ours, then reap them all.
# Call it with 2>/dev/null to silence bash's "Killed" job notices.
kill_reap() {
    local p
    for p in "$@"; do
        if alive_child "$p"; then kill -KILL "$p" || true; fi
    done
    for p in "$@"; do
        wait "$p" || true
    done
}

# This user's folder of runs (msgs::ipc::user_dir): the iceoryx2 roots and the run locks.
USER_DIR="/dev/shm/swarm-$(id -u)"

# Remove the iceoryx2 files of run $1 (only that run's, only this user's), then empty node
# folders. Call only when no process of that run is alive.
remove_run_files() {
    local name="$1"
    [[ "$name" =~ ^[A-Za-z0-9_-]+$ ]] || die "refusing to clean run name '$name'"
    find /dev/shm -maxdepth 1 -user "$(id -u)" -name "iox2_${name}_*" -delete 2>/dev/null || true
    if [[ -d "$USER_DIR" ]]; then
        find "$USER_DIR" -name "iox2_${name}_*" -delete 2>/dev/null || true
        # node folders, of host 0 (nodes/) and of the other hosts of a run over several (h*/nodes/)
        find "$USER_DIR" -mindepth 2 -maxdepth 3 -path '*nodes/*' -type d -empty -delete 2>/dev/null || true
    fi
}

# Count the leftover iceoryx2 files of run $1.
count_run_files() {
    local name="$1" n=0
    n=$(ls /dev/shm 2>/dev/null | grep -c "^iox2_${name}_" || true)
    if [[ -d "$USER_DIR" ]]; then
        n=$((n + $(find "$USER_DIR" -name "iox2_${name}_*" 2>/dev/null | wc -l)))
    fi
    echo "$n"
}

# Whether option $1 (e.g. --run-name) is among the other arguments, as `--opt` or `--opt=V`.
has_opt() {
    local o="$1" a
    shift
    for a in "$@"; do
        [[ "$a" == "$o" || "$a" == "$o="* ]] && return 0
    done
    return 1
}

now_ns() { date +%s%N; }

# A scenario argument: a preset name stays as it is; a file path is made absolute.
abs_path_if_file() {
    if [[ -f "$ORIG_PWD/$1" || "$1" == */* || "$1" == *.toml ]]; then abs_path "$1"; else printf '%s\n' "$1"; fi
}
