#!/usr/bin/env bash
# The table writer of bench/calibration/run.sh (bench/calibration/table.py) on a small made-up
# work directory (one β, two scopes, each run's result.json and each study's Table I rows as
# `colonsim study --json` writes them): the per-run and Table I rows carry the inputs' numbers
# in order (he2019 -> calibrated), the doc's marked block is replaced and the rest of the doc
# kept, a run that warned is listed, and a missing calibrated run or a doc without the markers
# fails (exit 1). The colonsim binary ($1) is not used: the full run is 18 solver runs.
set -euo pipefail
SRC="$(cd "$(dirname "$0")/../.." && pwd)"
W="$(mktemp -d)"
trap 'rm -rf "$W"' EXIT
python3 - "$W" <<'PY'
import json, os, sys
w = sys.argv[1]
json.dump({"selected_effect": "strain_stiffening", "selected_effects": ["strain_stiffening"],
           "error_before_pa": 1592.9, "error_after_pa": 604.1, "improvement_factor": 2.637,
           "material": {"model": "mooney-rivlin-3", "c10_pa": 16903.1, "c01_pa": 25468.6,
                        "c11_pa": 183730.6, "k1_pa": 62373.0, "k2": 0.09799, "jm": 0.0,
                        "density_kg_m3": 1040.0, "stiffening_form": "exponential"}},
          open(os.path.join(w, "report.json"), "w"))
runs = {"base": {"UTC": 13.531, "SDC": 23.274}, "calibrated": {"UTC": 13.304, "SDC": 28.791}}
for run, final in runs.items():
    for scope, mm in final.items():
        d = os.path.join(w, run, f"{scope}_beta30")
        os.makedirs(d)
        warnings = [{"code": "not_settled", "message": "m"}] if (run, scope) == ("calibrated", "SDC") else []
        json.dump({"final_deformation_mm": mm, "final_lateral_deformation_mm": mm - 0.5,
                   "peak_wall_stretch": 1.0901 if scope == "UTC" else 1.1854,
                   "peak_insertion_force_n": 8.66, "energy_balance_error": 0.0048,
                   "warnings": warnings}, open(os.path.join(d, "result.json"), "w"))
    json.dump({"rows": [{"beta_deg": 30.0, "final_deformation_mm": final,
                         "difference_mm": {"UTC": final["UTC"] - final["SDC"]},
                         "paper_difference_mm": {"UTC": -16.7}}]},
              open(os.path.join(w, run + ".json"), "w"))
    open(os.path.join(w, run + ".cpu"), "w").write("120.4 1.2\n")
PY
printf 'before\n<!-- calibration-table:begin -->\nstale\n<!-- calibration-table:end -->\nafter\n' > "$W/doc.md"
python3 "$SRC/bench/calibration/table.py" --work "$W" --out "$W/table.md" --doc "$W/doc.md" \
  --version "colonsim 0.1.0 (abc)" --request "req" --machine "AMD EPYC, 2 cores" --when "t" \
  --load "1 / 2" --workers 1
expect() {  # FILE TEXT: the line is in FILE
  grep -qF -- "$2" "$1" || { echo "FAIL: '$2' not in $1:" >&2; cat "$1" >&2; exit 1; }
}
expect "$W/table.md" "| UTC 30° | 13.53 → 13.30 | 13.03 → 12.80 | 1.090 → 1.090 | 8.7 → 8.7 | 0.48 % → 0.48 % |"
expect "$W/table.md" "| SDC 30° | 23.27 → 28.79 |"
expect "$W/table.md" "| 30° | -9.74 → -15.49 | – → – | -16.7 | – |"
expect "$W/table.md" "C10 = 16.9 kPa, C01 = 25.47 kPa, C11 = 183.7 kPa, k1 = 62.37 kPa, k2 = 0.09799 (exponential)"
expect "$W/table.md" "error 1.59 kPa → 0.604 kPa (×2.64)"
expect "$W/table.md" "CPU time 122 s (he2019) and 122 s (calibrated)"
expect "$W/table.md" "Runs that warned: SDC 30° calibrated: not_settled."
[ "$(head -1 "$W/doc.md")" = before ] && [ "$(tail -1 "$W/doc.md")" = after ] \
  || { echo "FAIL: the doc outside the block changed" >&2; cat "$W/doc.md" >&2; exit 1; }
! grep -q stale "$W/doc.md" || { echo "FAIL: the doc's old block is still there" >&2; exit 1; }
expect "$W/doc.md" "| UTC 30° | 13.53 → 13.30 |"
# A named block (--block measured) replaces its own markers only, and leaves the unnamed block.
printf 'a\n<!-- calibration-table:measured:begin -->\nold\n<!-- calibration-table:measured:end -->\n<!-- calibration-table:begin -->\nkeep\n<!-- calibration-table:end -->\n' > "$W/two.md"
python3 "$SRC/bench/calibration/table.py" --work "$W" --out "$W/t4.md" --doc "$W/two.md" \
  --block measured --workers 1
expect "$W/two.md" "| UTC 30° | 13.53 → 13.30 |"
grep -q keep "$W/two.md" && ! grep -q old "$W/two.md" \
  || { echo "FAIL: --block measured did not replace exactly its block" >&2; cat "$W/two.md" >&2; exit 1; }
# A doc without the markers, and a calibrated run missing: exit 1, nothing written.
echo "no markers" > "$W/plain.md"
if python3 "$SRC/bench/calibration/table.py" --work "$W" --out "$W/t2.md" --doc "$W/plain.md" 2>/dev/null; then
  echo "FAIL: a doc without the markers was accepted" >&2; exit 1
fi
rm -r "$W/calibrated/SDC_beta30"
if python3 "$SRC/bench/calibration/table.py" --work "$W" --out "$W/t3.md" --doc none 2>/dev/null; then
  echo "FAIL: a missing calibrated run was accepted" >&2; exit 1
fi
[ ! -e "$W/t2.md" ] && [ ! -e "$W/t3.md" ] || { echo "FAIL: a failed run wrote a table" >&2; exit 1; }
echo "ok: bench/calibration/table.py writes the runs and Table I, replaces the doc's (named) block, refuses bad input"
