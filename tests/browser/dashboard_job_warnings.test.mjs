// The job list marks each job whose result warns with a badge naming the codes
// (GET /jobs/{id}/result "warnings"); a job whose result does not warn has none.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor } from './lib/harness.mjs';

watchdog(200);
const bin = process.argv[2];
const art = artifactsDir('job-warnings');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

test('a warning badge per job in the job list', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '2'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  // Synthetic runs (executor.hpp fake_run): 0.3 s ends while the drive pushes (not_settled);
  // a 1 mm/s drive advances under 10 mm (no_contact, not_quasi_static); the default profile
  // rests before its end (no warning).
  const bodies = [
    { scope: 'UTC', beta_deg: 0, material: 'he2019', end_time_s: 0.3 },
    { scope: 'PDC', beta_deg: 30, material: 'he2019', end_time_s: 0.3, motion: [{ t_s: 0, velocity_mm_s: 1 }] },
    { scope: 'SDC', beta_deg: 45, material: 'he2019', end_time_s: 1.2 },
  ];
  const ids = [];
  for (const b of bodies) {
    const r = await api(daemon.base, 'POST', '/jobs', b);
    assert.equal(r.status, 202, JSON.stringify(r.body));
    ids.push(r.body.id);
  }
  await waitFor(async () => {
    const js = await Promise.all(ids.map((i) => api(daemon.base, 'GET', `/jobs/${i}`)));
    return js.every((j) => j.body.state === 'succeeded');
  }, { timeoutMs: 60000, intervalMs: 300, what: 'the jobs to succeed' });
  const expected = {};
  for (const i of ids) expected[i] = (await api(daemon.base, 'GET', `/jobs/${i}/result`)).body.warnings.map((w) => w.code);
  assert.ok(expected[ids[0]].includes('not_settled'), JSON.stringify(expected));
  assert.ok(expected[ids[1]].includes('no_contact'), JSON.stringify(expected));
  assert.deepEqual(expected[ids[2]], [], JSON.stringify(expected));

  await page.goto(`${daemon.base}/`);
  const list = page.getByTestId('job-list');
  await waitFor(async () => (await list.locator('[data-testid=warning-badge]').count()) === 2,
    { timeoutMs: 20000, what: 'two warning badges' });
  for (const i of ids) {
    const row = list.locator(`tr[data-job-id="${i}"]`);
    const badge = row.getByTestId('warning-badge');
    if (!expected[i].length) { assert.equal(await badge.count(), 0, `job ${i} has no warning`); continue; }
    assert.equal(await badge.getAttribute('data-codes'), expected[i].join(' '));
    assert.equal((await badge.innerText()).trim(), `⚠ ${expected[i].length}`);
    assert.match(await badge.getAttribute('aria-label'), new RegExp(expected[i].join(', ')));
    assert.match(await badge.getAttribute('title'), new RegExp(`${expected[i][0]}: `));
  }
  await page.screenshot({ path: join(art, 'job-list-badges.png'), fullPage: true });
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
