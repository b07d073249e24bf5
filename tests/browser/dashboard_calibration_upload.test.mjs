// The calibration page: a CSV file chosen in the browser is read there (its columns, rows and a
// preview in SI as the server would read it with the chosen mapping), the column and unit
// mapping is sent as POST /calibrations takes it (the file's text inline), a 422 goes to the
// field it names, and the report shows the fit, the chain of effects with the error after each
// step, the delivered material's constants with their intervals, the correlation matrix and
// the warnings. A prediction band in the report's curves is drawn (injected here with
// page.route: reports of this build carry none).
// Data: examples/data/uniaxial_tension_mr3.csv (synthetic MR3 uniaxial tension, examples/README.md).
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, colouredPixels, unlabelledControls } from './lib/harness.mjs';
import { fmt } from './lib/calibration_data.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('calibration-upload');
const csvPath = join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'examples', 'data', 'uniaxial_tension_mr3.csv');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

test('a CSV uploaded with its column and unit mapping is fitted and its report shown', async () => {
  const csv = readFileSync(csvPath, 'utf8');
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  const posts = [];
  page.on('request', (r) => { if (r.method() === 'POST' && r.url().endsWith('/api/v1/calibrations')) posts.push(JSON.parse(r.postData())); });

  await page.goto(`${daemon.base}/#/calibrations`);
  await page.locator('#cal-files').setInputFiles(csvPath);
  const block = page.getByTestId('calibration-test');
  await block.waitFor({ timeout: 10000 });
  // Read in the browser: the header, 17 data rows (the comment lines skipped), the mapping guessed.
  assert.deepEqual(await block.locator('[data-testid=calibration-columns] thead th').allInnerTexts(), ['stretch', 'nominal_stress_kPa']);
  assert.match(await block.locator('[data-testid=calibration-columns] caption').innerText(), /^17 data rows, separator ','/);
  assert.equal(await page.locator('#cal-0-kin').inputValue(), '0');
  assert.equal(await page.locator('#cal-0-kin-kind').inputValue(), 'stretch');
  assert.equal(await page.locator('#cal-0-stress').inputValue(), '1');
  assert.equal(await page.locator('#cal-0-stress-unit').inputValue(), 'kPa', 'the header\'s unit');
  assert.equal(await page.locator('#cal-0-time').inputValue(), '');
  assert.equal(await page.locator('#cal-0-mode').inputValue(), 'uniaxial');
  const summary = block.getByTestId('calibration-preview-summary');
  assert.equal(await summary.innerText(), 'Read as: stretch 1.000 to 1.400, nominal stress up to 284.74 kPa (17 points).');
  await block.locator('[data-testid=calibration-preview] canvas').first().waitFor();
  // The preview follows the mapping: the same column read as a strain is a stretch of 2 to 2.4.
  await page.locator('#cal-0-kin-kind').selectOption('strain');
  assert.match(await summary.innerText(), /stretch 2\.000 to 2\.400/);
  await page.locator('#cal-0-kin-kind').selectOption('stretch');

  // A unit the header contradicts: the server's 422 beside the unit.
  await page.locator('#cal-0-stress-unit').selectOption('MPa');
  assert.equal(await block.getByTestId('calibration-preview').getAttribute('data-stress-max-pa'), String(284.736 * 1e6));
  const submit = page.getByTestId('calibration-submit');
  assert.equal((await submit.innerText()).trim(), 'Fit 1 test');
  await submit.click();
  const unitErr = page.locator('#cal-0-stress-unit-error');
  await page.locator('#cal-0-stress-unit-error:not(:empty)').waitFor({ timeout: 10000 });
  const refused = await api(daemon.base, 'POST', '/calibrations', posts[0]);
  assert.equal(refused.status, 422);
  const msg = refused.body.errors.find((e) => e.pointer === '/tests/0/units/stress')?.message;
  assert.ok(msg, JSON.stringify(refused.body.errors));
  assert.equal(await unitErr.innerText(), msg);
  assert.equal(await page.locator('#cal-0-stress-unit').getAttribute('aria-invalid'), 'true');
  await page.screenshot({ path: join(art, 'unit-error.png'), fullPage: true });

  await page.locator('#cal-0-stress-unit').selectOption('kPa');
  await submit.click();
  await page.waitForURL(/#\/calibrations\/[^/]+$/, { timeout: 15000 });
  assert.equal(posts.length, 2);
  assert.deepEqual(posts[1], {
    tests: [{ name: 'uniaxial_tension_mr3', mode: 'uniaxial', csv, columns: { stretch: 'stretch', stress: 'nominal_stress_kPa' }, units: { stress: 'kPa' } }],
    effects: 'auto',
  });
  const id = decodeURIComponent(page.url().split('/').pop());
  const rep = await waitFor(async () => {
    const r = (await api(daemon.base, 'GET', `/calibrations/${id}`)).body;
    if (r.state === 'failed') throw new Error(JSON.stringify(r.error));
    return r.state === 'succeeded' && r;
  }, { timeoutMs: 120000, intervalMs: 500, what: `calibration ${id}` });

  // The chain of effects: the base error, then one row per step.
  const chain = page.getByTestId('calibration-chain');
  await chain.locator('[data-testid=calibration-steps]').waitFor({ timeout: 20000 });
  assert.equal(await chain.locator('dd[data-field=selected_effects]').innerText(), rep.selected_effects.length ? rep.selected_effects.join(' → ') : 'none');
  assert.equal(await chain.locator('[data-testid=calibration-steps] tbody tr').count(), 1 + rep.steps.length);
  assert.equal(await chain.locator('tr[data-step=base] td[data-field=error_pa]').innerText(), fmt(rep.error_before_pa, 1));
  for (const [i, st] of rep.steps.entries()) {
    assert.equal(await chain.locator(`tr[data-step="${i}"] td[data-field=error_pa]`).innerText(), fmt(st.error_after_pa, 1));
  }
  assert.equal(await chain.locator('dd[data-field=noise_estimate_pa]').innerText(), fmt(rep.noise_estimate_pa, 1));

  // The delivered material's constants (here the base fit's: no effect was accepted), their
  // intervals and the correlation matrix in the fit's order, c10, c01, c11.
  assert.deepEqual(rep.selected_effects, [], 'clean synthetic MR3 data: no effect');
  const mat = page.getByTestId('calibration-material');
  const rows = mat.locator('[data-testid=calibration-constants] tbody tr');
  assert.deepEqual(await rows.evaluateAll((r) => r.map((x) => x.dataset.param)), ['c10_pa', 'c01_pa', 'c11_pa']);
  for (const name of ['c10_pa', 'c01_pa', 'c11_pa']) {
    const row = mat.locator(`[data-testid=calibration-constants] tr[data-param="${name}"]`);
    assert.equal(Number(await row.locator('td[data-field=value]').getAttribute('data-value')), rep.base.params[name]);
    assert.equal(Number(await row.locator('td[data-field=std_error]').getAttribute('data-value')), rep.base.std_error[name]);
    assert.equal(Number(await row.locator('td[data-field=ci95]').getAttribute('data-lower')), rep.base.ci95[name][0]);
    assert.equal(Number(await row.locator('td[data-field=ci95]').getAttribute('data-upper')), rep.base.ci95[name][1]);
  }
  const corr = mat.getByTestId('calibration-correlation');
  assert.equal(await corr.getAttribute('data-labelled'), 'true');
  const order = ['c10_pa', 'c01_pa', 'c11_pa'];
  for (const [i, a] of order.entries()) {
    for (const [j, b] of order.entries()) {
      const cell = corr.locator(`tbody tr[data-param="${a}"] td[data-param="${b}"]`);
      assert.equal(Number(await cell.getAttribute('data-value')), rep.base.correlation[i][j], `r(${a}, ${b})`);
    }
  }
  // The identifiability warning names the pair and its r: the labelled cell holds that r.
  const ident = rep.warnings.find((w) => /^identifiability/.test(w));
  assert.ok(ident, `the example's identifiability warning: ${JSON.stringify(rep.warnings)}`);
  const [, pa, pb, r] = ident.match(/(\w+_pa) and (\w+_pa) correlated (-?[\d.]+)/);
  const cell = corr.locator(`tbody tr[data-param="${pa}"] td[data-param="${pb}"]`);
  assert.equal(Number(await cell.getAttribute('data-value')).toFixed(4), Number(r).toFixed(4));
  assert.match(await cell.getAttribute('class'), /warned/);
  const warnings = mat.getByTestId('calibration-warnings');
  assert.equal(await warnings.locator('li').count(), rep.warnings.length);
  assert.equal(await warnings.locator('li').first().getAttribute('data-kind'), 'identifiability');
  for (const k of ['c10_pa', 'c01_pa', 'c11_pa']) {
    assert.equal(await mat.locator(`[data-testid=calibration-material-fields] dd[data-field=${k}]`).innerText(), `${(rep.material[k] / 1000).toPrecision(4)} kPa`);
  }

  // The fit: data, base and delivered curves; no band in this report.
  const fit = page.locator('[data-testid=calibration-plot] [data-plot=fit]');
  await fit.locator('canvas').first().waitFor();
  assert.equal(await fit.getAttribute('data-band'), 'false');
  assert.equal(await fit.getAttribute('data-series'), '3');
  await page.waitForTimeout(300);
  assert.ok(await colouredPixels(page, '[data-testid=calibration-plot] [data-plot=fit]') > 200, 'fit plot blank');
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');
  await page.screenshot({ path: join(art, 'report-1280.png'), fullPage: true });

  // A report whose curves carry a prediction band: drawn as two lines and the area between.
  await page.route(`**/api/v1/calibrations/${id}`, async (route) => {
    const res = await route.fetch();
    const d = await res.json();
    for (const c of d.curves) c.band = { level: 0.95, lower_pa: c.selected_pa.map((v) => v * 0.97), upper_pa: c.selected_pa.map((v) => v * 1.03) };
    await route.fulfill({ response: res, json: d });
  });
  await page.goto('about:blank');
  await page.goto(`${daemon.base}/#/calibrations/${encodeURIComponent(id)}`);
  const banded = page.locator('[data-testid=calibration-plot] [data-plot=fit][data-band=true]');
  await banded.locator('canvas').first().waitFor({ timeout: 20000 });
  assert.equal(await banded.getAttribute('data-series'), '5');
  assert.match(await banded.innerText(), /95 % prediction band, upper/);
  assert.equal(await banded.evaluate((el) => el.uplot.bands?.length ?? el.uplot.opts?.bands?.length ?? 0), 1, 'the band is filled');
  await page.screenshot({ path: join(art, 'report-band.png'), fullPage: true });

  // A testing machine's export: ';' with decimal commas, a units row under the names, strain in %.
  // Read as the server reads it (the units merged into the header, each preselected), and accepted.
  const lines = [];
  for (let i = 0; i <= 8; i++) {
    const e = 5 * i;  // %
    const l = 1 + e / 100;
    const p = 2 * (l - 1 / (l * l)) * (10 + 5 / l);  // kPa, an MR2 curve
    lines.push(`${(0.5 * i).toFixed(1).replace('.', ',')};${e.toFixed(1).replace('.', ',')};${p.toFixed(3).replace('.', ',')}`);
  }
  const machine = `# exported by the machine\nZeit;Dehnung;Spannung\ns;%;kPa\n${lines.join('\n')}\n`;
  await page.goto(`${daemon.base}/#/calibrations`);
  await page.locator('#cal-files').setInputFiles({ name: 'machine.csv', mimeType: 'text/csv', buffer: Buffer.from(machine) });
  const m = page.locator('[data-testid=calibration-test][data-file="machine.csv"]');
  await m.waitFor();
  const k = await m.evaluate((el) => el.querySelector('select[id$=-mode]').id.split('-')[1]);
  assert.deepEqual(await m.locator('[data-testid=calibration-columns] thead th').allInnerTexts(), ['Zeit [s]', 'Dehnung [%]', 'Spannung [kPa]']);
  assert.match(await m.locator('[data-testid=calibration-columns] caption').innerText(), /^9 data rows, separator ';', decimal comma/);
  assert.equal(await page.locator(`#cal-${k}-kin`).inputValue(), '1');
  assert.equal(await page.locator(`#cal-${k}-kin-kind`).inputValue(), 'strain');
  assert.equal(await page.locator(`#cal-${k}-kin-unit`).inputValue(), '%');
  assert.equal(await page.locator(`#cal-${k}-stress-unit`).inputValue(), 'kPa');
  assert.equal(await page.locator(`#cal-${k}-time`).inputValue(), '0');
  assert.match(await m.getByTestId('calibration-preview-summary').innerText(), /stretch 1\.000 to 1\.400/);
  await page.locator('#cal-effects').selectOption('none');
  await page.getByTestId('calibration-submit').click();
  await page.waitForURL(/#\/calibrations\/[^/]+$/, { timeout: 15000 });
  assert.deepEqual(posts.at(-1).tests[0].columns, { strain: 'Dehnung [%]', stress: 'Spannung [kPa]', time: 'Zeit [s]' });
  assert.deepEqual(posts.at(-1).effects, []);
  const mid = decodeURIComponent(page.url().split('/').pop());
  const mrep = await waitFor(async () => {
    const r = (await api(daemon.base, 'GET', `/calibrations/${mid}`)).body;
    if (r.state === 'failed') throw new Error(JSON.stringify(r.error));
    return r.state === 'succeeded' && r;
  }, { timeoutMs: 120000, intervalMs: 500, what: `calibration ${mid}` });
  assert.deepEqual(mrep.curves[0].stretch.map((x) => Number(x.toFixed(6))), Array.from({ length: 9 }, (_, i) => Number((1 + 0.05 * i).toFixed(6))));
  assert.deepEqual(mrep.curves[0].t_s, Array.from({ length: 9 }, (_, i) => 0.5 * i));

  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(300);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `calibration page overflows a 390 px viewport by ${overflow} px`);
  await page.goto(`${daemon.base}/#/calibrations`);
  await page.locator('#cal-files').setInputFiles(csvPath);
  await page.getByTestId('calibration-test').waitFor();
  await page.waitForTimeout(300);
  await page.screenshot({ path: join(art, 'form-phone.png'), fullPage: true });
  const overflow2 = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow2 <= 1, `calibration form overflows a 390 px viewport by ${overflow2} px`);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
