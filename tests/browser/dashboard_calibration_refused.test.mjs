// A succeeded calibration the API refuses as a job material (material_refusal, from
// jobs::calibration_refusal: a base fit that ends on its bounds) is not offered as one: the job
// form's material list shows it apart, disabled, with the reason as its title, and a link that
// preselects it chooses nothing and says why; the calibration view shows the reason instead of
// the "new job with this material" link. A good fit of the same material stays usable.
// The data guards refuse the specimen-in-metres strip that used to end on its bounds (its 5 GPa
// stresses are a physical_range error), so no request reaches a pinned fit any more; the refusal
// itself is tested on reports in tests/unit/jobs/test_calibration_jobs.cpp and through the CLI in
// tests/integration/test_cli_study.cpp. Here the second of two good strips is given the refusal
// on its way to the page (page.route on GET /calibrations and /calibrations/{id}), so that what
// is checked is how the dashboard shows a refusal the API reports.
// Data: the MR3 stress of he2019 on a 30 × 10 × 2 mm strip (lib/calibration_data.mjs).
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, unlabelledControls } from './lib/harness.mjs';
import { stripRequest } from './lib/calibration_data.mjs';
import { join } from 'node:path';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('calibration_refused');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

async function finished(id) {
  return waitFor(async () => {
    const r = await api(daemon.base, 'GET', `/calibrations/${id}`);
    if (r.body.state === 'failed' || r.body.state === 'cancelled') throw new Error(`calibration ${id} ${r.body.state}: ${JSON.stringify(r.body.error)}`);
    return r.body.state === 'succeeded' && r.body;
  }, { timeoutMs: 120000, intervalMs: 300, what: `calibration ${id}` });
}

test('a calibration refused as a material is shown as refused, in the form and in its view', async () => {
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;

  // The metres strip is refused by the data guards before any fit.
  const metres = await api(daemon.base, 'POST', '/calibrations', stripRequest({ metres: true }));
  assert.equal(metres.status, 202, JSON.stringify(metres.body));
  const failed = await waitFor(async () => {
    const r = await api(daemon.base, 'GET', `/calibrations/${metres.body.id}`);
    return r.body.state === 'failed' && r.body;
  }, { timeoutMs: 60000, intervalMs: 300, what: 'the metres strip to fail' });
  assert.match(failed.error.message, /physical_range/);

  const good = await api(daemon.base, 'POST', '/calibrations', stripRequest());
  const bad = await api(daemon.base, 'POST', '/calibrations', stripRequest());
  assert.equal(good.status, 202, JSON.stringify(good.body));
  assert.equal(bad.status, 202, JSON.stringify(bad.body));
  const REFUSAL = 'its base fit ends on its bounds (c10_pa = 600000000 Pa): the bounds, not the data, set its material; check the units of the columns and of the specimen\'s dimensions, and calibrate again';
  const refuse = (c) => (c && String(c.id) === String(bad.body.id) ? { ...c, material_refusal: REFUSAL } : c);
  await page.route(/\/api\/v1\/calibrations(\/\d+)?(\?.*)?$/, async (route) => {
    if (route.request().method() !== 'GET') return route.continue();
    const r = await route.fetch();
    if (!r.ok()) return route.fulfill({ response: r });
    const body = await r.json();
    if (Array.isArray(body.calibrations)) body.calibrations = body.calibrations.map(refuse);
    return route.fulfill({ response: r, json: Array.isArray(body.calibrations) ? body : refuse(body) });
  });
  const goodCal = await finished(good.body.id);
  const badCal = { ...(await finished(bad.body.id)), material_refusal: REFUSAL };
  assert.equal(goodCal.material_refusal, null, `the mm strip is refused: ${goodCal.material_refusal}`);

  // The form: the good one selectable, the refused one disabled with its reason.
  await page.goto(`${daemon.base}/#/?material=${encodeURIComponent(badCal.material_name)}`);
  await page.locator('#f-material[data-ready=true]').waitFor({ timeout: 10000 });
  const material = page.locator('#f-material');
  const goodOpt = material.locator(`option[value="${goodCal.material_name}"]`);
  const badOpt = material.locator(`option[value="${badCal.material_name}"]`);
  assert.equal(await goodOpt.count(), 1, 'the usable calibration is missing');
  assert.equal(await goodOpt.isDisabled(), false, 'the usable calibration is disabled');
  assert.equal(await badOpt.count(), 1, 'the refused calibration is not listed');
  assert.equal(await badOpt.isDisabled(), true, 'the refused calibration can be chosen');
  assert.equal(await badOpt.getAttribute('title'), badCal.material_refusal);
  assert.equal(await badOpt.evaluate((o) => o.parentElement.label), 'Not usable as a material');
  assert.match(await badOpt.innerText(), /not usable/);
  // The link asked for it: not chosen, and the form says why.
  assert.notEqual(await material.inputValue(), badCal.material_name, 'the refused calibration was preselected');
  const note = (await page.getByTestId('material-note').innerText()).trim();
  assert.ok(note.includes(badCal.material_refusal), `material note: "${note}"`);
  // The good one is chosen by its link.
  await page.goto(`${daemon.base}/#/?material=${encodeURIComponent(goodCal.material_name)}`);
  await page.locator('#f-material[data-ready=true]').waitFor({ timeout: 10000 });
  assert.equal(await page.locator('#f-material').inputValue(), goodCal.material_name);
  assert.equal((await page.getByTestId('material-note').innerText()).trim(), '');
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.screenshot({ path: join(art, 'form.png'), fullPage: true });

  // The views: the refused one shows why and has no link; the good one has its link.
  await page.goto(`${daemon.base}/#/calibrations/${bad.body.id}`);
  await page.getByTestId('calibration-summary').waitFor({ timeout: 20000 });
  const refusal = page.getByTestId('material-refusal');
  assert.ok((await refusal.innerText()).includes(badCal.material_refusal), 'the view does not say why');
  assert.equal(await page.getByTestId('use-calibration').count(), 0, 'a refused calibration offers "new job with this material"');
  await page.screenshot({ path: join(art, 'refused-view.png'), fullPage: true });
  await page.goto(`${daemon.base}/#/calibrations/${good.body.id}`);
  await page.getByTestId('calibration-summary').waitFor({ timeout: 20000 });
  await page.getByTestId('use-calibration').waitFor({ timeout: 5000 });
  assert.equal(await page.getByTestId('material-refusal').count(), 0);

  // The list marks it too.
  await page.goto(`${daemon.base}/#/calibrations`);
  const row = page.locator(`[data-testid=calibration-list] tr[data-calibration-id="${bad.body.id}"]`);
  await row.waitFor({ timeout: 10000 });
  assert.equal(await row.locator('[data-field=material_refusal]').getAttribute('title'), badCal.material_refusal);
  const goodRow = page.locator(`[data-testid=calibration-list] tr[data-calibration-id="${good.body.id}"]`);
  assert.equal(await goodRow.locator('[data-field=material_refusal]').count(), 0);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
