// A robustness study's Table I (GET /studies/{id}/table "robustness"): the band of each cell
// (median and p05–p95 over the samples), the fraction of the samples for which each of the
// paper's trend criteria holds, the runs that warned, and per cell a chart of each input's
// Spearman rank correlation with it (which input decides the cell).
import { h, fmt, fmtSigned } from '../util.js';
import { lineChart } from '../plots.js';

const SCOPE_ORDER = ['UTC', 'PDC', 'SDC'];
function byScope(a, b) {
  const i = SCOPE_ORDER.indexOf(a), j = SCOPE_ORDER.indexOf(b);
  return (i < 0 ? 99 : i) - (j < 0 ? 99 : j) || a.localeCompare(b);
}

/** "−2.94 [−4.10, −1.20]" (mm) of a band {median, p05, p95}: the median, then the p05–p95 band. */
function bandText(b) {
  if (!b || typeof b.median !== 'number') return ['–'];
  return [h('strong', {}, fmtSigned(b.median)), ' ', h('small', { class: 'band' }, `[${fmtSigned(b.p05)}, ${fmtSigned(b.p95)}]`)];
}

/**
 * A band cell; `warned` lists the samples whose run of the cell (or, for a difference, the
 * reference's run of the same sample) warned: [{sample, scope, warnings}].
 */
function bandCell(b, col, beta, warned = [], extra = '') {
  const samples = [...new Set(warned.map((w) => w.sample))].sort((x, y) => x - y);
  const range = b && typeof b.min === 'number' ? `min ${fmt(b.min)}, max ${fmt(b.max)} mm over ${b.n} samples` : 'no sample with a value yet';
  const why = samples.length
    ? `; runs that warned: ${warned.map((w) => `sample ${w.sample} ${w.scope} (${(w.warnings || []).join(', ')})`).join('; ')}` : '';
  return h('td', {
    class: `num${extra ? ` ${extra}` : ''}${samples.length ? ' warned' : ''}`, 'data-col': col, 'data-beta': String(beta),
    'data-median-mm': typeof b?.median === 'number' ? String(b.median) : '',
    'data-p05-mm': typeof b?.p05 === 'number' ? String(b.p05) : '',
    'data-p95-mm': typeof b?.p95 === 'number' ? String(b.p95) : '',
    'data-n': String(b?.n ?? 0),
    'data-warned-samples': samples.join(' '),
    title: range + why,
  }, ...bandText(b), samples.length ? h('span', { class: 'warn-mark', 'aria-label': `${samples.length} samples warned` }, ` ⚠${samples.length}`) : null);
}

/** A short label of an input pointer: "/colon/wall_thickness_mm" -> "wall_thickness_mm". */
function shortName(pointer) {
  const parts = String(pointer).split('/').filter(Boolean);
  return parts[parts.length - 1] || pointer;
}

/** Horizontal bars of each input's Spearman ρ in [−1, 1] with one cell, on a canvas. */
function sensitivityChart(entries, beta, scope, field = 'difference_mm') {
  const rowH = 18, labelW = 150, barW = 160, pad = 6;
  const canvas = h('canvas', { width: labelW + barW + 50, height: pad * 2 + rowH * entries.length, role: 'img',
    'aria-label': `Spearman rank correlation of each input with ${field === 'difference_mm' ? `${scope} − reference` : `${scope}'s final deformation`} at β ${beta}°` });
  const ctx = canvas.getContext('2d');
  if (ctx) {
    ctx.font = '11px system-ui, sans-serif';
    ctx.textBaseline = 'middle';
    const x0 = labelW + barW / 2;
    ctx.strokeStyle = '#8c959f';
    ctx.beginPath(); ctx.moveTo(x0 + 0.5, pad); ctx.lineTo(x0 + 0.5, pad + rowH * entries.length); ctx.stroke();
    entries.forEach((e, i) => {
      const y = pad + rowH * i;
      ctx.fillStyle = '#1b1f24';
      ctx.fillText(shortName(e.pointer), 2, y + rowH / 2);
      if (typeof e.spearman === 'number') {
        const w = (e.spearman * barW) / 2;
        ctx.fillStyle = e.spearman >= 0 ? '#0b5cad' : '#cf222e';
        ctx.fillRect(w >= 0 ? x0 : x0 + w, y + 3, Math.abs(w), rowH - 6);
        ctx.fillStyle = '#1b1f24';
        ctx.fillText(fmtSigned(e.spearman), labelW + barW + 4, y + rowH / 2);
      } else {
        ctx.fillStyle = '#59636e';
        ctx.fillText('n/a', labelW + barW + 4, y + rowH / 2);
      }
    });
  }
  return h('figure', { 'data-testid': 'sensitivity-chart', 'data-field': field, 'data-beta': String(beta), 'data-scope': scope, style: 'margin:.5rem 0' },
    h('figcaption', { class: 'muted' }, `${field === 'difference_mm' ? `${scope} − reference` : `${scope} final deformation`}, β ${beta}°: Spearman ρ per input`),
    canvas,
    h('ul', { class: 'muted', style: 'font-size:.8rem;margin:0;padding-left:1rem' },
      entries.map((e) => h('li', { 'data-pointer': e.pointer, 'data-spearman': typeof e.spearman === 'number' ? String(e.spearman) : '', 'data-n': String(e.n) },
        `${e.pointer}: ${typeof e.spearman === 'number' ? fmtSigned(e.spearman) : 'n/a'} (${e.n} samples)`))));
}

/**
 * The difference cells against β: per small scope the median over the samples (solid), its p05
 * and p95 (dotted) and the paper's value (dashed).
 */
function bandChart(el, rows, small, ref, t) {
  const colours = { UTC: '#cf222e', PDC: '#0b5cad' };
  const x = rows.map((r) => r.beta_deg);
  const paperOf = new Map((t.rows || []).map((r) => [r.beta_deg, r.paper_difference_mm || null]));
  const num = (v) => (typeof v === 'number' ? v : null);
  const series = [];
  for (const s of small) {
    const c = colours[s];
    series.push({ label: `${s} − ${ref}, median (mm)`, values: rows.map((r) => num(r.difference_mm?.[s]?.median)), color: c, width: 2, points: true });
    series.push({ label: `${s} − ${ref}, p05 (mm)`, values: rows.map((r) => num(r.difference_mm?.[s]?.p05)), color: c, dash: [2, 3], width: 1 });
    series.push({ label: `${s} − ${ref}, p95 (mm)`, values: rows.map((r) => num(r.difference_mm?.[s]?.p95)), color: c, dash: [2, 3], width: 1 });
    if (rows.some((r) => typeof paperOf.get(r.beta_deg)?.[s] === 'number')) {
      series.push({ label: `${s} − ${ref}, paper (mm)`, values: rows.map((r) => num(paperOf.get(r.beta_deg)?.[s])), color: c, dash: [6, 4], points: true });
    }
  }
  el.classList.add('plot');
  el.dataset.series = String(series.length);
  lineChart(el, { x, xLabel: 'β (°)', series, axes: [{ label: 'difference (mm)' }], height: 260,
    title: `Difference from ${ref} over the samples: median and p05–p95`, exportName: 'robustness-chart' });
}

/**
 * Appends the robustness section to `card` (replacing an earlier one, when the table changed);
 * nothing without one. The folded parts stay as the reader left them.
 */
export function renderRobustness(card, t) {
  const old = card.querySelector('[data-testid=robustness]');
  const r = t?.robustness;
  const key = r ? JSON.stringify([r, (t.rows || []).map((x) => x.paper_difference_mm)]) : '';
  if (old && old.dataset.key === key && old.isConnected) return;
  const opened = new Map([...(old?.querySelectorAll('details[data-testid]') || [])].map((d) => [d.dataset.testid, d.open]));
  for (const el of old?.querySelectorAll('.plot') || []) el.uplot?.dispose?.();
  old?.remove();
  card.hidden = !r;
  if (!r) return;
  const ref = t.reference || 'SDC';
  const rows = [...(r.rows || [])].sort((a, b) => a.beta_deg - b.beta_deg);
  const scopes = [...new Set(rows.flatMap((x) => Object.keys(x.final_deformation_mm || {})))].sort(byScope);
  const small = scopes.filter((s) => s !== ref);
  const inputs = h('ul', { 'data-testid': 'robustness-inputs' }, (r.inputs || []).map((i) => h('li', { 'data-pointer': i.pointer },
    Array.isArray(i.levels) ? `${i.pointer}: one of ${i.levels.map((v) => JSON.stringify(v)).join(', ')}` : `${i.pointer}: ${fmt(i.min, 3)} to ${fmt(i.max, 3)}`)));
  const w = r.warned || {};
  // The runs that warned, by cell: a difference cell counts its scope's and the reference's.
  const warnedAt = (beta, list) => (w.cells || []).filter((c) => Math.abs(c.beta_deg - beta) < 1e-9 && list.includes(c.scope));
  const hasStop = rows.some((x) => Object.keys(x.drive_stop_difference_mm || {}).length);
  const bands = h('table', { 'data-testid': 'robustness-table', 'data-complete': r.complete ? 'true' : 'false' },
    h('caption', {}, `Table I over ${r.samples} samples (mm): median [p05, p95]; ⚠k: k samples whose runs warned`),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'β'),
      small.map((s) => h('th', { scope: 'col', class: 'num' }, `${s} − ${ref}`)),
      scopes.map((s) => h('th', { scope: 'col', class: 'num' }, `${s} final`)),
      hasStop ? small.map((s) => h('th', { scope: 'col', class: 'num hide-narrow' }, `${s} − ${ref} at the drive stop`)) : null)),
    h('tbody', {}, rows.map((x) => h('tr', { 'data-beta': String(x.beta_deg) }, h('th', { scope: 'row' }, `${x.beta_deg}°`),
      small.map((s) => bandCell(x.difference_mm?.[s], `${s}-${ref}`, x.beta_deg, warnedAt(x.beta_deg, [s, ref]))),
      scopes.map((s) => bandCell(x.final_deformation_mm?.[s], `${s}-final`, x.beta_deg, warnedAt(x.beta_deg, [s]))),
      hasStop ? small.map((s) => bandCell(x.drive_stop_difference_mm?.[s], `${s}-${ref}-drive-stop`, x.beta_deg, [], 'hide-narrow')) : null))));
  const known = rows.length ? Math.min(...rows.flatMap((x) => Object.values(x.difference_mm || {}).map((b) => b?.n ?? 0))) : 0;
  const progress = h('p', { class: 'muted', 'data-testid': 'robustness-progress', 'data-samples-known': String(known) },
    r.complete ? `All ${r.samples} samples have every run.` : `Filling in: every difference cell has ${known} of ${r.samples} samples so far.`);
  const trendRows = [];
  for (const [obs, list] of Object.entries(r.trend || {}))
    for (const c of list)
      trendRows.push(h('tr', {}, h('th', { scope: 'row' }, `${c.description} (${obs === 'final' ? 'settled' : 'drive stop'})`),
        h('td', { class: 'num', 'data-criterion': `${c.id}:${c.scope}`, 'data-observable': obs,
          'data-fraction': typeof c.fraction_holds === 'number' ? String(c.fraction_holds) : '' },
        typeof c.fraction_holds === 'number' ? `${fmt(100 * c.fraction_holds, 0)} % (${c.samples_holding} of ${c.samples_known})` : '–')));
  const trend = trendRows.length
    ? h('table', { 'data-testid': 'robustness-trend' }, h('caption', {}, 'Fraction of the samples in which each trend criterion holds'),
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'criterion'), h('th', { scope: 'col', class: 'num' }, 'holds in'))),
      h('tbody', {}, trendRows))
    : h('p', { class: 'muted', 'data-testid': 'robustness-trend' }, 'Trend criteria: only against the SDC.');
  const cellsWarned = new Set((w.cells || []).map((c) => `${c.beta_deg}|${c.scope}`));
  const warned = h('div', { class: 'muted', 'data-testid': 'robustness-warned', 'data-runs-warned': String(w.runs_warned ?? 0),
    'data-runs-failed': String(w.runs_failed ?? 0), 'data-cells-warned': String(cellsWarned.size) },
  h('p', {}, `${w.runs_warned ?? 0} of ${w.runs ?? 0} runs warned (in ${cellsWarned.size} of ${rows.length * scopes.length} cells), ${w.runs_failed ?? 0} failed.`),
  // Named one by one; a long list folded (open up to 8).
  (w.cells || []).length ? h('details', { 'data-testid': 'robustness-warned-runs', open: (w.cells || []).length <= 8 }, h('summary', {}, `The ${(w.cells || []).length} runs that warned`),
    h('ul', { 'data-field': 'warned' }, (w.cells || []).map((c) => h('li', { 'data-sample': String(c.sample), 'data-beta': String(c.beta_deg), 'data-scope': c.scope },
      `sample ${c.sample}, ${c.beta_deg}°, ${c.scope}: ${(c.warnings || []).join(', ')}`)))) : null,
  (w.failed || []).length ? h('ul', { 'data-field': 'failed' }, (w.failed || []).map((c) => h('li', { 'data-sample': String(c.sample), 'data-beta': String(c.beta_deg), 'data-scope': c.scope },
    `sample ${c.sample}, ${c.beta_deg}°, ${c.scope}: failed`))) : null);
  const charts = h('div', { style: 'display:flex;flex-wrap:wrap;gap:0 1.5rem' }, rows.flatMap((x) => small.map((s) => sensitivityChart(x.sensitivity?.difference_mm?.[s] || [], x.beta_deg, s))));
  const finalCharts = h('details', { 'data-testid': 'sensitivity-final' }, h('summary', {}, 'Sensitivity of each scope’s final deformation'),
    h('div', { style: 'display:flex;flex-wrap:wrap;gap:0 1.5rem' }, rows.flatMap((x) => scopes.map((s) => sensitivityChart(x.sensitivity?.final_deformation_mm?.[s] || [], x.beta_deg, s, 'final_deformation_mm')))));
  // Each sample's inputs (the design), as the stored request lists them.
  const ins = r.inputs || [];
  const sampleTable = ins.length && Array.isArray(ins[0].values) ? h('details', { 'data-testid': 'robustness-design' }, h('summary', {}, 'The samples’ inputs'),
    h('div', { class: 'table-wrap' }, h('table', {}, h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'sample'), ins.map((i) => h('th', { scope: 'col', class: 'num' }, shortName(i.pointer))))),
      h('tbody', {}, Array.from({ length: r.samples || 0 }, (_, k) => h('tr', { 'data-sample': String(k) }, h('th', { scope: 'row' }, String(k)),
        ins.map((i) => { const v = i.values?.[k]; return h('td', { class: 'num', 'data-pointer': i.pointer }, typeof v === 'number' ? fmt(v, 3) : JSON.stringify(v ?? null)); }))))))) : null;
  const chart = h('div', { 'data-testid': 'robustness-chart' });
  const section = h('section', { 'data-testid': 'robustness', 'aria-labelledby': 'robustness-title', 'data-key': key },
    h('h2', { id: 'robustness-title' }, 'Robustness: Table I over the inputs the paper does not state'),
    h('p', { class: 'muted' }, `${r.design === 'latin_hypercube' ? 'Latin hypercube' : r.design}, seed ${r.seed}; every scope and β of a sample share its inputs, so each difference is paired. The table above is sample 0.`),
    inputs,
    sampleTable,
    h('div', { class: 'table-wrap' }, bands),
    progress,
    chart,
    h('div', { class: 'table-wrap' }, trend),
    warned,
    h('h4', {}, 'Which input decides each cell (Spearman rank correlation over the samples)'),
    charts, finalCharts);
  for (const d of section.querySelectorAll('details[data-testid]')) if (opened.has(d.dataset.testid)) d.open = opened.get(d.dataset.testid);
  card.append(section);
  if (small.length && rows.length) bandChart(chart, rows, small, ref, t);
}
