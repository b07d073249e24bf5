// Every plot of the job page and of the study page downloads as PNG and as SVG: the PNG decodes
// to an image with the curves' colours in it, the SVG parses and draws one path per plotted series
// with one point per plotted sample, the axes' tick labels, the axis labels, the title and the legend.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, copyFileSync } from 'node:fs';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('plot-export');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

/** Clicks the plot's `format` button and returns {name, bytes} of the download. */
async function download(page, plot, format) {
  const button = plot.locator(`.plot-export button[data-format=${format}]`);
  assert.equal(await button.count(), 1, `no ${format} button`);
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 15000 }), button.click()]);
  const path = await dl.path();
  const name = dl.suggestedFilename();
  copyFileSync(path, join(art, name));
  return { name, bytes: readFileSync(path) };
}

/** Decodes the PNG in the page: its size and the number of strongly coloured pixels. */
async function decodePng(page, bytes) {
  assert.deepEqual([...bytes.subarray(0, 8)], [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a], 'not a PNG signature');
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let coloured = 0, dark = 0;
    for (let i = 0; i < d.length; i += 4) {
      const mx = Math.max(d[i], d[i + 1], d[i + 2]), mn = Math.min(d[i], d[i + 1], d[i + 2]);
      if (d[i + 3] > 128 && mx - mn > 60) coloured++;
      if (d[i + 3] > 128 && mx < 80) dark++;
    }
    return { width: c.width, height: c.height, coloured, dark };
  }, bytes.toString('base64'));
}

/** Parses the SVG in the page (DOMParser, image/svg+xml) and reads its parts. */
async function parseSvg(page, text) {
  return page.evaluate((src) => {
    const doc = new DOMParser().parseFromString(src, 'image/svg+xml');
    const err = doc.querySelector('parsererror');
    if (err) return { error: err.textContent };
    const root = doc.documentElement;
    const paths = [...doc.querySelectorAll('path.series-line')].map((p) => {
      const d = p.getAttribute('d') || '';
      const coords = [...d.matchAll(/[ML]\s*(-?[\d.]+)\s+(-?[\d.]+)/g)].map((m) => [Number(m[1]), Number(m[2])]);
      return { series: p.getAttribute('data-series'), points: Number(p.getAttribute('data-points')), coords, stroke: p.getAttribute('stroke') };
    });
    const texts = (sel) => [...doc.querySelectorAll(sel)].map((t) => t.textContent);
    return {
      root: root.localName, ns: root.namespaceURI, width: Number(root.getAttribute('width')), height: Number(root.getAttribute('height')),
      paths, title: texts('text.title'), tickLabels: texts('text.tick-label'), axisLabels: texts('text.axis-label'),
      legend: texts('.legend-item text'), markers: [...doc.querySelectorAll('g.marker')].map((g) => Number(g.getAttribute('data-x'))),
    };
  }, text);
}

/** The uPlot chart under `selector` as the page shows it: title, shown series, axis texts, data. */
async function chartOf(page, selector) {
  return page.evaluate((sel) => {
    const el = document.querySelector(sel);
    const u = el.uplot || el.querySelector('.uplot')?.parentElement?.uplot;
    const title = el.querySelector('.u-title')?.textContent || '';
    return {
      title,
      series: u.series.slice(1).filter((s) => s.show).map((s) => s.label),
      ticks: u.axes.filter((a) => a.show && a._show).flatMap((a) => a._values.filter((v) => v !== null && v !== '')).map(String),
      labels: u.axes.map((a) => a.label).filter(Boolean),
    };
  }, selector);
}

function checkSvg(svg, chart, expectPoints, what) {
  assert.ok(!svg.error, `${what}: the SVG does not parse: ${svg.error}`);
  assert.equal(svg.root, 'svg', what);
  assert.equal(svg.ns, 'http://www.w3.org/2000/svg', what);
  assert.ok(svg.width > 200 && svg.height > 150, `${what}: ${svg.width} × ${svg.height}`);
  assert.deepEqual(svg.title, [chart.title], `${what}: title`);
  assert.deepEqual(svg.paths.map((p) => p.series), chart.series, `${what}: one path per plotted series`);
  for (const p of svg.paths) {
    assert.equal(p.points, expectPoints(p.series), `${what}: points of "${p.series}"`);
    assert.equal(p.coords.length, p.points, `${what}: coordinates of "${p.series}"`);
    assert.ok(p.coords.every(([x, y]) => Number.isFinite(x) && Number.isFinite(y)), `${what}: a point is not finite`);
  }
  assert.deepEqual([...svg.tickLabels].sort(), [...chart.ticks].sort(), `${what}: tick labels`);
  assert.ok(svg.tickLabels.length >= 4, `${what}: ${svg.tickLabels.length} tick labels`);
  assert.deepEqual([...svg.axisLabels].sort(), [...chart.labels].sort(), `${what}: axis labels`);
  assert.deepEqual(svg.legend, chart.series, `${what}: legend`);
}

async function checkPng(page, bytes, what) {
  const png = await decodePng(page, bytes);
  assert.ok(png.width > 200 && png.height > 150, `${what}: PNG ${png.width} × ${png.height}`);
  assert.ok(png.coloured > 300, `${what}: only ${png.coloured} coloured pixels in the PNG`);
  assert.ok(png.dark > 100, `${what}: only ${png.dark} dark pixels (text) in the PNG`);
}

test('the job page and the study page export each plot as PNG and SVG', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '1', '--progress-interval-s', '0.05'] });
  browser = await launchBrowser({ width: 1400, height: 1000 });
  const { page } = browser;

  // A job: energies (log axis), the kinetic/internal ratio and the deformation with its force.
  const sub = await api(daemon.base, 'POST', '/jobs', { scope: 'UTC', beta_deg: 30, material: 'he2019', mesh: 'coarse' });
  assert.equal(sub.status, 202, JSON.stringify(sub.body));
  const id = sub.body.id;
  await waitFor(async () => (await api(daemon.base, 'GET', `/jobs/${id}`)).body.state === 'succeeded',
    { timeoutMs: 60000, intervalMs: 300, what: 'the job to succeed' });
  const energies = (await api(daemon.base, 'GET', `/jobs/${id}/energies`)).body;
  const deformation = (await api(daemon.base, 'GET', `/jobs/${id}/deformation`)).body;
  await page.goto(`${daemon.base}/#/jobs/${encodeURIComponent(id)}`);
  await page.locator('[data-testid=energy-plot][data-complete=true]').waitFor({ timeout: 20000 });
  await page.locator('[data-testid=deformation-plot][data-complete=true]').waitFor({ timeout: 20000 });
  await page.locator('[data-testid=deformation-plot][data-marker-drive-stop]').waitFor({ timeout: 20000 });

  const finite = (a) => (a || []).filter((v) => typeof v === 'number' && Number.isFinite(v)).length;
  const positive = (a) => (a || []).filter((v) => typeof v === 'number' && Number.isFinite(v) && v > 0).length;
  const nT = deformation.t_s.length;
  assert.ok(nT >= 10, `only ${nT} deformation samples`);
  const cases = [
    ['[data-plot=energies]', 'energies', (label) => {
      // Log axis: a value at or below 0 is not drawn; the label is "<name> (mJ)".
      const key = Object.keys(energies).find((k) => k.endsWith('_j') && label.startsWith(`${k.replace(/_j$/, '').replace(/_/g, ' ')} (`));
      assert.ok(key, `no energy column for "${label}"`);
      return positive(energies[key]);
    }],
    ['[data-plot=ratio]', 'energy-ratio', null],
    ['[data-plot=deformation]', 'deformation', (label) => {
      const key = { 'transverse deformation (mm)': 'transverse_deformation_mm', 'lateral deformation (mm)': 'lateral_deformation_mm',
        'insertion force (N)': 'insertion_force_n' }[label];
      assert.ok(key, `unexpected deformation series "${label}"`);
      return finite(deformation[key]);
    }],
  ];
  for (const [sel, name, expect] of cases) {
    const plot = page.locator(sel);
    const chart = await chartOf(page, sel);
    assert.ok(chart.series.length >= 2, `${name}: ${chart.series}`);
    const png = await download(page, plot, 'png');
    assert.equal(png.name, `job-${id}-${name}.png`);
    await checkPng(page, png.bytes, `job ${name}`);
    const svgFile = await download(page, plot, 'svg');
    assert.equal(svgFile.name, `job-${id}-${name}.svg`);
    const svg = await parseSvg(page, svgFile.bytes.toString('utf8'));
    // The ratio: points where the page's own series has a value (a ratio needs internal energy).
    const ratioPoints = await page.evaluate((s) => {
      const u = document.querySelector(s).uplot;
      return Object.fromEntries(u.series.slice(1).map((x, i) => [x.label, u.data[i + 1].filter((v) => typeof v === 'number' && v > 0).length]));
    }, sel);
    checkSvg(svg, chart, expect || ((label) => ratioPoints[label]), `job ${name}`);
    if (name === 'deformation') {
      assert.equal(svg.paths.find((p) => p.series === 'transverse deformation (mm)').points, nT);
      // The release and drive-stop markers are in the vector file too.
      const result = (await api(daemon.base, 'GET', `/jobs/${id}/result`)).body;
      const spec = (await api(daemon.base, 'GET', `/jobs/${id}`)).body.spec;
      assert.deepEqual(svg.markers, [spec.release_time_s, result.drive_stop_time_s].sort((a, b) => a - b));
    }
    if (name === 'ratio') assert.ok(svg.paths.some((p) => p.series === '10 % limit' && p.points === nT));
  }
  // A series hidden in the legend is left out of the SVG.
  await page.locator('[data-plot=deformation] .u-legend .u-series').nth(3).click();
  const hidden = await parseSvg(page, (await download(page, page.locator('[data-plot=deformation]'), 'svg')).bytes.toString('utf8'));
  assert.deepEqual(hidden.paths.map((p) => p.series), ['transverse deformation (mm)', 'lateral deformation (mm)']);

  // A study: the difference against β, ours and the paper's, three β each.
  const st = await api(daemon.base, 'POST', '/studies', { preset: 'he2019-table1', end_time_s: 0.3 });
  assert.equal(st.status, 202, JSON.stringify(st.body));
  const sid = st.body.id;
  await page.goto(`${daemon.base}/#/studies/${encodeURIComponent(sid)}`);
  const chartEl = page.getByTestId('table1-chart');
  await chartEl.locator('canvas').first().waitFor({ timeout: 120000 });
  const chart = await chartOf(page, '[data-testid=table1-chart]');
  assert.equal(chart.series.length, 4, chart.series.join(' | '));
  const png = await download(page, chartEl, 'png');
  assert.equal(png.name, `study-${sid}-table1-chart.png`);
  await checkPng(page, png.bytes, 'study chart');
  const svgFile = await download(page, chartEl, 'svg');
  assert.equal(svgFile.name, `study-${sid}-table1-chart.svg`);
  const svg = await parseSvg(page, svgFile.bytes.toString('utf8'));
  checkSvg(svg, chart, () => 3, 'study chart');
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
