// Study view (#/studies/{id}): the β × scope grid filling as the jobs run (GET /studies/{id}
// "grid"), Table I beside the paper's values (mm, as the API), and the difference against β.
import { h, fmt, fmtSigned, fmtDuration, isoMinute, stateBadge, progressEl, setProgress, specLine, onCleanup, viewToken, inputNumber, backoffMs, ACTIVE } from '../util.js';
import * as api from '../api.js';
import { lineChart } from '../plots.js';
import { compareHref, MAX_COMPARE } from './compare.js';
import { renderRobustness } from './robustness.js';
import { robustnessEditor } from './robustness_form.js';

/** He, Bai & Zhou (2019), Table I: final transverse deformation minus the SDC's, mm (the paper gives cm). */
export const PAPER_TABLE1_MM = {
  0: { UTC: 3.7, PDC: 13.0 },
  30: { UTC: -16.7, PDC: 1.2 },
  45: { UTC: -48.5, PDC: -10.8 },
};

/**
 * mm: the resolution the study's values are shown at, the settle threshold of a final value
 * (result warning not_settled: a range over the last 0.1 s above 0.1 mm). A finer digit is
 * noise: a 0° cell whose runs agree prints 0.0, not 6.1e-13.
 */
export const SHOWN_MM = 0.1;
/** A length in mm at SHOWN_MM ("12.3", "0.0"; '–' when missing). */
export function fmtMm(v) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '–';
  const r = Math.round(v / SHOWN_MM) * SHOWN_MM;
  return (Object.is(r, -0) || Math.abs(r) < SHOWN_MM / 2 ? 0 : r).toFixed(1);
}
/** A signed length in mm at SHOWN_MM (+3.7, −16.7, 0.0). */
export function fmtSignedMm(v) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '–';
  return fmtSigned(Math.round(v / SHOWN_MM) * SHOWN_MM, 1);
}

const KEY = 'colonsim.studies';
export function rememberStudy(id) {
  try {
    const l = JSON.parse(localStorage.getItem(KEY) || '[]').filter((x) => x !== id);
    l.unshift(id);
    localStorage.setItem(KEY, JSON.stringify(l.slice(0, 50)));
  } catch { /* storage unavailable */ }
}
function rememberedStudies() {
  try { return JSON.parse(localStorage.getItem(KEY) || '[]'); } catch { return []; }
}

/**
 * The presets this page knows: what each runs and how many runs it makes (× replicas where it
 * takes them; × samples for a robustness preset). A preset the daemon offers that is not here is
 * offered under its name, with the daemon's description and no duration estimate.
 */
export const PRESETS = {
  'he2019-table1': { runs: 9, replicas: true,
    text: 'The paper’s Table I: UTC, PDC and SDC at β = 0°, 30°, 45° (9 runs), reference SDC.' },
  'he2019-robustness': { runs: 9, replicas: false, robustness: true,
    text: 'Table I once per sample of the inputs the paper does not state (wall thickness, friction, colon size, advance, time step): samples × 9 runs.' },
};

/**
 * Wall time of one run, s, by mesh: measured with the real solver on AMD EPYC, 2 cores (coarse:
 * the 27 runs of the step-convergence study, 42–209 s, docs/reproduction.md; default: the
 * nine runs of the default study, 200–270 s each). `fine` is not measured.
 */
export const RUN_SECONDS = { coarse: [42, 209], default: [200, 270] };

/**
 * A study's wall time as "about 6–31 min" (runs one after another on a 2-core machine), or null.
 * robustness: {samples, factor} for a robustness study: samples × 9 runs, each `factor` times
 * as long on average (its time step × f, f ~ U[a, b]: ln(b/a)/(b − a), robustness_form.js).
 */
export function studyEstimate(preset, mesh, replicas = 1, robustness = null) {
  const p = PRESETS[preset];
  const per = RUN_SECONDS[mesh];
  if (!p || !per) return null;
  if (robustness && !robustness.samples) return null;
  const runs = robustness ? p.runs * robustness.samples : p.runs * (p.replicas ? replicas : 1);
  const factor = robustness?.factor || 1;
  const [lo, hi] = per.map((x) => x * runs * factor);
  const text = hi >= 5400 ? `${fmt(lo / 3600, 1)}–${fmt(hi / 3600, 1)} h` : `${Math.round(lo / 60)}–${Math.round(hi / 60)} min`;
  return { runs, lo, hi, factor, text: `about ${text}` };
}

/** The presets the daemon offers: POST /studies's "preset" enum in GET /openapi.json. */
let offered = null;
async function offeredPresets() {
  if (offered) return offered;
  try {
    const doc = await api.get('/openapi.json');
    const prop = doc?.components?.schemas?.StudyRequest?.properties?.preset;
    if (Array.isArray(prop?.enum) && prop.enum.every((x) => typeof x === 'string') && prop.enum.length) {
      offered = { names: prop.enum, description: prop.description || '' };
      return offered;
    }
  } catch { /* an older daemon: the paper's preset */ }
  return { names: ['he2019-table1'], description: '' };
}

/**
 * The control whose pointer is the longest prefix of an error's pointer (/robustness/vary/2/values/1
 * -> the values of input 3), or null.
 */
export function fieldFor(fields, ptr) {
  let best = null;
  for (const f of fields) {
    if ((ptr === f.pointer || ptr.startsWith(`${f.pointer}/`)) && (!best || f.pointer.length > best.pointer.length)) best = f;
  }
  return best;
}

/**
 * The study start form: a preset the daemon offers, a mesh, replicas, friction, the ascending end,
 * and a robustness study (samples, seed, the inputs with their ranges); long studies ask first.
 */
export function studyStarter() {
  const status = h('p', { role: 'status', 'aria-live': 'polite', class: 'muted', id: 'study-status' });
  const formError = h('div', { class: 'form-error', role: 'alert', id: 'study-error' });
  const errEl = (name) => h('p', { class: 'field-error', id: `${name}-error`, 'aria-live': 'polite' });
  const preset = h('select', { id: 'study-preset', name: 'study-preset', 'aria-describedby': 'study-preset-error preset-description' },
    h('option', { value: 'he2019-table1' }, 'he2019-table1'));
  const describe = h('p', { class: 'muted', id: 'preset-description', 'data-testid': 'preset-description' });
  // Every mesh is named: a study without one would run on the API's default mesh (5 mm).
  const mesh = h('select', { id: 'study-mesh', name: 'study-mesh', 'aria-describedby': 'study-mesh-error study-estimate' },
    h('option', { value: 'coarse', selected: true }, 'coarse (8 mm, fast)'),
    h('option', { value: 'default' }, 'default (5 mm)'), h('option', { value: 'fine' }, 'fine (3 mm, slow)'));
  // Replicas: each cell run again with the time step × 0.95, 0.90, ...: Table I's numerical spread.
  const replicas = h('select', { id: 'study-replicas', name: 'study-replicas', 'aria-describedby': 'study-replicas-error' },
    [1, 2, 3, 4].map((n) => h('option', { value: String(n) }, n === 1 ? '1 (no spread)' : String(n))));
  // Friction μ (the paper's contact is frictionless: empty = 0); the server's law is "stick".
  const friction = h('input', { type: 'text', class: 'num', id: 'study-friction', name: 'study-friction',
    placeholder: '0', inputmode: 'decimal', autocomplete: 'off', 'aria-describedby': 'study-friction-error' });
  // colon.ascending_end: "open" (the API's default, not sent) or "closed" (a hemispherical cap, the cecum).
  const ascending = h('select', { id: 'study-ascending-end', name: 'study-ascending-end', 'aria-describedby': 'study-ascending-end-error' },
    h('option', { value: 'open', selected: true }, 'open (default)'), h('option', { value: 'closed' }, 'closed (cecum cap)'));
  const robustOn = h('input', { type: 'checkbox', id: 'study-robustness', name: 'study-robustness', 'aria-controls': 'robustness-fieldset' });
  const robustToggle = h('span', { class: 'field-pair', hidden: true }, robustOn, h('label', { for: 'study-robustness' }, 'Robustness study'));
  const editor = robustnessEditor();
  editor.el.hidden = true;
  const errs = { 'study-preset': errEl('study-preset'), 'study-mesh': errEl('study-mesh'), 'study-replicas': errEl('study-replicas'),
    'study-friction': errEl('study-friction'), 'study-ascending-end': errEl('study-ascending-end') };
  const baseFields = [['/preset', preset], ['/mesh', mesh], ['/replicas', replicas], ['/contact', friction], ['/colon', ascending]]
    .map(([pointer, el]) => ({ pointer, el, slot: errs[el.id] }));
  const fields = () => [...baseFields, ...(robustOn.checked ? editor.fields() : [])];
  const estimate = h('p', { class: 'muted', id: 'study-estimate', 'data-testid': 'study-estimate' });
  const confirmBox = h('div', { class: 'warn-box', role: 'alertdialog', 'aria-labelledby': 'study-confirm-text', hidden: true, 'data-testid': 'study-confirm' });
  const clear = () => {
    formError.replaceChildren();
    for (const f of [...baseFields, ...editor.fields()]) { f.slot.textContent = ''; f.el.removeAttribute('aria-invalid'); }
  };
  /** Each {pointer, message} beside the control whose pointer is the longest prefix of it; the rest in formError. */
  const showErrors = (errors, detail) => {
    const rest = [];
    let first = null;
    const list = fields();
    for (const x of errors) {
      const hit = fieldFor(list, x.pointer || '');
      if (!hit) { rest.push(x); continue; }
      hit.slot.textContent = hit.slot.textContent ? `${hit.slot.textContent}; ${x.message}` : x.message;
      hit.el.setAttribute('aria-invalid', 'true');
      first = first || hit.el;
    }
    if (rest.length || !first) {
      formError.append(h('p', {}, `Could not start the study${detail ? `: ${detail}` : ''}.`));
      if (rest.length) formError.append(h('ul', {}, rest.map((x) => h('li', {}, x.message))));
    }
    if (first) first.focus();
  };
  const start = h('button', { type: 'button', class: 'primary', 'data-testid': 'start-study' }, 'Start the study');
  let daemonText = '';
  let names = ['he2019-table1'];
  const robust = () => robustOn.checked && !robustToggle.hidden;
  const currentEstimate = () => (robust()
    ? studyEstimate('he2019-robustness', mesh.value, 1, { samples: editor.samples(), factor: editor.runTimeFactor().factor })
    : studyEstimate(preset.value, mesh.value, Number(replicas.value)));
  /** The button says what it starts and for how long; a study on a finer mesh than coarse, or longer than 1 h, asks first. */
  const refresh = () => {
    const p = PRESETS[preset.value];
    replicas.disabled = robust() || (p ? !p.replicas : false);
    if (replicas.disabled) replicas.value = '1';
    editor.el.hidden = !robust();
    describe.textContent = p ? p.text : daemonText || preset.value;
    const est = currentEstimate();
    const ns = editor.samples();
    const what = robust() && ns ? `${preset.value} · ${ns} sample${ns === 1 ? '' : 's'}` : preset.value;
    start.textContent = est ? `Start ${what} · ${est.runs} runs · ${est.text}` : `Start ${what} (duration not known)`;
    start.dataset.confirm = String(!est || mesh.value !== 'coarse' || est.hi > 3600);
    const step = robust() ? editor.runTimeFactor() : null;
    const stepText = step?.range ? `, × ${fmt(step.factor, 2)} on average for the time step × ${fmt(step.range[0], 2)}–${fmt(step.range[1], 2)} (a run takes 1/f as long)` : '';
    estimate.textContent = est
      ? `${est.runs} runs on the ${mesh.value} mesh, ${fmtDuration(est.lo / est.runs / est.factor)} to ${fmtDuration(est.hi / est.runs / est.factor)} each (measured on AMD EPYC, 2 cores, one run after another)${stepText}: ${est.text}. More cores and workers shorten it.`
      : `No measured run time for ${p ? `the ${mesh.value} mesh` : 'this preset'}; a fine-mesh run takes several times a default one.`;
    confirmBox.hidden = true;
  };
  /** The request: a robustness study is he2019-robustness when it keeps every preset input, else he2019-table1 with its inputs. */
  function build() {
    const errors = [];
    const body = { preset: preset.value, mesh: mesh.value };
    if (!replicas.disabled && Number(replicas.value) > 1) body.replicas = Number(replicas.value);
    const mu = inputNumber(friction);
    if (Number.isNaN(mu)) errors.push({ pointer: '/contact/friction', message: 'not a number' });
    else if (mu !== undefined) body.contact = { friction: mu };
    if (ascending.value !== 'open') body.colon = { ascending_end: ascending.value };
    if (robust()) {
      const r = editor.read();
      errors.push(...r.errors);
      body.preset = editor.presetComplete() ? 'he2019-robustness' : 'he2019-table1';
      body.robustness = r.robustness;
    }
    return { body, errors };
  }
  async function send() {
    clear();
    confirmBox.hidden = true;
    const { body, errors } = build();
    if (errors.length) { showErrors(errors); return; }
    start.disabled = true;
    status.textContent = 'Starting…';
    try {
      const s = await api.startStudy(body);
      rememberStudy(s.id);
      location.hash = `#/studies/${encodeURIComponent(s.id)}`;
    } catch (e) {
      status.textContent = '';
      if (e.network) showErrors([], 'could not reach the daemon; check that colonsim serve is running, then try again');
      else showErrors(e.errors || [], e.message);
      start.disabled = false;
    }
  }
  const go = h('button', { type: 'button', class: 'primary', 'data-testid': 'study-confirm-start' }, 'Yes, start it');
  const back = h('button', { type: 'button', 'data-testid': 'study-confirm-back' }, 'Back');
  go.addEventListener('click', send);
  back.addEventListener('click', () => { confirmBox.hidden = true; start.focus(); });
  start.addEventListener('click', () => {
    if (start.dataset.confirm !== 'true') { send(); return; }
    clear();
    // A number that does not parse is refused before the question.
    const { errors } = build();
    if (errors.length) { confirmBox.hidden = true; showErrors(errors); return; }
    const est = currentEstimate();
    confirmBox.replaceChildren(h('p', { id: 'study-confirm-text' }, est
      ? `This study runs ${est.runs} jobs on the ${mesh.value} mesh: ${est.text} on a 2-core machine. Start it?`
      : `How long this study takes on the ${mesh.value} mesh is not known (no measured run time). Start it?`),
    h('div', { class: 'row' }, go, back));
    confirmBox.hidden = false;
    go.focus();
  });
  // The robustness box and the preset go together: he2019-robustness is a robustness study of
  // he2019-table1's cells; another preset has none.
  preset.addEventListener('change', () => {
    if (PRESETS[preset.value]?.robustness) robustOn.checked = true;
    else if (preset.value === 'he2019-table1') robustOn.checked = false;
    robustOn.disabled = !(preset.value in PRESETS);
    if (robustOn.disabled) robustOn.checked = false;
    refresh();
  });
  robustOn.addEventListener('change', () => {
    if (robustOn.checked && names.includes('he2019-robustness')) preset.value = 'he2019-robustness';
    else if (!robustOn.checked && PRESETS[preset.value]?.robustness) preset.value = 'he2019-table1';
    refresh();
    if (robustOn.checked) editor.el.querySelector('input')?.focus();
  });
  editor.onChange(refresh);
  for (const el of [mesh, replicas]) el.addEventListener('change', refresh);
  offeredPresets().then(({ names: offeredNames, description }) => {
    names = offeredNames;
    const keep = preset.value;
    preset.replaceChildren(...names.map((n) => h('option', { value: n }, n)));
    preset.value = names.includes(keep) ? keep : names[0];
    daemonText = description;
    // An older daemon without the robustness preset has no "robustness" member either.
    robustToggle.hidden = !names.includes('he2019-robustness');
    robustOn.checked = Boolean(PRESETS[preset.value]?.robustness);
    refresh();
  });
  refresh();
  const pair = (label, el) => h('span', { class: 'field-pair' }, h('label', { for: el.id }, label), el, errs[el.id]);
  return h('div', {}, describe, h('div', { class: 'row' }, pair('Preset', preset), pair('Mesh', mesh), pair('Replicas', replicas), pair('Friction μ', friction),
    pair('Ascending end', ascending), robustToggle),
  editor.el, h('div', { class: 'row' }, start), estimate, confirmBox, formError, status);
}

export async function renderStudies(main) {
  const idInput = h('input', { type: 'text', id: 'study-id', name: 'study-id', autocomplete: 'off' });
  const open = h('form', { class: 'row' }, h('label', { for: 'study-id' }, 'Open study by id'), idInput,
    h('button', { type: 'submit' }, 'Open'));
  open.addEventListener('submit', (ev) => {
    ev.preventDefault();
    if (idInput.value.trim()) location.hash = `#/studies/${encodeURIComponent(idInput.value.trim())}`;
  });
  const list = h('ul', { 'data-testid': 'study-list' });
  const status = h('p', { class: 'muted', role: 'status' }, 'Loading…');
  const more = h('button', { type: 'button', id: 'older-studies', hidden: true }, 'Show older studies');
  main.append(h('h1', {}, 'Studies'),
    h('section', { class: 'card', 'aria-labelledby': 'start-study-title' }, h('h2', { id: 'start-study-title' }, 'Start a study'), studyStarter()),
    h('section', { class: 'card', style: 'margin-top:1rem' }, open,
      h('h2', { style: 'margin-top:1rem' }, 'Studies'), list, status, more));
  const view = viewToken();
  const shown = new Set();
  const item = (st) => h('li', { 'data-study-id': st.id }, h('a', { href: `#/studies/${encodeURIComponent(st.id)}` }, `study ${st.id}`), ' ',
    st.state ? stateBadge(st.state) : null,
    st.request?.preset ? ` ${st.request.preset}` : '',
    st.request?.robustness ? ` · robustness, ${st.request.robustness.samples ?? '?'} samples` : '',
    Array.isArray(st.job_ids) ? ` · ${st.job_ids.length} jobs` : '',
    isoMinute(st.created_at) ? h('small', { class: 'muted' }, ' · started ', h('time', { datetime: st.created_at }, isoMinute(st.created_at))) : null);
  let token = null;
  async function page() {
    more.disabled = true;
    try {
      // GET /studies: newest first, {studies, next_page_token}.
      const data = await api.listStudies({ page_size: 20, page_token: token });
      if (!view.alive) return;
      for (const st of api.items(data, 'studies')) if (!shown.has(st.id)) { shown.add(st.id); list.append(item(st)); }
      token = data?.next_page_token ?? null;
      more.hidden = !token;
      status.textContent = shown.size ? '' : 'None yet.';
    } catch (e) {
      if (!view.alive) return;
      // Without the listing, the studies this browser opened.
      const ids = rememberedStudies().filter((id) => !shown.has(id));
      status.textContent = `Could not list studies: ${e.message}.${ids.length ? ' Studies opened from this browser:' : ''}`;
      for (const id of ids) { shown.add(id); list.append(item({ id })); }
    }
    more.disabled = false;
  }
  more.addEventListener('click', page);
  await page();
}

export async function renderStudy(main, id) {
  const head = h('section', { class: 'card' });
  const jobsCard = h('section', { class: 'card', 'aria-labelledby': 'study-jobs-title' }, h('h2', { id: 'study-jobs-title' }, 'Jobs'));
  const tableCard = h('section', { class: 'card', 'aria-labelledby': 'table1-title' },
    h('h2', { id: 'table1-title' }, 'Table I: final deformation minus the reference scope’s'),
    h('p', { class: 'muted', id: 'table1-status' }, 'Filled in as the jobs finish.'));
  // A robustness study's bands, fractions and sensitivities (views/robustness.js), kept apart
  // from Table I so that it is redrawn only when its numbers change.
  const robustCard = h('section', { class: 'card', hidden: true });
  const chartCard = h('section', { class: 'card', 'aria-labelledby': 'chart-title' },
    h('h2', { id: 'chart-title' }, 'Difference against β'), h('div', { 'data-testid': 'table1-chart' }));
  const gridCard = h('section', { class: 'card', 'aria-labelledby': 'study-grid-title' },
    h('h2', { id: 'study-grid-title' }, 'Runs by β and scope'), h('div', { class: 'table-wrap', 'data-testid': 'study-grid-wrap' }));
  const sid = encodeURIComponent(id);
  const downloads = h('p', { class: 'downloads', 'data-testid': 'study-downloads' }, 'Table I as ',
    h('a', { href: `/api/v1/studies/${sid}/table?format=csv`, download: `study-${id}-table.csv`, 'data-testid': 'table1-csv' }, 'CSV'),
    ' · ', h('a', { href: `/api/v1/studies/${sid}/table`, download: `study-${id}-table.json`, 'data-testid': 'table1-json' }, 'JSON'));
  // Table I takes the page's width (its columns are not cut off at 1400 px); the chart beside the grid.
  main.append(h('p', {}, h('a', { href: '#/studies' }, '← Studies')), h('h1', {}, `Study ${id}`), head,
    h('div', { class: 'grid2', style: 'margin-top:1rem' }, gridCard, chartCard),
    h('div', { style: 'margin-top:1rem' }, tableCard),
    h('div', { style: 'margin-top:1rem' }, robustCard),
    h('div', { style: 'margin-top:1rem' }, jobsCard));

  const badge = h('span');
  const prog = h('div');
  const warning = h('div', { class: 'notice', role: 'status', 'aria-live': 'polite', 'data-testid': 'refresh-warning' });
  const fatal = h('div', { role: 'alert' });
  const cancelErr = h('span', { class: 'form-error', role: 'alert' });
  const cancel = h('button', { type: 'button', 'data-testid': 'cancel-study', disabled: true }, 'Cancel study');
  cancel.addEventListener('click', async () => {
    cancel.disabled = true;
    cancelErr.textContent = '';
    try {
      await api.cancelStudy(id);  // 202 with the study; its jobs stop one by one
      schedule(0);
    } catch (e) {
      cancelErr.textContent = `Could not cancel: ${e.network ? 'could not reach the daemon' : e.message}`;
      cancel.disabled = false;
    }
  });
  head.append(fatal, h('div', { class: 'row' }, h('strong', {}, 'State: '), badge, cancel, cancelErr), prog, warning);
  const jobRows = new Map();
  const tbody = h('tbody');
  jobsCard.append(h('div', { class: 'table-wrap' }, h('table', { 'data-testid': 'job-list' },
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'Job'), h('th', { scope: 'col' }, 'Spec'), h('th', { scope: 'col' }, 'State'), h('th', { scope: 'col' }, 'Progress'))),
    tbody)));
  const compareLinks = h('p', { 'data-testid': 'study-compare' });
  jobsCard.append(compareLinks);

  let timer = null;
  let tableShownComplete = false;
  let chartDrawn = false;
  onCleanup(() => clearTimeout(timer));
  const view = viewToken();

  let failures = 0;  // consecutive failed loads: the view keeps its content and retries
  let remembered = false;
  async function tick() {
    if (!view.alive) return;
    let s, jobs;
    try {
      s = await api.getStudy(id);
      const ids = s.job_ids || (s.jobs || []).map((j) => j.id);
      // A job that cannot be read keeps its last row; losing the daemon fails the whole tick.
      jobs = await Promise.all(ids.map((jid) => {
        const inline = (s.jobs || []).find((j) => j.id === jid && j.state);
        return inline ? Promise.resolve(inline) : api.getJob(jid).catch((e) => {
          if (e.network) throw e;
          return jobRows.get(jid)?.job || { id: jid, state: 'unknown' };
        });
      }));
      if (!view.alive) return;
    } catch (e) {
      if (!view.alive) return;
      if (e.status === 404) {
        fatal.replaceChildren(h('div', { class: 'error-box' }, `Could not load study ${id}: ${e.message}`));
        cancel.disabled = true;
        return;
      }
      failures += 1;
      const wait = backoffMs(failures, 2000, 15000);
      warning.textContent = `${e.network ? 'Connection to the daemon lost' : `Could not refresh the study (${e.message})`}; `
        + `showing the last state. Retrying in ${Math.round(wait / 1000)} s…`;
      schedule(wait);
      return;
    }
    failures = 0;
    warning.textContent = '';
    if (!remembered) { remembered = true; rememberStudy(id); }
    const done = jobs.filter((j) => j.state === 'succeeded').length;
    const fraction = typeof s.progress?.fraction === 'number' ? s.progress.fraction
      : jobs.reduce((a, j) => a + (j.state === 'succeeded' ? 1 : j.progress?.fraction || 0), 0) / Math.max(1, jobs.length);
    const state = s.state || (jobs.every((j) => !ACTIVE.has(j.state)) ? 'succeeded' : 'running');
    cancel.disabled = !(ACTIVE.has(state) || jobs.some((j) => ACTIVE.has(j.state)));
    badge.replaceChildren(stateBadge(state), ` ${done} of ${jobs.length} jobs finished`);
    const studyJob = { id, state, progress: { fraction, eta_s: s.progress?.eta_s } };
    if (!prog.firstChild) prog.append(progressEl(studyJob)); else setProgress(prog.firstChild, studyJob);
    prog.firstChild.dataset.testid = 'study-progress';
    if (s.grid) renderGrid(gridCard.querySelector('[data-testid=study-grid-wrap]'), s.grid, s.reference);

    for (const j of jobs) {
      let r = jobRows.get(j.id);
      if (!r) {
        const p = progressEl(j);
        const st = h('td', {}, stateBadge(j.state));
        const tr = h('tr', { 'data-job-id': j.id }, h('td', {}, h('a', { href: `#/jobs/${encodeURIComponent(j.id)}` }, j.id)),
          h('td', { class: 'spec' }, specLine(j.spec, j.kind)), st, h('td', {}, p));
        tbody.append(tr);
        r = { tr, p, st };
        jobRows.set(j.id, r);
      }
      r.job = j;
      r.tr.dataset.state = j.state;
      r.st.replaceChildren(stateBadge(j.state));
      setProgress(r.p, j);
    }

    compareLinks.replaceChildren(...studyCompareLinks(jobs, s.reference));

    const finished = !ACTIVE.has(state) && jobs.every((j) => !ACTIVE.has(j.state));
    if (done > 0 && !tableShownComplete) {
      try {
        const t = await api.getStudyTable(id);
        const complete = finished && t.complete !== false;
        renderTable(tableCard, t, complete, downloads);
        renderRobustness(robustCard, t);
        if (finished) tableShownComplete = true;
        if (complete && !chartDrawn) { chartDrawn = true; renderChart(chartCard.querySelector('[data-testid=table1-chart]'), t); }
      } catch (e) {
        tableCard.querySelector('#table1-status').textContent = `Table not available yet: ${e.message}`;
      }
    }
    // Finished with no succeeded job (e.g. cancelled): no table will come, stop polling.
    if (!finished || (done > 0 && !tableShownComplete)) schedule(finished ? 1000 : 2000);
  }
  /** One pending tick at most: a tick ending while another is pending replaces it. */
  function schedule(ms) { clearTimeout(timer); if (view.alive) timer = setTimeout(tick, ms); }
  tick();
}

/** Scope names in the paper's order (UTC, PDC, SDC), then any others alphabetically. */
const ORDER = ['UTC', 'PDC', 'SDC'];
function byScope(a, b) {
  const ia = ORDER.indexOf(a), ib = ORDER.indexOf(b);
  if (ia >= 0 || ib >= 0) return (ia < 0 ? 99 : ia) - (ib < 0 ? 99 : ib);
  return a.localeCompare(b);
}

/** The β × scope grid (GET /studies/{id} "grid"): each cell's state, progress, ETA, final value and warnings. */
function renderGrid(wrap, grid, ref) {
  const scopes = grid.scopes || [];
  const byKey = new Map((grid.cells || []).map((c) => [`${c.beta_deg}|${c.scope}`, c]));
  let table = wrap.querySelector('table');
  if (!table) {
    table = h('table', { 'data-testid': 'study-grid' },
      h('caption', { class: 'sr-only' }, 'The study’s runs by droop angle β and scope'),
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'β'), scopes.map((sc) => h('th', { scope: 'col' }, sc === ref ? `${sc} (reference)` : sc)))),
      h('tbody', {}, (grid.betas_deg || []).map((b) => h('tr', { 'data-beta': String(b) }, h('th', { scope: 'row' }, `${fmt(b, 0)}°`),
        scopes.map((sc) => h('td', { 'data-beta': String(b), 'data-scope': sc, class: 'grid-cell' }))))));
    wrap.replaceChildren(table);
  }
  for (const td of table.querySelectorAll('td.grid-cell')) {
    const c = byKey.get(`${td.dataset.beta}|${td.dataset.scope}`);
    if (!c) continue;
    const codes = c.warnings || [];
    td.dataset.state = c.state;
    td.dataset.fraction = String(c.fraction ?? 0);
    td.dataset.valueMm = typeof c.final_deformation_mm === 'number' ? String(c.final_deformation_mm) : '';
    td.dataset.warnings = codes.join(' ');
    td.classList.toggle('warned', codes.length > 0);
    td.title = codes.length ? `the run warned: ${codes.join(', ')} (see the job's result)` : '';
    const pct = Math.round(100 * Math.max(0, Math.min(1, c.fraction || 0)));
    const line = c.state === 'running' ? `${pct} % · ETA ${typeof c.eta_s === 'number' ? fmtDuration(c.eta_s) : '–'}`
      : c.state === 'succeeded' ? `${fmtMm(c.final_deformation_mm)} mm` : c.state;
    const first = (c.job_ids || [])[0];
    td.replaceChildren(stateBadge(c.state),
      h('progress', { max: 1, value: Math.max(0, Math.min(1, c.fraction || 0)), 'aria-label': `${c.scope} at ${fmt(c.beta_deg, 0)}°: ${pct} %` }),
      h('div', { class: 'grid-line' }, first ? h('a', { href: `#/jobs/${encodeURIComponent(first)}` }, line) : line, codes.length ? warnMark() : null));
  }
}

/** Table I: ours beside the paper's, plus each scope's final deformation; all in mm, as the API. */
function renderTable(card, t, complete, downloads) {
  const ref = t.reference || 'SDC';
  const scopes = [...new Set((t.rows || []).flatMap((r) => Object.keys(r.difference_mm || {})))].sort(byScope);
  const allScopes = [...new Set((t.rows || []).flatMap((r) => Object.keys(r.final_deformation_mm || {})))].sort(byScope);
  const nRep = Math.max(0, ...(t.rows || []).map((r) => r.replicas?.n || 0));
  const head = [
    h('tr', {}, h('th', { scope: 'col', rowspan: '2' }, 'β'),
      scopes.map((s) => h('th', { scope: 'colgroup', colspan: '2', class: 'num' }, `${s} − ${ref} (mm)`)),
      allScopes.length ? h('th', { scope: 'colgroup', colspan: String(allScopes.length), class: 'num hide-narrow' }, 'Final deformation (mm)') : null,
      scopes.length ? h('th', { scope: 'colgroup', colspan: String(scopes.length), class: 'num hide-narrow' }, `Run maximum, SC − ${ref} (mm)`) : null,
      scopes.length ? h('th', { scope: 'colgroup', colspan: String(scopes.length), class: 'num hide-narrow',
        title: 'Deformation when the drive stops (the end of the insertion), before the rest' }, `At the drive stop, SC − ${ref} (mm)`) : null,
      nRep > 1 && scopes.length ? h('th', { scope: 'colgroup', colspan: String(scopes.length), class: 'num hide-narrow' },
        `Over ${nRep} replicas, SC − ${ref}: mean [min, max] (mm)`) : null),
    h('tr', {}, scopes.flatMap(() => [h('th', { scope: 'col', class: 'num' }, 'ours'), h('th', { scope: 'col', class: 'num' }, 'paper')]),
      allScopes.map((s) => h('th', { scope: 'col', class: 'num hide-narrow' }, s)),
      scopes.map((s) => h('th', { scope: 'col', class: 'num hide-narrow' }, s)),
      scopes.map((s) => h('th', { scope: 'col', class: 'num hide-narrow' }, s)),
      nRep > 1 ? scopes.map((s) => h('th', { scope: 'col', class: 'num hide-narrow' }, s)) : null),
  ];
  const body = h('tbody');
  for (const r of t.rows || []) {
    const paper = r.paper_difference_mm || PAPER_TABLE1_MM[r.beta_deg];
    const tr = h('tr', { 'data-beta': String(r.beta_deg) }, h('th', { scope: 'row' }, `${fmt(r.beta_deg, 0)}°`));
    for (const s of scopes) {
      const mm = r.difference_mm?.[s];
      const shown = typeof mm === 'number' ? Math.round(mm / SHOWN_MM) * SHOWN_MM : null;
      const wd = warned(r, s, ref);
      tr.append(h('td', { class: `num ${shown > 0 ? 'pos' : shown < 0 ? 'neg' : ''}${wd ? ' warned' : ''}`, 'data-col': `${s}-${ref}`, 'data-source': 'ours',
        'data-value-mm': typeof mm === 'number' ? String(mm) : '', 'data-warnings': wd ? wd.codes : null, title: wd ? wd.title : null },
      fmtSignedMm(mm), wd ? warnMark() : null));
      const p = paper?.[s];
      tr.append(h('td', { class: 'num muted', 'data-col': `${s}-${ref}`, 'data-source': 'paper' }, p === undefined ? '–' : fmtSignedMm(p)));
    }
    for (const s of allScopes) {
      const v = r.final_deformation_mm?.[s];
      // Half the range over the run's last 0.1 s: how settled the final value is.
      const rg = r.final_range_mm?.[s];
      const settle = typeof rg === 'number' && rg >= 0.1 ? h('small', { class: 'muted' }, ` ±${fmt(rg / 2, 1)}`) : null;
      const wf = warned(r, s);
      const varied = typeof rg === 'number' ? `varied by ${fmt(rg, 2)} mm over the last 0.1 s of the run` : null;
      tr.append(h('td', { class: `num hide-narrow${wf ? ' warned' : ''}`, 'data-col': `${s}-final`, 'data-value-mm': typeof v === 'number' ? String(v) : '',
        'data-range-mm': typeof rg === 'number' ? String(rg) : '', 'data-warnings': wf ? wf.codes : null,
        title: [varied, wf?.title].filter(Boolean).join('; ') || null }, fmtMm(v), settle, wf ? warnMark() : null));
    }
    for (const s of scopes) {
      const mm = r.max_difference_mm?.[s];
      tr.append(h('td', { class: 'num hide-narrow', 'data-col': `${s}-${ref}-max`, 'data-value-mm': typeof mm === 'number' ? String(mm) : '' },
        fmtSignedMm(mm)));
    }
    for (const s of scopes) {
      const mm = r.drive_stop_difference_mm?.[s];
      tr.append(h('td', { class: 'num hide-narrow', 'data-col': `${s}-${ref}-drive-stop`, 'data-value-mm': typeof mm === 'number' ? String(mm) : '' },
        fmtSignedMm(mm)));
    }
    if (nRep > 1) {
      for (const s of scopes) {
        const st = r.replicas?.difference_mm?.[s];
        const mm = fmtSignedMm;
        tr.append(h('td', { class: 'num hide-narrow', 'data-col': `${s}-${ref}-replicas`,
          'data-mean-mm': typeof st?.mean === 'number' ? String(st.mean) : '',
          title: typeof st?.sd === 'number' ? `standard deviation ${fmt(st.sd, 2)} mm over ${nRep} replicas` : null },
        st && typeof st.mean === 'number' ? `${mm(st.mean)} [${mm(st.min)}, ${mm(st.max)}]` : '–'));
      }
    }
    body.append(tr);
  }
  const table = h('table', { 'data-testid': 'table1', 'data-complete': complete ? 'true' : 'false' },
    h('caption', { class: 'sr-only' }, 'Table I, ours beside He, Bai & Zhou 2019'), h('thead', {}, head), body);
  card.replaceChildren(...[h('h2', { id: 'table1-title' }, 'Table I: final deformation minus the reference scope’s'),
    h('div', { class: 'table-wrap' }, table),
    downloads,
    trendTable(t.trend),
    h('p', { class: 'muted', id: 'table1-status' }, complete ? 'Paper: He, Bai & Zhou (2019), Table I (given in cm there). Negative means less deformation than the SDC. Values to 0.1 mm, the settle threshold of a final value. ±: half the range of the final deformation over the last 0.1 s of the run (how settled it is).'
      : (t.rows || []).some((r) => Object.values(r.final_deformation_mm || {}).some((v) => typeof v !== 'number'))
        ? 'Partial: cells without a finished job are empty.' : 'Partial.')].filter(Boolean));
}

/** The warnings of a row's cell (GET /studies/{id}/table rows[].warnings: {scope: [codes]}), its and the reference's. */
function warned(r, s, ref) {
  const codes = [...new Set([...(r.warnings?.[s] || []), ...(ref ? (r.warnings?.[ref] || []) : [])])];
  if (codes.length === 0) return null;
  const whose = ref && (r.warnings?.[ref] || []).length ? ` (${s} or the reference ${ref})` : '';
  return { codes: codes.join(' '), title: `the run warned${whose}: ${codes.join(', ')} (see the job's result)` };
}

function warnMark() {
  return h('span', { class: 'warn-mark', 'aria-label': 'warning' }, ' ⚠');
}

const OBSERVABLES = [['final', 'final'], ['drive_stop', 'at the drive stop'], ['max', 'run maximum'], ['paper', 'paper']];

/** The paper's trend criteria (GET /studies/{id}/table "trend"), per criterion and observable. */
function trendTable(trend) {
  if (!trend) return null;
  if (trend.applicable === false) return h('p', { class: 'muted', 'data-testid': 'table1-trend' }, `Trend criteria: not applicable (${trend.reason || 'reference is not the SDC'}).`);
  const obs = OBSERVABLES.filter(([k]) => Array.isArray(trend.observables?.[k]?.criteria));
  if (!obs.length) return null;
  const rowsOf = new Map();  // "id:scope" -> description, in the first observable's order
  for (const [k] of obs) for (const c of trend.observables[k].criteria) if (!rowsOf.has(`${c.id}:${c.scope}`)) rowsOf.set(`${c.id}:${c.scope}`, c.description);
  const verdict = (v) => (v === true ? 'yes' : v === false ? 'no' : '–');
  const body = h('tbody');
  for (const [key, description] of rowsOf) {
    const tr = h('tr', {}, h('th', { scope: 'row' }, description));
    for (const [k] of obs) {
      const c = trend.observables[k].criteria.find((x) => `${x.id}:${x.scope}` === key);
      const rep = typeof c?.replicas_holding === 'number'
        ? ` (${c.replicas_holding}/${c.replicas_known ?? c.replicas}${c.resolved ? ', resolved' : ''})` : '';
      tr.append(h('td', { class: `num ${c?.holds === true ? 'neg' : c?.holds === false ? 'pos' : ''}`,
        'data-criterion': key, 'data-observable': k,
        'data-holds': typeof c?.holds === 'boolean' ? String(c.holds) : '',
        'data-margin-mm': typeof c?.margin_mm === 'number' ? String(c.margin_mm) : '',
        title: typeof c?.margin_mm === 'number' ? `margin ${fmt(c.margin_mm, 3)} mm` : null },
      verdict(c?.holds), h('small', { class: 'muted' }, rep)));
    }
    body.append(tr);
  }
  body.append(h('tr', {}, h('th', { scope: 'row' }, 'all criteria'),
    obs.map(([k]) => h('td', { class: 'num', 'data-observable': k, 'data-criterion': 'all',
      'data-holds': typeof trend.observables[k].holds === 'boolean' ? String(trend.observables[k].holds) : '' },
    verdict(trend.observables[k].holds)))));
  return h('div', { class: 'table-wrap' },
    h('table', { 'data-testid': 'table1-trend' },
      h('caption', {}, 'The trend of He, Bai & Zhou 2019 (each small scope’s difference from the SDC falls with β and is negative at the largest β; the UTC’s below the PDC’s there), per observable'),
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'criterion'), obs.map(([, label]) => h('th', { scope: 'col', class: 'num' }, label)))),
      body),
    h('p', { class: 'muted' }, 'yes: every comparison holds by more than 0.01 mm. (k/n): replicas in which it holds, of those with every cell; resolved: no replica could flip it.'));
}

function renderChart(el, t) {
  const ref = t.reference || 'SDC';
  const rows = [...(t.rows || [])].sort((a, b) => a.beta_deg - b.beta_deg);
  const x = rows.map((r) => r.beta_deg);
  const scopes = [...new Set(rows.flatMap((r) => Object.keys(r.difference_mm || {})))].sort(byScope);
  const colours = { UTC: '#cf222e', PDC: '#0b5cad' };
  const series = [];
  for (const s of scopes) {
    series.push({ label: `${s} − ${ref}, ours (mm)`, values: rows.map((r) => (typeof r.difference_mm?.[s] === 'number' ? r.difference_mm[s] : null)), color: colours[s], points: true, width: 2 });
    series.push({ label: `${s} − ${ref}, paper (mm)`, values: rows.map((r) => (r.paper_difference_mm ? r.paper_difference_mm[s] : PAPER_TABLE1_MM[r.beta_deg]?.[s]) ?? null), color: colours[s], dash: [6, 4], points: true });
  }
  el.classList.add('plot');
  lineChart(el, { x, xLabel: 'β (°)', series, axes: [{ label: 'difference (mm)' }], height: 280, title: `Difference from ${ref} against β`, exportName: 'table1-chart' });
}

/**
 * Links to #/compare for the runs of each β (the first job of each scope, so replicas are left
 * out), the reference scope's run as the reference.
 */
function studyCompareLinks(jobs, reference) {
  const byBeta = new Map();  // β -> Map(scope key -> job)
  for (const j of jobs) {
    if (typeof j.spec?.beta_deg !== 'number') continue;
    const key = JSON.stringify(j.spec.scope);
    if (!byBeta.has(j.spec.beta_deg)) byBeta.set(j.spec.beta_deg, new Map());
    const m = byBeta.get(j.spec.beta_deg);
    if (!m.has(key)) m.set(key, j);
  }
  const links = [];
  for (const [beta, m] of [...byBeta.entries()].sort((a, b) => a[0] - b[0])) {
    const group = [...m.values()].slice(0, MAX_COMPARE);
    if (group.length < 2) continue;
    const ref = group.find((j) => j.spec.scope === reference);
    links.push(h('a', { href: compareHref(group.map((j) => String(j.id)), ref ? String(ref.id) : undefined), 'data-beta': String(beta) },
      `β ${fmt(beta, 0)}°`));
  }
  return links.length ? ['Compare the runs at ', ...links.flatMap((a, i) => (i ? [' · ', a] : [a]))] : [];
}
