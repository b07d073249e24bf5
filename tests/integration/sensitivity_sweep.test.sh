#!/usr/bin/env bash
# bench/sensitivity/{run,summarize}.sh: the sensitivity sweep of Table I over [ours] choices.
# Usage: sensitivity_sweep.test.sh COLONSIM_BINARY
set -euo pipefail
bin="$1"
root="$(cd "$(dirname "$0")/../.." && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# 1. summarize.sh on a hand-made table.json; the expected row is computed by hand from it:
#    cells rounded to 0.1 mm, 45° tip arc lengths to 1 mm (PDC failed, no SDC 45° run: –),
#    penetration to 0.001 mm, balance to 0.01 %, R fraction to 1 %.
mkdir -p "$tmp/fix/00"
echo "fixture" > "$tmp/fix/00/variant.txt"
cat > "$tmp/fix/00/table.json" <<'JSON'
{"rows": [
  {"beta_deg": 0, "difference_mm": {"UTC": 0, "PDC": 0}},
  {"beta_deg": 30, "difference_mm": {"UTC": -10.24, "PDC": -3.41},
   "drive_stop_difference_mm": {"UTC": -6.34, "PDC": 1.48},
   "max_difference_mm": {"UTC": -11.9, "PDC": -7.53}},
  {"beta_deg": 45, "difference_mm": {"UTC": -4.41, "PDC": -4.26},
   "drive_stop_difference_mm": {"UTC": -12.65, "PDC": -12.19},
   "max_difference_mm": {"UTC": null, "PDC": -8.7}}],
 "trend": {"observables": {
   "final": {"holds": false, "criteria": [
     {"id": "falls_with_beta", "scope": "UTC", "holds": false},
     {"id": "falls_with_beta", "scope": "PDC", "holds": true},
     {"id": "utc_below_pdc", "scope": "UTC,PDC", "holds": false}]},
   "drive_stop": {"holds": true, "criteria": []},
   "max": {"holds": null, "criteria": []}}},
 "runs": [
   {"scope": "UTC", "beta_deg": 30, "result": {"max_penetration_mm": 0.1234,
    "energy_balance_error": 0.0037, "fraction_time_ratio_below_10pct": 0.712,
    "final_deformation_range_mm": 0.104}},
   {"scope": "SDC", "beta_deg": 30, "result": {"max_penetration_mm": 0.05,
    "energy_balance_error": 0.001, "fraction_time_ratio_below_10pct": 0.8,
    "final_deformation_range_mm": 0.03}},
   {"scope": "UTC", "beta_deg": 45, "result": {"drive_stop_tip_arc_length_mm": 105.6,
    "final_tip_arc_length_mm": 155.4}},
   {"scope": "PDC", "beta_deg": 45, "error": {"code": "solver_failed", "message": "NaN"}}],
 "wall_time_s": 181.6}
JSON
want='| fixture | -10.2 / -3.4 | -4.4 / -4.3 | -6.3 / 1.5 | -12.7 / -12.2 | -11.9 / -7.5 | – / -8.7 | no (falls_with_beta:UTC, utc_below_pdc:UTC,PDC) / yes / n/a | 106 → 155 / – / – | 0.123 | 0.37 % | 71 % | 0.1 | 182 | PDC 45°: solver_failed |'
got="$("$root/bench/sensitivity/summarize.sh" "$tmp/fix" | sed -n 3p)"
[ "$got" = "$want" ] || fail "summary row
 got: $got
want: $want"

# 2. run.sh end to end with the real binary: two short variants and one the spec rejects.
cat > "$tmp/v.json" <<'JSON'
{"short": {"end_time_s": 0.02},
 "short, lumen 40 mm": {"end_time_s": 0.02, "colon": {"inner_diameter_mm": 40}},
 "bad lumen": {"colon": {"inner_diameter_mm": 5}}}
JSON
export COLONSIM="$bin" STUDY_ARGS="--betas 0 30 --scopes UTC SDC"
set +e
"$root/bench/sensitivity/run.sh" "$tmp/out" coarse "$tmp/v.json" > "$tmp/run1.txt" 2> "$tmp/run1.err"
rc=$?
set -e
# Exit 1: one variant (the rejected one) has no table.
[ "$rc" -eq 1 ] || fail "run.sh exited $rc, want 1: $(cat "$tmp/run1.err")"
[ "$(grep -c '^|' "$tmp/out/summary.md")" -eq 5 ] || fail "summary: want header, rule, 3 rows: $(cat "$tmp/out/summary.md")"
for v in 00 01; do
  [ -f "$tmp/out/$v/table.json" ] || fail "variant $v: no table.json"
  [ "$(jq '[.runs[].result.final_deformation_mm | numbers] | length' "$tmp/out/$v/table.json")" -eq 4 ] \
    || fail "variant $v: want 4 finished runs"
done
# The variant's patch reached every run of its study (spec.json is the spec each run used).
for r in UTC_beta0 UTC_beta30 SDC_beta0 SDC_beta30; do
  [ "$(jq '.colon.inner_diameter_mm' "$tmp/out/01/$r/spec.json")" = 40 ] || fail "01/$r: patch not applied"
  [ "$(jq '.colon.inner_diameter_mm' "$tmp/out/00/$r/spec.json")" = 50 ] || fail "00/$r: not the default lumen"
done
[ "$(jq -c '.set' "$tmp/out/01/table.json")" = '{"colon":{"inner_diameter_mm":40},"end_time_s":0.02}' ] \
  || fail "variant 01: set is $(jq -c '.set' "$tmp/out/01/table.json")"
# Its 30° cells are numbers (UTC only: the PDC was not run).
grep -Eq '^\| short, lumen 40 mm \| -?[0-9]+\.[0-9] / – \| – \| ' "$tmp/out/summary.md" \
  || fail "second variant's row: $(grep 'lumen 40' "$tmp/out/summary.md")"
# The rejected variant: no table, and its row carries the spec error with its pointer.
[ ! -f "$tmp/out/02/table.json" ] || fail "rejected variant wrote a table"
grep -q '^| bad lumen | no table.json: --set: /colon/inner_diameter_mm: ' "$tmp/out/summary.md" \
  || fail "rejected variant row: $(grep 'bad lumen' "$tmp/out/summary.md")"

# 3. A second call keeps the finished studies and retries only the one without a table.
before="$(stat -c %Y.%s "$tmp/out/00/table.json")"
"$root/bench/sensitivity/run.sh" "$tmp/out" coarse "$tmp/v.json" > /dev/null 2> "$tmp/run2.err" && rc=0 || rc=$?
[ "$rc" -eq 1 ] || fail "resume: run.sh exited $rc, want 1 (the rejected variant still has no table)"
grep -q '\[1/3\] short: done before, kept' "$tmp/run2.err" || fail "resume: $(cat "$tmp/run2.err")"
grep -q '\[3/3\] bad lumen: {' "$tmp/run2.err" || fail "resume did not retry the rejected variant"
[ "$(stat -c %Y.%s "$tmp/out/00/table.json")" = "$before" ] || fail "resume rewrote a finished table"

# 4. The same OUT_DIR with another patch under the same name, or another mesh, is refused
#    before anything runs, and the finished table is left as it was.
jq '.short.end_time_s = 0.03' "$tmp/v.json" > "$tmp/v2.json"
set +e
"$root/bench/sensitivity/run.sh" "$tmp/out" coarse "$tmp/v2.json" > /dev/null 2> "$tmp/run3.err"
rc=$?
"$root/bench/sensitivity/run.sh" "$tmp/out" default "$tmp/v.json" > /dev/null 2>> "$tmp/run3.err"
rc2=$?
set -e
[ "$rc" -eq 2 ] && [ "$rc2" -eq 2 ] || fail "another sweep in the same OUT_DIR: exit $rc / $rc2, want 2"
grep -q 'holds another sweep' "$tmp/run3.err" || fail "refusal message: $(cat "$tmp/run3.err")"
[ "$(stat -c %Y.%s "$tmp/out/00/table.json")" = "$before" ] || fail "a refused sweep rewrote a table"

# 5. A variants file that is not a JSON object is refused before anything runs.
echo '[1, 2]' > "$tmp/bad.json"
set +e
"$root/bench/sensitivity/run.sh" "$tmp/out2" coarse "$tmp/bad.json" > /dev/null 2> "$tmp/bad.err"
rc=$?
set -e
[ "$rc" -eq 2 ] || fail "bad variants file: exit $rc, want 2"
[ ! -d "$tmp/out2" ] || fail "bad variants file created the output directory"
echo "sensitivity sweep: ok"
