// Calibration view (#/calibrations/{id}): data against the fit before and after the selected
// effect, residuals, the selected effect and the error before and after
// (report fields of docs/api.md, "Calibrations").
import { h, fmt, stateBadge, onCleanup, viewToken, backoffMs, isoDate, isoMinute, ACTIVE } from '../util.js';
import * as api from '../api.js';
import { lineChart } from '../plots.js';
import { calibrationForm } from './calibration_form.js';

export async function renderCalibrations(main) {
  const idInput = h('input', { type: 'text', id: 'cal-id', name: 'cal-id', autocomplete: 'off' });
  const open = h('form', { class: 'row' }, h('label', { for: 'cal-id' }, 'Open calibration by id'), idInput, h('button', { type: 'submit' }, 'Open'));
  open.addEventListener('submit', (ev) => {
    ev.preventDefault();
    if (idInput.value.trim()) location.hash = `#/calibrations/${encodeURIComponent(idInput.value.trim())}`;
  });
  const list = h('div', {}, h('p', { class: 'muted' }, 'Loading…'));
  main.append(h('h1', {}, 'Calibrations'),
    h('section', { class: 'card', 'aria-labelledby': 'new-cal-title' }, h('h2', { id: 'new-cal-title' }, 'New calibration'),
      calibrationForm((cid) => { location.hash = `#/calibrations/${encodeURIComponent(cid)}`; })),
    h('section', { class: 'card', style: 'margin-top:1rem' }, open, h('h2', { style: 'margin-top:1rem' }, 'Known calibrations'), list));
  calibrationList(list);
}

const PAGE_SIZE = 20;

/** Date of a calibration: when it was queued (the list's order), else when it last changed. */
const whenOf = (c) => c.created_at || c.finished_at || c.updated_at || '';

/**
 * GET /calibrations, newest first, one page at a time ("Show older calibrations" follows
 * next_page_token). While a listed calibration is queued or running, the loaded pages are read
 * again every few seconds. A daemon without the route: its calibration-kind jobs (api.js).
 */
function calibrationList(box) {
  const tbody = h('tbody');
  const table = h('table', { 'data-testid': 'calibration-list' },
    h('thead', {}, h('tr', {}, ['Calibration', 'State', 'Selected effect', 'Error before → after (Pa)', 'Date']
      .map((t) => h('th', { scope: 'col' }, t)))),
    tbody);
  const wrap = h('div', { class: 'table-wrap' }, table);
  const note = h('p', { class: 'muted', role: 'status', 'aria-live': 'polite' });
  const more = h('button', { type: 'button', id: 'older-calibrations', hidden: true }, 'Show older calibrations');
  const view = viewToken();
  let pages = 1;
  let gen = 0;
  let timer = null;
  let failures = 0;
  onCleanup(() => clearTimeout(timer));
  more.addEventListener('click', () => { pages += 1; load(); });
  box.replaceChildren(note);

  async function load() {
    clearTimeout(timer);
    const my = ++gen;
    more.disabled = true;
    const cals = [];
    let token;
    let hasMore = false;
    let fallback = false;
    try {
      for (let i = 0; i < pages; i++) {
        const page = await api.listCalibrations({ page_size: PAGE_SIZE, page_token: token });
        if (my !== gen || !view.alive) return;
        fallback = fallback || page.fallback;
        for (const c of page.calibrations) if (!cals.some((x) => String(x.id) === String(c.id))) cals.push(c);
        token = page.next_page_token;
        hasMore = Boolean(token);
        if (!token) break;
      }
    } catch (e) {
      if (my !== gen || !view.alive) return;
      failures += 1;
      const wait = backoffMs(failures, 3000, 30000);
      note.textContent = `${e.network ? 'Connection to the daemon lost' : `Could not list calibrations (${e.message})`}; `
        + `retrying in ${Math.round(wait / 1000)} s…`;
      more.disabled = false;
      timer = setTimeout(load, wait);
      return;
    }
    failures = 0;
    more.disabled = false;
    more.hidden = !hasMore;
    tbody.replaceChildren(...cals.map(rowOf));
    if (cals.length) {
      note.textContent = fallback ? 'This daemon has no GET /calibrations: calibrations found among its jobs.' : '';
      box.replaceChildren(wrap, note, more);
    } else {
      note.textContent = 'None listed. Start one with the form above, POST /api/v1/calibrations or `colonsim calibrate`.';
      box.replaceChildren(note, more);
    }
    if (cals.some((c) => ACTIVE.has(c.state))) timer = setTimeout(load, 3000);
  }
  load();
}

function rowOf(c) {
  const id = String(c.id);
  const before = c.error_before_pa;
  const after = c.error_after_pa;
  const errors = typeof before === 'number' || typeof after === 'number'
    ? h('span', { title: typeof c.improvement_factor === 'number' ? `improvement ×${fmt(c.improvement_factor, 2)}` : null },
      `${fmt(before, 1)} → ${fmt(after, 1)}`)
    : '–';
  const when = whenOf(c);
  return h('tr', { 'data-calibration-id': id, 'data-state': c.state || '' },
    h('td', {}, h('a', { href: `#/calibrations/${encodeURIComponent(id)}` }, id)),
    h('td', {}, stateBadge(c.state),
      c.state === 'failed' && c.error ? h('small', { class: 'muted', style: 'display:block' }, [c.error.code, c.error.message].filter(Boolean).join(': ')) : null,
      typeof c.material_refusal === 'string' && c.material_refusal
        ? h('small', { class: 'muted', style: 'display:block', title: c.material_refusal, 'data-field': 'material_refusal' }, 'not usable as a material') : null),
    h('td', { 'data-field': 'selected_effect' }, c.selected_effect ?? '–'),
    h('td', { class: 'num', 'data-field': 'errors' }, errors),
    h('td', { 'data-field': 'date' }, when ? h('time', { datetime: when, title: isoMinute(when) || when }, isoDate(when) || when) : '–'));
}

const ascending = (a) => a.every((v, i) => i === 0 || v >= a[i - 1]);

/**
 * Curves per test from report.curves[]: {name, stretch, t_s?, measured_pa, base_pa, selected_pa}
 * (jobs/src/calibration_io.cpp). x is the stretch when it only grows, else time (or the sample
 * index) so that loading-unloading data stays readable.
 */
export function curvesOf(rep) {
  const raw = Array.isArray(rep.curves) ? rep.curves : [];
  const out = [];
  for (const c of raw) {
    const measured = c.measured_pa;
    if (!Array.isArray(measured)) continue;
    const before = c.base_pa;
    const after = c.selected_pa;
    let x, xLabel;
    if (Array.isArray(c.stretch) && ascending(c.stretch)) { x = c.stretch; xLabel = 'stretch (1)'; }
    else if (Array.isArray(c.t_s)) { x = c.t_s; xLabel = 't (s)'; }
    else { x = measured.map((_, i) => i); xLabel = 'sample'; }
    out.push({ name: c.name || '', x, xLabel, measured, before, after, band: bandOf(c, measured.length) });
  }
  return out;
}

/**
 * A curve's prediction band of the delivered fit, {lower, upper} (Pa), when the report carries
 * one: `band` / `prediction_band` as {lower_pa, upper_pa} (or lower/upper) or as [[lower,
 * upper], ...], or `band_lower_pa` / `band_upper_pa` beside the curve; null otherwise.
 */
export function bandOf(c, n) {
  const ok = (a) => Array.isArray(a) && a.length === n && a.every((v) => v === null || typeof v === 'number');
  for (const b of [c.band, c.prediction_band, c.selected_band]) {
    if (!b) continue;
    if (Array.isArray(b) && b.length === n && b.every((p) => Array.isArray(p) && p.length === 2)) {
      return { lower: b.map((p) => p[0]), upper: b.map((p) => p[1]) };
    }
    const lower = b.lower_pa ?? b.lower ?? b.lo_pa, upper = b.upper_pa ?? b.upper ?? b.hi_pa;
    if (ok(lower) && ok(upper)) return { lower, upper, level: b.level ?? b.coverage ?? null };
  }
  if (ok(c.band_lower_pa) && ok(c.band_upper_pa)) return { lower: c.band_lower_pa, upper: c.band_upper_pa };
  return null;
}

/**
 * The parameters of a fit in the order of its `correlation` rows: the fit engine's (solver
 * fit.cpp: c10, c01, c11, then each effect's in the order of the chain), as the report's
 * `params` object lists its keys alphabetically. Null when that order does not account for
 * exactly the fit's parameters (the matrix is then shown by index).
 */
export function paramOrder(fit, effect) {
  const keys = Object.keys(fit?.params || {});
  const n0 = Array.isArray(fit?.correlation) ? fit.correlation.length : 0;
  if (Array.isArray(fit?.param_names) && fit.param_names.length === n0 && n0 > 0) return fit.param_names;
  const per = {
    viscoelastic: ['g1', 'tau1_s', 'g2', 'tau2_s'],
    strain_stiffening: keys.includes('jm') && !keys.includes('k2') ? ['k1_pa', 'jm'] : ['k1_pa', 'k2'],
    anisotropy: ['k1_pa', 'k2'], mullins: ['mullins_r', 'mullins_m_pa'], slack: ['slack_stretch'],
    compliance: ['series_modulus_pa'], offset: ['offset_pa'],
  };
  const order = ['c10_pa', 'c01_pa', 'c11_pa'];
  for (const e of String(effect || '').split('+').filter((x) => x && x !== 'none')) order.push(...(per[e] || [`?${e}`]));
  const n = Array.isArray(fit?.correlation) ? fit.correlation.length : 0;
  if (order.length !== n || order.length !== keys.length || !order.every((k) => keys.includes(k))) return null;
  return order;
}

/** The fit whose constants the delivered material carries: the candidate of the whole chain, else the base. */
export function deliveredFit(rep) {
  const chain = (rep.selected_effects || []).join('+') || (rep.selected_effect && rep.selected_effect !== 'none' ? rep.selected_effect : '');
  const c = chain ? (rep.candidates || []).find((k) => k.effect === chain) : null;
  return c ? { fit: c, effect: chain } : { fit: rep.base, effect: '' };
}

export async function renderCalibration(main, id) {
  const head = h('section', { class: 'card' });
  const plotCard = h('section', { class: 'card', 'aria-labelledby': 'cal-plot-title' },
    h('h2', { id: 'cal-plot-title' }, 'Data against the fit'), h('div', { 'data-testid': 'calibration-plot' }));
  const tableCard = h('section', { class: 'card', 'aria-labelledby': 'cal-cand-title' }, h('h2', { id: 'cal-cand-title' }, 'Effects tried'));
  const chainCard = h('section', { class: 'card', 'aria-labelledby': 'cal-chain-title', 'data-testid': 'calibration-chain' },
    h('h2', { id: 'cal-chain-title' }, 'Chain of effects'));
  const materialCard = h('section', { class: 'card', 'aria-labelledby': 'cal-mat-title', 'data-testid': 'calibration-material' },
    h('h2', { id: 'cal-mat-title' }, 'Delivered material and its uncertainty'));
  main.append(h('p', {}, h('a', { href: '#/calibrations' }, '← Calibrations')), h('h1', {}, `Calibration ${id}`), head,
    h('div', { class: 'grid2', style: 'margin-top:1rem' }, plotCard, h('div', { style: 'min-width:0' }, chainCard, h('div', { style: 'margin-top:1rem' }, tableCard))),
    h('div', { style: 'margin-top:1rem' }, materialCard));
  let timer = null;
  onCleanup(() => clearTimeout(timer));
  const view = viewToken();

  const warning = h('div', { class: 'notice', role: 'status', 'aria-live': 'polite', 'data-testid': 'refresh-warning' });
  head.after(warning);
  let failures = 0;  // consecutive failed loads: keep what is shown, retry with back-off; 404 is final
  async function load() {
    if (!view.alive) return;
    let c;
    try {
      c = await api.getCalibration(id);
      if (!view.alive) return;
    } catch (e) {
      if (!view.alive) return;
      if (e.status === 404) {
        warning.textContent = '';
        head.replaceChildren(h('div', { class: 'error-box', role: 'alert' }, `Could not load calibration ${id}: ${e.message}`));
        return;
      }
      failures += 1;
      const wait = backoffMs(failures, 2000, 15000);
      warning.textContent = `${e.network ? 'Connection to the daemon lost' : `Could not load the calibration (${e.message})`}; `
        + `retrying in ${Math.round(wait / 1000)} s…`;
      timer = setTimeout(load, wait);
      return;
    }
    failures = 0;
    warning.textContent = '';
    const rep = c.report || c;
    const state = c.state || (rep.selected_effect ? 'succeeded' : 'unknown');
    if (ACTIVE.has(state)) {
      head.replaceChildren(h('div', { class: 'row' }, h('strong', {}, 'State: '), stateBadge(state)),
        h('p', { class: 'muted' }, 'The report appears when the fit has finished.'));
      timer = setTimeout(load, 2000);
      return;
    }
    if (state === 'failed') {
      head.replaceChildren(h('div', { class: 'error-box', role: 'alert' }, `Failed: ${c.error?.code || ''} ${c.error?.message || ''}`));
      return;
    }
    const dl = h('dl', { class: 'summary', 'data-testid': 'calibration-summary' },
      h('dt', {}, 'Base model'), h('dd', {}, rep.base_model || c.base_model || rep.base?.model || 'mooney-rivlin-3'),
      h('dt', {}, 'Selected effect'), h('dd', { 'data-field': 'selected_effect' }, rep.selected_effect ?? '–'),
      h('dt', {}, 'Error before (Pa)'), h('dd', { 'data-field': 'error_before_pa' }, fmt(rep.error_before_pa, 1)),
      h('dt', {}, 'Error after (Pa)'), h('dd', { 'data-field': 'error_after_pa' }, fmt(rep.error_after_pa, 1)),
      h('dt', {}, 'Improvement factor'), h('dd', { 'data-field': 'improvement_factor' }, fmt(rep.improvement_factor, 2)),
      h('dt', {}, 'Base fit'), h('dd', {}, `RMSE ${fmt(rep.base?.rmse_pa, 1)} Pa · NRMSE ${fmt(rep.base?.nrmse, 3)} · R² ${fmt(rep.base?.r2, 4)} · AIC ${fmt(rep.base?.aic, 1)}`),
      h('dt', {}, 'Use in a job'), useInAJob(c, id));
    head.replaceChildren(h('div', { class: 'row' }, h('strong', {}, 'State: '), stateBadge(state)), dl);
    if (rep.base?.params) head.append(h('h3', {}, 'Base parameters'), h('div', { class: 'table-wrap' }, paramsTable(rep.base)));
    if (rep.base?.residual_diagnostics) {
      head.append(h('details', {}, h('summary', {}, 'Residual diagnostics (why this effect)'),
        h('pre', { style: 'overflow:auto' }, JSON.stringify(rep.base.residual_diagnostics, null, 2))));
    }

    renderChain(chainCard, rep);
    renderMaterial(materialCard, rep);
    const cands = rep.candidates || [];
    tableCard.append(cands.length ? h('div', { class: 'table-wrap' }, h('table', {},
      h('thead', {}, h('tr', {}, ['effect', 'RMSE (Pa)', 'AIC', 'ΔAIC', 'held-out RMSE (Pa)', 'verdict'].map((t) => h('th', { scope: 'col' }, t)))),
      h('tbody', {}, cands.map((k) => h('tr', { 'data-effect': k.effect, class: k.effect === rep.selected_effect ? 'selected' : '' },
        h('td', {}, k.effect === rep.selected_effect ? h('strong', {}, `${k.effect} (selected)`) : k.effect),
        h('td', { class: 'num' }, fmt(k.rmse_pa, 1)), h('td', { class: 'num' }, fmt(k.aic, 1)), h('td', { class: 'num' }, fmt(k.delta_aic, 1)),
        h('td', { class: 'num' }, fmt(k.held_out_rmse_pa, 1)),
        h('td', {}, k.accepted === undefined ? '' : h('strong', {}, k.accepted ? 'accepted' : 'rejected'),
          k.reason ? h('details', {}, h('summary', {}, 'why'), h('small', {}, k.reason)) : null))))))
      : h('p', { class: 'muted' }, 'No effects were tried.'));

    const el = plotCard.querySelector('[data-testid=calibration-plot]');
    const curves = curvesOf(rep);
    if (!curves.length) {
      el.append(h('p', { class: 'muted' }, 'This report carries no curves to plot (expected "curves": [{name, stretch, measured_pa, base_pa, selected_pa}]).'));
      return;
    }
    for (const cv of curves) {
      const kpa = (a) => (Array.isArray(a) ? a.map((v) => (v == null ? null : v / 1000)) : null);
      const series = [{ label: 'data (kPa)', values: kpa(cv.measured), points: true, width: 0, color: '#1b1f24' }];
      if (cv.before) series.push({ label: 'base fit (kPa)', values: kpa(cv.before), dash: [6, 4], color: '#9a6700' });
      const chainName = (rep.selected_effects || []).length ? rep.selected_effects.join(' + ') : rep.selected_effect;
      if (cv.after) series.push({ label: chainName && chainName !== 'none' ? `with ${chainName} (kPa)` : 'delivered fit: base (kPa)', values: kpa(cv.after), color: '#0b5cad', width: 2 });
      // The prediction band, when the report has one: two thin lines and the area between them.
      const bands = [];
      if (cv.band) {
        const pct = typeof cv.band.level === 'number' ? `${fmt(100 * cv.band.level, 0)} % ` : '';
        series.push({ label: `${pct}prediction band, upper (kPa)`, values: kpa(cv.band.upper), color: '#54aeff', width: 1 });
        series.push({ label: `${pct}prediction band, lower (kPa)`, values: kpa(cv.band.lower), color: '#54aeff', width: 1 });
        bands.push({ series: [series.length - 1, series.length], fill: 'rgba(84,174,255,0.18)' });
      }
      const a = el.appendChild(h('div', { class: 'plot', 'data-plot': 'fit', 'data-band': cv.band ? 'true' : 'false', 'data-series': String(series.length) }));
      lineChart(a, { x: cv.x, xLabel: cv.xLabel, series, bands, axes: [{ label: 'nominal stress (kPa)' }], title: `${cv.name} · data and fits` });
      const res = [];
      if (cv.before) res.push({ label: 'residual, base (kPa)', values: cv.measured.map((m, i) => (m - cv.before[i]) / 1000), color: '#9a6700' });
      if (cv.after) res.push({ label: 'residual, after (kPa)', values: cv.measured.map((m, i) => (m - cv.after[i]) / 1000), color: '#0b5cad' });
      if (res.length) {
        const b = el.appendChild(h('div', { class: 'plot', 'data-plot': 'residual' }));
        lineChart(b, { x: cv.x, xLabel: cv.xLabel, series: [...res, { label: 'zero', values: cv.x.map(() => 0), color: '#8c959f', dash: [2, 3], width: 1 }],
          axes: [{ label: 'residual (kPa)' }], title: `${cv.name} · residuals`, height: 200 });
      }
    }
  }
  load();
}

/**
 * "material": "calibration:<id>" and a link to the form with it chosen; for a calibration the API
 * refuses as a material (material_refusal: its fit ends on its bounds, ...) the reason instead.
 */
function useInAJob(c, id) {
  const name = c.material_name || `calibration:${id}`;
  if (typeof c.material_refusal === 'string' && c.material_refusal) {
    return h('dd', { class: 'form-error', 'data-testid': 'material-refusal' },
      `Not usable as a job material: ${c.material_refusal}`);
  }
  return h('dd', {}, h('code', {}, `"material": "${name}"`), ' · ',
    h('a', { href: `#/?material=${encodeURIComponent(name)}`, 'data-testid': 'use-calibration' }, 'new job with this material'));
}

/** Fit parameters: params {name: value}, std_error {name: σ}, at_bound [names] (the report's). */
function paramsTable(fit) {
  const { params } = fit;
  const list = Array.isArray(params) ? params
    : Object.entries(params).map(([name, value]) => ({ name, value, std_error: fit.std_error?.[name], at_bound: (fit.at_bound || []).includes(name) }));
  return h('table', {}, h('thead', {}, h('tr', {}, ['parameter', 'value', '± std. error', ''].map((t) => h('th', { scope: 'col' }, t)))),
    h('tbody', {}, list.map((p) => h('tr', {}, h('th', { scope: 'row' }, p.name),
      h('td', { class: 'num' }, typeof p.value === 'number' ? fmt(p.value, 4) : JSON.stringify(p.value)),
      h('td', { class: 'num' }, typeof p.std_error === 'number' ? fmt(p.std_error, 2) : '–'),
      h('td', {}, p.at_bound ? 'at bound' : '')))));
}

/** Pa as kPa text at `digits` significant digits ("42.80 kPa"). */
function kpaText(v, digits = 4) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '–';
  return `${(v / 1000).toPrecision(digits)} kPa`;
}
/** A parameter's value in its unit: *_pa in kPa, others as they are; strings as they are. */
function paramText(name, v, digits = 4) {
  if (typeof v === 'string') return v;
  if (typeof v !== 'number') return v === undefined || v === null ? '–' : JSON.stringify(v);
  return name.endsWith('_pa') ? kpaText(v, digits) : Number(v.toPrecision(digits)).toString();
}
/** Significant digits that show a value's standard error: two digits of it, at least 4, at most 10. */
function digitsFor(v, se) {
  if (!(typeof v === 'number' && typeof se === 'number' && se > 0 && v !== 0)) return 4;
  return Math.max(4, Math.min(10, Math.ceil(Math.log10(Math.abs(v) / se)) + 2));
}

/**
 * The chain of effects (selected_effects, in order) and its steps: the error of the base fit,
 * then the error after each accepted step, and why the chain stopped.
 */
function renderChain(card, rep) {
  const chain = Array.isArray(rep.selected_effects) ? rep.selected_effects
    : rep.selected_effect && rep.selected_effect !== 'none' ? [rep.selected_effect] : [];
  const steps = Array.isArray(rep.steps) ? rep.steps : [];
  const rows = [h('tr', { 'data-step': 'base' }, h('th', { scope: 'row' }, 'base (Mooney–Rivlin, 3 terms)'),
    h('td', { class: 'num', 'data-field': 'error_pa' }, fmt(rep.error_before_pa, 1)), h('td', { class: 'num' }, '–'), h('td', {}, ''))];
  steps.forEach((st, i) => rows.push(h('tr', { 'data-step': String(i), 'data-step-effect': st.effect },
    h('th', { scope: 'row' }, `+ ${st.effect}`),
    h('td', { class: 'num', 'data-field': 'error_pa' }, fmt(st.error_after_pa, 1)),
    h('td', { class: 'num' }, fmt(st.delta_aic, 1)),
    h('td', {}, st.reason ? h('small', {}, st.reason) : ''))));
  const facts = h('dl', { class: 'summary' },
    h('dt', {}, 'Chain'), h('dd', { 'data-field': 'selected_effects' }, chain.length ? chain.join(' → ') : 'none'),
    h('dt', {}, 'Delivered material, error (Pa)'), h('dd', { 'data-field': 'delivered_material_error_pa' }, fmt(rep.delivered_material_error_pa, 1)),
    (rep.delivered_material_per_test || []).length > 1 ? [h('dt', {}, 'Per test (Pa)'), h('dd', { 'data-field': 'delivered_material_per_test' },
      rep.delivered_material_per_test.map((t) => `${t.name} ${fmt(t.rmse_pa, 1)}`).join(' · '))] : null,
    h('dt', {}, 'Noise estimate (Pa)'), h('dd', { 'data-field': 'noise_estimate_pa' }, fmt(rep.noise_estimate_pa, 1)),
    h('dt', {}, 'Residual unexplained'), h('dd', { 'data-field': 'residual_unexplained' }, rep.residual_unexplained === true ? 'yes: a structured residual the chain does not explain' : rep.residual_unexplained === false ? 'no' : '–'));
  card.replaceChildren(...[card.firstChild, facts,
    h('div', { class: 'table-wrap' }, h('table', { 'data-testid': 'calibration-steps' },
      h('caption', { class: 'muted' }, 'RMS error after each step (Pa); ΔAIC against the step before'),
      h('thead', {}, h('tr', {}, ['step', 'error (Pa)', 'ΔAIC', 'why'].map((t) => h('th', { scope: 'col' }, t)))),
      h('tbody', {}, rows))),
    rep.no_candidate_reason ? h('p', { class: 'muted', 'data-field': 'no_candidate_reason' }, rep.no_candidate_reason) : null,
    (rep.notes || []).length ? h('details', {}, h('summary', {}, `Notes (${rep.notes.length})`), h('ul', {}, rep.notes.map((n) => h('li', {}, n)))) : null]
    .filter(Boolean));
}

/**
 * The delivered material (report.material, the job-body form) and the uncertainty of the fit it
 * comes from: standard error, 95 % interval, bounds, the correlation matrix, and the warnings
 * (identifiability first).
 */
function renderMaterial(card, rep) {
  const mat = rep.material || {};
  const { fit, effect } = deliveredFit(rep);
  const params = fit?.params || {};
  const order = paramOrder(fit, effect) || Object.keys(params);
  const atBound = new Set(fit?.at_bound || []);
  const body = order.map((name) => {
    const v = params[name];
    const ci = fit?.ci95?.[name];
    const spansZero = Array.isArray(ci) && typeof ci[0] === 'number' && typeof ci[1] === 'number' && ci[0] <= 0 && ci[1] >= 0;
    const b = fit?.bounds?.[name];
    const dg = digitsFor(v, fit?.std_error?.[name]);
    const flags = [atBound.has(name) ? 'at a bound' : '', spansZero ? 'interval spans zero' : ''].filter(Boolean).join('; ');
    return h('tr', { 'data-param': name, class: flags ? 'flagged' : '' },
      h('th', { scope: 'row' }, name),
      h('td', { class: 'num', 'data-field': 'value', 'data-value': typeof v === 'number' ? String(v) : '' }, paramText(name, v, dg)),
      h('td', { class: 'num', 'data-field': 'std_error', 'data-value': typeof fit?.std_error?.[name] === 'number' ? String(fit.std_error[name]) : '' },
        paramText(name, fit?.std_error?.[name])),
      h('td', { class: 'num', 'data-field': 'ci95', 'data-lower': typeof ci?.[0] === 'number' ? String(ci[0]) : '', 'data-upper': typeof ci?.[1] === 'number' ? String(ci[1]) : '' },
        Array.isArray(ci) ? `[${paramText(name, ci[0], dg)}, ${paramText(name, ci[1], dg)}]` : '–'),
      h('td', { class: 'num hide-narrow' }, Array.isArray(b) ? `${paramText(name, b[0])} – ${paramText(name, b[1])}` : '–'),
      h('td', { 'data-field': 'flags' }, flags));
  });
  const constants = h('table', { 'data-testid': 'calibration-constants' },
    h('caption', { class: 'muted' }, `Fitted constants of ${effect ? `the ${effect.split('+').join(' + ')} fit` : 'the base fit'}; 95 % interval = value ± 1.96 s.e., the standard error inflated for autocorrelated residuals (lag-1 ${fmt(fit?.residual_lag1, 2)})`),
    h('thead', {}, h('tr', {}, ['constant', 'value', '± s.e.', '95 % interval', 'bounds', ''].map((t, i) => h('th', { scope: 'col', class: i === 4 ? 'hide-narrow' : null }, t)))),
    h('tbody', {}, body));
  // The correlation matrix, labelled in the fit's parameter order.
  const corr = Array.isArray(fit?.correlation) ? fit.correlation : [];
  const labelled = Boolean(paramOrder(fit, effect));
  const names = labelled ? order : corr.map((_, i) => `#${i + 1}`);
  const matrix = corr.length ? h('table', { 'data-testid': 'calibration-correlation', 'data-labelled': String(labelled) },
    h('caption', { class: 'muted' }, labelled ? 'Correlation of the constants (|r| > 0.99 highlighted: not determined separately)'
      : 'Correlation of the constants, by index: the report does not say which constant each row is'),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, ''), names.map((n) => h('th', { scope: 'col', class: 'num' }, n)))),
    h('tbody', {}, corr.map((row, i) => h('tr', { 'data-param': names[i] }, h('th', { scope: 'row' }, names[i]),
      row.map((r, j) => h('td', { class: `num${i !== j && typeof r === 'number' && Math.abs(r) > 0.99 ? ' warned' : ''}`, 'data-param': names[j], 'data-value': typeof r === 'number' ? String(r) : '' },
        typeof r === 'number' ? r.toFixed(3) : '–')))))) : h('p', { class: 'muted' }, 'No correlation matrix in this report.');
  const warnings = rep.warnings || [];
  const kind = (w) => (/^identifiab/i.test(w) ? 'identifiability' : String(w).split(':')[0].slice(0, 40));
  const sorted = [...warnings].sort((a, b) => (kind(b) === 'identifiability') - (kind(a) === 'identifiability'));
  const warnBox = warnings.length ? h('div', { class: 'warn-box', 'data-testid': 'calibration-warnings' }, h('strong', {}, `${warnings.length} warning${warnings.length === 1 ? '' : 's'}`),
    h('ul', {}, sorted.map((w) => h('li', { 'data-kind': kind(w) }, w))))
    : h('p', { class: 'muted', 'data-testid': 'calibration-warnings' }, 'No warnings.');
  const fields = Object.entries(mat).filter(([k]) => !['effects'].includes(k));
  const matList = h('dl', { class: 'summary', 'data-testid': 'calibration-material-fields' }, fields.flatMap(([k, v]) => [h('dt', {}, k),
    h('dd', { 'data-field': k }, Array.isArray(v) ? v.map((x) => paramText(k, x)).join(', ') : paramText(k, v))]));
  const range = rep.calibrated_range;
  card.replaceChildren(...[card.firstChild, warnBox,
    h('div', { class: 'table-wrap' }, constants),
    h('div', { class: 'table-wrap' }, matrix),
    h('h3', {}, 'The material a job gets'),
    matList,
    range ? h('p', { class: 'muted', 'data-testid': 'calibrated-range' }, `Calibrated for stretch ${fmt(range.stretch?.[0], 3)}–${fmt(range.stretch?.[1], 3)}`,
      Array.isArray(range.rate_per_s) ? `, strain rate ${fmt(range.rate_per_s[0], 3)}–${fmt(range.rate_per_s[1], 3)} /s` : '',
      Array.isArray(range.modes) ? `, ${range.modes.join(', ')}` : '', '; outside it the material is an extrapolation.') : null].filter(Boolean));
}
