// No page prints a missing value as "null", "undefined" or "NaN": the jobs list, the job page of
// a queued, running, succeeded, failed and cancelled job, the studies list, a finished and a
// queued study, the calibrations list and a calibration are walked, and every text node (and
// every title and aria-label) is read once the page has drawn.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, sleep } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('no-null');
const examples = join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'examples');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const BAD = /\b(null|undefined|NaN)\b/;

/** Every text node, title and aria-label of the page that reads null, undefined or NaN. */
async function badTexts(page) {
  return page.evaluate((re) => {
    const bad = new RegExp(re);
    const out = [];
    const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
    for (let n = walker.nextNode(); n; n = walker.nextNode()) {
      const p = n.parentElement;
      if (!p || p.closest('script, style, pre')) continue;  // <pre>: the job's spec as JSON
      if (bad.test(n.textContent)) out.push(`${p.tagName.toLowerCase()}${p.dataset.testid ? `[${p.dataset.testid}]` : ''}: "${n.textContent.trim().slice(0, 80)}"`);
    }
    for (const el of document.querySelectorAll('[title], [aria-label]')) {
      for (const a of ['title', 'aria-label']) {
        const v = el.getAttribute(a);
        if (v && bad.test(v)) out.push(`${el.tagName.toLowerCase()}@${a}: "${v.slice(0, 80)}"`);
      }
    }
    return out;
  }, BAD.source);
}

async function state(id) { return (await api(daemon.base, 'GET', `/jobs/${id}`)).body.state; }
async function submit(spec) {
  const r = await api(daemon.base, 'POST', '/jobs', { scope: 'UTC', beta_deg: 30, material: 'he2019', mesh: 'coarse', ...spec });
  assert.equal(r.status, 202, JSON.stringify(r.body));
  return r.body.id;
}
const until = (id, want, timeoutMs = 60000) => waitFor(async () => want.includes(await state(id)),
  { timeoutMs, intervalMs: 200, what: `job ${id} to be ${want}` });

test('no page shows null, undefined or NaN for a job in any state', async () => {
  // One worker: the long job runs while the ones behind it stay queued.
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '1', '--progress-interval-s', '0.05'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;

  // Synthetic runner: 2 s of wall time per simulated second; contact.friction 1.5 fails halfway.
  const failed = await submit({ end_time_s: 0.4, release_time_s: 0.2, contact: { friction: 1.5 } });
  const succeeded = await submit({});
  const calib = await api(daemon.base, 'POST', '/calibrations', JSON.parse(readFileSync(join(examples, 'calibration_request.json'), 'utf8')));
  assert.equal(calib.status, 202, JSON.stringify(calib.body));
  const done = await api(daemon.base, 'POST', '/studies', { preset: 'he2019-table1', end_time_s: 0.2 });
  assert.equal(done.status, 202, JSON.stringify(done.body));
  await until(failed, ['failed']);
  await until(succeeded, ['succeeded']);
  await waitFor(async () => (await api(daemon.base, 'GET', `/studies/${done.body.id}`)).body.state === 'succeeded',
    { timeoutMs: 90000, intervalMs: 300, what: 'the short study to finish' });
  await until(calib.body.id, ['succeeded', 'failed'], 90000);
  const running = await submit({ end_time_s: 40 });
  await until(running, ['running']);
  const queued = await submit({ beta_deg: 45, end_time_s: 0.4 });
  const cancelled = await submit({ beta_deg: 0, end_time_s: 0.4 });
  assert.equal((await api(daemon.base, 'POST', `/jobs/${cancelled}/cancel`)).status < 300, true);
  await until(cancelled, ['cancelled']);
  const waiting = await api(daemon.base, 'POST', '/studies', { preset: 'he2019-table1', end_time_s: 0.2 });
  assert.equal(waiting.status, 202, JSON.stringify(waiting.body));
  assert.equal(await state(queued), 'queued');

  const pages = [
    ['jobs list', '#/', '[data-testid=job-list] tr'],
    [`job ${failed} (failed)`, `#/jobs/${failed}`, '[data-testid=job-error]'],
    [`job ${succeeded} (succeeded)`, `#/jobs/${succeeded}`, '[data-testid=result-summary]'],
    [`job ${running} (running)`, `#/jobs/${running}`, '[data-testid=job-progress][data-state=running]'],
    [`job ${queued} (queued)`, `#/jobs/${queued}`, '[data-testid=job-progress][data-state=queued]'],
    [`job ${cancelled} (cancelled)`, `#/jobs/${cancelled}`, '[data-testid=job-progress][data-state=cancelled]'],
    ['studies list', '#/studies', '[data-testid=study-list] li'],
    [`study ${done.body.id} (succeeded)`, `#/studies/${done.body.id}`, '[data-testid=table1][data-complete=true]'],
    [`study ${waiting.body.id} (queued)`, `#/studies/${waiting.body.id}`, '[data-testid=study-grid]'],
    ['calibrations list', '#/calibrations', '[data-testid=calibration-list] tr[data-calibration-id]'],
    [`calibration ${calib.body.id}`, `#/calibrations/${calib.body.id}`, 'h1'],
    ['compare', `#/compare?jobs=${succeeded},${failed},${running}`, '[data-testid=compare-table]'],
  ];
  const found = [];
  for (const [what, hash, ready] of pages) {
    await page.goto('about:blank');
    await page.goto(`${daemon.base}/${hash}`);
    await page.locator(ready).first().waitFor({ timeout: 20000 });
    await sleep(1500);  // later loads (series, summary, 3D view) and a refresh or two
    const bad = await badTexts(page);
    if (bad.length) {
      await page.screenshot({ path: join(art, `${what.replace(/\W+/g, '-')}.png`), fullPage: true });
      found.push(`${what}: ${bad.join('; ')}`);
    }
  }
  assert.deepEqual(found, [], `pages that print null/undefined/NaN:\n${found.join('\n')}`);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
