// A robustness study's Table I (GET /studies/{id}/table "robustness"): the band of each cell
// (median and p05–p95 over the samples), the fraction of the samples for which each of the
// paper's trend criteria holds, the runs that warned, and per cell a chart of each input's
// Spearman rank correlation with it (which input decides the cell).
import { h, fmt, fmtSigned } from '../util.js';

const SCOPE_ORDER = ['UTC', 'PDC', 'SDC'];
function byScope(a, b) {
  const i = SCOPE_ORDER.indexOf(a), j = SCOPE_ORDER.indexOf(b);
  return (i < 0 ? 99 : i) - (j < 0 ? 99 : j) || a.localeCompare(b);
}

/** "−2.94 [−4.10, −1.20]" (mm) of a band {median, p05, p95}. */
function bandText(b) {
  if (!b || typeof b.median !== 'number') return '–';
  return `${fmtSigned(b.median)} [${fmtSigned(b.p05)}, ${fmtSigned(b.p95)}]`;
}

function bandCell(b, col, beta) {
  return h('td', {
    class: 'num', 'data-col': col, 'data-beta': String(beta),
    'data-median-mm': typeof b?.median === 'number' ? String(b.median) : '',
    'data-p05-mm': typeof b?.p05 === 'number' ? String(b.p05) : '',
    'data-p95-mm': typeof b?.p95 === 'number' ? String(b.p95) : '',
    'data-n': String(b?.n ?? 0),
    title: b && typeof b.min === 'number' ? `min ${fmt(b.min)}, max ${fmt(b.max)} mm over ${b.n} samples` : 'no sample with a value yet',
  }, bandText(b));
}

/** A short label of an input pointer: "/colon/wall_thickness_mm" -> "wall_thickness_mm". */
function shortName(pointer) {
  const parts = String(pointer).split('/').filter(Boolean);
  return parts[parts.length - 1] || pointer;
}

/** Horizontal bars of each input's Spearman ρ in [−1, 1] with one cell, on a canvas. */
function sensitivityChart(entries, beta, scope) {
  const rowH = 18, labelW = 150, barW = 160, pad = 6;
  const canvas = h('canvas', { width: labelW + barW + 50, height: pad * 2 + rowH * entries.length, role: 'img',
    'aria-label': `Spearman rank correlation of each input with ${scope} − reference at β ${beta}°` });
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
  return h('figure', { 'data-testid': 'sensitivity-chart', 'data-beta': String(beta), 'data-scope': scope, style: 'margin:.5rem 0' },
    h('figcaption', { class: 'muted' }, `${scope} − reference, β ${beta}°: Spearman ρ per input`),
    canvas,
    h('ul', { class: 'muted', style: 'font-size:.8rem;margin:0;padding-left:1rem' },
      entries.map((e) => h('li', { 'data-pointer': e.pointer, 'data-spearman': typeof e.spearman === 'number' ? String(e.spearman) : '', 'data-n': String(e.n) },
        `${e.pointer}: ${typeof e.spearman === 'number' ? fmtSigned(e.spearman) : 'n/a'} (${e.n} samples)`))));
}

/** Appends the robustness section to `card` (replacing an earlier one); nothing without one. */
export function renderRobustness(card, t) {
  card.querySelector('[data-testid=robustness]')?.remove();
  const r = t?.robustness;
  if (!r) return;
  const ref = t.reference || 'SDC';
  const rows = [...(r.rows || [])].sort((a, b) => a.beta_deg - b.beta_deg);
  const scopes = [...new Set(rows.flatMap((x) => Object.keys(x.final_deformation_mm || {})))].sort(byScope);
  const small = scopes.filter((s) => s !== ref);
  const inputs = h('ul', { 'data-testid': 'robustness-inputs' }, (r.inputs || []).map((i) => h('li', { 'data-pointer': i.pointer },
    Array.isArray(i.levels) ? `${i.pointer}: one of ${i.levels.map((v) => JSON.stringify(v)).join(', ')}` : `${i.pointer}: ${fmt(i.min, 3)} to ${fmt(i.max, 3)}`)));
  const bands = h('table', { 'data-testid': 'robustness-table', 'data-complete': r.complete ? 'true' : 'false' },
    h('caption', {}, `Table I over ${r.samples} samples (mm): median [p05, p95]`),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'β'),
      small.map((s) => h('th', { scope: 'col', class: 'num' }, `${s} − ${ref}`)),
      scopes.map((s) => h('th', { scope: 'col', class: 'num' }, `${s} final`)))),
    h('tbody', {}, rows.map((x) => h('tr', { 'data-beta': String(x.beta_deg) }, h('th', { scope: 'row' }, `${x.beta_deg}°`),
      small.map((s) => bandCell(x.difference_mm?.[s], `${s}-${ref}`, x.beta_deg)),
      scopes.map((s) => bandCell(x.final_deformation_mm?.[s], `${s}-final`, x.beta_deg))))));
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
  const w = r.warned || {};
  const warned = h('p', { class: 'muted', 'data-testid': 'robustness-warned', 'data-runs-warned': String(w.runs_warned ?? 0), 'data-runs-failed': String(w.runs_failed ?? 0) },
    `${w.runs_warned ?? 0} of ${w.runs ?? 0} runs warned, ${w.runs_failed ?? 0} failed`,
    (w.cells || []).length ? `: ${(w.cells || []).map((c) => `sample ${c.sample} ${c.beta_deg}° ${c.scope} (${c.warnings.join(', ')})`).join('; ')}` : '');
  const charts = h('div', { style: 'display:flex;flex-wrap:wrap;gap:0 1.5rem' }, rows.flatMap((x) => small.map((s) => sensitivityChart(x.sensitivity?.difference_mm?.[s] || [], x.beta_deg, s))));
  card.append(h('section', { 'data-testid': 'robustness', 'aria-labelledby': 'robustness-title', style: 'margin-top:1rem' },
    h('h3', { id: 'robustness-title' }, 'Robustness over the inputs the paper does not state'),
    h('p', { class: 'muted' }, `${r.design === 'latin_hypercube' ? 'Latin hypercube' : r.design}, seed ${r.seed}; every scope and β of a sample share its inputs, so each difference is paired. The table above is sample 0.`),
    inputs,
    h('div', { class: 'table-wrap' }, bands),
    h('div', { class: 'table-wrap' }, trend),
    warned,
    h('h4', {}, 'Which input decides each cell (Spearman rank correlation over the samples)'),
    charts));
}
