// One click starts the paper's study (POST /studies {"preset": "he2019-table1"}); the study view
// follows its jobs and, once they finish, shows Table I with our differences equal to
// GET /studies/{id}/table (mm, to 0.1 mm) beside the paper's values (He, Bai & Zhou 2019,
// Table I: UTC−SDC / PDC−SDC at 0°: +3.7/+13.0, 30°: −16.7/+1.2, 45°: −48.5/−10.8 mm).
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, colouredPixels, unlabelledControls } from './lib/harness.mjs';

watchdog(560);
const bin = process.argv[2];
const art = artifactsDir('study');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const PAPER_MM = { 0: { UTC: 3.7, PDC: 13.0 }, 30: { UTC: -16.7, PDC: 1.2 }, 45: { UTC: -48.5, PDC: -10.8 } };
/** Same formatting as web_static/js/views/study.js fmtSignedMm(): mm to 0.1 mm, minus U+2212. */
function signed(v) {
  const r = Math.round(v / 0.1) * 0.1;
  const s = Math.abs(r).toFixed(1);
  if (Number(s) === 0) return s;
  return (r > 0 ? '+' : '\u2212') + s;
}

test('the paper study starts with one click and Table I matches the API beside the paper', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '2'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  await page.goto(`${daemon.base}/`);
  // With the real solver, pick the coarse mesh so the nine runs stay short.
  if (!daemon.fakeRunner) await page.locator('#study-mesh').selectOption('coarse');
  // With the synthetic runner, a friction coefficient too (it changes nothing there).
  if (daemon.fakeRunner) await page.locator('#study-friction').fill('0.3');
  const posted = page.waitForRequest((r) => r.method() === 'POST' && r.url().endsWith('/api/v1/studies'));
  await page.getByTestId('start-study').click();
  const body = JSON.parse((await posted).postData());
  // The mesh is always named (coarse unless chosen otherwise).
  assert.deepEqual(body, daemon.fakeRunner ? { preset: 'he2019-table1', mesh: 'coarse', contact: { friction: 0.3 } }
    : { preset: 'he2019-table1', mesh: 'coarse' });
  await page.waitForURL(/#\/studies\/[^/]+$/, { timeout: 15000 });
  const id = decodeURIComponent(page.url().split('#/studies/')[1]);
  const study = await api(daemon.base, 'GET', `/studies/${id}`);
  assert.equal(study.status, 200, `GET /studies/${id}: ${JSON.stringify(study.body)}`);
  const jobIds = study.body.job_ids || (study.body.jobs || []).map((j) => j.id);
  assert.equal(jobIds.length, 9, 'the he2019-table1 preset is 3 scopes × 3 angles');
  if (daemon.fakeRunner) {
    const job = (await api(daemon.base, 'GET', `/jobs/${jobIds[0]}`)).body;
    assert.equal(job.spec.contact.friction, 0.3, 'the study\'s jobs do not carry its friction');
    assert.equal(job.spec.contact.friction_law, 'stick');
  }

  // Progress of the study's jobs is shown while they run.
  const rows = page.locator('[data-testid=job-list] tr[data-job-id]');
  await waitFor(async () => (await rows.count()) === 9, { timeoutMs: 20000, what: '9 job rows' });
  await page.getByTestId('job-progress').first().waitFor();
  await page.screenshot({ path: join(art, 'study-running.png'), fullPage: true });

  // First the study's jobs finish (API), then the page must show the complete table promptly.
  await waitFor(async () => {
    const st = (await api(daemon.base, 'GET', `/studies/${id}`)).body;
    if (st.state === 'failed' || st.state === 'cancelled') {
      const details = await Promise.all(jobIds.map((j) => api(daemon.base, 'GET', `/jobs/${j}`)));
      throw new Error(`study ended ${st.state}: ${JSON.stringify(details.map((d) => [d.body.id, d.body.state, d.body.error]))}`);
    }
    return st.state === 'succeeded';
  }, { timeoutMs: 900000, intervalMs: 1000, what: 'the study to succeed' });
  const apiTable = (await api(daemon.base, 'GET', `/studies/${id}/table`)).body;
  const empty = apiTable.rows.flatMap((r) => Object.entries(r.final_deformation_mm).filter(([, v]) => typeof v !== 'number').map(([s]) => `${s}@${r.beta_deg}`));
  assert.deepEqual(empty, [], `GET /studies/${id}/table has empty cells although every job succeeded: ${JSON.stringify(apiTable)}`);
  const table = page.locator('[data-testid=table1][data-complete=true]');
  await table.waitFor({ timeout: 20000 });
  // Opening the finished study afresh (a new page load of /#/studies/{id}) shows it too.
  await page.goto('about:blank');
  await page.goto(`${daemon.base}/#/studies/${encodeURIComponent(id)}`);
  await table.waitFor({ timeout: 20000 });

  const t = (await api(daemon.base, 'GET', `/studies/${id}/table`)).body;
  assert.equal(t.reference, 'SDC');
  assert.deepEqual(t.rows.map((r) => r.beta_deg).sort((a, b) => a - b), [0, 30, 45]);
  for (const r of t.rows) {
    for (const s of ['UTC', 'PDC']) {
      const mm = r.difference_mm[s];
      assert.equal(typeof mm, 'number', `API table lacks ${s} at β ${r.beta_deg}`);
      const ours = table.locator(`tr[data-beta="${r.beta_deg}"] td[data-col="${s}-SDC"][data-source=ours]`);
      // A cell whose run (or the reference's) warned is marked, with the codes (rows[].warnings).
      const codes = [...new Set([...(r.warnings?.[s] || []), ...(r.warnings?.SDC || [])])];
      assert.equal((await ours.innerText()).trim(), signed(mm) + (codes.length ? ' ⚠' : ''), `ours ${s} β ${r.beta_deg}`);
      assert.equal((await ours.getAttribute('data-warnings')) || '', codes.join(' '), `warnings ${s} β ${r.beta_deg}`);
      assert.equal(Number(await ours.getAttribute('data-value-mm')), mm);
      const paper = table.locator(`tr[data-beta="${r.beta_deg}"] td[data-col="${s}-SDC"][data-source=paper]`);
      assert.equal((await paper.innerText()).trim(), signed(PAPER_MM[r.beta_deg][s]), `paper ${s} β ${r.beta_deg}`);
      const stop = r.drive_stop_difference_mm[s];
      assert.equal(typeof stop, 'number', `API table lacks the drive-stop difference of ${s} at β ${r.beta_deg}`);
      const stopCell = table.locator(`tr[data-beta="${r.beta_deg}"] td[data-col="${s}-SDC-drive-stop"]`);
      assert.equal(Number(await stopCell.getAttribute('data-value-mm')), stop, `drive stop ${s} β ${r.beta_deg}`);
      assert.equal((await stopCell.innerText()).trim(), signed(stop), `drive stop text ${s} β ${r.beta_deg}`);
    }
    for (const s of ['UTC', 'PDC', 'SDC']) {
      const cell = table.locator(`tr[data-beta="${r.beta_deg}"] td[data-col="${s}-final"]`);
      assert.equal(Number(await cell.getAttribute('data-value-mm')), r.final_deformation_mm[s], `final ${s} β ${r.beta_deg}`);
      assert.equal((await cell.getAttribute('data-warnings')) || '', (r.warnings?.[s] || []).join(' '), `final warnings ${s} β ${r.beta_deg}`);
      assert.equal(typeof r.final_range_mm[s], 'number', `API table lacks the final range of ${s} at β ${r.beta_deg}`);
      assert.equal(Number(await cell.getAttribute('data-range-mm')), r.final_range_mm[s], `final range ${s} β ${r.beta_deg}`);
    }
  }
  // The paper's trend criteria per observable: each cell is the API's verdict and margin.
  const trend = page.getByTestId('table1-trend');
  for (const [obs, o] of Object.entries(t.trend.observables)) {
    assert.equal(o.criteria.length, 5, `${obs}: 2 criteria per small scope + UTC below PDC`);
    for (const c of o.criteria) {
      const cell = trend.locator(`td[data-criterion="${c.id}:${c.scope}"][data-observable="${obs}"]`);
      assert.equal(await cell.getAttribute('data-holds'), typeof c.holds === 'boolean' ? String(c.holds) : '', `${obs} ${c.id} ${c.scope}`);
      const margin = await cell.getAttribute('data-margin-mm');
      assert.equal(margin === '' ? null : Number(margin), c.margin_mm, `${obs} ${c.id} ${c.scope} margin`);
      assert.match((await cell.innerText()).trim(), c.holds === true ? /^yes/ : c.holds === false ? /^no/ : /^–/);
    }
    const all = trend.locator(`td[data-criterion=all][data-observable="${obs}"]`);
    assert.equal(await all.getAttribute('data-holds'), typeof o.holds === 'boolean' ? String(o.holds) : '', `${obs} all`);
  }
  // The paper's own Table I meets its claim (He, Bai & Zhou 2019: −48.5 < −10.8 mm at 45°, ...).
  assert.equal(t.trend.observables.paper.holds, true);
  const states = await rows.evaluateAll((trs) => trs.map((tr) => tr.dataset.state));
  assert.deepEqual(states, Array(9).fill('succeeded'));

  const chart = page.locator('[data-testid=table1-chart] canvas');
  await chart.first().waitFor({ timeout: 10000 });
  await page.waitForTimeout(300);
  const px = await colouredPixels(page, '[data-testid=table1-chart]');
  console.log(`# difference-vs-β chart: ${px} coloured pixels`);
  assert.ok(px > 100, `difference chart looks blank (${px})`);
  await page.screenshot({ path: join(art, 'study-table1-1280.png'), fullPage: true });
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(art, 'study-table1-phone.png'), fullPage: true });
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `study page overflows a 390 px viewport by ${overflow} px`);

  // A study with replicas (POST /studies {"replicas": 2}): Table I gains a column group with each
  // difference's mean [min, max] over the replicas, equal to the API's.
  await page.setViewportSize({ width: 1280, height: 900 });
  const rs = await api(daemon.base, 'POST', '/studies',
    { scopes: ['UTC', 'SDC'], betas_deg: [0], replicas: 2, mesh: 'coarse', end_time_s: 0.05 });
  assert.equal(rs.status, 202, JSON.stringify(rs.body));
  assert.equal(rs.body.job_ids.length, 4);
  await waitFor(async () => (await api(daemon.base, 'GET', `/studies/${rs.body.id}`)).body.state === 'succeeded',
    { timeoutMs: 120000, intervalMs: 500, what: 'the replica study to succeed' });
  await page.goto(`${daemon.base}/#/studies/${encodeURIComponent(rs.body.id)}`);
  const rtable = page.locator('[data-testid=table1][data-complete=true]');
  await rtable.waitFor({ timeout: 20000 });
  const rt = (await api(daemon.base, 'GET', `/studies/${rs.body.id}/table`)).body;
  const spreadUtc = rt.rows[0].replicas.difference_mm.UTC;
  assert.equal(rt.rows[0].replicas.n, 2);
  const rcell = rtable.locator('tr[data-beta="0"] td[data-col="UTC-SDC-replicas"]');
  assert.equal(Number(await rcell.getAttribute('data-mean-mm')), spreadUtc.mean);
  assert.equal((await rcell.innerText()).trim(),
    `${signed(spreadUtc.mean)} [${signed(spreadUtc.min)}, ${signed(spreadUtc.max)}]`);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
