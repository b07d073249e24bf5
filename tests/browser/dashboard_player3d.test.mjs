// The job page's 3D player (web_static/js/player3d.js) on a synthetic-runner job. The runner's
// colon is a 10 mm square moved along −z by the deformation; its frames are rewritten on the way
// to the page (page.route) so that the square is also stretched along x by 1 + t/2, which gives a
// closed-form largest principal stretch of 1 + t/2 in every frame (field3d.test.mjs checks the
// stretch formula itself). Checks: the player opens at the last frame, colours by wall stretch
// with a ticked colour bar whose range is that stretch, marks the node under the scope as in
// contact (distance 0 to the scope axis, reach r + t/2 + 0.5 mm) at the end and none at the start,
// plays, pauses and loops, takes a deformation scale factor, loads every frame in the background,
// the whole-run range is the maximum over all frames, and the page's download links (result,
// series as CSV and JSON, VTK) answer with the job's files. Screenshots: $COLONSIM_ARTIFACTS/browser/player3d/.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, unlabelledControls } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('player3d');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const stretchAt = (t) => 1 + t / 2;

test('the 3D player opens at the end, colours by stretch, marks contact, plays and loops', async () => {
  daemon = await startDaemon(bin);
  if (!daemon.fakeRunner) { console.log('# skipped: needs the synthetic runner'); return; }
  browser = await launchBrowser({ width: 1400, height: 1000 });
  const { page } = browser;
  await page.route(/\/api\/v1\/jobs\/\d+\/frames/, async (route) => {
    const r = await route.fetch();
    if (!r.ok()) return route.fulfill({ response: r });
    const f = await r.json();
    const s = stretchAt(f.t_s);
    f.colon_nodes_mm = f.colon_nodes_mm.map((v, i) => (i % 3 === 0 ? v * s : v));
    return route.fulfill({ response: r, json: f });
  });
  const sub = await api(daemon.base, 'POST', '/jobs', { scope: 'UTC', beta_deg: 30, material: 'he2019', mesh: 'coarse', end_time_s: 1, release_time_s: 0.4 });
  assert.equal(sub.status, 202, JSON.stringify(sub.body));
  const id = sub.body.id;
  await waitFor(async () => (await api(daemon.base, 'GET', `/jobs/${id}`)).body.state === 'succeeded', { timeoutMs: 60000, what: 'the job to succeed' });
  const lastFrame = (await api(daemon.base, 'GET', `/jobs/${id}/frames`)).body;
  const times = lastFrame.frame_times_s;
  const n = times.length;
  assert.ok(n >= 10, `too few frames (${n})`);

  await page.goto(`${daemon.base}/#/jobs/${id}`);
  const box = page.getByTestId('view3d');
  await box.waitFor({ timeout: 20000 });
  const attr = async (k) => box.getAttribute(`data-${k}`);
  const num = async (k) => Number(await attr(k));
  await waitFor(async () => (await attr('frame-index')) !== null, { timeoutMs: 10000, what: 'the first frame drawn' });

  // Opens at the last stored frame, coloured by the largest principal stretch from 1.
  assert.equal(await num('frame-index'), n - 1, 'the player does not open at the last frame');
  assert.equal(await num('frame-t'), lastFrame.t_s, 'the frame shown is not the last one');
  assert.equal(await attr('colour-field'), 'stretch');
  const sEnd = stretchAt(lastFrame.t_s);
  assert.ok(Math.abs(await num('field-max') - sEnd) < 1e-4, `stretch ${await num('field-max')} != ${sEnd}`);
  assert.equal(await num('colour-lo'), 1, 'the stretch colour range does not start at 1');
  assert.ok(Math.abs(await num('colour-hi') - sEnd) < 1e-4, 'the per-frame range does not end at the frame maximum');
  const ticks = await page.getByTestId('colorbar-ticks').locator('span').allTextContents();
  assert.ok(ticks.length >= 3, `colour bar has ${ticks.length} ticks: ${ticks}`);
  for (const t of ticks) assert.ok(Number(t) >= 1 - 1e-9 && Number(t) <= sEnd + 1e-9, `tick ${t} outside [1, ${sEnd}]`);
  // The node under the scope axis is in contact at the end.
  assert.equal(await num('contact-nodes'), 1, 'contact region at the end');
  await page.screenshot({ path: join(art, 'player-end-1400.png'), fullPage: true });

  // Every frame loads in the background.
  await waitFor(async () => (await num('frames-loaded')) === n, { timeoutMs: 30000, what: 'all frames to load' });
  assert.equal(await page.getByTestId('frames-loaded').innerText(), `${n} frames`);

  // The slider's first frame: stretch 1 + t0/2, nothing in contact yet.
  const slider = page.locator('#frame-slider');
  await slider.focus();
  await page.keyboard.press('Home');
  await waitFor(async () => (await num('frame-index')) === 0, { timeoutMs: 5000, what: 'the first frame' });
  assert.ok(Math.abs(await num('field-max') - stretchAt(times[0])) < 1e-4, 'stretch of the first frame');
  assert.equal(await num('contact-nodes'), 0, 'contact at the start');

  // Whole-run range: the same upper end at the first and the last frame, the run maximum.
  await page.locator('#p3-range').selectOption('run');
  await waitFor(async () => Math.abs(await num('colour-hi') - stretchAt(Math.max(...times))) < 1e-4, { timeoutMs: 5000, what: 'the whole-run range' });

  // Displacement: grows with t, range from 0.
  await page.locator('#p3-field').selectOption('displacement');
  await waitFor(async () => (await attr('colour-field')) === 'displacement', { timeoutMs: 5000, what: 'the displacement field' });
  assert.equal(await num('colour-lo'), 0);
  const hiRun = await num('colour-hi');
  assert.ok(hiRun > await num('field-max'), 'the whole-run maximum is not above the first frame');

  // Deformation scale factor.
  await page.locator('#p3-scale').fill('3');
  await waitFor(async () => (await num('scale')) === 3, { timeoutMs: 5000, what: 'the scale factor' });

  // Play from the start: frames advance; pause stops them.
  await page.getByTestId('play').click();
  await waitFor(async () => (await num('frame-index')) >= 3, { timeoutMs: 10000, what: 'playback to advance' });
  assert.equal(await attr('playing'), 'true');
  await page.getByTestId('play').click();
  assert.equal(await attr('playing'), 'false');
  const paused = await num('frame-index');
  await page.waitForTimeout(500);
  assert.ok(Math.abs(await num('frame-index') - paused) <= 1, 'frames still advance after pause');

  // Loop: from the last frame, playing wraps to the start.
  await slider.focus();
  await page.keyboard.press('End');
  await waitFor(async () => (await num('frame-index')) === n - 1, { timeoutMs: 5000, what: 'the last frame' });
  await page.getByTestId('play').click();
  await waitFor(async () => (await num('frame-index')) < n - 1, { timeoutMs: 10000, what: 'the loop to wrap' });
  await page.getByTestId('play').click();

  // The job page's download links answer with the job's files, CSV as text/csv.
  for (const [key, type] of [['result', 'json'], ['deformation-csv', 'text/csv'], ['deformation-json', 'json'], ['energies-csv', 'text/csv'], ['energies-json', 'json'], ['vtk', 'application/zip']]) {
    const a = page.locator(`[data-testid=job-downloads] a[data-download=${key}]`);
    assert.equal(await a.count(), 1, `no ${key} download link`);
    const r = await fetch(new URL(await a.getAttribute('href'), daemon.base));
    assert.equal(r.status, 200, `${key}: ${r.status}`);
    assert.ok((r.headers.get('content-type') || '').includes(type), `${key}: ${r.headers.get('content-type')}`);
  }
  // The VTK download link answers with the job's ZIP.
  const href = await page.getByTestId('vtk-download').getAttribute('href');
  const zip = await fetch(new URL(href, daemon.base));
  assert.equal(zip.status, 200, `GET ${href}`);
  assert.equal(zip.headers.get('content-type'), 'application/zip');
  const bytes = new Uint8Array(await zip.arrayBuffer());
  assert.deepEqual([...bytes.slice(0, 4)], [0x50, 0x4b, 0x03, 0x04], 'not a ZIP');

  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.screenshot({ path: join(art, 'player-1400.png'), fullPage: true });
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(400);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `page overflows a 390 px viewport by ${overflow} px`);
  await page.screenshot({ path: join(art, 'player-phone.png'), fullPage: true });
});
