#!/usr/bin/env bash
# Markdown summary of a sensitivity sweep (bench/sensitivity/run.sh): per variant, SC − SDC at
# 30° and 45° (UTC / PDC, mm) for the settled final, the drive stop and the run maximum; the
# trend verdict (docs/reproduction.md, The scenario) of each observable (jobs::trend_criteria,
# with the failed criteria);
# where each 45° tip is at the drive stop and at the end (centre-line arc length, mm);
# and the run checks (worst penetration, balance error, smallest fraction of time with
# R_tot < 0.1, largest final range), from each study's table.json.
set -euo pipefail
out="${1:?usage: summarize.sh OUT_DIR}"
echo "| variant | final 30° | final 45° | drive stop 30° | drive stop 45° | max 30° | max 45° | trend: final / drive stop / max | 45° tip s mm, stop → end (UTC / PDC / SDC) | worst pen. mm | worst balance | min t(R<0.1) | max final range mm | wall s | failed runs |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for dir in "$out"/*/; do
  if [ ! -f "$dir/table.json" ]; then
    why=$(grep -m1 -E '^--|error' "$dir/study.err" 2>/dev/null | tr '|' '/' || true)
    echo "| $(cat "$dir/variant.txt" 2>/dev/null || basename "$dir") | no table.json: ${why:-not run or cut off} |"
    continue
  fi
  name="$(cat "$dir/variant.txt" 2>/dev/null || basename "$dir")"
  jq -r --arg name "$name" '
    def f: if . == null then "–"
      else (. * 10 | round) as $n
        | (if $n == 0 then "0.0" else ($n / 10 | tostring) end)
        | if test("\\.") then . else . + ".0" end end;
    def cell($b; $k): ([.rows[] | select(.beta_deg == $b) | .[$k]] | first) as $d
      | if $d == null then "–" else "\($d.UTC | f) / \($d.PDC | f)" end;
    # $x rounded to 1 / $scale (percentages: $scale 10000 = 0.01 % of a fraction).
    def num($scale; $unit): if . == null then "–"
      elif $unit == " %" then (. * $scale | round / ($scale / 100) | tostring) + $unit
      else (. * $scale | round / $scale | tostring) + $unit end;
    def verdict($o): .trend.observables[$o] as $t
      | if $t == null then "–"
        elif $t.holds == true then "yes"
        elif $t.holds == null then "n/a"
        else "no (" + ([$t.criteria[] | select(.holds == false) | .id + (if (.scope // "") != "" then ":" + .scope else "" end)] | join(", ")) + ")" end;
    # Where the 45° tip is (centre-line mm from the ascending end) at the drive stop and the end.
    def tip($s): ([.runs[] | select(.scope == $s and .beta_deg == 45) | .result // empty] | first) as $x
      | if $x == null or $x.final_tip_arc_length_mm == null then "–"
        else "\($x.drive_stop_tip_arc_length_mm // null | if . == null then "–" else round end)"
          + " → \($x.final_tip_arc_length_mm | round)" end;
    [.runs[] | .result // empty] as $r
    | "| \($name) | \(cell(30; "difference_mm")) | \(cell(45; "difference_mm")) | "
      + "\(cell(30; "drive_stop_difference_mm")) | \(cell(45; "drive_stop_difference_mm")) | "
      + "\(cell(30; "max_difference_mm")) | \(cell(45; "max_difference_mm")) | "
      + "\(verdict("final")) / \(verdict("drive_stop")) / \(verdict("max")) | "
      + "\(tip("UTC")) / \(tip("PDC")) / \(tip("SDC")) | "
      + "\([$r[].max_penetration_mm | numbers] | max | num(1000; "")) | "
      + "\([$r[].energy_balance_error | numbers] | max | num(10000; " %")) | "
      + "\([$r[].fraction_time_ratio_below_10pct | numbers] | min | num(100; " %")) | "
      + "\([$r[].final_deformation_range_mm | numbers] | max | num(100; "")) | "
      + "\(.wall_time_s | round) | "
      + (if ([.runs[] | select(.error)] | length) > 0
         then ([.runs[] | select(.error) | "\(.scope) \(.beta_deg)°: \(.error.code)"] | join("; "))
         else "–" end) + " |"
  ' "$dir/table.json" 2>/dev/null || echo "| $name | unreadable table.json |"
done
