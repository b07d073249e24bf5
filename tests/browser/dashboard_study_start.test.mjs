// The studies list and the study start form: timestamps read as "2026-12-25 10:12 UTC", every
// preset the daemon offers (POST /studies's preset enum in GET /openapi.json) can be started on
// a chosen mesh, the start button says how many runs and how long (measured run times), and a
// study on a finer mesh than coarse, or longer than an hour, asks for confirmation first.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, sleep } from './lib/harness.mjs';

watchdog(240);
const bin = process.argv[2];
const art = artifactsDir('study-start');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const minuteUtc = (ts) => `${new Date(ts).toISOString().slice(0, 16).replace('T', ' ')} UTC`;

test('the studies list reads its dates, offers the daemon\'s presets with a mesh, and asks before a long study', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '1'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  const posts = [];
  page.on('request', (r) => { if (r.method() === 'POST' && r.url().endsWith('/api/v1/studies')) posts.push(JSON.parse(r.postData())); });

  // A study to list: its start time in words, not the raw RFC 3339 text.
  const made = await api(daemon.base, 'POST', '/studies', { preset: 'he2019-table1', mesh: 'coarse', end_time_s: 0.2 });
  assert.equal(made.status, 202, JSON.stringify(made.body));
  const listed = (await api(daemon.base, 'GET', '/studies')).body.studies.find((s) => s.id === made.body.id);
  assert.match(listed.created_at, /^\d{4}-\d\d-\d\dT\d\d:\d\d/);
  await page.goto(`${daemon.base}/#/studies`);
  const item = page.locator(`[data-testid=study-list] li[data-study-id="${made.body.id}"]`);
  await item.waitFor();
  const text = await item.innerText();
  assert.ok(text.includes(`started ${minuteUtc(listed.created_at)}`), text);
  assert.ok(!text.includes(listed.created_at) && !/\d{2}T\d{2}:|Z\b/.test(text), `a raw timestamp in "${text}"`);
  assert.equal(await item.locator('time').getAttribute('datetime'), listed.created_at);

  // The presets: the daemon's own list, read from its OpenAPI document.
  const doc = (await api(daemon.base, 'GET', '/openapi.json')).body;
  const names = doc.components.schemas.StudyRequest.properties.preset.enum;
  const preset = page.locator('#study-preset');
  await waitFor(async () => JSON.stringify(await preset.locator('option').evaluateAll((o) => o.map((x) => x.value))) === JSON.stringify(names),
    { timeoutMs: 10000, what: `the preset choice to list ${names}` });
  assert.ok(names.includes('he2019-table1'));
  assert.equal(await page.locator('#study-mesh').inputValue(), 'coarse', 'a study starts on the coarse mesh unless told otherwise');
  assert.deepEqual(await page.locator('#study-mesh option').evaluateAll((o) => o.map((x) => x.value)), ['coarse', 'default', 'fine'],
    'every mesh choice is named (no "preset\'s mesh" that is really the default mesh)');
  assert.match(await page.getByTestId('preset-description').innerText(), /UTC, PDC and SDC/);

  // coarse: 9 runs × 42–209 s; the button says so and starts at once.
  const start = page.getByTestId('start-study');
  assert.equal((await start.innerText()).trim(), 'Start he2019-table1 · 9 runs · about 6–31 min');
  assert.match(await page.getByTestId('study-estimate').innerText(), /42 s to 3 min 29 s each \(measured on AMD EPYC, 2 cores/);
  await start.click();
  await page.waitForURL(/#\/studies\/[^/]+$/, { timeout: 15000 });
  assert.deepEqual(posts, [{ preset: 'he2019-table1', mesh: 'coarse' }]);

  // default: 9 runs × 200–270 s; the button says 30–41 min and asks first.
  await page.goto(`${daemon.base}/#/studies`);
  await page.locator('#study-mesh').selectOption('default');
  assert.equal((await start.innerText()).trim(), 'Start he2019-table1 · 9 runs · about 30–41 min');
  await start.click();
  const confirm = page.getByTestId('study-confirm');
  await confirm.waitFor({ state: 'visible', timeout: 5000 });
  assert.match(await confirm.innerText(), /runs 9 jobs on the default mesh: about 30–41 min/);
  assert.equal(await page.evaluate(() => document.activeElement?.dataset.testid), 'study-confirm-start', 'focus on the confirmation');
  await page.screenshot({ path: join(art, 'confirm-default.png'), fullPage: true });
  await sleep(300);
  assert.equal(posts.length, 1, 'a default-mesh study started without confirmation');
  await page.getByTestId('study-confirm-back').click();
  assert.equal(await confirm.isVisible(), false);
  assert.equal(posts.length, 1, 'Back started the study');
  await start.click();
  await page.getByTestId('study-confirm-start').click();
  await page.waitForURL(/#\/studies\/[^/]+$/, { timeout: 15000 });
  assert.deepEqual(posts[1], { preset: 'he2019-table1', mesh: 'default' });

  // Replicas multiply the runs: 2 × 9 coarse runs may take more than an hour, so it asks too.
  await page.goto(`${daemon.base}/#/studies`);
  await page.locator('#study-replicas').selectOption('2');
  assert.equal((await start.innerText()).trim(), 'Start he2019-table1 · 18 runs · about 13–63 min');
  await start.click();
  await confirm.waitFor({ state: 'visible', timeout: 5000 });
  await page.getByTestId('study-confirm-back').click();

  // A daemon that offers more presets: each is listed; the robustness preset (16 samples × 9
  // runs, no replicas, each run 1.39 times as long on average for its time step × 0.5–1) is
  // estimated in hours, one this page does not know has no estimate.
  await page.route('**/api/v1/openapi.json', async (r) => {
    const res = await r.fetch();
    const d = await res.json();
    d.components.schemas.StudyRequest.properties.preset.enum = ['he2019-table1', 'he2019-robustness', 'lab-sweep'];
    d.components.schemas.StudyRequest.properties.preset.description = 'lab-sweep: the lab\'s own sweep.';
    await r.fulfill({ response: res, json: d });
  });
  await page.goto('about:blank');
  await page.goto(`${daemon.base}/#/studies`);
  await waitFor(async () => (await preset.locator('option').count()) === 3, { timeoutMs: 10000, what: 'three presets' });
  await preset.selectOption('he2019-robustness');
  assert.equal(await page.locator('#study-replicas').isDisabled(), true, 'the robustness preset takes no replicas');
  assert.equal((await start.innerText()).trim(), 'Start he2019-robustness · 16 samples · 144 runs · about 2.3–11.6 h');
  assert.equal(await page.locator('#study-robustness').isChecked(), true, 'the robustness preset is a robustness study');
  await preset.selectOption('lab-sweep');
  assert.equal((await start.innerText()).trim(), 'Start lab-sweep (duration not known)');
  assert.equal(await page.locator('#study-robustness').isDisabled(), true, 'no robustness study of a preset this page does not know');
  assert.match(await page.getByTestId('preset-description').innerText(), /lab-sweep/);
  await start.click();
  await confirm.waitFor({ state: 'visible', timeout: 5000 });
  assert.match(await confirm.innerText(), /not known/);
  await page.getByTestId('study-confirm-back').click();
  assert.equal(posts.length, 2);
  await page.unroute('**/api/v1/openapi.json');

  // The jobs page has the same start form.
  await page.goto(`${daemon.base}/#/`);
  await page.getByTestId('start-study').waitFor();
  assert.match(await page.getByTestId('start-study').innerText(), /9 runs · about 6–31 min/);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
