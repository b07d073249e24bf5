// The Calibrations page lists GET /api/v1/calibrations (newest first; per row the id, state,
// selected effect, error before → after and the date) and reaches older pages through
// next_page_token ("Show older calibrations"); the job form's material dropdown takes the
// succeeded calibrations from GET /calibrations?state=succeeded, every page, labelled
// "calibration <id> · <effect> · <date>", and does not scan GET /jobs for them. A daemon
// without the route (405) still gets its calibrations listed from GET /jobs.
// Page size: the browser's requests to GET /calibrations are rewritten to page_size=2, so five
// calibrations take three pages. Data: Treloar (1944) uniaxial, from github LivingMatterLab/CANN
// @ 6d4d273, read from treloarCsvPath (lib/calibration_data.mjs).
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, unlabelledControls } from './lib/harness.mjs';
import { treloarRequest, treloarCsvPath, fmt } from './lib/calibration_data.mjs';
import { join } from 'node:path';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('calibration_list');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const N = 5;
const PAGE = 2;

const isList = (url) => new URL(url).pathname === '/api/v1/calibrations';

test('calibrations list with older pages, and the material dropdown from GET /calibrations', async (t) => {
  const request = treloarRequest();
  // The measured data are not shipped (docs/calibration.md §4): without them the test is skipped.
  if (!request) { t.skip(`measured data not found: ${treloarCsvPath}`); return; }
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '2', '--threads-per-job', '1'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;

  const ids = [];
  for (let i = 0; i < N; i++) {
    const sub = await api(daemon.base, 'POST', '/calibrations', request);
    assert.equal(sub.status, 202, `POST /calibrations: ${JSON.stringify(sub.body)}`);
    ids.push(String(sub.body.id));
  }
  // A simulation job too: it must appear neither in the list nor in the dropdown's calibrations.
  const sim = await api(daemon.base, 'POST', '/jobs', { scope: 'SDC', beta_deg: 0, material: 'he2019', mesh: 'coarse', end_time_s: 0.2, release_time_s: 0.1 });
  assert.equal(sim.status, 202, JSON.stringify(sim.body));
  const summaries = await waitFor(async () => {
    const r = await api(daemon.base, 'GET', '/calibrations?page_size=100');
    assert.equal(r.status, 200, JSON.stringify(r.body));
    const cals = r.body.calibrations.filter((c) => ids.includes(String(c.id)));
    for (const c of cals) if (c.state === 'failed' || c.state === 'cancelled') throw new Error(`calibration ${c.id} ${c.state}: ${JSON.stringify(c.error)}`);
    return cals.length === N && cals.every((c) => c.state === 'succeeded') && cals;
  }, { timeoutMs: 120000, intervalMs: 500, what: `${N} calibrations to succeed` });
  const newestFirst = [...ids].reverse();
  assert.deepEqual(summaries.map((c) => String(c.id)), newestFirst, 'GET /calibrations is not newest first');
  const byId = new Map(summaries.map((c) => [String(c.id), c]));

  // Small pages: every GET /calibrations the page makes asks for page_size=2.
  const listCalls = [];
  const jobCalls = [];
  page.on('request', (r) => {
    const u = new URL(r.url());
    if (u.pathname === '/api/v1/calibrations') listCalls.push(u.search);
    if (u.pathname === '/api/v1/jobs' && r.method() === 'GET') jobCalls.push(u.search);
  });
  await page.route(isList, (route) => {
    const u = new URL(route.request().url());
    u.searchParams.set('page_size', String(PAGE));
    return route.continue({ url: u.toString() });
  });

  // The Calibrations page: first page, then older pages until the button goes.
  await page.goto(`${daemon.base}/#/calibrations`);
  const table = page.getByTestId('calibration-list');
  const rows = table.locator('tbody tr[data-calibration-id]');
  await rows.first().waitFor({ timeout: 10000 });
  const shown = () => rows.evaluateAll((l) => l.map((x) => x.dataset.calibrationId));
  assert.deepEqual(await shown(), newestFirst.slice(0, PAGE), 'first page');
  const older = page.getByRole('button', { name: 'Show older calibrations' });
  for (let n = 2 * PAGE; n < N + PAGE; n += PAGE) {
    await older.click();
    await waitFor(async () => (await rows.count()) === Math.min(n, N), { timeoutMs: 10000, what: `${Math.min(n, N)} rows` });
  }
  await waitFor(async () => !(await older.isVisible()), { timeoutMs: 5000, what: 'the older button to hide on the last page' });
  assert.deepEqual(await shown(), newestFirst, 'all calibrations, newest first, after "Show older"');
  assert.ok(listCalls.some((q) => new URLSearchParams(q).get('page_token')), `no page_token followed: ${listCalls.join(' ')}`);
  for (const id of newestFirst) {
    const c = byId.get(id);
    const row = table.locator(`tr[data-calibration-id="${id}"]`);
    assert.equal(await row.getByRole('link', { name: id, exact: true }).getAttribute('href'), `#/calibrations/${id}`);
    assert.equal(await row.locator('[data-state]').first().getAttribute('data-state'), 'succeeded');
    assert.equal((await row.locator('td[data-field=selected_effect]').innerText()).trim(), c.selected_effect);
    assert.equal((await row.locator('td[data-field=errors]').innerText()).trim(), `${fmt(c.error_before_pa, 1)} → ${fmt(c.error_after_pa, 1)}`);
    assert.equal((await row.locator('td[data-field=date]').innerText()).trim(), c.created_at.slice(0, 10));
  }
  assert.equal(await table.locator(`tr[data-calibration-id="${sim.body.id}"]`).count(), 0, 'a simulation job listed as a calibration');
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.screenshot({ path: join(art, 'calibrations-1280.png'), fullPage: true });
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(200);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `calibrations page overflows a 390 px viewport by ${overflow} px`);
  await page.setViewportSize({ width: 1280, height: 900 });

  // The job form: every succeeded calibration, over all pages, with id, effect and date.
  listCalls.length = 0;
  jobCalls.length = 0;
  await page.goto(`${daemon.base}/#/`);
  await page.locator('#f-material[data-ready=true]').waitFor({ timeout: 10000 });
  const options = await page.locator('#f-material optgroup option').evaluateAll((l) => l.map((o) => [o.value, o.textContent]));
  assert.deepEqual(options, newestFirst.map((id) => {
    const c = byId.get(id);
    return [`calibration:${id}`, `calibration ${id} · ${c.selected_effect} · ${c.created_at.slice(0, 10)}`];
  }), 'material dropdown entries');
  const succeededCalls = listCalls.filter((q) => new URLSearchParams(q).get('state') === 'succeeded');
  assert.ok(succeededCalls.length >= Math.ceil(N / PAGE), `dropdown did not follow every page: ${listCalls.join(' ')}`);
  assert.ok(!jobCalls.some((q) => new URLSearchParams(q).get('state') === 'succeeded'),
    `the dropdown still scans GET /jobs: ${jobCalls.join(' ')}`);

  // An older daemon without GET /calibrations (405): the page and the form fall back to GET /jobs.
  await page.unroute(isList);
  await page.route(isList, (route) => route.fulfill({ status: 405, contentType: 'application/problem+json',
    headers: { Allow: 'POST' }, json: { title: 'Method Not Allowed', status: 405 } }));
  await page.goto(`${daemon.base}/#/calibrations`);
  await rows.first().waitFor({ timeout: 10000 });
  assert.deepEqual(await shown(), newestFirst, 'fallback list from GET /jobs');
  await page.goto(`${daemon.base}/#/`);
  await page.locator('#f-material[data-ready=true]').waitFor({ timeout: 10000 });
  const fallbackValues = await page.locator('#f-material optgroup option').evaluateAll((l) => l.map((o) => o.value));
  assert.deepEqual(fallbackValues, newestFirst.map((id) => `calibration:${id}`), 'fallback dropdown from GET /jobs');

  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
