// The calibration view draws the data against the fit before and after the selected effect, the
// residuals, and shows the selected effect and the error before and after, equal to the report.
// Data: Treloar (1944) uniaxial rubber, ../shared/data/measured/treloar1944 (see its README).
// The report comes from the daemon (POST /api/v1/calibrations) when it serves calibrations;
// until then from `colonsim calibrate --request … --json` (the same calibration, interfaces.md),
// handed to the page at GET /api/v1/calibrations/{id} by request interception.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { existsSync, readFileSync, writeFileSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, colouredPixels, unlabelledControls, onExit } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('calibration');
const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const csvPath = join(root, '..', 'shared', 'data', 'measured', 'treloar1944', 'treloar1944_20C_uniaxial.csv');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

function fmt(v, digits) {
  if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e6)) return v.toExponential(digits);
  return v.toFixed(digits);
}

test('calibration view shows fits, residuals, the selected effect and the errors', async (t) => {
  if (!existsSync(csvPath)) { t.skip(`measured data not found: ${csvPath}`); return; }
  const request = {
    tests: [{
      name: 'treloar-uniaxial', mode: 'uniaxial', csv: readFileSync(csvPath, 'utf8'),
      columns: { stretch: 'stretch', stress: 'nominal_stress_MPa(=kgf/cm2*0.0980665)' },
      units: { stretch: '1', stress: 'MPa' },
    }],
    base_model: 'mooney-rivlin-3',
    effects: 'auto',
  };
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;

  let id, report;
  const sub = await api(daemon.base, 'POST', '/calibrations', request);
  if (sub.status === 202) {
    id = sub.body.id;
    const done = await waitFor(async () => {
      const r = await api(daemon.base, 'GET', `/calibrations/${id}`);
      const state = r.body.state;
      if (state === 'failed' || state === 'cancelled') throw new Error(`calibration ${id} ${state}: ${JSON.stringify(r.body.error)}`);
      return (state === 'succeeded' || (!state && r.body.selected_effect)) && r.body;
    }, { timeoutMs: 120000, intervalMs: 500, what: `calibration ${id}` });
    report = done.report || done;
    console.log(`# report from the daemon, calibration ${id}`);
  } else {
    assert.ok([404, 405].includes(sub.status), `POST /calibrations: unexpected ${sub.status} ${JSON.stringify(sub.body)}`);
    const dir = mkdtempSync(join(tmpdir(), 'colonsim-cal-'));
    onExit(() => rmSync(dir, { recursive: true, force: true }));
    writeFileSync(join(dir, 'req.json'), JSON.stringify(request));
    const out = spawnSync(bin, ['calibrate', '--request', join(dir, 'req.json'), '--json'], { encoding: 'utf8', timeout: 120000 });
    assert.equal(out.status, 0, `colonsim calibrate failed: ${out.stderr}`);
    report = JSON.parse(out.stdout);
    id = 'cli-1';
    await page.route(`**/api/v1/calibrations/${id}`, (route) => route.fulfill({
      status: 200, contentType: 'application/json', body: JSON.stringify({ id, state: 'succeeded', report }),
    }));
    console.log(`# the daemon has no /calibrations yet (${sub.status}); serving the report of colonsim calibrate`);
  }
  assert.ok(Array.isArray(report.curves) && report.curves.length === 1, 'report has one curve per test');

  await page.goto(`${daemon.base}/#/calibrations/${encodeURIComponent(id)}`);
  const summary = page.getByTestId('calibration-summary');
  await summary.waitFor({ timeout: 20000 });
  assert.equal((await summary.locator('dd[data-field=selected_effect]').innerText()).trim(), report.selected_effect);
  assert.equal((await summary.locator('dd[data-field=error_before_pa]').innerText()).trim(), fmt(report.error_before_pa, 1));
  assert.equal((await summary.locator('dd[data-field=error_after_pa]').innerText()).trim(), fmt(report.error_after_pa, 1));
  assert.equal((await summary.locator('dd[data-field=improvement_factor]').innerText()).trim(), fmt(report.improvement_factor, 2));
  assert.equal(await page.locator('tr[data-effect]').count(), report.candidates.length, 'one row per candidate effect');
  if (report.selected_effect !== 'none') {
    assert.match(await page.locator(`tr[data-effect="${report.selected_effect}"]`).innerText(), /selected/);
  }

  const plot = page.getByTestId('calibration-plot');
  await plot.locator('[data-plot=fit] canvas').first().waitFor();
  await plot.locator('[data-plot=residual] canvas').first().waitFor();
  await page.waitForTimeout(300);
  const fitPx = await colouredPixels(page, '[data-testid=calibration-plot] [data-plot=fit]');
  const resPx = await colouredPixels(page, '[data-testid=calibration-plot] [data-plot=residual]');
  console.log(`# coloured pixels: fit ${fitPx}, residual ${resPx}`);
  assert.ok(fitPx > 200, `fit plot looks blank (${fitPx})`);
  assert.ok(resPx > 200, `residual plot looks blank (${resPx})`);
  const legend = await plot.innerText();
  for (const s of ['data', 'base fit', 'residual, base']) assert.ok(legend.includes(s), `calibration legend lacks "${s}"`);
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.screenshot({ path: join(art, 'calibration-1280.png'), fullPage: true });
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(art, 'calibration-phone.png'), fullPage: true });
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `calibration page overflows a 390 px viewport by ${overflow} px`);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
