// View details: a result without "runner" shows no stray "null"; a cancelled job reads
// "Cancelled on request"; the Studies page lists GET /studies and remembers only studies that
// loaded; the Calibrations page lists GET /calibrations ("None listed" when empty); a calibration opened at
// #/jobs/{id} moves to #/calibrations/{id}; the calibration view retries after failed loads and
// keeps its parameters table inside .table-wrap at 375 px; fmtDuration rounds before splitting;
// no favicon 404. Synthetic answers come from page.route where the daemon has no such data.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, textOf } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('views');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const text = textOf;
const spec = { scope: 'SDC', beta_deg: 0, material: 'he2019', mesh: 'coarse' };

test('summary, cancelled text, studies list, calibrations, durations, favicon', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '2', '--threads-per-job', '1'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  const notFound = [];
  const calls = [];
  page.on('response', (r) => { if (r.status() === 404) notFound.push(r.url()); });
  page.on('request', (r) => calls.push(`${r.method()} ${new URL(r.url()).pathname}`));

  // A finished job whose result has no "runner" (as the solver's results): no "null" text.
  const short = await api(daemon.base, 'POST', '/jobs', { ...spec, end_time_s: 0.2, release_time_s: 0.1 });
  assert.equal(short.status, 202, JSON.stringify(short.body));
  const id = short.body.id;
  await waitFor(async () => (await api(daemon.base, 'GET', `/jobs/${id}`)).body.state === 'succeeded',
    { timeoutMs: 120000, intervalMs: 500, what: `job ${id} to succeed` });
  let warned = false;  // the result's warnings box (result-warnings) stands before the list
  await page.route(`**/api/v1/jobs/${id}/result`, async (route) => {
    const res = await route.fetch();
    const json = await res.json();
    delete json.runner;
    warned = Array.isArray(json.warnings) && json.warnings.length > 0;
    await route.fulfill({ response: res, json });
  });
  await page.goto(`${daemon.base}/#/jobs/${id}`);
  const summary = page.locator('section[aria-labelledby=summary-title]');
  await summary.locator('[data-testid=result-summary]').waitFor({ timeout: 20000 });
  const nodes = await summary.evaluate((s) => [...s.childNodes].map((n) => (n.nodeType === 3 ? `#text:${n.textContent}` : n.tagName)));
  // The summary is a block of groups (a div of sections, each a heading and a dl).
  assert.deepEqual(nodes, warned ? ['H2', 'DIV', 'DIV'] : ['H2', 'DIV'], 'stray nodes in the result summary');
  await page.unroute(`**/api/v1/jobs/${id}/result`);

  // A cancelled job.
  const long = await api(daemon.base, 'POST', '/jobs', { ...spec, end_time_s: 60 });
  await api(daemon.base, 'POST', `/jobs/${long.body.id}/cancel`);
  await waitFor(async () => (await api(daemon.base, 'GET', `/jobs/${long.body.id}`)).body.state === 'cancelled',
    { timeoutMs: 20000, what: 'the long job to be cancelled' });
  await page.goto(`${daemon.base}/#/jobs/${long.body.id}`);
  const box = page.locator('main .error-box').filter({ hasText: /Cancelled/ });
  await box.waitFor({ timeout: 10000 });
  assert.equal(await text(box), 'Cancelled on request');

  // Durations: round, then split.
  const d = await page.evaluate(() => import('/js/util.js').then((u) => [u.fmtDuration(119.6), u.fmtDuration(59.7), u.fmtDuration(7199.9), u.fmtDuration(3661)]));
  assert.deepEqual(d, ['2 min 0 s', '1 min 0 s', '2 h 0 min', '1 h 1 min']);

  // Studies: listed from GET /studies, although this browser never opened them.
  const s1 = await api(daemon.base, 'POST', '/studies', { scopes: ['UTC', 'SDC'], betas_deg: [0], end_time_s: 60 });
  const s2 = await api(daemon.base, 'POST', '/studies', { scopes: ['PDC', 'SDC'], betas_deg: [0], end_time_s: 60 });
  assert.equal(s2.status, 202, JSON.stringify(s2.body));
  for (const s of [s1, s2]) await api(daemon.base, 'POST', `/studies/${s.body.id}/cancel`);
  await page.goto(`${daemon.base}/#/studies`);
  const list = page.getByTestId('study-list');
  await list.locator(`li[data-study-id="${s2.body.id}"] a`).waitFor({ timeout: 10000 });
  assert.deepEqual(await list.locator('li').evaluateAll((l) => l.map((x) => x.dataset.studyId)), [s2.body.id, s1.body.id], 'newest first');
  assert.ok(calls.some((c) => c === 'GET /api/v1/studies'), 'GET /studies not called');
  // A study that does not exist: a final error, and it is not remembered.
  await page.goto(`${daemon.base}/#/studies/424242`);
  await page.locator('main .error-box').filter({ hasText: /424242/ }).waitFor({ timeout: 10000 });
  const remembered = await page.evaluate(() => localStorage.getItem('colonsim.studies') || '[]');
  assert.ok(!JSON.parse(remembered).includes('424242'), `a study that failed to load was remembered: ${remembered}`);

  // Calibrations page: listed from GET /calibrations; none yet.
  calls.length = 0;
  await page.goto(`${daemon.base}/#/calibrations`);
  await page.locator('main').filter({ hasText: /None listed|calibration/ }).waitFor();
  await page.locator('main p.muted').filter({ hasText: /None listed/ }).waitFor({ timeout: 10000 });
  assert.ok(calls.includes('GET /api/v1/calibrations'), `GET /calibrations not called: ${calls.join(', ')}`);

  // A calibration at #/jobs/{id} moves to #/calibrations/{id}; its view retries after a network
  // failure and a 503, keeping a warning until it loads.
  const cid = '900001';
  await page.route(`**/api/v1/jobs/${cid}`, (r) => r.fulfill({ json: { id: cid, kind: 'calibration', state: 'succeeded', spec: {} } }));
  const params = Object.fromEntries(['mu1_first_mooney_rivlin_coefficient_pa', 'mu2_second_mooney_rivlin_coefficient_pa',
    'c11_third_coefficient_of_the_three_term_model_pa'].map((k, i) => [k, 123456.789 * (i + 1)]));
  const report = { base_model: 'mooney-rivlin-3', selected_effect: 'none', error_before_pa: 10, error_after_pa: 10, improvement_factor: 1,
    base: { params, std_error: {}, at_bound: [], rmse_pa: 10, nrmse: 0.1, r2: 0.99, aic: 1 }, candidates: [], curves: [] };
  let n = 0;
  await page.route(`**/api/v1/calibrations/${cid}`, (r) => {
    n += 1;
    if (n === 1) return r.abort('connectionrefused');
    if (n === 2) return r.fulfill({ status: 503, contentType: 'application/problem+json', json: { title: 'Service Unavailable', status: 503, detail: 'job store busy' } });
    return r.fulfill({ json: { id: cid, state: 'succeeded', report } });
  });
  await page.goto(`${daemon.base}/#/jobs/${cid}`);
  await page.waitForURL(`**/#/calibrations/${cid}`, { timeout: 10000 });
  const warning = page.getByTestId('refresh-warning');
  await waitFor(async () => /connection to the daemon lost/i.test(await text(warning)), { timeoutMs: 5000, what: 'the calibration warning' });
  await page.getByTestId('calibration-summary').waitFor({ timeout: 20000 });
  assert.equal(await text(warning), '', 'warning kept after the load');
  assert.equal(n, 3);
  await page.setViewportSize({ width: 375, height: 812 });
  await page.waitForTimeout(300);
  const wrapped = await page.evaluate(() => [...document.querySelectorAll('main table')].every((t) => t.closest('.table-wrap')));
  assert.ok(wrapped, 'a calibration table outside .table-wrap');
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  await page.screenshot({ path: join(art, 'calibration-375.png'), fullPage: true });
  assert.ok(overflow <= 1, `calibration page overflows a 375 px viewport by ${overflow} px`);

  assert.deepEqual(notFound.filter((u) => /favicon/.test(u)), [], 'favicon 404');
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource|ERR_CONNECTION_REFUSED/.test(m)), [], 'console errors');
});
