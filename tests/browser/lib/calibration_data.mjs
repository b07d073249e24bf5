// Shared by the calibration browser tests: the Treloar (1944) uniaxial request
// (natural rubber, 8 % sulphur, 20 °C; from github LivingMatterLab/CANN @ 6d4d273,
// GICANN/input/CANNsRUBBERdata.xlsx, as CSV) and the dashboard's number format. The tests read it
// from treloarCsvPath, shared/data/measured/treloar1944/ in the directory that holds the
// repository; without that file they fail.
import { existsSync, readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..', '..');
export const treloarCsvPath = join(root, '..', 'shared', 'data', 'measured', 'treloar1944',
  'treloar1944_20C_uniaxial.csv');

/** The calibration request for Treloar's uniaxial data (effects auto), or null without the file. */
export function treloarRequest() {
  if (!existsSync(treloarCsvPath)) return null;
  return {
    tests: [{
      name: 'treloar-uniaxial', mode: 'uniaxial', csv: readFileSync(treloarCsvPath, 'utf8'),
      columns: { stretch: 'stretch', stress: 'nominal_stress_MPa(=kgf/cm2*0.0980665)' },
      units: { stretch: '1', stress: 'MPa' },
    }],
    base_model: 'mooney-rivlin-3',
    effects: 'auto',
  };
}

/** The dashboard's number format (web_static/js/util.js fmt): '–' when absent. */
export function fmt(v, digits) {
  if (v === undefined || v === null) return '–';
  if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e6)) return v.toExponential(digits);
  return v.toFixed(digits);
}

/**
 * A uniaxial test of the he2019 material (c10 652.01, c01 42.8e3, c11 219.1e3 Pa) on a
 * 30 × 10 × 2 mm strip: displacement in mm and force in N from the MR3 nominal stress, as
 * tests/integration/test_api_calibration.cpp builds it. With `metres`, every length is written
 * in m but labelled mm: the stresses are 10^6 too large and the base fit ends on its bounds
 * (c10_pa = c01_pa = 6e8), which the API refuses as a job material.
 */
export function stripRequest({ metres = false } = {}) {
  const [c10, c01, c11] = [652.01, 42.8e3, 219.1e3];
  let csv = 'time_s,disp,force_n\n';
  for (let i = 0; i <= 25; i++) {
    const l = 1 + 0.5 * i / 25;
    const i1 = l * l + 2 / l;
    const i2 = 2 * l + 1 / (l * l);
    const p = 2 * (l - 1 / (l * l)) * ((c10 + c11 * (i2 - 3)) + (c01 + c11 * (i1 - 3)) / l);
    const dMm = (l - 1) * 30;
    csv += `${(0.1 * i).toFixed(2)},${(metres ? dMm * 1e-3 : dMm).toPrecision(10)},${(p * 20e-6).toPrecision(10)}\n`;
  }
  const s = metres ? 1e-3 : 1;
  return {
    tests: [{
      name: metres ? 'metres' : 'millimetres', mode: 'uniaxial',
      specimen: { gauge_length_mm: 30 * s, width_mm: 10 * s, thickness_mm: 2 * s },
      csv, columns: { time: 'time_s', displacement: 'disp', force: 'force_n' },
      units: { time: 's', displacement: 'mm', force: 'N' },
    }],
    effects: 'auto',
  };
}
