#!/usr/bin/env bash
# Sensitivity of Table I to the [ours] choices of docs/reproduction.md, The scenario: one
# `colonsim study he2019` per variant of VARIANTS (a JSON object: name -> job-spec merge patch),
# then a markdown summary.
# Usage: bench/sensitivity/run.sh OUT_DIR [MESH=coarse] [VARIANTS=bench/sensitivity/variants.json]
# Env: COLONSIM (binary, default build/bin/colonsim), WORKERS (default 2), STUDY_ARGS (more
# `colonsim study` options for every variant, e.g. "--betas 30 45 --replicas 3").
# The summary (OUT_DIR/summary.md) comes from the studies' table.json files alone
# (bench/sensitivity/summarize.sh OUT_DIR rebuilds it). A second call with the same arguments
# keeps every finished study and runs the rest; an OUT_DIR of another sweep is refused (exit 2).
# Exit 1 when some variant has no table.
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
  if [ -f "$dir/variant.txt" ]; then
    # Resume only the same sweep: same variant name, patch, mesh and study options.
    same=$(jq -n --arg name "$name" --arg was "$(cat "$dir/variant.txt")" \
      --argjson patch "$patch" --argjson set "$(cat "$dir/patch.json" 2>/dev/null || echo null)" \
      --arg mesh "$mesh" --arg wasmesh "$(cat "$dir/mesh.txt" 2>/dev/null)" \
      --arg args "${STUDY_ARGS:-}" --arg wasargs "$(cat "$dir/study_args.txt" 2>/dev/null)" \
      '$name == $was and $patch == $set and $mesh == $wasmesh and $args == $wasargs')
    if [ "$same" != true ]; then
      echo "run.sh: $dir holds another sweep's study ($(cat "$dir/variant.txt"), mesh" \
        "$(cat "$dir/mesh.txt" 2>/dev/null)); use a new OUT_DIR" >&2
      exit 2
    fi
    if jq -e '.rows | type == "array"' "$dir/table.json" >/dev/null 2>&1; then
      echo "[$((i + 1))/$n] $name: done before, kept" >&2
      continue
    fi
  fi
  echo "[$((i + 1))/$n] $name: $patch" >&2
  mkdir -p "$dir"
  printf '%s\n' "$name" > "$dir/variant.txt"
  printf '%s\n' "$patch" > "$dir/patch.json"
  printf '%s\n' "$mesh" > "$dir/mesh.txt"
  printf '%s' "${STUDY_ARGS:-}" > "$dir/study_args.txt"
  # A study whose runs fail still writes table.json (null cells); keep going.
  # shellcheck disable=SC2086  # STUDY_ARGS is a list of options
  "$bin" study he2019 --mesh "$mesh" --workers "$workers" --out "$dir" --set "$patch" ${STUDY_ARGS:-} \
    > "$dir/study.txt" 2> "$dir/study.err" || echo "  study exited $? (see $dir/study.err)" >&2
done
"$here/summarize.sh" "$out" > "$out/summary.md"
cat "$out/summary.md"
# Exit 1 when a variant has no table (rejected by the spec, or its study did not finish).
for ((i = 0; i < n; i++)); do
  [ -f "$out/$(printf '%02d' "$i")/table.json" ] || exit 1
done
