#!/usr/bin/env bash
# Table I before and after a calibration, made by the code (docs/calibration.md, section 8):
#   1. `colonsim calibrate` on the request: with --data CSV, the mouse large-intestine uniaxial
#      test (bench/calibration/make_measured_request.py builds the request from the CSV; the file
#      is not shipped, docs/calibration.md §8 says where to get it); with --request REQ.json, that
#      request; with neither, the he2019-like curve that
#      tests/verification/calibration/make_he2019_like_request.py writes (section 8). Its report is
#      kept as report.json;
#   2. `colonsim study he2019 --mesh coarse --workers N` with the base material (he2019), then
#      with `--material report.json` (the calibrated one), one after the other;
#   3. bench/calibration/table.py writes the markdown (per-run figures, Table I he2019 ->
#      calibrated beside the paper, the calibrated constants, the data, the binary's commit, the
#      CPU, the load average and each study's CPU time) to OUT and replaces the block between
#      `<!-- calibration-table:NAME:begin -->` and `<!-- calibration-table:NAME:end -->` in DOC
#      (docs/calibration.md). NAME and OUT: `measured` and docs/calibration_table.md with --data,
#      `he2019-like` and docs/calibration_table_he2019_like.md otherwise.
# Usage: bench/calibration/run.sh [--bin PATH] [--data CSV | --request REQ.json] [--work DIR]
#          [--out FILE] [--doc FILE|none] [--block NAME] [--workers N] [--end-time S]
#          [--betas "0 30 45"] [--scopes "UTC PDC SDC"]
#   --bin       the colonsim binary (build/bin/colonsim)
#   --data      the mouse large-intestine CSV (sample_data/intensive_large-1.csv of the source,
#               as it is: semicolons and decimal commas are read)
#   --work      keep the runs there (default: a temporary directory, removed at the end)
#   --base-from DIR  take the he2019 study from DIR (the --work of an earlier run: base/,
#               base.json, base.cpu) instead of running it again; the table says so. The he2019
#               runs do not depend on the calibration, so they need rerunning only when the solver
#               changed.
#   --end-time, --betas, --scopes: passed to both studies (quick checks; the doc's table is the
#               full study: none of them given)
# The full run is 18 coarse-mesh runs on one core with --workers 1 (the default here).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BIN="$ROOT/build/bin/colonsim"
REQUEST=""
DATA=""
WORK=""
OUT=""
BLOCK=""
DOC="$ROOT/docs/calibration.md"
WORKERS=1
BASE_FROM=""
STUDY_ARGS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) BIN="$2"; shift 2 ;;
    --request) REQUEST="$2"; shift 2 ;;
    --data) DATA="$2"; shift 2 ;;
    --block) BLOCK="$2"; shift 2 ;;
    --base-from) BASE_FROM="$2"; shift 2 ;;
    --work) WORK="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --doc) DOC="$2"; shift 2 ;;
    --workers) WORKERS="$2"; shift 2 ;;
    --end-time) STUDY_ARGS+=(--end-time "$2"); shift 2 ;;
    # shellcheck disable=SC2206  # a list of words on purpose
    --betas) STUDY_ARGS+=(--betas $2); shift 2 ;;
    # shellcheck disable=SC2206
    --scopes) STUDY_ARGS+=(--scopes $2); shift 2 ;;
    -h|--help) sed -n '2,28p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1 (see --help)" >&2; exit 2 ;;
  esac
done
KEEP=1
if [ -z "$WORK" ]; then WORK="$(mktemp -d)"; KEEP=0; fi
mkdir -p "$WORK"
cleanup() { [ "$KEEP" = 1 ] || rm -rf "$WORK"; }
trap cleanup EXIT
if [ -n "$DATA" ] && [ -n "$REQUEST" ]; then
  echo "give --data or --request, not both" >&2; exit 2
fi
if [ -n "$DATA" ]; then
  python3 "$ROOT/bench/calibration/make_measured_request.py" "$DATA" > "$WORK/request.json"
  REQUEST_NAME="the mouse large-intestine uniaxial test (github karinaurazova/Fit_models_and_predict_PINN_to_experimental_data_soft_tussie @ 930de0211655cbb1769d4affe3fcd87e5dc60b32, \`sample_data/intensive_large-1.csv\`, MIT licence; data file sha256 $(sha256sum "$DATA" | cut -c1-12)…; request by bench/calibration/make_measured_request.py: Time s, Strain %, Stress MPa)"
  : "${BLOCK:=measured}" "${OUT:=$ROOT/docs/calibration_table.md}"
elif [ -n "$REQUEST" ]; then
  cp "$REQUEST" "$WORK/request.json"
  REQUEST_NAME="$(basename "$REQUEST")"
  : "${BLOCK:=request}" "${OUT:=$ROOT/docs/calibration_table_request.md}"
else
  python3 "$ROOT/tests/verification/calibration/make_he2019_like_request.py" > "$WORK/request.json"
  REQUEST_NAME="tests/verification/calibration/make_he2019_like_request.py (he2019-like curve)"
  : "${BLOCK:=he2019-like}" "${OUT:=$ROOT/docs/calibration_table_he2019_like.md}"
fi
# Checked before any run: a missing block would fail only after the 18 runs.
if [ "$DOC" != none ] && ! grep -qF "<!-- calibration-table:$BLOCK:begin -->" "$DOC"; then
  echo "$DOC has no <!-- calibration-table:$BLOCK:begin --> block: give --block NAME or --doc none" >&2
  exit 2
fi
"$BIN" calibrate --request "$WORK/request.json" --json > "$WORK/report.json"
LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
T0="$(date -u +%Y-%m-%dT%H:%MZ)"
RUNS=(base calibrated)
BASE_NOTE=""
if [ -n "$BASE_FROM" ]; then
  for f in base base.json base.cpu; do
    [ -e "$BASE_FROM/$f" ] || { echo "--base-from $BASE_FROM: no $f" >&2; exit 2; }
    cp -r "$BASE_FROM/$f" "$WORK/"
  done
  RUNS=(calibrated)
  BASE_NOTE="the he2019 study taken from an earlier run ($(date -u -r "$BASE_FROM/base.json" +%Y-%m-%dT%H:%MZ))"
fi
for run in "${RUNS[@]}"; do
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
  --load "$LOAD_BEFORE / $LOAD_AFTER" --study-args "${STUDY_ARGS[*]:-}" --workers "$WORKERS" \
  --block "$BLOCK" --base-note "$BASE_NOTE"
echo "wrote $OUT" >&2
