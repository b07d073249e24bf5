// The compare view: jobs ticked in the job list open #/compare, whose table shows each job's
// result beside the reference's with the difference (equal to GET /jobs/{id}/result), marks the
// spec fields that differ, plots one series per job, exports the plotted series as CSV, and
// refuses bad addresses with a message. A study's view links the runs of each β.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, colouredPixels, unlabelledControls, textOf } from './lib/harness.mjs';

watchdog(420);
const bin = process.argv[2];
const art = artifactsDir('compare');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

async function finished(id) {
  return waitFor(async () => {
    const r = await api(daemon.base, 'GET', `/jobs/${id}`);
    if (r.body.state === 'failed' || r.body.state === 'cancelled') throw new Error(`job ${id} ${r.body.state}: ${JSON.stringify(r.body.error)}`);
    return r.body.state === 'succeeded' && r.body;
  }, { timeoutMs: 240000, intervalMs: 300, what: `job ${id} to succeed` });
}

test('compare view: table with differences, differing spec rows, overlaid plot, CSV, errors', async () => {
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page, consoleErrors } = browser;
  // Short jobs: the real solver runs 50 ms of simulated time; the synthetic runner 0.5 s.
  const end = daemon.fakeRunner ? 0.5 : 0.05;
  const body = (scope, beta, release = 0.4) => ({ scope, beta_deg: beta, material: 'he2019', mesh: 'coarse', end_time_s: end, release_time_s: end * release });
  const ids = [];
  for (const [scope, beta, release] of [['UTC', 30], ['SDC', 30], ['SDC', 45], ['UTC', 30, 0.5]]) {
    const r = await api(daemon.base, 'POST', '/jobs', body(scope, beta, release));
    assert.equal(r.status, 202, `POST /jobs: ${JSON.stringify(r.body)}`);
    ids.push(String(r.body.id));
  }
  for (const id of ids) await finished(id);
  const results = {};
  for (const id of ids) results[id] = (await api(daemon.base, 'GET', `/jobs/${id}/result`)).body;
  const [a, b, c, d] = ids;

  // The job list's spec filters (GET /jobs?scope=&beta_deg=) find the runs to compare.
  await page.goto(`${daemon.base}/`);
  const listed = async () => (await page.locator('[data-testid=job-list] tr[data-job-id]').evaluateAll((els) => els.map((e) => e.dataset.jobId))).sort();
  await page.locator(`[data-testid=job-list] tr[data-job-id="${a}"]`).waitFor({ timeout: 15000 });
  await page.locator('#scope-filter').selectOption('UTC');
  await waitFor(async () => JSON.stringify(await listed()) === JSON.stringify([a, d].sort()), { what: 'scope filter to list the UTC jobs' });
  await page.locator('#scope-filter').selectOption('');
  await page.locator('#beta-filter').fill('45');
  await page.locator('#beta-filter').press('Enter');
  await page.locator('#beta-filter').blur();
  await waitFor(async () => JSON.stringify(await listed()) === JSON.stringify([c]), { what: 'β filter to list the 45° job' });
  await page.locator('#beta-filter').fill('4x');
  await page.locator('#beta-filter').blur();
  await waitFor(async () => (await textOf(page.locator('#filter-error'))) === 'β: not a number', { what: 'β filter error' });
  await page.locator('#beta-filter').fill('');
  await page.locator('#beta-filter').blur();
  await waitFor(async () => (await listed()).length === 4, { what: 'filters cleared' });

  // The job list: the button needs two ticks.
  const compare = page.getByTestId('compare-selected');
  for (const id of [a, b]) await page.locator(`[data-testid=job-list] tr[data-job-id="${id}"]`).waitFor({ timeout: 15000 });
  assert.ok(await compare.isDisabled(), 'compare enabled with nothing ticked');
  await page.getByLabel(`Compare job ${a}`, { exact: true }).check();
  assert.ok(await compare.isDisabled(), 'compare enabled with one job ticked');
  await page.getByLabel(`Compare job ${b}`, { exact: true }).check();
  assert.equal((await compare.innerText()).trim(), 'Compare selected (2)');
  // Ticks survive the state filter hiding their rows.
  await page.locator('#state-filter').selectOption('queued');
  await waitFor(async () => (await page.locator(`[data-testid=job-list] tr[data-job-id="${a}"]`).count()) === 0, { what: 'filter to hide the rows' });
  await page.locator('#state-filter').selectOption('');
  await page.locator(`[data-testid=job-list] tr[data-job-id="${a}"]`).waitFor({ timeout: 15000 });
  assert.equal((await compare.innerText()).trim(), 'Compare selected (2)', 'ticks lost when the filter changed');
  await compare.click();
  await page.waitForURL(`**/#/compare?jobs=${a},${b}`);

  const table = page.getByTestId('compare-table');
  await table.waitFor({ timeout: 15000 });
  assert.equal(await table.getAttribute('data-reference'), a, 'the first (oldest) job is the reference');
  const cell = (field, id) => table.locator(`tr[data-field="${field}"] td[data-job-id="${id}"]`);
  const fmt2 = (v) => v.toFixed(2);
  for (const id of [a, b]) {
    assert.equal(await cell('final_deformation_mm', id).getAttribute('data-value'), String(results[id].final_deformation_mm));
    assert.ok((await cell('final_deformation_mm', id).innerText()).startsWith(fmt2(results[id].final_deformation_mm)));
  }
  const delta = async (field, id) => Number(await cell(field, id).locator('.delta').getAttribute('data-delta'));
  const want = results[b].final_deformation_mm - results[a].final_deformation_mm;
  assert.ok(Math.abs(want) > 1e-6, 'the two jobs should differ (UTC and SDC)');
  assert.ok(Math.abs((await delta('final_deformation_mm', b)) - want) < 1e-9, 'Δ is not b − a');
  assert.equal(await cell('final_deformation_mm', a).locator('.delta').count(), 0, 'the reference has no Δ');
  // Spec rows: the scope differs, β and material do not.
  assert.equal(await table.locator('tr[data-field=scope]').getAttribute('data-differs'), 'true');
  assert.equal(await table.locator('tr[data-field=beta_deg]').getAttribute('data-differs'), 'false');
  assert.equal(await table.locator('tr[data-field=material]').getAttribute('data-differs'), 'false');
  assert.equal((await cell('scope', b).innerText()).trim(), 'SDC');
  assert.equal(await cell('scope', b).getAttribute('data-differs-from-ref'), 'true');
  assert.match(await cell('scope', a).getAttribute('class'), /\bref\b/, 'the reference column is not marked');
  // Warnings row: the result's codes, or "none".
  const wText = (await cell('warnings', a).innerText()).trim();
  const wWant = results[a].warnings.length ? results[a].warnings.map((w) => w.code).join(', ') : 'none';
  assert.equal(wText, wWant);

  // The plot: one series per job, drawn.
  const plot = page.getByTestId('compare-plot');
  await page.locator('[data-testid=compare-plot] canvas').first().waitFor({ timeout: 10000 });
  assert.equal(await plot.getAttribute('data-series'), '2');
  assert.equal(await plot.getAttribute('data-quantity'), 'transverse_deformation_mm');
  assert.ok((await colouredPixels(page, '[data-testid=compare-plot]')) > 200, 'compare plot looks blank');
  const legend = await page.locator('[data-testid=compare-plot] .u-legend').innerText();
  assert.match(legend, new RegExp(`job ${a} \\(reference\\): UTC`));
  assert.match(legend, new RegExp(`job ${b}: SDC`));
  assert.deepEqual(await unlabelledControls(page), [], 'unlabelled controls on the compare view');
  await page.screenshot({ path: join(art, 'compare.png'), fullPage: true });

  // Another reference: the differences are taken from it.
  await page.locator('#compare-ref').selectOption(b);
  await waitFor(async () => (await table.getAttribute('data-reference')) === b, { what: 'reference to change' });
  assert.ok(Math.abs((await delta('final_deformation_mm', a)) + want) < 1e-9, 'Δ is not a − b after the change');
  assert.match(page.url(), new RegExp(`#/compare\\?jobs=${a},${b}&ref=${b}$`), 'the address keeps the reference');

  // Another quantity, and its CSV: one column per job, one row per sample.
  await page.locator('#compare-quantity').selectOption('insertion_force_n');
  await waitFor(async () => (await plot.getAttribute('data-quantity')) === 'insertion_force_n', { what: 'quantity to change' });
  const [download] = await Promise.all([page.waitForEvent('download'), page.getByTestId('compare-csv').click()]);
  const path = join(art, 'compare.csv');
  await download.saveAs(path);
  const lines = readFileSync(path, 'utf8').trim().split('\n');
  assert.equal(lines[0], `t_s,job_${a}_insertion_force_n,job_${b}_insertion_force_n`);
  assert.equal(lines.length - 1, Number(await plot.getAttribute('data-samples')));
  const series = (await api(daemon.base, 'GET', `/jobs/${a}/deformation`)).body;
  assert.equal(lines.length - 1, series.t_s.length, 'both jobs share the sample times, so the union is one grid');
  const row = lines[1].split(',').map(Number);
  assert.equal(row[0], series.t_s[0]);
  assert.equal(row[1], series.insertion_force_n[0]);

  // Series on different sample times are interpolated onto the reference's (the solver's
  // samples fall at step multiples, so two runs rarely share them).
  const aligned = await page.evaluate(async () => {
    const m = await import('/js/views/compare.js');
    return m.alignOnTime([{ t: [0, 0.1, 0.2], v: [0, 1, 2] }, { t: [0, 0.15, 0.3], v: [0, 3, 6] }], 0);
  });
  assert.deepEqual(aligned.x, [0, 0.1, 0.2, 0.3]);
  assert.deepEqual(aligned.ys[0], [0, 1, 2, null]);
  assert.ok(aligned.ys[1].every((y, i) => Math.abs(y - [0, 2, 4, 6][i]) < 1e-12), `interpolated: ${aligned.ys[1]}`);

  // Any other spec field that differs gets its own row, named by its JSON pointer.
  await page.goto(`${daemon.base}/#/compare?jobs=${a},${d}`);
  await page.getByTestId('compare-table').waitFor({ timeout: 15000 });
  const rel = page.locator('[data-testid=compare-table] tr[data-field="/release_time_s"]');
  assert.equal(await rel.getAttribute('data-differs'), 'true', 'release_time_s difference not shown');
  assert.equal(await page.locator('[data-testid=compare-table] tr[data-field=scope]').getAttribute('data-differs'), 'false');
  assert.equal(await page.locator('[data-testid=compare-table] tr[data-field^="/material"]').count(), 0, 'same material shown as differing');

  // A job that does not exist is left out with a message; fewer than two is refused.
  await page.goto(`${daemon.base}/#/compare?jobs=${a},${c},999999`);
  await page.getByTestId('compare-table').waitFor({ timeout: 15000 });
  assert.match(await textOf(page.getByTestId('compare-error')), /job 999999: not found/);
  assert.equal(await page.locator(`[data-testid=compare-table] th[data-job-id]`).count(), 2);
  assert.equal(await page.getByTestId('compare-table').locator('tr[data-field=beta_deg]').getAttribute('data-differs'), 'true');
  await page.goto(`${daemon.base}/#/compare?jobs=${a}`);
  await page.getByTestId('compare-error').waitFor();
  assert.match(await textOf(page.getByTestId('compare-error')), /at least two jobs/);
  await page.goto(`${daemon.base}/#/compare?jobs=${a},0${a}`);
  await page.getByTestId('compare-error').waitFor();
  assert.match(await textOf(page.getByTestId('compare-error')), new RegExp(`Job ${a} is given 2 times`));
  await page.goto(`${daemon.base}/#/compare?jobs=${a},x7`);
  await page.getByTestId('compare-error').waitFor();
  assert.match(await textOf(page.getByTestId('compare-error')), /“x7” is not a job id/);
  await page.goto(`${daemon.base}/#/compare?jobs=1,2,3,4,5,6,7,8,9`);
  await page.getByTestId('compare-error').waitFor();
  assert.match(await textOf(page.getByTestId('compare-error')), /At most 8 jobs/);
  await page.goto(`${daemon.base}/#/compare?jobs=${a},${b}&ref=${c}`);
  await page.getByTestId('compare-error').waitFor();
  assert.match(await textOf(page.getByTestId('compare-error')), new RegExp(`reference job ${c} is not among`));

  // A study links the runs of each β, its reference scope as the reference.
  const st = await api(daemon.base, 'POST', '/studies', { scopes: ['UTC', 'SDC'], betas_deg: [30], reference: 'SDC', end_time_s: end, release_time_s: end * 0.4, mesh: 'coarse' });
  assert.equal(st.status, 202, `POST /studies: ${JSON.stringify(st.body)}`);
  const jobIds = st.body.job_ids;
  for (const id of jobIds) await finished(id);
  await page.goto(`${daemon.base}/#/studies/${st.body.id}`);
  const link = page.locator('[data-testid=study-compare] a[data-beta="30"]');
  await link.waitFor({ timeout: 20000 });
  const jobsOf = await Promise.all(jobIds.map(async (id) => (await api(daemon.base, 'GET', `/jobs/${id}`)).body));
  const sdc = jobsOf.find((j) => j.spec.scope === 'SDC').id;
  await link.click();
  await page.getByTestId('compare-table').waitFor({ timeout: 15000 });
  assert.equal(await page.getByTestId('compare-table').getAttribute('data-reference'), String(sdc));
  assert.equal(await page.locator('[data-testid=compare-table] th[data-job-id]').count(), 2);

  assert.deepEqual(consoleErrors.filter((e) => !/Failed to load resource/.test(e)), [], 'console errors');
});
