// The job view's energy chart keeps every series readable when they span many decades, as a real
// insertion run's do (work and dissipation in mJ, kinetic energies 1e-6 to 1e-4 J, the contact
// energy far smaller). The synthetic runner's energies are rewritten on their way to the page
// (page.route) to add such series: a contact energy of 1e-10 J, a scope internal energy of
// 1e-6 J/s * t, a damping of 2e-4 J/s * t, while the scope kinetic energy stays 0.
// Checks: the log axis is the default and is labelled, its y range covers the tiny contact energy
// and the largest energy, values at 0 are left out (null, named in the note), energies are in mJ
// below 1 J and in J from 1 J on, and the linear / log choice survives the live refresh of a
// running job and a reload. Screenshots go to $COLONSIM_ARTIFACTS/browser/energy/.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, unlabelledControls } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('energy');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const CONTACT_J = 1e-10;
let workFactor = 1;  // external work multiplier in the rewritten energies (200: over 1 J)

/** The stored energies with the small series of a real run added. */
function rewrite(e) {
  const t = e.t_s;
  return {
    ...e,
    contact_j: t.map(() => CONTACT_J),
    scope_internal_j: t.map((s) => 1e-6 * s),
    damping_j: t.map((s) => 2e-4 * s),
    scope_kinetic_j: t.map(() => 0),
    external_work_j: e.external_work_j.map((w) => w * workFactor),
  };
}

/** The energies chart's state: its data attributes and, from the uPlot instance, y range and data. */
async function chart(page) {
  return page.evaluate(() => {
    const a = document.querySelector('[data-testid=energy-plot] [data-plot=energies]');
    const u = a.uplot;
    return {
      scale: a.dataset.scale, unit: a.dataset.unit,
      yMin: u.scales.y.min, yMax: u.scales.y.max, attrMin: Number(a.dataset.yMin), attrMax: Number(a.dataset.yMax),
      distr: u.scales.y.distr,
      labels: u.series.slice(1).map((s) => s.label),
      data: u.data.slice(1),
      checked: document.querySelector('[data-testid=energy-plot] input[type=radio]:checked')?.value,
      axis: u.axes.map((x) => x.label),
      note: document.querySelector('[data-testid=energy-plot] [data-role=log-note]').textContent,
      samples: Number(a.closest('[data-testid=energy-plot]').dataset.samples),
    };
  });
}

const series = (c, name) => c.data[c.labels.findIndex((l) => l.startsWith(`${name} (`))];

/** Log axis: the contact energy (constant, tiny) and the largest energy are inside the y range. */
function assertLogCovers(c, what) {
  assert.equal(c.scale, 'log', `${what}: scale`);
  assert.equal(c.distr, 3, `${what}: uPlot y distr`);
  assert.equal(c.attrMin, c.yMin, `${what}: data-y-min mirrors the scale`);
  assert.equal(c.attrMax, c.yMax, `${what}: data-y-max mirrors the scale`);
  const f = c.unit === 'mJ' ? 1e3 : 1;
  const contact = series(c, 'contact');
  assert.ok(contact.length >= 2 && contact.every((v) => v !== null && Math.abs(v - CONTACT_J * f) <= 1e-9 * CONTACT_J * f),
    `${what}: contact series not drawn at ${CONTACT_J * f} ${c.unit}: ${contact.slice(0, 5)}`);
  assert.ok(c.yMin > 0 && c.yMin <= CONTACT_J * f, `${what}: y min ${c.yMin} above the contact energy ${CONTACT_J * f}`);
  const peak = Math.max(...c.data.flat().filter((v) => v !== null));
  assert.ok(c.yMax >= peak, `${what}: y max ${c.yMax} below the largest energy ${peak}`);
  assert.ok(c.yMax <= 100 * peak, `${what}: y max ${c.yMax} more than two decades above ${peak}`);
  // Zeros are gaps on a log axis, and the note says which series never rise above 0.
  assert.ok(series(c, 'scope kinetic').every((v) => v === null), `${what}: zero scope kinetic energy not null on the log axis`);
  assert.match(c.note, /not drawn: .*scope kinetic/, `${what}: note does not name the series left out`);
  assert.ok(c.axis.includes(`energy (${c.unit}, log)`), `${what}: axis label ${JSON.stringify(c.axis)}`);
}

async function pick(page, value) {
  await page.locator('[data-testid=energy-plot] fieldset').getByLabel(value, { exact: true }).check();
  await waitFor(async () => (await chart(page)).scale === value, { timeoutMs: 5000, what: `energy axis to become ${value}` });
}

/** Waits until the running job's live refresh has added samples to the energies chart. */
async function nextUpdate(page, id, after) {
  return waitFor(async () => {
    const c = await chart(page);
    return c.samples > after && c;
  }, { timeoutMs: 15000, intervalMs: 100, what: `job ${id}: the live refresh to add samples beyond ${after}` });
}

test('energy chart: log axis by default, tiny series inside its range, mJ, toggle kept across refreshes', async () => {
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page, consoleErrors } = browser;
  await page.route(/\/api\/v1\/jobs\/\d+\/energies$/, async (route) => {
    const r = await route.fetch();
    if (!r.ok()) return route.fulfill({ response: r });
    return route.fulfill({ response: r, json: rewrite(await r.json()) });
  });
  // The synthetic runner takes 2 s of wall time per simulated s: 8 s run 16 s, several 2 s
  // refreshes while the job runs. The real solver's 50 ms run ends before a refresh.
  const endTime = daemon.fakeRunner ? 8 : 0.05;
  const sub = await api(daemon.base, 'POST', '/jobs', { scope: 'UTC', beta_deg: 30, material: 'he2019', mesh: 'coarse', end_time_s: endTime, release_time_s: endTime / 2 });
  assert.equal(sub.status, 202, JSON.stringify(sub.body));
  const id = sub.body.id;
  await page.goto(`${daemon.base}/#/jobs/${id}`);
  const ep = page.getByTestId('energy-plot');
  await page.locator('[data-testid=energy-plot] [data-plot=energies] canvas').first().waitFor({ timeout: 20000 });

  let c = await chart(page);
  assert.equal(c.checked, 'log', 'the log axis is not the default');
  assert.equal(c.unit, 'mJ', 'energies below 1 J not in mJ');
  for (const s of ['colon kinetic', 'colon internal', 'scope kinetic', 'scope internal', 'contact', 'damping', 'external work']) {
    assert.ok(c.labels.includes(`${s} (mJ)`), `legend lacks "${s} (mJ)": ${c.labels}`);
  }
  assert.ok((await ep.innerText()).includes('external work (mJ)'), 'legend text lacks the unit');
  assertLogCovers(c, 'default');
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');

  if (daemon.fakeRunner) {
    assert.equal(await ep.getAttribute('data-complete'), 'false', 'job already finished: no live refresh to check');
    // Linear: the contact energy is a flat line at the bottom, 1e-7 mJ on a mJ axis.
    await pick(page, 'linear');
    c = await chart(page);
    assert.equal(c.distr, 1, 'linear axis still log');
    assert.ok(c.axis.includes('energy (mJ)'), `linear axis label ${JSON.stringify(c.axis)}`);
    assert.equal(c.note, '', 'log note shown on the linear axis');
    assert.ok(series(c, 'scope kinetic').every((v) => v === 0), 'zeros dropped on the linear axis');
    assert.ok((CONTACT_J * 1e3 - c.yMin) / (c.yMax - c.yMin) < 1e-6, 'the contact energy should be unreadable on the linear axis');
    const n1 = c.samples;
    c = await nextUpdate(page, id, n1);
    assert.equal(c.checked, 'linear', 'the live refresh reset the radios');
    assert.equal(c.scale, 'linear', 'the live refresh reset the axis to log');
    assert.equal(c.distr, 1, 'the live refresh reset the uPlot scale');
    console.log(`# linear kept over a refresh: ${n1} -> ${c.samples} samples`);
    // Back to log; the next refresh keeps it and the range still covers the new samples.
    await pick(page, 'log');
    const n2 = (await chart(page)).samples;
    c = await nextUpdate(page, id, n2);
    assert.equal(c.checked, 'log');
    assertLogCovers(c, 'log after a refresh');
    console.log(`# log kept over a refresh: ${n2} -> ${c.samples} samples; y ${c.yMin} .. ${c.yMax} mJ`);
    await page.screenshot({ path: join(art, 'energy-log-running.png'), fullPage: true });
  }

  await page.locator('[data-testid=energy-plot][data-complete=true]').waitFor({ timeout: 120000 });
  c = await chart(page);
  const e = (await api(daemon.base, 'GET', `/jobs/${id}/energies`)).body;
  assert.equal(c.samples, e.t_s.length, 'final energies not all plotted');
  assertLogCovers(c, 'final');
  await page.locator('[data-testid=result-summary]').waitFor({ timeout: 20000 });
  await page.screenshot({ path: join(art, 'job-view-log.png'), fullPage: true });
  await ep.screenshot({ path: join(art, 'energy-log.png') });

  // The choice is kept across a reload.
  await pick(page, 'linear');
  await page.reload();
  await page.locator('[data-testid=energy-plot][data-complete=true] [data-plot=energies] canvas').first().waitFor();
  c = await chart(page);
  assert.equal(c.checked, 'linear', 'linear not kept across a reload');
  assert.equal(c.scale, 'linear');
  await page.screenshot({ path: join(art, 'job-view-linear.png'), fullPage: true });
  await ep.screenshot({ path: join(art, 'energy-linear.png') });

  // From 1 J on, the chart is in J.
  await pick(page, 'log');
  workFactor = 200;
  await page.reload();
  await page.locator('[data-testid=energy-plot][data-complete=true] [data-plot=energies] canvas').first().waitFor();
  c = await chart(page);
  assert.equal(c.unit, 'J', `external work of ${Math.max(...e.external_work_j) * workFactor} J not shown in J`);
  assert.ok(c.labels.includes('external work (J)'), `legend lacks "external work (J)": ${c.labels}`);
  assertLogCovers(c, 'in J');
  await ep.screenshot({ path: join(art, 'energy-log-J.png') });
  assert.deepEqual(consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
