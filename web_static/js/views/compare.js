// Compare view (#/compare?jobs=3,5,7&ref=5): the specs and result summaries of up to
// MAX_COMPARE simulation jobs side by side, each value with its difference from the reference
// job, the spec fields that differ marked, and one time series of every job on one plot.
import { h, fmt, stateBadge, specLine, onCleanup, viewToken, backoffMs, ACTIVE } from '../util.js';
import * as api from '../api.js';
import { lineChart } from '../plots.js';

export const MAX_COMPARE = 8;

/**
 * Spec rows: [key, label, value(job) -> number | string | undefined, digits, pointers into the
 * resolved spec that the row shows]. Any other field of the resolved spec that differs between
 * the jobs gets a row of its own, labelled with its JSON pointer.
 */
const SPEC_ROWS = [
  ['scope', 'Scope', (j) => (typeof j.spec?.scope === 'string' ? j.spec.scope : 'custom'), 0, []],
  ['scope_diameter_mm', 'Scope diameter (mm)', (j) => j.resolved?.scope?.diameter_mm ?? j.spec?.scope?.diameter_mm, 1, ['/scope/diameter_mm']],
  ['beta_deg', 'β (°)', (j) => j.spec?.beta_deg, 1, ['/beta_deg']],
  ['material', 'Material', (j) => (typeof j.spec?.material === 'string' ? j.spec.material : 'custom'), 0, ['/material/name']],
  ['mesh', 'Mesh', (j) => (typeof j.spec?.mesh === 'string' ? j.spec.mesh : j.spec?.mesh?.element_size_mm !== undefined ? `h ${j.spec.mesh.element_size_mm} mm` : undefined), 0, ['/mesh', '/mesh/element_size_mm']],
  ['wall_thickness_mm', 'Wall thickness (mm)', (j) => j.spec?.colon?.wall_thickness_mm, 2, ['/colon/wall_thickness_mm']],
  ['inner_diameter_mm', 'Inner diameter (mm)', (j) => j.spec?.colon?.inner_diameter_mm, 1, ['/colon/inner_diameter_mm']],
  ['apex_radius_mm', 'Apex radius (mm)', (j) => j.spec?.colon?.apex_radius_mm, 1, ['/colon/apex_radius_mm']],
  ['friction', 'Friction μ (1)', (j) => j.spec?.contact?.friction, 3, ['/contact/friction']],
  ['end_time_s', 'End time (s)', (j) => j.spec?.end_time_s, 3, ['/end_time_s']],
  ['dt_safety', 'Step fraction dt_safety (1)', (j) => j.spec?.numerics?.dt_safety, 3, ['/numerics/dt_safety']],
];

/** Every leaf of a JSON value as [pointer, value] (RFC 6901 escapes; empty objects are leaves). */
export function leaves(v, at = '', out = []) {
  if (v && typeof v === 'object' && Object.keys(v).length) {
    for (const [k, x] of Object.entries(v)) leaves(x, `${at}/${String(k).replace(/~/g, '~0').replace(/\//g, '~1')}`, out);
  } else out.push([at, v]);
  return out;
}

/**
 * Pointers of the jobs' resolved specs (presets and calibrations written out) whose values
 * differ, leaving out `skip`: [{pointer, values: [one per job, undefined where absent]}].
 */
export function otherDifferences(jobs, skip) {
  const flat = jobs.map((j) => new Map(leaves(j.resolved || j.spec || {})));
  const pointers = [...new Set(flat.flatMap((m) => [...m.keys()]))].filter((p) => !skip.has(p));
  return pointers.map((p) => ({ pointer: p, values: flat.map((m) => m.get(p)) }))
    .filter((d) => new Set(d.values.map((v) => JSON.stringify(v ?? null))).size > 1);
}

/** A difference in a field's unit: signed, with the digits of fmt (exponent when tiny). */
export function fmtDelta(d, digits) {
  if (typeof d !== 'number' || Number.isNaN(d)) return '–';
  if (d === 0) return '0';
  return (d > 0 ? '+' : '\u2212') + fmt(Math.abs(d), digits);
}

/** Result rows: [field of GET /jobs/{id}/result, label, digits]; numbers get a difference. */
const RESULT_ROWS = [
  ['final_deformation_mm', 'Final transverse deformation (mm)', 2],
  ['final_deformation_range_mm', 'Range over the last 0.1 s (mm; 0 = settled)', 2],
  ['max_deformation_mm', 'Max transverse deformation (mm)', 2],
  ['drive_stop_deformation_mm', 'Deformation when the drive stops (mm)', 2],
  ['final_lateral_deformation_mm', 'Final lateral deformation (mm)', 2],
  ['final_tip_region', 'Tip region at the end', 0],
  ['final_tip_arc_length_mm', 'Tip at the end: centre-line distance (mm)', 1],
  ['peak_insertion_force_n', 'Peak insertion force (N)', 3],
  ['peak_contact_force_n', 'Peak contact force (N)', 3],
  ['peak_wall_stretch', 'Peak wall stretch (1)', 3],
  ['fraction_time_ratio_below_10pct', 'Time fraction with kinetic/internal below 10 % (1)', 3],
  ['energy_balance_error', 'Energy balance error (1)', 4],
  ['max_penetration_mm', 'Max penetration (mm)', 3],
  ['wall_time_s', 'Wall time (s)', 1],
];

/** Plotted quantities: [column of GET /jobs/{id}/deformation, label]. */
export const QUANTITIES = [
  ['transverse_deformation_mm', 'Transverse deformation (mm)'],
  ['lateral_deformation_mm', 'Lateral deformation (mm)'],
  ['insertion_force_n', 'Insertion force (N)'],
  ['contact_force_n', 'Contact force (N)'],
  ['peak_wall_stretch', 'Peak wall stretch (1)'],
  ['max_penetration_mm', 'Max penetration (mm)'],
];

/**
 * The `jobs` parameter -> {ids, error}: comma-separated positive integers, repeats dropped,
 * 2 to MAX_COMPARE of them.
 */
export function parseJobIds(text) {
  const parts = String(text ?? '').split(',').map((s) => s.trim()).filter((s) => s !== '');
  const bad = parts.find((s) => !/^\d+$/.test(s));
  if (bad !== undefined) return { ids: [], error: `“${bad}” is not a job id (job ids are whole numbers).` };
  const ids = [...new Set(parts.map((s) => s.replace(/^0+(?=\d)/, '')))];  // as text: no rounding past 2^53
  if (ids.length < 2 && parts.length >= 2) return { ids, error: `Job ${ids[0]} is given ${parts.length} times; choose at least two different jobs.` };
  if (ids.length < 2) return { ids, error: 'Choose at least two jobs to compare (tick them in the job list).' };
  if (ids.length > MAX_COMPARE) return { ids, error: `At most ${MAX_COMPARE} jobs can be compared at once; ${ids.length} were given.` };
  return { ids, error: null };
}

/** The comparison's address: #/compare?jobs=a,b,c[&ref=r]. */
export function compareHref(ids, ref) {
  const q = new URLSearchParams({ jobs: ids.join(',') });
  if (ref !== undefined && ref !== null && String(ref) !== String(ids[0])) q.set('ref', String(ref));
  return `#/compare?${q.toString().replace(/%2C/g, ',')}`;
}

/** v(tq) of one series, linear between its samples; null outside [t0, tn] or next to a null. */
function interpolate(t, v, tq) {
  if (!t.length || tq < t[0] - 1e-12 || tq > t[t.length - 1] + 1e-12) return null;
  let lo = 0;
  let hi = t.length - 1;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (t[mid] <= tq) lo = mid; else hi = mid; }
  if (Math.abs(t[lo] - tq) <= 1e-12) return v[lo] ?? null;
  if (Math.abs(t[hi] - tq) <= 1e-12) return v[hi] ?? null;
  if (v[lo] === null || v[lo] === undefined || v[hi] === null || v[hi] === undefined) return null;
  return v[lo] + ((v[hi] - v[lo]) * (tq - t[lo])) / (t[hi] - t[lo]);
}

/**
 * Series sampled at their own times -> one time axis and every series on it. The axis is the
 * reference series' sample times, s, followed by any other series' times past its end; each
 * series is interpolated linearly onto it, null outside its own time range, so every row of the
 * plot and of the CSV has a value of every job that ran that long.
 * series: [{t: number[], v: number[]}]; ref: index of the reference series.
 */
export function alignOnTime(series, ref = 0) {
  if (!series.length) return { x: [], ys: [] };
  const base = series[ref].t.filter((t) => typeof t === 'number');
  const end = base.length ? base[base.length - 1] : -Infinity;
  const extra = [...new Set(series.flatMap((s, i) => (i === ref ? [] : s.t.filter((t) => typeof t === 'number' && t > end + 1e-12))))]
    .sort((a, b) => a - b);
  const x = base.concat(extra);
  const ys = series.map((s, i) => (i === ref && !extra.length ? s.v.slice(0, x.length).map((y) => y ?? null) : x.map((tq) => interpolate(s.t, s.v, tq))));
  return { x, ys };
}

function label(job, ref) {
  return `job ${job.id}${String(job.id) === ref ? ' (reference)' : ''}: ${specLine(job.spec, job.kind)}`;
}

export async function renderCompare(main, params = new URLSearchParams()) {
  main.append(h('p', {}, h('a', { href: '#/' }, '← Jobs')), h('h1', {}, 'Compare jobs'));
  const { ids, error } = parseJobIds(params.get('jobs'));
  if (error) {
    main.append(h('div', { class: 'error-box', role: 'alert', 'data-testid': 'compare-error' }, error));
    return;
  }
  let ref = params.get('ref') !== null ? params.get('ref').trim().replace(/^0+(?=\d)/, '') : ids[0];
  if (!ids.includes(ref)) {
    main.append(h('div', { class: 'error-box', role: 'alert', 'data-testid': 'compare-error' },
      `The reference job ${params.get('ref')} is not among the compared jobs (${ids.join(', ')}).`));
    return;
  }

  const status = h('div', { class: 'notice', role: 'status', 'aria-live': 'polite', 'data-testid': 'refresh-warning' });
  const problems = h('div', { role: 'alert' });
  const refSelect = h('select', { id: 'compare-ref' });
  const quantity = h('select', { id: 'compare-quantity' }, QUANTITIES.map(([k, l]) => h('option', { value: k }, l)));
  const csv = h('button', { type: 'button', 'data-testid': 'compare-csv', disabled: true }, 'Download CSV');
  const tableCard = h('section', { class: 'card', 'aria-labelledby': 'compare-table-title' },
    h('h2', { id: 'compare-table-title' }, 'Specs and results'),
    h('p', { class: 'muted' }, 'Δ: the value minus the reference job’s. Spec rows whose values differ are marked “differs”.'),
    h('div', { class: 'row' }, h('label', { for: 'compare-ref' }, 'Reference job '), refSelect),
    h('div', { class: 'table-wrap', id: 'compare-table-wrap' }));
  const plotEl = h('div', { 'data-testid': 'compare-plot' });
  const plotCard = h('section', { class: 'card', style: 'margin-top:1rem', 'aria-labelledby': 'compare-plot-title' },
    h('h2', { id: 'compare-plot-title' }, 'Time series'),
    h('div', { class: 'row' }, h('label', { for: 'compare-quantity' }, 'Quantity '), quantity, csv), plotEl);
  main.append(status, problems, tableCard, plotCard);

  const view = viewToken();
  let timer = null;
  onCleanup(() => clearTimeout(timer));
  let failures = 0;
  let jobs = [];        // [{id, state, spec, resolved, ...}] in the order of ids, found ones only
  const results = new Map();  // id -> result body (succeeded jobs)
  const series = new Map();   // id -> deformation body
  let plotted = '';     // signature of what the plot shows

  async function load() {
    const missing = [];
    const got = await Promise.all(ids.map((id) => api.getJob(id).catch((e) => {
      if (e.network) throw e;
      missing.push(`job ${id}: ${e.status === 404 ? 'not found' : e.message}`);
      return null;
    })));
    const found = [];
    for (const j of got) {
      if (!j) continue;
      if (j.kind === 'calibration') { missing.push(`job ${j.id}: a calibration, not a simulation`); continue; }
      found.push(j);
    }
    await Promise.all(found.map(async (j) => {
      const old = jobs.find((o) => String(o.id) === String(j.id));
      const changed = !old || old.state !== j.state || ACTIVE.has(j.state) || !series.has(String(j.id));
      if (j.state === 'succeeded' && !results.has(String(j.id))) {
        results.set(String(j.id), await api.jobPart(j.id, 'result').catch((e) => { if (e.network) throw e; return null; }));
      }
      if (changed) {
        const d = await api.jobPart(j.id, 'deformation').catch((e) => { if (e.network) throw e; return null; });
        if (d) series.set(String(j.id), d);
      }
    }));
    return { found, missing };
  }

  async function tick() {
    if (!view.alive) return;
    let found, missing;
    try {
      ({ found, missing } = await load());
      if (!view.alive) return;
    } catch (e) {
      if (!view.alive) return;
      failures += 1;
      const wait = backoffMs(failures, 2000, 15000);
      status.textContent = `Connection to the daemon lost; showing the last state. Retrying in ${Math.round(wait / 1000)} s…`;
      timer = setTimeout(tick, wait);
      return;
    }
    failures = 0;
    status.textContent = '';
    jobs = found;
    problems.replaceChildren(...(missing.length
      ? [h('div', { class: 'error-box', 'data-testid': 'compare-error' }, `Left out: ${missing.join('; ')}.`)] : []));
    if (jobs.length < 2) {
      tableCard.hidden = plotCard.hidden = true;
      problems.append(h('p', {}, 'Fewer than two simulation jobs remain to compare.'));
      return;
    }
    if (!jobs.some((j) => String(j.id) === ref)) ref = String(jobs[0].id);
    refSelect.replaceChildren(...jobs.map((j) => h('option', { value: String(j.id), selected: String(j.id) === ref }, label(j, null))));
    renderTable();
    drawPlot(false);
    if (jobs.some((j) => ACTIVE.has(j.state))) timer = setTimeout(tick, 3000);
  }

  function renderTable() {
    const isRef = (j) => String(j.id) === ref;
    const refIndex = jobs.findIndex(isRef);
    const head = h('tr', {}, h('th', { scope: 'col' }, 'Quantity'), jobs.map((j) => h('th', { scope: 'col', 'data-job-id': j.id, class: isRef(j) ? 'ref' : null },
      h('a', { href: `#/jobs/${encodeURIComponent(j.id)}` }, `job ${j.id}`), String(j.id) === ref ? ' (reference)' : '', h('br'),
      h('small', { class: 'muted' }, specLine(j.spec, j.kind)), h('br'), stateBadge(j.state))));
    const rows = [];
    rows.push(h('tr', { class: 'group' }, h('th', { scope: 'rowgroup', colspan: jobs.length + 1 }, 'Spec')));
    const specRow = (key, text, vals, show) => {
      const shown = vals.map(show);
      const differs = new Set(shown).size > 1;
      return h('tr', { 'data-field': key, 'data-differs': String(differs), class: differs ? 'differs' : null },
        h('th', { scope: 'row' }, text, differs ? h('span', { class: 'tag' }, ' differs') : null),
        jobs.map((j, i) => {
          const off = differs && !isRef(j) && shown[i] !== shown[refIndex];
          return h('td', { 'data-job-id': j.id, class: [isRef(j) ? 'ref' : '', off ? 'off-ref' : ''].join(' ').trim() || null,
            'data-differs-from-ref': differs && !isRef(j) ? String(off) : null }, shown[i]);
        }));
    };
    const covered = new Set();
    for (const [key, text, value, digits, pointers] of SPEC_ROWS) {
      for (const p of pointers) covered.add(p);
      const vals = jobs.map(value);
      if (vals.every((v) => v === undefined)) continue;
      rows.push(specRow(key, text, vals, (v) => (typeof v === 'number' ? fmt(v, digits) : v ?? '–')));
    }
    // Whatever else differs: the release time, the friction law, a material's constants, …
    for (const d of otherDifferences(jobs, covered)) {
      rows.push(specRow(d.pointer, d.pointer, d.values, (v) => (v === undefined ? '–' : typeof v === 'number' ? String(Number(v.toPrecision(6))) : typeof v === 'string' ? v : JSON.stringify(v))));
    }
    rows.push(h('tr', { class: 'group' }, h('th', { scope: 'rowgroup', colspan: jobs.length + 1 }, 'Result')));
    const refRes = results.get(ref);
    for (const [field, text, digits] of RESULT_ROWS) {
      rows.push(h('tr', { 'data-field': field }, h('th', { scope: 'row' }, text), jobs.map((j) => {
        const r = results.get(String(j.id));
        if (!r) return h('td', { 'data-job-id': j.id, class: `muted${isRef(j) ? ' ref' : ''}` }, j.state === 'succeeded' ? '–' : `(${j.state})`);
        const v = r[field];
        const cell = h('td', { 'data-job-id': j.id, 'data-value': typeof v === 'number' ? String(v) : null, class: isRef(j) ? 'ref' : null },
          typeof v === 'number' ? fmt(v, digits) : v ?? '–');
        const rv = refRes ? refRes[field] : undefined;
        if (!isRef(j) && typeof v === 'number' && typeof rv === 'number') {
          const d = v - rv;
          const pct = rv !== 0 && Math.abs(d) > 0 ? ` (${fmtDelta((100 * d) / Math.abs(rv), 0)} %)` : '';
          cell.append(h('br'), h('small', { class: 'delta', 'data-delta': String(d) }, `Δ ${fmtDelta(d, Math.max(digits, 1))}${pct}`));
        } else if (!isRef(j) && typeof v === 'string' && typeof rv === 'string' && v !== rv) {
          cell.classList.add('off-ref');
        }
        return cell;
      })));
    }
    rows.push(h('tr', { 'data-field': 'warnings' }, h('th', { scope: 'row' }, 'Warnings'), jobs.map((j) => {
      const r = results.get(String(j.id));
      const w = r && Array.isArray(r.warnings) ? r.warnings : null;
      return h('td', { 'data-job-id': j.id, class: [w && w.length ? 'warn' : '', isRef(j) ? 'ref' : ''].join(' ').trim() || null },
        !r ? '–' : w === null ? 'not computed' : w.length ? w.map((x) => x.code).join(', ') : 'none');
    })));
    const table = h('table', { 'data-testid': 'compare-table', 'data-reference': ref }, h('thead', {}, head), h('tbody', {}, rows));
    tableCard.querySelector('#compare-table-wrap').replaceChildren(table);
  }

  function plotData() {
    const col = quantity.value;
    const have = jobs.filter((j) => Array.isArray(series.get(String(j.id))?.[col]) && (series.get(String(j.id)).t_s || []).length > 0);
    const refAt = Math.max(0, have.findIndex((j) => String(j.id) === ref));
    const merged = alignOnTime(have.map((j) => ({ t: series.get(String(j.id)).t_s, v: series.get(String(j.id))[col] })), refAt);
    return { col, have, ...merged };
  }

  function drawPlot(force) {
    const d = plotData();
    const sig = `${d.col}|${ref}|${d.have.map((j) => `${j.id}:${series.get(String(j.id)).t_s.length}`).join(',')}`;
    if (!force && sig === plotted) return;
    plotted = sig;
    plotEl.replaceChildren();
    plotEl.dataset.quantity = d.col;
    plotEl.dataset.series = String(d.have.length);
    plotEl.dataset.samples = String(d.x.length);
    csv.disabled = d.x.length === 0;
    if (d.x.length < 2) {
      plotEl.append(h('p', { class: 'muted' }, 'No series to plot yet.'));
      return;
    }
    const div = plotEl.appendChild(h('div', { class: 'plot' }));
    const qLabel = QUANTITIES.find(([k]) => k === d.col)[1];
    lineChart(div, {
      x: d.x, xLabel: 't (s)', title: qLabel, height: 300, axes: [{ label: qLabel }],
      series: d.have.map((j, i) => ({ label: label(j, ref), values: d.ys[i], spanGaps: true,
        width: String(j.id) === ref ? 2.6 : 1.6 })),
    });
  }

  refSelect.addEventListener('change', () => {
    ref = refSelect.value;
    history.replaceState(null, '', compareHref(ids, ref));
    renderTable();
    drawPlot(true);
  });
  quantity.addEventListener('change', () => drawPlot(true));
  csv.addEventListener('click', () => {
    const d = plotData();
    const headRow = ['t_s', ...d.have.map((j) => `job_${j.id}_${d.col}`)].join(',');
    const lines = d.x.map((t, i) => [t, ...d.ys.map((y) => (y[i] === null || y[i] === undefined ? 'nan' : y[i]))].join(','));
    const blob = new Blob([`${[headRow, ...lines].join('\n')}\n`], { type: 'text/csv' });
    const a = h('a', { href: URL.createObjectURL(blob), download: `compare_${ids.join('_')}_${d.col}.csv` });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  });
  await tick();
}
