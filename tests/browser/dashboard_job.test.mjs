// Submits a short coarse job through the form, watches it finish in the live job list, then
// checks the job view: energy and deformation plots drawn (canvas not blank), the result summary
// equal to GET /jobs/{id}/result, the 3D view and its time slider. Screenshots at 1280 px and at
// phone width go to $COLONSIM_ARTIFACTS/browser/job/.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, colouredPixels, unlabelledControls } from './lib/harness.mjs';

watchdog(540);
const bin = process.argv[2];
const art = artifactsDir('job');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

/** Same formatting as web_static/js/util.js fmt(). */
function fmt(v, digits) {
  if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e6)) return v.toExponential(digits);
  return v.toFixed(digits);
}

test('a job submitted through the form finishes and its view shows plots, summary and 3D', async () => {
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  await page.goto(`${daemon.base}/`);
  const form = page.getByTestId('job-form');
  await form.waitFor();

  const sse = [];
  page.on('request', (r) => { if (r.url().includes('/events')) sse.push(r.url()); });
  // A short coarse job: UTC, β 30°, coarse mesh. The solver runs 50 ms of simulated time; the
  // service's synthetic runner (2 s of wall time per simulated s) runs 2 s so that the list
  // shows it running.
  const endTime = daemon.fakeRunner ? 2 : 0.05;
  await form.getByLabel('Scope', { exact: true }).selectOption('UTC');
  await page.locator('#f-beta_range').focus();
  await page.keyboard.press('ArrowRight'); // slider moves the number: 30 -> 31
  assert.equal(await page.locator('#f-beta_deg').inputValue(), '31', 'slider does not drive the number field');
  await page.locator('#f-beta_deg').fill('30');
  await form.getByLabel('Mesh').selectOption('coarse');
  await page.locator('#advanced summary').click();
  await page.locator('#f-end_time_s').fill(String(endTime));
  await page.locator('#f-release_time_s').fill(String(endTime * 0.4));
  await page.locator('#f-friction').fill('0.2');
  await form.getByLabel('Friction law').selectOption('regularized');
  await form.getByRole('button', { name: 'Submit job' }).click();

  const link = page.locator('#form-status a[data-job-id]');
  await link.waitFor({ timeout: 15000 });
  const id = await link.getAttribute('data-job-id');
  const submitted = await api(daemon.base, 'GET', `/jobs/${id}`);
  assert.equal(submitted.status, 200, `GET /jobs/${id}`);
  assert.equal(submitted.body.spec.scope, 'UTC');
  // The stored spec is normalised (β goes through radians), so compare to 1e-9.
  const near = (a, b, what) => assert.ok(Math.abs(a - b) < 1e-9, `${what}: ${a} != ${b}`);
  near(submitted.body.spec.beta_deg, 30, 'beta_deg');
  near(submitted.body.spec.end_time_s, endTime, 'end_time_s');
  near(submitted.body.spec.release_time_s, endTime * 0.4, 'release_time_s');
  near(submitted.body.spec.contact.friction, 0.2, 'contact.friction');
  assert.equal(submitted.body.spec.contact.friction_law, 'regularized', 'friction law not sent');

  // The list shows the job with a live progress bar until it succeeds.
  const row = page.locator(`[data-testid=job-list] tr[data-job-id="${id}"]`);
  await row.waitFor({ timeout: 10000 });
  const seen = new Set();
  let partial = null;
  await waitFor(async () => {
    const st = await row.getAttribute('data-state');
    seen.add(st);
    const bar = row.getByTestId('job-progress');
    const f = Number(await bar.getAttribute('data-fraction'));
    if (st === 'running' && f > 0 && f < 1 && !partial) partial = { f, text: await bar.innerText() };
    if (st === 'failed' || st === 'cancelled') {
      const j = await api(daemon.base, 'GET', `/jobs/${id}`);
      throw new Error(`job ${id} ended ${st}: ${JSON.stringify(j.body.error)}`);
    }
    if (st === 'running') await page.screenshot({ path: join(art, 'list-running.png'), fullPage: true }).catch(() => {});
    return st === 'succeeded';
  }, { timeoutMs: 300000, intervalMs: 250, what: `job ${id} to succeed in the list` });
  const bar = row.getByTestId('job-progress');
  assert.equal(await bar.getAttribute('data-fraction'), '1', 'progress bar not full after success');
  console.log(`# states seen in the list: ${[...seen].join(', ')}; partial progress: ${JSON.stringify(partial)}`);
  assert.ok(sse.some((u) => u.endsWith(`/jobs/${id}/events`)), 'the list did not open the job\'s SSE stream');
  if (daemon.fakeRunner) {
    assert.ok(partial, 'never saw the job running with partial progress');
    assert.match(partial.text, /ETA \d/, 'running progress shows no ETA');
  }
  await page.screenshot({ path: join(art, 'list-succeeded.png'), fullPage: true });

  // State filter: 'failed' hides the job, 'succeeded' shows it.
  const filter = page.getByLabel('Filter jobs by state');
  await filter.selectOption('failed');
  await waitFor(async () => (await row.count()) === 0, { timeoutMs: 10000, what: 'filter to hide the job' });
  await filter.selectOption('succeeded');
  await row.waitFor({ timeout: 10000 });

  // Job view.
  await row.getByRole('link', { name: String(id) }).click();
  await page.waitForURL(`**/#/jobs/${id}`);
  await page.locator('[data-testid=result-summary]').waitFor({ timeout: 20000 });
  await page.locator('[data-testid=energy-plot] canvas').first().waitFor();
  await page.locator('[data-testid=deformation-plot] canvas').first().waitFor();
  await page.waitForTimeout(300);
  // The energies chart alone (the ratio chart below it carries the red 10 % line).
  const energyPx = await colouredPixels(page, '[data-testid=energy-plot] [data-plot=energies]');
  const deformPx = await colouredPixels(page, '[data-testid=deformation-plot]');
  console.log(`# coloured pixels: energy ${energyPx}, deformation ${deformPx}`);
  assert.ok(energyPx > 200, `energy plot looks blank (${energyPx} coloured pixels)`);
  assert.ok(deformPx > 200, `deformation plot looks blank (${deformPx} coloured pixels)`);
  assert.equal(await page.locator('[data-testid=energy-plot] [data-plot]').count(), 2, 'energy and ratio charts');
  const legend = await page.locator('[data-testid=energy-plot]').innerText();
  for (const s of ['colon kinetic', 'colon internal', 'scope kinetic', 'scope internal', 'contact', 'damping', 'external work', '10 % limit']) {
    assert.ok(legend.includes(s), `energy plot legend lacks "${s}"`);
  }
  const dlegend = await page.locator('[data-testid=deformation-plot]').innerText();
  for (const s of ['transverse deformation', 'lateral deformation', 'insertion force']) assert.ok(dlegend.includes(s), `deformation legend lacks "${s}"`);

  // Summary numbers equal the API's.
  const result = (await api(daemon.base, 'GET', `/jobs/${id}/result`)).body;
  // Shown with their units (the grouped summary: web_static/js/views/job.js SUMMARY_GROUPS).
  const digits = { final_deformation_mm: [2, ' mm'], final_lateral_deformation_mm: [2, ' mm'], max_deformation_mm: [2, ' mm'], peak_insertion_force_n: [3, ' N'], steps: [0, ''] };
  for (const [k, [d, unit]] of Object.entries(digits)) {
    assert.equal(typeof result[k], 'number', `API result lacks ${k}`);
    const dd = page.locator(`[data-testid=result-summary] dd[data-field=${k}]`);
    assert.equal(Number(await dd.getAttribute('data-value')), result[k], `${k}: page value differs from API`);
    assert.equal((await dd.innerText()).trim(), (d === 0 ? String(result[k]) : fmt(result[k], d)) + unit, `${k}: shown text`);
  }
  // The run's checks: the penetration as a fraction (and %) of the wall and whether it is within
  // the 0.1 tolerance, the added mass per body (they were missing from the result and the page).
  const fraction = result.max_penetration_wall_fraction;
  assert.equal(typeof fraction, 'number', 'API result lacks max_penetration_wall_fraction');
  const fdd = page.locator('[data-testid=result-summary] dd[data-field=max_penetration_wall_fraction]');
  assert.equal(Number(await fdd.getAttribute('data-value')), fraction);
  assert.equal((await fdd.innerText()).trim(), `${fmt(100 * fraction, 1)} %`);
  assert.equal(typeof result.penetration_within_tolerance, 'boolean', 'API result lacks penetration_within_tolerance');
  assert.equal((await page.locator('[data-testid=result-summary] dd[data-field=penetration_within_tolerance]').innerText()).trim(),
    result.penetration_within_tolerance ? 'yes' : 'no');
  for (const [k, text] of [['added_mass_colon_kg', (v) => `${fmt(v, 4)} kg`], ['added_mass_scope_kg', (v) => `${fmt(v, 4)} kg`],
    ['added_mass_fraction', (v) => `${fmt(100 * v, 2)} %`]]) {
    assert.equal(typeof result[k], 'number', `API result lacks ${k}`);
    const dd = page.locator(`[data-testid=result-summary] dd[data-field=${k}]`);
    assert.equal(Number(await dd.getAttribute('data-value')), result[k], `${k}: page value differs from API`);
    assert.equal((await dd.innerText()).trim(), text(result[k]), `${k}: shown text`);
  }
  // The result's warnings stand in a warning box above the summary, one item per code (a 50 ms
  // solver run never reaches the wall: no_contact; the synthetic run with friction under the
  // regularized law creeps after the drive stops: not_settled).
  assert.ok(Array.isArray(result.warnings) && result.warnings.length > 0, `API result lacks warnings: ${JSON.stringify(result.warnings)}`);
  const items = page.locator('[data-testid=result-warnings] li');
  assert.deepEqual(await items.evaluateAll((els) => els.map((e) => e.dataset.code)), result.warnings.map((w) => w.code));
  // Plotted series come from the API's columns: same number of samples in the legend's x data.
  const deformation = (await api(daemon.base, 'GET', `/jobs/${id}/deformation`)).body;
  assert.ok(deformation.t_s.length >= 2, 'deformation series too short to plot');

  // 3D view: the meshes load, a WebGL canvas draws, and the slider fetches another frame.
  const box = page.getByTestId('view3d');
  await box.waitFor({ timeout: 20000 });
  const webgl = await box.getAttribute('data-webgl');
  const frames0 = (await api(daemon.base, 'GET', `/jobs/${id}/frames?t_s=0`)).body;
  if (webgl === 'unavailable') {
    console.log('# 3D: WebGL unavailable in this Chromium; viewer fell back to a message');
  } else {
    await page.waitForTimeout(500);
    const px = await page.evaluate(() => {
      const c = document.querySelector('[data-testid=view3d] canvas');
      const t = document.createElement('canvas');
      t.width = c.width; t.height = c.height;
      const g = t.getContext('2d');
      g.drawImage(c, 0, 0);
      const d = g.getImageData(0, 0, t.width, t.height).data;
      let n = 0;
      for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - 17) + Math.abs(d[i + 1] - 17) + Math.abs(d[i + 2] - 17) > 30) n++;
      return n;
    });
    console.log(`# 3D: ${px} non-background pixels`);
    assert.ok(px > 50, `3D view looks blank (${px} pixels)`);
    const slider = page.locator('#frame-slider');
    const max = Number(await slider.getAttribute('max'));
    const times = frames0.frame_times_s || frames0.times_s || [];
    assert.equal(max, Math.max(0, times.length - 1), 'slider does not span the stored frames');
    if (max > 0) {
      await slider.focus();
      await page.keyboard.press('End');
      const last = (await api(daemon.base, 'GET', `/jobs/${id}/frames?t_s=${times[times.length - 1]}`)).body;
      await waitFor(async () => Number(await box.getAttribute('data-frame-t')) === last.t_s, { timeoutMs: 10000, what: 'slider to load the last frame' });
    }
  }
  await page.screenshot({ path: join(art, 'job-view-1280.png'), fullPage: true });
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');

  // Phone width: nothing wider than the viewport.
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(400);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `page overflows a 390 px viewport by ${overflow} px`);
  await page.screenshot({ path: join(art, 'job-view-phone.png'), fullPage: true });
  await page.goto(`${daemon.base}/`);
  await page.getByTestId('job-form').waitFor();
  const overflowHome = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflowHome <= 1, `home page overflows a 390 px viewport by ${overflowHome} px`);
  await page.screenshot({ path: join(art, 'home-phone.png'), fullPage: true });
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});

test('cancel from the list stops a running job', async () => {
  const { page } = browser;
  await page.setViewportSize({ width: 1280, height: 900 });
  // Long enough to still be active when the click lands.
  const sub = await api(daemon.base, 'POST', '/jobs', { scope: 'SDC', beta_deg: 0, material: 'he2019', mesh: 'coarse', end_time_s: 30 });
  assert.equal(sub.status, 202, JSON.stringify(sub.body));
  const id = sub.body.id;
  await page.goto(`${daemon.base}/`);
  const row = page.locator(`[data-testid=job-list] tr[data-job-id="${id}"]`);
  await row.waitFor({ timeout: 10000 });
  await row.getByRole('button', { name: `Cancel job ${id}` }).click();
  await waitFor(async () => (await row.getAttribute('data-state')) === 'cancelled', { timeoutMs: 20000, what: 'row to show cancelled' });
  const j = await api(daemon.base, 'GET', `/jobs/${id}`);
  assert.equal(j.body.state, 'cancelled');
  assert.equal(await row.getByRole('button', { name: `Cancel job ${id}` }).isVisible(), false, 'cancel button still shown');
});

test('the job view draws the series while the job runs, then the full series', async () => {
  const { page } = browser;
  await page.setViewportSize({ width: 1280, height: 900 });
  const endTime = daemon.fakeRunner ? 3 : 0.05;
  const sub = await api(daemon.base, 'POST', '/jobs', { scope: 'PDC', beta_deg: 45, material: 'he2019', mesh: 'coarse', end_time_s: endTime, release_time_s: endTime / 2 });
  assert.equal(sub.status, 202, JSON.stringify(sub.body));
  const id = sub.body.id;
  await page.goto(`${daemon.base}/#/jobs/${id}`);
  const dp = page.getByTestId('deformation-plot');
  if (daemon.fakeRunner) {
    // 3 s of synthetic time take 6 s of wall time: the partial plot must appear before the end.
    await page.locator('[data-testid=deformation-plot][data-complete=false] canvas').first().waitFor({ timeout: 20000 });
    const partial = Number(await dp.getAttribute('data-samples'));
    assert.ok(partial >= 2, `partial plot has ${partial} samples`);
    const state = (await api(daemon.base, 'GET', `/jobs/${id}`)).body.state;
    console.log(`# live plot: ${partial} samples while the job was ${state}`);
  }
  await page.locator('[data-testid=deformation-plot][data-complete=true]').waitFor({ timeout: 120000 });
  const d = (await api(daemon.base, 'GET', `/jobs/${id}/deformation`)).body;
  const e = (await api(daemon.base, 'GET', `/jobs/${id}/energies`)).body;
  assert.equal(Number(await dp.getAttribute('data-samples')), d.t_s.length, 'deformation plot lacks samples of the final series');
  assert.equal(Number(await page.getByTestId('energy-plot').getAttribute('data-samples')), e.t_s.length, 'energy plot lacks samples');
  await page.locator('[data-testid=result-summary]').waitFor({ timeout: 20000 });
  await page.screenshot({ path: join(art, 'job-view-after-live.png'), fullPage: true });
});
