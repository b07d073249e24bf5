// Calibration view (#/calibrations/{id}): data against the fit before and after the selected
// effect, residuals, the selected effect and the error before and after
// (report fields of docs/api.md, "Calibrations").
import { h, fmt, stateBadge, onCleanup, viewToken, backoffMs, isoDate, isoMinute, ACTIVE } from '../util.js';
import * as api from '../api.js';
import { lineChart } from '../plots.js';

export async function renderCalibrations(main) {
  const idInput = h('input', { type: 'text', id: 'cal-id', name: 'cal-id', autocomplete: 'off' });
  const open = h('form', { class: 'row' }, h('label', { for: 'cal-id' }, 'Open calibration by id'), idInput, h('button', { type: 'submit' }, 'Open'));
  open.addEventListener('submit', (ev) => {
    ev.preventDefault();
    if (idInput.value.trim()) location.hash = `#/calibrations/${encodeURIComponent(idInput.value.trim())}`;
  });
  const list = h('div', {}, h('p', { class: 'muted' }, 'Loading…'));
  main.append(h('h1', {}, 'Calibrations'), h('section', { class: 'card' }, open, h('h2', { style: 'margin-top:1rem' }, 'Known calibrations'), list));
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
      note.textContent = 'None listed. Calibrations are submitted with POST /api/v1/calibrations or `colonsim calibrate`.';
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
    out.push({ name: c.name || '', x, xLabel, measured, before, after });
  }
  return out;
}

export async function renderCalibration(main, id) {
  const head = h('section', { class: 'card' });
  const plotCard = h('section', { class: 'card', 'aria-labelledby': 'cal-plot-title' },
    h('h2', { id: 'cal-plot-title' }, 'Data against the fit'), h('div', { 'data-testid': 'calibration-plot' }));
  const tableCard = h('section', { class: 'card', 'aria-labelledby': 'cal-cand-title' }, h('h2', { id: 'cal-cand-title' }, 'Effects tried'));
  main.append(h('p', {}, h('a', { href: '#/calibrations' }, '← Calibrations')), h('h1', {}, `Calibration ${id}`), head,
    h('div', { class: 'grid2', style: 'margin-top:1rem' }, plotCard, tableCard));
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
      if (cv.after) series.push({ label: `with ${rep.selected_effect} (kPa)`, values: kpa(cv.after), color: '#0b5cad', width: 2 });
      const a = el.appendChild(h('div', { class: 'plot', 'data-plot': 'fit' }));
      lineChart(a, { x: cv.x, xLabel: cv.xLabel, series, axes: [{ label: 'nominal stress (kPa)' }], title: `${cv.name} · data and fits` });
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
