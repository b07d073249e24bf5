#!/usr/bin/env bash
# Table I before and after a calibration, made by the code (docs/calibration.md, section 8):
#   1. `colonsim calibrate` on REQUEST (default: the he2019-like curve that
#      tests/verification/calibration/make_he2019_like_request.py writes, the data section 8
#      describes), its report kept as report.json;
#   2. `colonsim study he2019 --mesh coarse --workers N` with the base material (he2019), then
#      with `--material report.json` (the calibrated one), one after the other;
#   3. bench/calibration/table.py writes the markdown (per-run figures, Table I he2019 ->
#      calibrated beside the paper, the calibrated constants, the binary's commit, the CPU, the
#      load average and each study's CPU time) to OUT (docs/calibration_table.md) and replaces
#      the block between `<!-- calibration-table:begin -->` and `<!-- calibration-table:end -->`
#      in DOC (docs/calibration.md).
# Usage: bench/calibration/run.sh [--bin PATH] [--request REQ.json] [--work DIR] [--out FILE]
#          [--doc FILE|none] [--workers N] [--end-time S] [--betas "0 30 45"] [--scopes "UTC PDC SDC"]
#   --bin       the colonsim binary (build/bin/colonsim)
#   --work      keep the runs there (default: a temporary directory, removed at the end)
#   --end-time, --betas, --scopes: passed to both studies (quick checks; the doc's table is the
#               full study: none of them given)
# The full run is 18 coarse-mesh runs on one core with --workers 1 (the default here).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BIN="$ROOT/build/bin/colonsim"
REQUEST=""
WORK=""
OUT="$ROOT/docs/calibration_table.md"
DOC="$ROOT/docs/calibration.md"
WORKERS=1
STUDY_ARGS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) BIN="$2"; shift 2 ;;
    --request) REQUEST="$2"; shift 2 ;;
    --work) WORK="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --doc) DOC="$2"; shift 2 ;;
    --workers) WORKERS="$2"; shift 2 ;;
    --end-time) STUDY_ARGS+=(--end-time "$2"); shift 2 ;;
    # shellcheck disable=SC2206  # a list of words on purpose
    --betas) STUDY_ARGS+=(--betas $2); shift 2 ;;
    # shellcheck disable=SC2206
    --scopes) STUDY_ARGS+=(--scopes $2); shift 2 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1 (see --help)" >&2; exit 2 ;;
  esac
done
KEEP=1
if [ -z "$WORK" ]; then WORK="$(mktemp -d)"; KEEP=0; fi
mkdir -p "$WORK"
cleanup() { [ "$KEEP" = 1 ] || rm -rf "$WORK"; }
trap cleanup EXIT
if [ -z "$REQUEST" ]; then
  python3 "$ROOT/tests/verification/calibration/make_he2019_like_request.py" > "$WORK/request.json"
  REQUEST_NAME="tests/verification/calibration/make_he2019_like_request.py (he2019-like curve)"
else
  cp "$REQUEST" "$WORK/request.json"
  REQUEST_NAME="$(basename "$REQUEST")"
fi
"$BIN" calibrate --request "$WORK/request.json" --json > "$WORK/report.json"
LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
T0="$(date -u +%Y-%m-%dT%H:%MZ)"
for run in base calibrated; do
  args=(study he2019 --mesh coarse --workers "$WORKERS" --out "$WORK/$run" --json "${STUDY_ARGS[@]}")
  [ "$run" = calibrated ] && args+=(--material "$WORK/report.json")
  # Exit 3 is "every run succeeded but one warned" (--strict only), 0 otherwise: anything else
  # is a failed study.
  /usr/bin/env time -f '%U %S' -o "$WORK/$run.cpu" "$BIN" "${args[@]}" \
    > "$WORK/$run.json" 2> "$WORK/$run.log" || { tail -20 "$WORK/$run.log" >&2; exit 1; }
done
T1="$(date -u +%Y-%m-%dT%H:%MZ)"
LOAD_AFTER="$(cut -d' ' -f1-3 /proc/loadavg)"
CPU="$(awk -F': ' '/^model name/{print $2; exit}' /proc/cpuinfo)"
python3 "$ROOT/bench/calibration/table.py" --work "$WORK" --out "$OUT" --doc "$DOC" \
  --version "$("$BIN" --version)" --request "$REQUEST_NAME" \
  --machine "$CPU, $(nproc) cores" --when "$T0 to $T1" \
  --load "$LOAD_BEFORE / $LOAD_AFTER" --study-args "${STUDY_ARGS[*]:-}" --workers "$WORKERS"
echo "wrote $OUT" >&2
