// A robustness study started from the study form (POST /studies "robustness", docs/api.md):
// the preset's inputs filled in and editable, the 422's errors beside the field their pointer
// names, an input removed (the study then goes out as he2019-table1 with the inputs left) and a
// categorical one added, colon.ascending_end set; then the study page's robustness table fills
// and equals GET /studies/{id}/table. The job form sends colon.ascending_end too.
// The daemon runs the synthetic runner; the form's study is sent on with end_time_s 0.2 s
// (page.route) so that its 18 runs take seconds.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, sleep, unlabelledControls } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('robustness-start');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

/** Same formatting as web_static/js/util.js fmtSigned(). */
function signed(v) {
  const s = Math.abs(v).toFixed(2);
  if (Number(s) === 0) return s;
  return (v > 0 ? '+' : '\u2212') + s;
}

/** The he2019-robustness preset's inputs (jobs/src/robustness.cpp he2019_robustness_inputs). */
const PRESET = [
  ['/colon/wall_thickness_mm', 1.5, 3], ['/contact/friction', 0, 0.1], ['/colon/inner_diameter_mm', 40, 60],
  ['/colon/apex_radius_mm', 35, 70], ['/study/advance_scale', 0.9, 1], ['/study/step_factor', 0.5, 1],
];

test('a robustness study starts from the form, its errors sit at their fields, and its table fills', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '2'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  const posts = [];
  await page.route('**/api/v1/studies', async (route) => {
    const req = route.request();
    if (req.method() !== 'POST') return route.continue();
    const body = JSON.parse(req.postData());
    posts.push(body);
    return route.continue({ postData: JSON.stringify({ ...body, end_time_s: 0.2 }) });
  });

  await page.goto(`${daemon.base}/#/studies`);
  const box = page.locator('#study-robustness');
  await box.waitFor({ state: 'visible', timeout: 10000 });
  assert.equal(await page.getByTestId('robustness-form').isVisible(), false, 'the robustness inputs show only once asked for');
  await box.check();
  assert.equal(await page.locator('#study-preset').inputValue(), 'he2019-robustness');
  assert.equal(await page.locator('#study-replicas').isDisabled(), true, 'a robustness study takes no replicas');
  const rows = page.locator('[data-testid=robustness-inputs-form] .rob-row');
  assert.equal(await rows.count(), PRESET.length);
  for (const [i, [ptr, lo, hi]] of PRESET.entries()) {
    assert.equal(await page.locator(`#robustness-${i}-pointer`).inputValue(), ptr);
    assert.equal(Number(await page.locator(`#robustness-${i}-min`).inputValue()), lo, `${ptr} min`);
    assert.equal(Number(await page.locator(`#robustness-${i}-max`).inputValue()), hi, `${ptr} max`);
  }
  assert.equal(await page.locator('#robustness-samples').inputValue(), '16');
  assert.equal(await page.locator('#robustness-seed').inputValue(), '1');
  // 16 samples × 9 runs at 42–209 s, × ln 2 / 0.5 = 1.39 for the time step × 0.5–1.
  const start = page.getByTestId('start-study');
  assert.equal((await start.innerText()).trim(), 'Start he2019-robustness · 16 samples · 144 runs · about 2.3–11.6 h');
  assert.match(await page.getByTestId('study-estimate').innerText(), /× 1\.39 on average for the time step × 0\.50–1\.00/);

  // A seed that is not a number is refused at its field; nothing is sent.
  await page.locator('#robustness-seed').fill('one');
  await start.click();
  assert.equal(await page.locator('#robustness-seed-error').innerText(), 'not a number');
  assert.equal(await page.locator('#robustness-seed').getAttribute('aria-invalid'), 'true');
  await sleep(200);
  assert.equal(posts.length, 0, 'a form with a bad number was sent');

  // The API's 422: samples under 2 and min ≥ max, each beside its own field.
  await page.locator('#robustness-seed').fill('1');
  await page.locator('#robustness-samples').fill('1');
  await page.locator('#robustness-0-min').fill('3');
  await page.locator('#robustness-0-max').fill('1.5');
  await start.click();
  await page.locator('#robustness-samples-error:not(:empty)').waitFor({ timeout: 10000 });
  assert.equal(posts.length, 1);
  assert.equal(posts[0].preset, 'he2019-robustness', 'every preset input kept: the preset is sent');
  assert.deepEqual(posts[0].robustness.vary[0], { pointer: '/colon/wall_thickness_mm', min: 3, max: 1.5 });
  const refused = await api(daemon.base, 'POST', '/studies', posts[0]);
  assert.equal(refused.status, 422);
  const byPointer = Object.fromEntries(refused.body.errors.map((e) => [e.pointer, e.message]));
  assert.ok(byPointer['/robustness/samples'] && byPointer['/robustness/vary/0/max'], JSON.stringify(refused.body.errors));
  assert.match(await page.locator('#robustness-samples-error').innerText(), new RegExp(byPointer['/robustness/samples'].slice(0, 20)));
  assert.match(await page.locator('#robustness-0-max-error').innerText(), new RegExp(byPointer['/robustness/vary/0/max'].slice(0, 12)));
  assert.equal(await page.locator('#robustness-0-max').getAttribute('aria-invalid'), 'true');
  assert.equal(await page.locator('#robustness-0-min-error').innerText(), '', 'the error names max, not min');
  await page.screenshot({ path: join(art, 'errors.png'), fullPage: true });

  // Fixed; the apex radius removed (so he2019-table1 with these inputs), the friction law added
  // as a list, the ascending end closed.
  await page.locator('#robustness-samples').fill('2');
  await page.locator('#robustness-0-min').fill('1,5');  // a decimal comma is read
  await page.locator('#robustness-0-max').fill('3');
  await page.getByRole('button', { name: 'Remove input 4' }).click();
  assert.equal(await rows.count(), PRESET.length - 1);
  assert.match(await page.getByTestId('robustness-preset-note').innerText(), /Without \/colon\/apex_radius_mm the study is sent as he2019-table1/);
  await page.locator('#robustness-add').click();
  const n = PRESET.length - 1;
  await page.locator(`#robustness-${n}-pointer`).fill('/contact/friction_law');
  await page.locator(`#robustness-${n}-kind`).selectOption('list');
  await page.locator(`#robustness-${n}-values`).fill('stick, regularized');
  await page.locator('#study-ascending-end').selectOption('closed');
  // 2 × 9 runs × 42–209 s × 1.39: longer than an hour at worst, so it asks.
  assert.equal((await start.innerText()).trim(), 'Start he2019-robustness · 2 samples · 18 runs · about 17–87 min');
  await start.click();
  await page.getByTestId('study-confirm').waitFor({ state: 'visible', timeout: 5000 });
  await page.getByTestId('study-confirm-start').click();
  await page.waitForURL(/#\/studies\/[^/]+$/, { timeout: 15000 });
  assert.equal(posts.length, 2);
  const want = {
    preset: 'he2019-table1', mesh: 'coarse', colon: { ascending_end: 'closed' },
    robustness: {
      samples: 2, seed: 1,
      vary: [...PRESET.filter(([p]) => p !== '/colon/apex_radius_mm').map(([pointer, min, max]) => ({ pointer, min, max })),
        { pointer: '/contact/friction_law', values: ['stick', 'regularized'] }],
    },
  };
  assert.deepEqual(posts[1], want);
  const id = decodeURIComponent(page.url().split('/').pop());
  const st = (await api(daemon.base, 'GET', `/studies/${id}`)).body;
  assert.equal(st.job_ids.length, 18);
  assert.equal(st.request.colon.ascending_end, 'closed');
  const job0 = (await api(daemon.base, 'GET', `/jobs/${st.job_ids[0]}`)).body;
  assert.equal(job0.spec.colon.ascending_end, 'closed', 'the jobs run with the closed end');

  // The table fills as the runs finish, then equals the API's.
  const progress = page.getByTestId('robustness-progress');
  await progress.waitFor({ timeout: 30000 });
  const seen = new Set();
  await waitFor(async () => {
    seen.add(await progress.getAttribute('data-samples-known'));
    return (await page.locator('[data-testid=robustness-table][data-complete=true]').count()) === 1;
  }, { timeoutMs: 120000, intervalMs: 250, what: 'the robustness table to complete' });
  console.log(`# samples known per difference cell, as seen: ${[...seen].join(', ')}`);
  const t = (await api(daemon.base, 'GET', `/studies/${id}/table`)).body;
  const r = t.robustness;
  assert.equal(r.samples, 2);
  assert.equal(r.complete, true);
  const table = page.getByTestId('robustness-table');
  let cells = 0;
  for (const row of r.rows) {
    for (const [field, suffix] of [['difference_mm', '-SDC'], ['final_deformation_mm', '-final'], ['drive_stop_difference_mm', '-SDC-drive-stop']]) {
      for (const [s, b] of Object.entries(row[field])) {
        const cell = table.locator(`tr[data-beta="${row.beta_deg}"] td[data-col="${s}${suffix}"]`);
        assert.equal(Number(await cell.getAttribute('data-median-mm')), b.median, `${field} ${s} β ${row.beta_deg} median`);
        assert.equal(Number(await cell.getAttribute('data-p05-mm')), b.p05);
        assert.equal(Number(await cell.getAttribute('data-p95-mm')), b.p95);
        assert.equal(Number(await cell.getAttribute('data-n')), 2);
        assert.ok((await cell.textContent()).startsWith(`${signed(b.median)} [${signed(b.p05)}, ${signed(b.p95)}]`));
        ++cells;
      }
    }
  }
  assert.equal(cells, 3 * (2 + 3 + 2), 'three angles × (2 differences, 3 finals, 2 at the drive stop)');
  assert.equal(await progress.getAttribute('data-samples-known'), '2');
  // Trend fractions, the warned runs counted and named, a sensitivity chart per difference cell.
  for (const [obs, list] of Object.entries(r.trend)) {
    for (const c of list) {
      const cell = page.locator(`[data-testid=robustness-trend] td[data-criterion="${c.id}:${c.scope}"][data-observable="${obs}"]`);
      assert.equal(Number(await cell.getAttribute('data-fraction')), c.fraction_holds);
    }
  }
  const warned = page.getByTestId('robustness-warned');
  assert.equal(Number(await warned.getAttribute('data-runs-warned')), r.warned.runs_warned);
  assert.equal(await warned.locator('li[data-sample]').count(), r.warned.cells.length + r.warned.failed.length);
  assert.equal(await page.locator('[data-testid=sensitivity-chart][data-field=difference_mm]').count(), 6);
  assert.equal(await page.locator('[data-testid=sensitivity-chart][data-field=final_deformation_mm]').count(), 9);
  const inputs = page.locator('[data-testid=robustness-inputs] li');
  assert.equal(await inputs.count(), 6);
  assert.match(await page.locator('[data-testid=robustness-inputs] li[data-pointer="/contact/friction_law"]').innerText(), /one of "stick", "regularized"/);
  await page.getByTestId('robustness-design').locator('summary').click();
  assert.equal(await page.locator('[data-testid=robustness-design] tbody tr').count(), 2);
  await page.screenshot({ path: join(art, 'study-1280.png'), fullPage: true });
  await page.getByTestId('robustness').screenshot({ path: join(art, 'robustness-section.png') });

  // The studies list says it is a robustness study.
  await page.goto(`${daemon.base}/#/studies`);
  const item = page.locator(`[data-testid=study-list] li[data-study-id="${id}"]`);
  await item.waitFor();
  assert.match(await item.innerText(), /robustness, 2 samples/);

  // The job form: the ascending end in the colon options.
  await page.goto(`${daemon.base}/#/`);
  const jobPosts = [];
  page.on('request', (q) => { if (q.method() === 'POST' && q.url().endsWith('/api/v1/jobs')) jobPosts.push(JSON.parse(q.postData())); });
  await page.locator('#advanced summary').click();
  assert.equal(await page.locator('#f-ascending_end').inputValue(), 'open');
  await page.locator('#f-ascending_end').selectOption('closed');
  await page.locator('#f-end_time_s').fill('0.1');
  await page.getByTestId('job-form').getByRole('button', { name: 'Submit job' }).click();
  const queued = page.locator('#form-status a[data-job-id]');
  await queued.waitFor({ timeout: 10000 });
  assert.deepEqual(jobPosts.at(-1).colon, { ascending_end: 'closed' });
  const job = (await api(daemon.base, 'GET', `/jobs/${await queued.getAttribute('data-job-id')}`)).body;
  assert.equal(job.spec.colon.ascending_end, 'closed');

  // The open form at phone width: labelled, no sideways scrolling.
  await page.goto(`${daemon.base}/#/studies`);
  await page.locator('#study-robustness').check();
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(art, 'form-phone.png'), fullPage: true });
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `studies page overflows a 390 px viewport by ${overflow} px`);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
