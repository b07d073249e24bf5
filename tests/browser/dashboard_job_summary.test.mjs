// The job page's result summary in groups (deformation, contact, energy, numerics), each value
// with its unit and a plain label, every field of GET /jobs/{id}/result shown once; the
// deformation and energy plots mark the release (spec) and the drive stop (result).
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor } from './lib/harness.mjs';

watchdog(200);
const bin = process.argv[2];
const art = artifactsDir('job-summary');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

test('the result summary is grouped with units and the plots mark the release and the drive stop', async () => {
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  // The default profile (synthetic runner: 3.4 s of wall time): release 0.6 s, drive stop 0.97 s.
  const sub = await api(daemon.base, 'POST', '/jobs', { scope: 'UTC', beta_deg: 30, material: 'he2019', mesh: 'coarse' });
  assert.equal(sub.status, 202, JSON.stringify(sub.body));
  const id = sub.body.id;
  await waitFor(async () => (await api(daemon.base, 'GET', `/jobs/${id}`)).body.state === 'succeeded',
    { timeoutMs: 60000, intervalMs: 300, what: 'the job to succeed' });
  const result = (await api(daemon.base, 'GET', `/jobs/${id}/result`)).body;
  const spec = (await api(daemon.base, 'GET', `/jobs/${id}`)).body.spec;

  await page.goto(`${daemon.base}/#/jobs/${encodeURIComponent(id)}`);
  const summary = page.getByTestId('result-summary');
  await summary.waitFor({ timeout: 20000 });
  const groups = await summary.locator('section.summary-group').evaluateAll((els) => els.map((e) => e.dataset.group));
  assert.deepEqual(groups, ['deformation', 'contact', 'energy', 'numerics']);
  assert.equal(await summary.locator('h3').evaluateAll((els) => els.map((e) => e.textContent).join(',')), 'Deformation,Contact,Energy,Numerics');

  // Every number, flag and tip region of the result once (the runner label stands apart, above;
  // job_id is the page's own),
  // none under its raw API name.
  const fields = Object.entries(result).filter(([k, v]) => !['runner', 'job_id'].includes(k) && ['number', 'boolean', 'string'].includes(typeof v)).map(([k]) => k).sort();
  const shown = await summary.locator('dd[data-field]').evaluateAll((els) => els.map((e) => e.dataset.field));
  assert.deepEqual([...shown].sort(), fields, 'summary fields differ from the result\'s');
  const labels = await summary.locator('dt').allInnerTexts();
  assert.ok(!labels.some((t) => t.includes('_')), `raw field names among the labels: ${labels.filter((t) => t.includes('_'))}`);
  // A field's group and its text with its unit.
  const cases = [
    ['final_deformation_mm', 'deformation', `${result.final_deformation_mm.toFixed(2)} mm`],
    ['drive_stop_time_s', 'deformation', `${result.drive_stop_time_s.toFixed(3)} s`],
    ['peak_contact_force_n', 'contact', `${result.peak_contact_force_n.toFixed(3)} N`],
    ['max_penetration_wall_fraction', 'contact', `${(100 * result.max_penetration_wall_fraction).toFixed(1)} %`],
    ['final_internal_energy_j', 'energy', null],
    ['fraction_time_ratio_below_10pct', 'energy', `${(100 * result.fraction_time_ratio_below_10pct).toFixed(1)} %`],
    ['dt_s', 'numerics', `${result.dt_s.toExponential(2)} s`],
    ['steps', 'numerics', String(result.steps)],
  ];
  for (const [k, group, text] of cases) {
    const dd = summary.locator(`section[data-group=${group}] dd[data-field=${k}]`);
    assert.equal(await dd.count(), 1, `${k} not in the ${group} group`);
    if (text) assert.equal((await dd.innerText()).trim(), text, k);
    else assert.match((await dd.innerText()).trim(), / J$/, `${k} without its unit`);
  }
  // The tip region in words.
  assert.equal((await summary.locator('dd[data-field=final_tip_region]').innerText()).trim(), result.final_tip_region.replace(/_/g, ' '));

  // Markers: the release of the spec and the drive stop of the result, on both plots, drawn.
  const dp = page.getByTestId('deformation-plot');
  await waitFor(async () => (await dp.getAttribute('data-marker-drive-stop')) !== null, { timeoutMs: 20000, what: 'the drive-stop marker' });
  for (const tid of ['deformation-plot', 'energy-plot']) {
    const el = page.getByTestId(tid);
    assert.equal(Number(await el.getAttribute('data-marker-release')), spec.release_time_s, `${tid} release`);
    assert.equal(Number(await el.getAttribute('data-marker-drive-stop')), result.drive_stop_time_s, `${tid} drive stop`);
  }
  await page.waitForTimeout(300);
  const drawn = await page.evaluate(([release, stop]) => {
    const u = document.querySelector('[data-testid=deformation-plot] [data-plot=deformation]').uplot;
    const ctx = u.ctx;
    const count = (x, test) => {
      const px = Math.round(u.valToPos(x, 'x', true));
      const { top, height } = u.bbox;
      const d = ctx.getImageData(px - 1, top, 3, height).data;
      let n = 0;
      for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 128 && test(d[i], d[i + 1], d[i + 2])) n++;
      return n;
    };
    return {
      release: count(release, (r, g, b) => Math.abs(r - 110) < 25 && Math.abs(g - 119) < 25 && Math.abs(b - 129) < 25),
      stop: count(stop, (r, g, b) => r < 70 && g < 70 && b < 70),
    };
  }, [spec.release_time_s, result.drive_stop_time_s]);
  assert.ok(drawn.release > 20, `release marker not drawn (${drawn.release} pixels)`);
  assert.ok(drawn.stop > 20, `drive-stop marker not drawn (${drawn.stop} pixels)`);
  await page.screenshot({ path: join(art, 'job-summary.png'), fullPage: true });
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
