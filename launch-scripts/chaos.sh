#!/usr/bin/env bash
# Run a scenario multi-process while a randomly chosen place agent or UAV is SIGKILLed every
# N steps, then the same scenario uninterrupted (in-process, the reference), and compare the
# two run folders. Prints the kills, each recovery time, and whether the folders are identical.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT

usage() {
    cat <<EOF2
Usage: ${0##*/} [--scenario S] [--seed N] [--steps N] [--tiles AxB] [--dump-fields L] --every N [--chaos-seed S] [--keep]

Kills one random agent (place agent or UAV) every N recorded steps of a multi-process run
(the orchestrator does the killing, so it hits agents at any moment of a step), then runs the
same scenario in-process and compares every file of the two run folders, the fault events
of events.jsonl, agents.json and summary.json's runtime figures aside.
Exits 0 if identical, 1 if not, 2 on bad input.
EOF2
}

scenario=paper-50 seed=1 steps="" tiles=2x2 every="" chaos_seed=1 dump="" keep=0
while (($#)); do
    case "$1" in
        -h | --help) usage; exit 0 ;;
        --scenario) scenario="$2"; shift 2 ;;
        --seed) seed="$2"; shift 2 ;;
        --steps) steps="$2"; shift 2 ;;
        --tiles) tiles="$2"; shift 2 ;;
        --dump-fields) dump="$2"; shift 2 ;;
        --every) every="$2"; shift 2 ;;
        --chaos-seed) chaos_seed="$2"; shift 2 ;;
        --keep) keep=1; shift ;;
        *) usage_error "unknown option '$1'" ;;
    esac
done
[[ "$every" =~ ^[1-9][0-9]*$ ]] || usage_error "--every N is required (a positive number of steps), got '${every}'"
ensure_built

TMP="$(mktemp -d "${TMPDIR:-/tmp}/swarm-chaos.XXXXXX")"
name="chaos$$_${seed}"
cleanup() {
    remove_run_files "$name" 2>/dev/null || true
    ((keep)) || rm -rf "$TMP"
}
trap cleanup EXIT
args=(--scenario "$(abs_path_if_file "$scenario")" --seed "$seed" --quiet)
[[ -n "$steps" ]] && args+=(--steps "$steps")
[[ -n "$dump" ]] && args+=(--dump-fields "$dump")

set +e
"$BIN/orchestrator" run "${args[@]}" --tiles "$tiles" --run-name "$name" --chaos-every "$every" --chaos-seed "$chaos_seed" --out "$TMP/chaos" 2>"$TMP/chaos.log"
st=$?
set -e
if ((st != 0)); then
    tail -5 "$TMP/chaos.log" >&2
    exit "$st"
fi
"$BIN/orchestrator" run "${args[@]}" --in-process --out "$TMP/reference" >/dev/null

python3 - "$TMP/chaos" "$TMP/reference" <<'PY'
import json, os, statistics, sys
a, b = sys.argv[1], sys.argv[2]
def files(d):
    out = []
    for root, _, fs in os.walk(d):
        for f in fs:
            out.append(os.path.relpath(os.path.join(root, f), d))
    return sorted(f for f in out if f != "agents.json")
fa, fb = files(a), files(b)
diff = sorted(set(fa) ^ set(fb))
for f in sorted(set(fa) & set(fb)):
    x, y = open(os.path.join(a, f), "rb").read(), open(os.path.join(b, f), "rb").read()
    if f == "summary.json":
        jx, jy = json.loads(x), json.loads(y)
        jx.pop("runtime"); jy.pop("runtime")
        same = jx == jy
    elif f == "events.jsonl":
        model = lambda v: [l for l in v.decode().splitlines() if '"event":"agent_' not in l]
        same = model(x) == model(y)
    else:
        same = x == y
    if not same:
        diff.append(f)
rt = json.load(open(os.path.join(a, "summary.json")))["runtime"]
faults = [json.loads(l) for l in open(os.path.join(a, "events.jsonl")) if '"event":"agent_' in l]
rec = rt.get("recovery_ms", [])
print(f"kills                 {rt.get('chaos_kills', 0)} (deaths seen {sum(1 for e in faults if e['event'] == 'agent_died')}, restarts {rt.get('restarts', 0)})")
det = rt.get("detection_ms", [])
if det:
    print(f"kill -> detection (ms) median {statistics.median(det):.0f}, worst {max(det):.0f}")
if rec:
    print(f"detection -> resumed  median {statistics.median(rec):.0f} ms, worst {max(rec):.0f} ms, all {[round(r) for r in rec]}")
print(f"multi-process steps/s {rt['steps_per_s']:.0f} with the kills")
print(f"run folders identical {'yes' if not diff else 'NO: ' + ', '.join(diff)} ({len(fb)} files compared)")
sys.exit(1 if diff else 0)
PY
