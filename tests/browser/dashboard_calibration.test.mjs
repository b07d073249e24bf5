// The calibration view draws the data against the fit before and after the selected effect, the
// residuals, and shows the selected effect and the error before and after, equal to the report.
// Data: Treloar (1944) uniaxial rubber, from github LivingMatterLab/CANN @ 6d4d273, read from
// treloarCsvPath (lib/calibration_data.mjs).
// Also: the job list links the calibration, the form offers it as a material set, and a job
// with that material is accepted.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, colouredPixels, unlabelledControls } from './lib/harness.mjs';
import { treloarRequest, treloarCsvPath, fmt } from './lib/calibration_data.mjs';
import { join } from 'node:path';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('calibration');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });


test('calibration view shows fits, residuals, the selected effect and the errors', async (t) => {
  const request = treloarRequest();
  // The measured data are not shipped (docs/calibration.md §4): without them the test is skipped.
  if (!request) { t.skip(`measured data not found: ${treloarCsvPath}`); return; }
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;

  const sub = await api(daemon.base, 'POST', '/calibrations', request);
  assert.equal(sub.status, 202, `POST /calibrations: ${JSON.stringify(sub.body)}`);
  const id = sub.body.id;
  const done = await waitFor(async () => {
    const r = await api(daemon.base, 'GET', `/calibrations/${id}`);
    const state = r.body.state;
    if (state === 'failed' || state === 'cancelled') throw new Error(`calibration ${id} ${state}: ${JSON.stringify(r.body.error)}`);
    return state === 'succeeded' && r.body;
  }, { timeoutMs: 120000, intervalMs: 500, what: `calibration ${id}` });
  const report = done.report || done;

  // The job list links the calibration to its own view.
  await page.goto(`${daemon.base}/`);
  const row = page.locator(`[data-testid=job-list] tr[data-job-id="${id}"]`);
  await row.waitFor({ timeout: 10000 });
  assert.equal(await row.getByRole('link', { name: String(id) }).getAttribute('href'), `#/calibrations/${id}`);
  // The form offers the finished calibration as a material set.
  const material = page.locator('#f-material');
  await page.locator('#f-material[data-ready=true]').waitFor({ timeout: 10000 });
  assert.ok(await material.locator(`option[value="calibration:${id}"]`).count() === 1, 'finished calibration missing from the material sets');
  await row.getByRole('link', { name: String(id) }).click();
  assert.ok(Array.isArray(report.curves) && report.curves.length === 1, 'report has one curve per test');

  await page.waitForURL(`**/#/calibrations/${id}`);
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

  // "New job with this material" opens the form with it chosen; the job is accepted.
  await page.setViewportSize({ width: 1280, height: 900 });
  await page.getByTestId('use-calibration').click();
  await page.locator('#f-material[data-ready=true]').waitFor({ timeout: 10000 });
  assert.equal(await material.inputValue(), `calibration:${id}`, 'material not preselected');
  await page.locator('#f-mesh').selectOption('coarse');
  await page.getByTestId('job-form').getByRole('button', { name: 'Submit job' }).click();
  const link = page.locator('#form-status a[data-job-id]');
  await link.waitFor({ timeout: 15000 });
  const job = await api(daemon.base, 'GET', `/jobs/${await link.getAttribute('data-job-id')}`);
  assert.equal(job.status, 200);
  assert.equal(job.body.kind, 'simulation');

  // The calibrations page lists it.
  await page.goto(`${daemon.base}/#/calibrations`);
  await page.locator(`main a[href="#/calibrations/${id}"]`).waitFor({ timeout: 10000 });
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
