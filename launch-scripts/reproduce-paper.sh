#!/usr/bin/env bash
# Reproduce the paper's experiments (Figs. 4-7, 9, 10 and the robustness claim of Section
# 4.3.3) on the multi-process system, then write REPORT.md with 'orchestrator report'.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh" # sets ROOT, BIN; cds to ROOT

usage() {
    cat <<EOF
Usage: ${0##*/} [OPTIONS]

Runs every experiment of the paper, each run in its own folder under DIR, then
'orchestrator report DIR' writes DIR/REPORT.md and DIR/figures/. Every process a run
starts is ended when it finishes, fails or this script is interrupted.

  paper-50/pheromone/seed-N    paper-50, the swarm, seeds 1..S          Figs. 4a, 5a, 6a
  paper-50/exhaustive/seed-1   the baseline (it draws no random numbers:
                               every seed gives the same run)           Fig. 6a
  paper-100/...                the same on paper-100                     Figs. 4b, 5b, 6b
  fig7/                        paper-50 seed 1 again, with its fields dumped at the
                               step all targets are first found and at a step with
                               revisit signals on ('orchestrator fig7-steps')  Fig. 7
  robustness/<s>-lose-K/       paper-50, the last K = 1, 2, 3 UAVs lost after step
                               --lose-at, swarm (seeds 1..S) and baseline      Section 4.3.3
  nav-100/{vector,scalar}/     navigation with either leader, seeds 1..S      Figs. 9, 10
  nav-study/                   'orchestrator nav-study', 8 map kinds x 5 models x 2S seeds,
                               in-process: where vector pheromones beat scalar

Options:
  --seeds S         seeds 1..S of every experiment                      [10]
  --in-process      run each scenario in one process (same folders, faster)
  --out DIR         results folder                          [runs/reproduce-paper]
  --steps-100 N     steps of the paper-100 runs (the paper's Nc)        [10000]
  --lose-at STEP    robustness: the step after which UAVs are lost      [50]
  --tiles AxB       tiling of the multi-process runs                    [2x2]
  --force           replace the results of an earlier reproduction in DIR
  -h, --help        this text

Takes about 5 minutes with the defaults on a 2-core machine (76 runs), under a
minute with --in-process. Exits 0 when the report is written, 1 if a run fails
(its log is in DIR/logs/), 2 on bad options.
EOF
}

seeds=10 in_process=0 out="$ROOT/runs/reproduce-paper" steps100=10000 lose_at=50 tiles=2x2 force=0
while (($#)); do
    opt="$1" val="" has_eq=0
    if [[ "$opt" == --*=* ]]; then
        val="${opt#*=}" opt="${opt%%=*}" has_eq=1
    fi
    case "$opt" in
        -h | --help) usage; exit 0 ;;
        --in-process | --force)
            ((has_eq)) && usage_error "option $opt takes no value"
            [[ "$opt" == --force ]] && force=1 || in_process=1
            shift; continue ;;
        --seeds | --out | --steps-100 | --lose-at | --tiles)
            if ((!has_eq)); then
                (($# >= 2)) || usage_error "option $opt needs a value"
                val="$2"; shift
            fi
            shift ;;
        *) usage_error "unknown option '$1'" ;;
    esac
    case "$opt" in
        --seeds) seeds="$val" ;;
        --out) out="$(abs_path "$val")" ;;
        --steps-100) steps100="$val" ;;
        --lose-at) lose_at="$val" ;;
        --tiles) tiles="$val" ;;
    esac
done
[[ "$seeds" =~ ^[1-9][0-9]*$ ]] || usage_error "--seeds wants a positive number, not '$seeds'"
[[ "$steps100" =~ ^[1-9][0-9]*$ ]] || usage_error "--steps-100 wants a positive number, not '$steps100'"
[[ "$lose_at" =~ ^[1-9][0-9]*$ ]] || usage_error "--lose-at wants a positive number, not '$lose_at'"
[[ "$tiles" =~ ^[1-9][0-9]*[xX][1-9][0-9]*$ ]] || usage_error "--tiles wants AxB, not '$tiles'"

EXPERIMENTS=(paper-50 paper-100 fig7 robustness nav-100 nav-study figures logs REPORT.md)
if [[ -e "$out" ]]; then
    [[ -d "$out" ]] || usage_error "--out $out exists and is not a folder"
    for e in "${EXPERIMENTS[@]}"; do
        if [[ -e "$out/$e" ]]; then
            ((force)) || die "$out already holds results ($e); pass --force to replace them"
            rm -rf "${out:?}/$e"
        fi
    done
fi
mkdir -p "$out/logs"

ensure_built

CUR_PID="" CUR_NAME=""
# Stop the run in progress (SIGTERM lets the orchestrator end its agents; SIGKILL after 5 s,
# then the agents see their orchestrator gone and exit), and remove its iceoryx2 files.
cleanup() {
    if [[ -n "$CUR_PID" ]] && alive_child "$CUR_PID"; then
        stop_child "$CUR_PID" 5 2>/dev/null
        sleep 1.5 # the agents of a killed orchestrator exit within a second
    fi
    CUR_PID=""
    if [[ -n "$CUR_NAME" ]]; then
        remove_run_files "$CUR_NAME"
        CUR_NAME=""
    fi
}
trap cleanup EXIT
trap 'echo "${0##*/}: interrupted" >&2; exit 130' INT
trap 'echo "${0##*/}: terminated" >&2; exit 143' TERM

# The plan is the orchestrator's (orchestrator/src/paper.rs), the one 'orchestrator report'
# reads back: LABEL<TAB>FOLDER<TAB>ARGS, one run a line.
plan="$("$BIN/orchestrator" paper-plan --seeds "$seeds" --steps-100 "$steps100" --lose-at "$lose_at")" ||
    die "orchestrator paper-plan failed"
total="$(wc -l <<<"$plan")"
done_runs=0
started_all="$(now_ns)"

# run_one LABEL FOLDER ARGS...: one 'orchestrator run' into $out/FOLDER, logged to $out/logs/.
run_one() {
    local label="$1" folder="$2"
    shift 2
    local log="$out/logs/${folder//\//_}.log" rc=0 t0
    local args=(run --quiet --out "$out/$folder" "$@")
    if ((in_process)); then
        args+=(--in-process)
    else
        CUR_NAME="rp$$_${done_runs}"
        args+=(--tiles "$tiles" --run-name "$CUR_NAME")
    fi
    t0="$(now_ns)"
    "$BIN/orchestrator" "${args[@]}" </dev/null >"$log" 2>&1 &
    CUR_PID=$!
    wait "$CUR_PID" || rc=$?
    CUR_PID=""
    if [[ -n "$CUR_NAME" ]]; then
        remove_run_files "$CUR_NAME"
        CUR_NAME=""
    fi
    if ((rc != 0)); then
        tail -n 5 "$log" >&2
        die "$label failed with status $rc (log: $log)"
    fi
    done_runs=$((done_runs + 1))
    printf '[%2d/%d] %-44s %6.1f s\n' "$done_runs" "$total" "$label" "$(($(now_ns) - t0))e-9" >&2
}

mode="multi-process, tiles $tiles"
((in_process)) && mode="in-process"
echo "${0##*/}: $total runs ($mode), $seeds seeds -> $out" >&2

while IFS=$'\t' read -r label folder argline; do
    read -r -a a <<<"$argline"
    for i in "${!a[@]}"; do
        if [[ "${a[$i]}" == @fig7-steps:* ]]; then # the steps of Fig. 7, from a run before
            a[i]="$("$BIN/orchestrator" fig7-steps "$out/${a[$i]#@fig7-steps:}")" || die "cannot pick the steps of Fig. 7"
            label="$label at ${a[$i]}"
        fi
    done
    run_one "$label" "$folder" "${a[@]}"
done <<<"$plan"

echo "nav-study: 8 map kinds x 5 models x $((2 * seeds)) seeds, both leaders, in-process" >&2
"$BIN/orchestrator" nav-study --seeds "$((2 * seeds))" --out "$out/nav-study" >"$out/logs/nav-study.log" 2>&1 ||
    die "orchestrator nav-study failed (see $out/logs/nav-study.log)"

"$BIN/orchestrator" report "$out" >/dev/null || die "orchestrator report $out failed"
printf '%s: %d runs in %.0f s; report: %s\n' "${0##*/}" "$done_runs" "$(($(now_ns) - started_all))e-9" "$out/REPORT.md" >&2
