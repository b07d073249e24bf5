// Job view (#/jobs/{id}): state and progress, energy and deformation plots, result summary, 3D view.
import { h, fmt, stateBadge, progressEl, setProgress, specLine, onCleanup, viewToken, ACTIVE } from '../util.js';
import * as api from '../api.js';
import { energyPlot, deformationPlot } from '../plots.js';
import { render3d } from '../player3d.js';

/**
 * The result summary, in groups: [title, [[field, plain label, unit, digits | format]]]. Units
 * are those of GET /jobs/{id}/result (mm, N, J, s, kg); '%' shows a fraction (1) in per cent.
 * A field not listed here is shown under "Other" with its API name.
 */
export const SUMMARY_GROUPS = [
  ['Deformation', [
    ['final_deformation_mm', 'Final transverse deformation', 'mm', 2],
    ['final_lateral_deformation_mm', 'Final lateral deformation', 'mm', 2],
    ['max_deformation_mm', 'Largest transverse deformation during the run', 'mm', 2],
    ['final_deformation_range_mm', 'Change over the last 0.1 s (0 = settled)', 'mm', 2],
    ['drive_stop_deformation_mm', 'Transverse deformation when the drive stops', 'mm', 2],
    ['drive_stop_time_s', 'Drive stops (end of the insertion) at', 's', 3],
    ['drive_stop_tip_region', 'Tip region when the drive stops', '', 'text'],
    ['drive_stop_tip_arc_length_mm', 'Tip when the drive stops, along the centre line from the ascending end', 'mm', 1],
    ['final_tip_region', 'Tip region at the end', '', 'text'],
    ['final_tip_arc_length_mm', 'Tip at the end, along the centre line from the ascending end', 'mm', 1],
    ['peak_wall_stretch', 'Largest wall stretch (1 = unstretched)', '', 3],
  ]],
  ['Contact', [
    ['peak_insertion_force_n', 'Largest insertion force', 'N', 3],
    ['peak_contact_force_n', 'Largest contact force', 'N', 3],
    ['max_penetration_mm', 'Deepest penetration of the scope into the wall', 'mm', 3],
    ['max_penetration_wall_fraction', 'Deepest penetration, share of the wall thickness (tolerance 10 %)', '%', 1],
    ['penetration_within_tolerance', 'Penetration within the tolerance', '', 'bool'],
  ]],
  ['Energy', [
    ['max_kinetic_internal_ratio', 'Largest kinetic / internal energy', '%', 1],
    ['fraction_time_ratio_below_10pct', 'Share of the run with kinetic under 10 % of internal energy', '%', 1],
    ['max_deformational_ratio', 'Largest kinetic / internal energy, scope sliding left out', '%', 1],
    ['fraction_time_deformational_ratio_below_10pct', 'Share of the run under 10 %, scope sliding left out', '%', 1],
    ['fraction_time_colon_ratio_below_10pct', 'Share of the run under 10 %, colon alone', '%', 1],
    ['ratio_samples', 'Samples in these checks, from the first contact (0: no contact)', '', 0],
    ['final_internal_energy_j', 'Energy stored in colon and scope at the end', 'J', 4],
    ['final_external_work_j', 'Work done by the drive at the end', 'J', 4],
    ['final_damping_j', 'Energy dissipated by the end', 'J', 4],
    ['energy_plausible', 'Work and dissipation within 10 × the stored energy', '', 'bool'],
    ['energy_balance_error', 'Energy balance error', '%', 2],
    ['mass_scaling_energy_j', 'Kinetic energy removed by mass scaling', 'J', 4],
  ]],
  ['Numerics', [
    ['steps', 'Time steps', '', 0],
    ['dt_s', 'Time step', 's', 'exp'],
    ['wall_time_s', 'Wall time', 's', 1],
    ['threads_used', 'Threads used', '', 0],
    ['colon_nodes', 'Colon mesh nodes', '', 0],
    ['colon_triangles', 'Colon mesh triangles', '', 0],
    ['scope_nodes', 'Scope nodes', '', 0],
    ['added_mass_kg', 'Mass added by mass scaling', 'kg', 4],
    ['added_mass_colon_kg', 'of which on the colon', 'kg', 4],
    ['added_mass_scope_kg', 'of which on the scope', 'kg', 4],
    ['added_mass_fraction', 'Largest added mass, share of a body’s own mass', '%', 2],
  ]],
];
const LISTED = new Set(SUMMARY_GROUPS.flatMap(([, rows]) => rows.map(([k]) => k)));

export async function renderJob(main, id) {
  const title = h('h1', {}, `Job ${id}`);
  const head = h('section', { class: 'card' });
  const summary = h('section', { class: 'card', 'aria-labelledby': 'summary-title' },
    h('h2', { id: 'summary-title' }, 'Result summary'), h('p', { class: 'muted' }, 'Available when the job has finished.'));
  const energy = h('section', { class: 'card', 'aria-labelledby': 'energy-title' },
    h('h2', { id: 'energy-title' }, 'Energies'), h('div', { 'data-testid': 'energy-plot' }));
  const deform = h('section', { class: 'card', 'aria-labelledby': 'deform-title' },
    h('h2', { id: 'deform-title' }, 'Deformation'), h('div', { 'data-testid': 'deformation-plot' }));
  const view3dCard = h('section', { class: 'card', 'aria-labelledby': 'view3d-title' }, h('h2', { id: 'view3d-title' }, '3D view'));
  main.append(h('p', {}, h('a', { href: '#/' }, '← Jobs')), title, head,
    h('div', { class: 'grid2', style: 'margin-top:1rem' }, deform, summary),
    h('div', { class: 'grid2', style: 'margin-top:1rem' }, energy, view3dCard));

  const view = viewToken();
  let job;
  try {
    job = await api.getJob(id);
    if (!view.alive) return;
  } catch (e) {
    head.append(h('div', { class: 'error-box', role: 'alert' }, `Could not load job ${id}: ${e.message}`));
    return;
  }
  // A calibration has its own view.
  if (job.kind === 'calibration') { location.replace(`#/calibrations/${encodeURIComponent(id)}`); return; }
  const badge = h('span', {}, stateBadge(job.state));
  const prog = progressEl(job);
  const err = h('div', { role: 'alert' });
  const notice = h('div', { class: 'notice', role: 'status', 'aria-live': 'polite', 'data-testid': 'connection-notice' });
  const cancel = h('button', { type: 'button', hidden: !ACTIVE.has(job.state) }, 'Cancel job');
  cancel.addEventListener('click', async () => {
    cancel.disabled = true;
    try { update(await api.cancelJob(id)); } catch (e) { err.textContent = e.message; }
    cancel.disabled = false;
  });
  head.append(h('div', { class: 'row' }, h('strong', {}, 'State: '), badge, cancel),
    h('p', { class: 'muted' }, specLine(job.spec),
      job.study_id ? [' · part of ', h('a', { href: `#/studies/${encodeURIComponent(job.study_id)}` }, `study ${job.study_id}`)] : null),
    prog, notice, err, specWarnings(job.warnings) ?? '',
    downloads(id),
    h('details', {}, h('summary', {}, 'Full spec'), h('pre', { style: 'overflow:auto' }, JSON.stringify(job.spec, null, 2))));

  const release = job.spec?.release_time_s;
  const ep = energy.querySelector('[data-testid=energy-plot]');
  const dp = deform.querySelector('[data-testid=deformation-plot]');
  let plots = null;      // {energy, deformation} updaters once drawn
  let seriesBusy = null;  // Promise of the load in flight
  let liveTimer = null;
  onCleanup(() => clearTimeout(liveTimer));

  /** Draws (or extends) both plots from the stored series; partial while the job runs. */
  async function loadSeries(final) {
    if (seriesBusy && !final) return;
    while (seriesBusy) await seriesBusy;  // the final load waits for a live one in flight
    let done;
    seriesBusy = new Promise((r) => { done = r; });
    try {
      const [en, de] = await Promise.allSettled([api.jobPart(id, 'energies'), api.jobPart(id, 'deformation')]);
      if (!view.alive) return;
      const ok = en.status === 'fulfilled' && de.status === 'fulfilled';
      const n = ok ? (de.value.t_s || []).length : 0;
      if (ok && n >= 2) {
        if (!plots || !plots.energy.update(en.value) || !plots.deformation.update(de.value)) {
          ep.replaceChildren();
          dp.replaceChildren();
          plots = { energy: energyPlot(ep, en.value, markersOf(release)), deformation: deformationPlot(dp, de.value, markersOf(release)) };
        }
        ep.dataset.complete = dp.dataset.complete = String(Boolean(final));
      } else if (final && !plots) {
        const why = (r) => (r.status === 'rejected' ? r.reason.message : 'fewer than two samples');
        ep.replaceChildren(h('p', { class: 'form-error' }, `Energies unavailable: ${why(en)}`));
        dp.replaceChildren(h('p', { class: 'form-error' }, `Deformation unavailable: ${why(de)}`));
      }
    } finally {
      seriesBusy = null;
      done();
    }
  }

  function live() {
    if (!view.alive || !ACTIVE.has(job.state)) return;
    if (job.state === 'running') loadSeries(false);
    liveTimer = setTimeout(live, 2000);
  }

  let finished = false;
  function update(upd) {
    Object.assign(job, upd);
    badge.replaceChildren(stateBadge(job.state));
    setProgress(prog, job);
    cancel.hidden = !ACTIVE.has(job.state);
    if ((job.state === 'failed' || job.state === 'cancelled') && job.error) {
      err.replaceChildren(h('div', { class: 'error-box', 'data-testid': 'job-error' }, outcomeText(job.state, job.error)));
    }
    if (!ACTIVE.has(job.state) && job.state && !finished) { finished = true; loadFinal(); }
  }

  async function loadFinal() {
    clearTimeout(liveTimer);
    if (job.state !== 'succeeded') {
      summary.replaceChildren(h('h2', { id: 'summary-title' }, 'Result summary'),
        h('p', { class: 'muted' }, `No result: the job ${job.state}. The plots show the series up to its end.`));
      await loadSeries(true);
      return;
    }
    const [res] = await Promise.allSettled([api.jobPart(id, 'result'), loadSeries(true)]);
    if (!view.alive) return;
    if (res.status === 'fulfilled') renderSummary(summary, res.value);
    else summary.append(h('p', { class: 'form-error' }, `Result unavailable: ${res.reason.message}`));
    if (res.status === 'fulfilled' && plots) {
      const m = markersOf(release, res.value.drive_stop_time_s);
      plots.energy.setMarkers(m);
      plots.deformation.setMarkers(m);
    }
    render3d(view3dCard, id, view, res.status === 'fulfilled' ? res.value : {});
  }

  if (ACTIVE.has(job.state)) {
    // The final event carries state and error. Failed polls (daemon gone) show a notice.
    const stop = api.followJob(id, update, { onConnection: ({ ok, failures, retryMs, error }) => {
      if (!view.alive) return;
      if (ok) { notice.textContent = ''; delete notice.dataset.failures; return; }
      notice.dataset.failures = String(failures);
      notice.textContent = error && !error.network
        ? `Could not refresh the job (${error.message}); retrying in ${Math.round(retryMs / 1000)} s…`
        : `Connection to the daemon lost, retrying in ${Math.round(retryMs / 1000)} s… (${failures} failed attempt${failures === 1 ? '' : 's'})`;
    } });
    onCleanup(stop);
    live();
  }
  update({});
}

/** Plot markers, s: the release of the lateral constraint (spec) and the drive stop, the end of the insertion (result). */
function markersOf(release, driveStop) {
  const m = [];
  if (typeof release === 'number') m.push({ x: release, label: `release ${fmt(release, 2)} s`, kind: 'release' });
  if (typeof driveStop === 'number') m.push({ x: driveStop, label: `drive stop ${fmt(driveStop, 2)} s`, kind: 'drive-stop', color: '#24292f' });
  return m;
}

/** "Failed: <message> (<code>)"; "Cancelled on request" rather than "cancelled cancelled on request". */
function outcomeText(state, error) {
  const label = state === 'failed' ? 'Failed' : 'Cancelled';
  const message = (error.message || '').trim();
  const code = (error.code || '').trim();
  if (message.toLowerCase().startsWith(state)) return `${label}${message.slice(state.length)}`;
  const detail = message || code;
  const showCode = code && message && code !== state && !message.includes(code);
  return `${label}${detail ? `: ${detail}` : ''}${showCode ? ` (${code})` : ''}`;
}

function renderSummary(card, r) {
  const box = h('div', { class: 'summary-groups', 'data-testid': 'result-summary' });
  const dlOf = (title, rows) => {
    const dl = h('dl', { class: 'summary' });
    for (const [k, label, unit, digits] of rows) {
      if (r[k] === undefined) continue;
      dl.append(h('dt', {}, label), h('dd', { 'data-field': k, 'data-value': String(r[k]), 'data-unit': unit }, summaryText(k, r[k], unit, digits)));
    }
    if (!dl.childElementCount) return null;
    const slug = title.toLowerCase();
    return h('section', { class: 'summary-group', 'data-group': slug, 'aria-labelledby': `summary-${slug}` },
      h('h3', { id: `summary-${slug}` }, title), dl);
  };
  for (const [title, rows] of SUMMARY_GROUPS) box.append(dlOf(title, rows) ?? '');
  // Fields this page does not know yet (a newer daemon), under their API names.
  const other = Object.entries(r).filter(([k, v]) => !LISTED.has(k) && (typeof v === 'number' || typeof v === 'boolean'))
    .map(([k, v]) => [k, k.replace(/_/g, ' '), '', typeof v === 'boolean' ? 'bool' : Number.isInteger(v) ? 0 : 3]);
  if (other.length) box.append(dlOf('Other', other));
  const note = typeof r.runner === 'string'
    ? h('p', { class: 'error-box', 'data-field': 'runner' }, `Runner: ${r.runner}`) : null;
  card.replaceChildren(...[h('h2', { id: 'summary-title' }, 'Result summary'), resultWarnings(r.warnings), note, box].filter(Boolean));
}

/** The result's warnings ({code, message}): a run that succeeded but whose numbers should not be trusted. */
function resultWarnings(list) {
  if (!Array.isArray(list) || list.length === 0) return null;
  return h('div', { class: 'warn-box', role: 'alert', 'data-testid': 'result-warnings' },
    h('strong', {}, `Do not trust these numbers as they stand (${list.length} warning${list.length === 1 ? '' : 's'}):`),
    h('ul', {}, ...list.map((w) => h('li', { 'data-code': w.code }, h('code', {}, w.code), ': ', w.message))));
}

/** The job's submit-time warnings ({pointer, message}): plausible unit slips in the spec. */
function specWarnings(list) {
  if (!Array.isArray(list) || list.length === 0) return null;
  return h('div', { class: 'warn-box', role: 'status', 'data-testid': 'spec-warnings' },
    h('strong', {}, 'Check the spec:'),
    h('ul', {}, ...list.map((w) => h('li', { 'data-pointer': w.pointer }, h('code', {}, w.pointer), ': ', w.message))));
}

/** A summary value as shown, with its unit: fractions in per cent, the step in exponent form. */
export function summaryText(k, v, unit, digits) {
  if (typeof v === 'boolean' || digits === 'bool') return v ? 'yes' : 'no';
  if (digits === 'text' || typeof v !== 'number') return String(v ?? '–').replace(/_/g, ' ');
  if (digits === 'exp') return `${v.toExponential(2)} ${unit}`;
  if (unit === '%') return `${fmt(100 * v, digits)} %`;
  const text = Number.isInteger(v) && digits === 0 ? String(v) : fmt(v, digits);
  return unit ? `${text} ${unit}` : text;
}

/** Links to the job's data as files: result JSON, both series as CSV and JSON, the VTK series. */
function downloads(id) {
  const base = `${api.BASE}/jobs/${encodeURIComponent(id)}`;
  const link = (href, file, text, key) => h('a', { href, download: file, 'data-download': key }, text);
  return h('p', { class: 'muted', 'data-testid': 'job-downloads' }, 'Download: ',
    link(`${base}/result`, `job-${id}-result.json`, 'result (JSON)', 'result'), ' · ',
    link(`${base}/deformation?format=csv`, `job-${id}-deformation.csv`, 'deformation (CSV)', 'deformation-csv'), ' ',
    link(`${base}/deformation`, `job-${id}-deformation.json`, '(JSON)', 'deformation-json'), ' · ',
    link(`${base}/energies?format=csv`, `job-${id}-energies.csv`, 'energies (CSV)', 'energies-csv'), ' ',
    link(`${base}/energies`, `job-${id}-energies.json`, '(JSON)', 'energies-json'), ' · ',
    link(`${base}/vtk`, `job-${id}-vtk.zip`, 'VTK (zip)', 'vtk'));
}
