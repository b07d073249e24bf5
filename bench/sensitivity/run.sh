#!/usr/bin/env bash
# Sensitivity of Table I to the [ours] choices of scenario.md: one `colonsim study he2019` per
# variant of VARIANTS (a JSON object: name -> job-spec merge patch), then a markdown summary.
# Usage: bench/sensitivity/run.sh OUT_DIR [MESH=coarse] [VARIANTS=bench/sensitivity/variants.json]
# Env: COLONSIM (binary, default build/bin/colonsim), WORKERS (default 2), STUDY_ARGS (more
# `colonsim study` options for every variant, e.g. "--betas 30 45 --replicas 3").
# The summary (OUT_DIR/summary.md) comes from the studies' table.json files alone
# (bench/sensitivity/summarize.sh OUT_DIR rebuilds it), so a cut-off sweep resumes where it was.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:?usage: run.sh OUT_DIR [MESH] [VARIANTS]}"
mesh="${2:-coarse}"
variants="${3:-$here/variants.json}"
bin="${COLONSIM:-$here/../../build/bin/colonsim}"
workers="${WORKERS:-2}"
[ -x "$bin" ] || { echo "run.sh: no colonsim binary at $bin (set COLONSIM)" >&2; exit 2; }
jq -e 'type == "object"' "$variants" >/dev/null || { echo "run.sh: $variants is not a JSON object" >&2; exit 2; }
mkdir -p "$out"
n=$(jq 'length' "$variants")
for ((i = 0; i < n; i++)); do
  name=$(jq -r "keys_unsorted[$i]" "$variants")
  patch=$(jq -c --arg k "$name" '.[$k]' "$variants")
  dir="$out/$(printf '%02d' "$i")"
  if [ -f "$dir/table.json" ]; then
    echo "[$((i + 1))/$n] $name: done before, kept" >&2
    continue
  fi
  echo "[$((i + 1))/$n] $name: $patch" >&2
  mkdir -p "$dir"
  printf '%s\n' "$name" > "$dir/variant.txt"
  # A study whose runs fail still writes table.json (null cells); keep going.
  # shellcheck disable=SC2086  # STUDY_ARGS is a list of options
  "$bin" study he2019 --mesh "$mesh" --workers "$workers" --out "$dir" --set "$patch" ${STUDY_ARGS:-} \
    > "$dir/study.txt" 2> "$dir/study.err" || echo "  study exited $? (see $dir/study.err)" >&2
done
"$here/summarize.sh" "$out" > "$out/summary.md"
cat "$out/summary.md"
