// Shared by the calibration browser tests: the Treloar (1944) uniaxial request
// (../shared/data/measured/treloar1944, see its README) and the dashboard's number format.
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
