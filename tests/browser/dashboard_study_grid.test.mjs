// The study page shows the β × scope grid of GET /studies/{id} filling as the jobs run (state,
// progress, ETA, final value in mm, warnings) and the study's ETA; Table I is in mm as the API,
// at 0.1 mm (no 6.1e-13 for a 0° cell), with nothing cut off at 1400 px, a CSV link, and no
// reference to documents a user does not have.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, sleep } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('study-grid');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

test('the study grid fills, Table I is in mm without artefacts, fits 1400 px and links its CSV', async () => {
  // One worker: the nine synthetic runs (0.3 s each, 0.6 s of wall time) run one after another.
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '1', '--progress-interval-s', '0.05'] });
  browser = await launchBrowser({ width: 1400, height: 1000 });
  const { page } = browser;
  const st = await api(daemon.base, 'POST', '/studies', { preset: 'he2019-table1', end_time_s: 0.3 });
  assert.equal(st.status, 202, JSON.stringify(st.body));
  const id = st.body.id;
  await page.goto(`${daemon.base}/#/studies/${encodeURIComponent(id)}`);
  const grid = page.getByTestId('study-grid');
  await grid.waitFor({ timeout: 15000 });
  assert.equal(await grid.locator('td.grid-cell').count(), 9, 'one cell per (β, scope)');

  // Watch the grid fill: states seen per cell, and a running cell's ETA and the study's ETA.
  const seen = new Set();
  let cellEta = false, studyEta = false;
  await waitFor(async () => {
    const cells = await grid.locator('td.grid-cell').evaluateAll((tds) => tds.map((td) => ({ state: td.dataset.state, text: td.innerText })));
    for (const c of cells) {
      seen.add(c.state);
      if (c.state === 'running' && /ETA \d/.test(c.text)) cellEta = true;
    }
    const prog = await page.getByTestId('study-progress').innerText().catch(() => '');
    if (/ETA \d/.test(prog)) studyEta = true;
    return cells.length === 9 && cells.every((c) => c.state === 'succeeded');
  }, { timeoutMs: 120000, intervalMs: 150, what: 'every grid cell to succeed' });
  assert.ok(seen.has('queued') || seen.has('running'), `the grid never showed a cell before it finished: ${[...seen]}`);
  assert.ok(cellEta, 'no running cell showed its ETA');
  assert.ok(studyEta, 'the study progress never showed an ETA');
  await page.screenshot({ path: join(art, 'grid-done-1400.png'), fullPage: true });

  // Each cell: the API's final value in mm (0.1 mm) and its warning codes (0.3 s runs: not_settled).
  const s = (await api(daemon.base, 'GET', `/studies/${id}`)).body;
  for (const c of s.grid.cells) {
    const td = grid.locator(`td.grid-cell[data-beta="${c.beta_deg}"][data-scope="${c.scope}"]`);
    assert.equal(Number(await td.getAttribute('data-value-mm')), c.final_deformation_mm);
    assert.match(await td.innerText(), new RegExp(`${c.final_deformation_mm.toFixed(1)} mm`));
    assert.equal(await td.getAttribute('data-warnings'), c.warnings.join(' '));
    assert.ok(c.warnings.includes('not_settled'), JSON.stringify(c));
    assert.ok((await td.getAttribute('class')).includes('warned'));
  }

  // Table I in mm, as the API; no column group in cm.
  const table = page.locator('[data-testid=table1][data-complete=true]');
  await table.waitFor({ timeout: 20000 });
  const heads = await table.locator('th').allInnerTexts();
  assert.ok(heads.some((t) => t.includes('(mm)')), heads.join(' | '));
  assert.ok(!heads.some((t) => t.includes('(cm)')), heads.join(' | '));
  // No exponent artefacts anywhere in the table, and the page's formatter rounds to 0.1 mm.
  const texts = await table.locator('td').allInnerTexts();
  assert.ok(!texts.some((t) => /\de[-+]?\d/.test(t)), texts.join(' | '));
  const f = await page.evaluate(async () => {
    const m = await import('/js/views/study.js');
    return [m.fmtMm(6.1e-13), m.fmtSignedMm(-6.1e-13), m.fmtMm(21.449), m.fmtSignedMm(-16.66)];
  });
  assert.deepEqual(f, ['0.0', '0.0', '21.4', '\u221216.7']);

  // Nothing cut off at 1400 px: the table fits its card without a horizontal scroll.
  const fit = await page.evaluate(() => {
    const t = document.querySelector('[data-testid=table1]');
    const wrap = t.closest('.table-wrap');
    const card = t.closest('.card').getBoundingClientRect();
    const cells = [...t.querySelectorAll('th, td')].filter((c) => c.offsetParent !== null);
    return { over: wrap.scrollWidth - wrap.clientWidth, right: Math.max(...cells.map((c) => c.getBoundingClientRect().right)) - card.right };
  });
  assert.ok(fit.over <= 1, `Table I scrolls sideways at 1400 px by ${fit.over} px`);
  assert.ok(fit.right <= 0, `a Table I cell ends ${fit.right} px past its card`);

  // The CSV link is the API's Table I as CSV.
  const href = await page.getByTestId('table1-csv').getAttribute('href');
  assert.equal(href, `/api/v1/studies/${encodeURIComponent(id)}/table?format=csv`);
  const csv = await fetch(`${daemon.base}${href}`);
  assert.equal(csv.status, 200);
  assert.match(csv.headers.get('content-type'), /text\/csv/);
  assert.match((await csv.text()).split('\n')[0], /^beta_deg,scope,final_deformation_mm/);

  // No document the user does not have (the scenario's sections), here or on the studies list.
  const body = await page.evaluate(() => document.body.innerText);
  assert.ok(!/scenario|§/.test(body), body.match(/.{0,40}(scenario|§).{0,40}/)?.[0]);
  await page.goto(`${daemon.base}/#/studies`);
  await page.getByTestId('study-list').waitFor();
  await sleep(300);
  assert.ok(!/scenario|§/.test(await page.evaluate(() => document.body.innerText)));
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
