// A robustness study (POST /studies "robustness") on the study page: Table I's band of each cell
// (median [p05, p95] over the samples), the fraction of the samples per trend criterion, the
// warned runs and a sensitivity chart (Spearman ρ per input) per difference cell, each equal
// to GET /studies/{id}/table "robustness".
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, unlabelledControls } from './lib/harness.mjs';

watchdog(560);
const bin = process.argv[2];
const art = artifactsDir('robustness');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

/** Same formatting as web_static/js/util.js fmtSigned(). */
function signed(v) {
  const s = Math.abs(v).toFixed(2);
  if (Number(s) === 0) return s;
  return (v > 0 ? '+' : '\u2212') + s;
}

test('a robustness study shows each cell\'s band, the trend fractions and a sensitivity chart per cell', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '2'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  const body = {
    scopes: ['UTC', 'PDC', 'SDC'], betas_deg: [30, 45],
    end_time_s: daemon.fakeRunner ? 0.1 : 0.01, mesh: 'coarse',
    robustness: {
      samples: 3, seed: 4,
      vary: [{ pointer: '/colon/wall_thickness_mm', min: 1.5, max: 3 }, { pointer: '/contact/friction', min: 0, max: 0.1 }],
    },
  };
  const made = await api(daemon.base, 'POST', '/studies', body);
  assert.equal(made.status, 202, JSON.stringify(made.body));
  const id = made.body.id;
  assert.equal(made.body.job_ids.length, 18, '3 samples × 3 scopes × 2 angles');
  await waitFor(async () => {
    const st = (await api(daemon.base, 'GET', `/studies/${id}`)).body;
    if (st.state === 'failed' || st.state === 'cancelled') throw new Error(`study ended ${st.state}`);
    return st.state === 'succeeded';
  }, { timeoutMs: 400000, intervalMs: 1000, what: 'the robustness study to succeed' });
  const t = (await api(daemon.base, 'GET', `/studies/${id}/table`)).body;
  const r = t.robustness;
  assert.ok(r, `GET /studies/${id}/table has no robustness: ${JSON.stringify(t)}`);

  await page.goto(`${daemon.base}/#/studies/${encodeURIComponent(id)}`);
  const table = page.locator('[data-testid=robustness-table][data-complete=true]');
  await table.waitFor({ timeout: 20000 });
  // Every band cell: the API's median, p05, p95 and sample count, and its text.
  for (const row of r.rows) {
    for (const [field, suffix] of [['difference_mm', '-SDC'], ['final_deformation_mm', '-final']]) {
      for (const [s, b] of Object.entries(row[field])) {
        const cell = table.locator(`tr[data-beta="${row.beta_deg}"] td[data-col="${s}${suffix}"]`);
        assert.equal(Number(await cell.getAttribute('data-median-mm')), b.median, `${field} ${s} β ${row.beta_deg} median`);
        assert.equal(Number(await cell.getAttribute('data-p05-mm')), b.p05, `${field} ${s} β ${row.beta_deg} p05`);
        assert.equal(Number(await cell.getAttribute('data-p95-mm')), b.p95, `${field} ${s} β ${row.beta_deg} p95`);
        assert.equal(Number(await cell.getAttribute('data-n')), 3);
        // The band, then ⚠k when k samples' runs of the cell warned.
        const text = (await cell.textContent()).trim();
        assert.ok(text.startsWith(`${signed(b.median)} [${signed(b.p05)}, ${signed(b.p95)}]`), text);
        const warnedSamples = new Set(r.warned.cells.filter((c) => c.beta_deg === row.beta_deg
          && (c.scope === s || (field === 'difference_mm' && c.scope === t.reference))).map((c) => c.sample));
        assert.equal(await cell.getAttribute('data-warned-samples'), [...warnedSamples].sort((a, b2) => a - b2).join(' '));
        if (warnedSamples.size) assert.ok(text.endsWith(`⚠${warnedSamples.size}`), text);
      }
    }
  }
  // The trend criteria: one fraction per criterion and observable.
  const trend = page.getByTestId('robustness-trend');
  let criteria = 0;
  for (const [obs, list] of Object.entries(r.trend)) {
    for (const c of list) {
      const cell = trend.locator(`td[data-criterion="${c.id}:${c.scope}"][data-observable="${obs}"]`);
      assert.equal(Number(await cell.getAttribute('data-fraction')), c.fraction_holds, `${obs} ${c.id} ${c.scope}`);
      ++criteria;
    }
  }
  assert.equal(criteria, 10, '5 criteria for the settled and the drive-stop difference');
  // A sensitivity chart per difference cell (2 angles × UTC, PDC), one entry per input.
  const charts = page.locator('[data-testid=sensitivity-chart][data-field=difference_mm]');
  assert.equal(await charts.count(), 4);
  assert.equal(await page.locator('[data-testid=sensitivity-chart][data-field=final_deformation_mm]').count(), 6, 'and one per scope\'s final deformation');
  // The bands against β: median, p05 and p95 of each small scope (no paper values without the preset).
  assert.equal(await page.locator('[data-testid=robustness-chart]').getAttribute('data-series'), '6');
  await page.locator('[data-testid=robustness-chart] canvas').first().waitFor();
  for (const row of r.rows) {
    for (const [s, list] of Object.entries(row.sensitivity.difference_mm)) {
      const chart = page.locator(`[data-testid=sensitivity-chart][data-field=difference_mm][data-beta="${row.beta_deg}"][data-scope="${s}"]`);
      assert.equal(await chart.locator('canvas').count(), 1);
      for (const e of list) {
        const li = chart.locator(`li[data-pointer="${e.pointer}"]`);
        const v = await li.getAttribute('data-spearman');
        assert.equal(v === '' ? null : Number(v), e.spearman, `ρ ${e.pointer} ${s} β ${row.beta_deg}`);
      }
    }
  }
  const warned = page.getByTestId('robustness-warned');
  assert.equal(Number(await warned.getAttribute('data-runs-warned')), r.warned.runs_warned);
  assert.equal(Number(await warned.getAttribute('data-runs-failed')), r.warned.runs_failed);
  const inputs = page.locator('[data-testid=robustness-inputs] li');
  assert.equal(await inputs.count(), 2);
  await page.screenshot({ path: join(art, 'robustness-1280.png'), fullPage: true });
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(300);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `study page overflows a 390 px viewport by ${overflow} px`);
});
