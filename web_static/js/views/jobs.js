// Home: the job form, the paper's study button, and the live job list.
import { h, stateBadge, progressEl, setProgress, specLine, jobHref, onCleanup, viewToken, parseNumber, inputNumber, backoffMs, isoDate, ACTIVE } from '../util.js';
import * as api from '../api.js';
import { studyStarter } from './study.js';
import { compareHref, MAX_COMPARE } from './compare.js';

/** params: URLSearchParams of the hash (#/?material=calibration:7 preselects a material). */
export async function renderHome(main, params = new URLSearchParams()) {
  const formCard = h('section', { class: 'card', 'aria-labelledby': 'form-title' });
  const listCard = h('section', { class: 'card', 'aria-labelledby': 'list-title' });
  main.append(h('h1', {}, 'Jobs'), h('div', { class: 'grid' }, h('div', {}, formCard, studyCard()), listCard));
  const list = jobList(listCard);
  jobForm(formCard, (job) => list.refresh(job), params);
}

function studyCard() {
  return h('section', { class: 'card', style: 'margin-top:1rem', 'aria-labelledby': 'study-title' },
    h('h2', { id: 'study-title' }, 'Start a study'),
    studyStarter());
}

// ---------------------------------------------------------------- form

/** Field name -> JSON pointer of the API body it fills. */
const POINTERS = {
  scope: '/scope', diameter_mm: '/scope/diameter_mm', beta_deg: '/beta_deg', material: '/material',
  mesh: '/mesh', inner_diameter_mm: '/colon/inner_diameter_mm', wall_thickness_mm: '/colon/wall_thickness_mm',
  apex_radius_mm: '/colon/apex_radius_mm', ascending_end: '/colon/ascending_end', motion: '/motion', release_time_s: '/release_time_s',
  end_time_s: '/end_time_s', friction: '/contact/friction', friction_law: '/contact/friction_law',
  sample_interval_s: '/output/sample_interval_s',
};

function fieldId(name) { return `f-${name}`; }

function errorEl(name) {
  return h('p', { class: 'field-error', id: `${fieldId(name)}-error`, 'data-pointer': POINTERS[name], 'aria-live': 'polite' });
}

/** Numbers are typed as text (inputmode decimal) and parsed by parseNumber: a decimal comma is
 * accepted, anything else that is not a number is refused at its field, never dropped. */
function numberField(name, label, { placeholder, hint } = {}) {
  const input = h('input', { type: 'text', class: 'num', id: fieldId(name), name, placeholder, inputmode: 'decimal',
    autocomplete: 'off', 'data-number': 'true', 'aria-describedby': `${fieldId(name)}-error` });
  return h('div', { class: 'field' }, h('label', { for: fieldId(name) }, label),
    input, hint ? h('small', { class: 'muted' }, hint) : null, errorEl(name));
}

function jobForm(card, onSubmitted, params) {
  const scope = h('select', { id: fieldId('scope'), name: 'scope', 'aria-describedby': `${fieldId('scope')}-error` },
    h('option', { value: 'UTC' }, 'UTC, ultrathin, 9.2 mm'),
    h('option', { value: 'PDC' }, 'PDC, paediatric, 11.1 mm'),
    h('option', { value: 'SDC', selected: true }, 'SDC, standard, 13.3 mm'),
    h('option', { value: 'custom' }, 'Other diameter…'));
  const diameter = numberField('diameter_mm', 'Scope diameter (mm)', { placeholder: '9.2', hint: '2 to 30 mm' });
  diameter.hidden = true;
  scope.addEventListener('change', () => {
    diameter.hidden = scope.value !== 'custom';
    if (!diameter.hidden) diameter.querySelector('input').focus();
  });

  const betaRange = h('input', { type: 'range', id: fieldId('beta_range'), min: 0, max: 60, step: 1, value: 30,
    'aria-label': 'β, transverse colon droop angle (slider, degrees)' });
  const betaNum = h('input', { type: 'text', class: 'num', id: fieldId('beta_deg'), name: 'beta_deg', value: '30',
    inputmode: 'decimal', autocomplete: 'off', 'data-number': 'true', 'aria-describedby': `${fieldId('beta_deg')}-error` });
  betaRange.addEventListener('input', () => { betaNum.value = betaRange.value; });
  betaNum.addEventListener('input', () => {
    const b = parseNumber(betaNum.value);
    if (Number.isFinite(b)) betaRange.value = String(b);
  });

  const material = h('select', { id: fieldId('material'), name: 'material',
    'aria-describedby': `${fieldId('material')}-error ${fieldId('material')}-note` },
    h('option', { value: 'he2019' }, 'he2019 (paper’s fit)'),
    h('option', { value: 'he2019-initial' }, 'he2019-initial (paper’s initial guess)'));
  const materialNote = h('small', { class: 'muted', id: `${fieldId('material')}-note`, 'aria-live': 'polite',
    'data-testid': 'material-note' });
  const wanted = params.get('material');
  // Succeeded calibrations from GET /calibrations?state=succeeded (every page up to 500),
  // newest first, each "calibration 16 · strain_stiffening · 2026-12-17". One the API would
  // refuse as a material (material_refusal, e.g. a fit that ends on its bounds) is listed apart,
  // disabled, with the reason as its title.
  api.listFinishedCalibrations({ cap: 500 }).then((cals) => {
    const ids = cals.map((c) => String(c.id));
    const wantedId = wanted && wanted.startsWith('calibration:') ? wanted.slice(12) : null;
    if (wantedId && !ids.includes(wantedId)) ids.unshift(wantedId);
    const usable = h('optgroup', { label: 'Finished calibrations' });
    const refused = h('optgroup', { label: 'Not usable as a material', 'data-testid': 'refused-calibrations' });
    for (const id of ids) {
      const c = cals.find((x) => String(x.id) === id) || {};
      const effect = c.selected_effect || c.report?.selected_effect;
      const date = isoDate(c.created_at || c.finished_at || c.updated_at);
      const label = [`calibration ${id}`, effect, date].filter(Boolean).join(' · ');
      const value = c.material_name || `calibration:${id}`;
      if (typeof c.material_refusal === 'string' && c.material_refusal) {
        refused.append(h('option', { value, disabled: true, title: c.material_refusal, 'data-refusal': c.material_refusal },
          `${label} (not usable)`));
        if (value === wanted) materialNote.textContent = `${value} cannot be chosen: ${c.material_refusal}`;
      } else {
        usable.append(h('option', { value }, label));
      }
    }
    if (usable.children.length) material.append(usable);
    if (refused.children.length) material.append(refused);
    if (wanted && [...material.options].some((o) => o.value === wanted && !o.disabled)) material.value = wanted;
    material.dataset.ready = 'true';
  });

  const mesh = h('select', { id: fieldId('mesh'), name: 'mesh', 'aria-describedby': `${fieldId('mesh')}-error` },
    h('option', { value: 'coarse' }, 'coarse (fast)'),
    h('option', { value: 'default', selected: true }, 'default'),
    h('option', { value: 'fine' }, 'fine (slow)'));

  const motion = h('textarea', { id: fieldId('motion'), name: 'motion', rows: 4, placeholder: '0, 600\n0.3, 600\n0.32, 0',
    'aria-describedby': `${fieldId('motion')}-hint ${fieldId('motion')}-error` });

  const frictionLaw = h('select', { id: fieldId('friction_law'), name: 'friction_law',
    'aria-describedby': `${fieldId('friction_law')}-error` },
    h('option', { value: '', selected: true }, 'server default (stick)'),
    h('option', { value: 'stick' }, 'stick: holds below μ f_n'),
    h('option', { value: 'regularized' }, 'regularized: creeps below μ f_n'));

  // colon.ascending_end: "open" is the API's default and is not sent.
  const ascendingEnd = h('select', { id: fieldId('ascending_end'), name: 'ascending_end',
    'aria-describedby': `${fieldId('ascending_end')}-hint ${fieldId('ascending_end')}-error` },
    h('option', { value: 'open', selected: true }, 'open (default)'),
    h('option', { value: 'closed' }, 'closed (cecum cap)'));

  const advanced = h('details', { id: 'advanced' },
    h('summary', {}, 'Advanced (colon, motion, times, friction)'),
    h('fieldset', {}, h('legend', {}, 'Colon'),
      numberField('inner_diameter_mm', 'Inner diameter (mm)', { placeholder: '50' }),
      numberField('wall_thickness_mm', 'Wall thickness (mm)', { placeholder: '2' }),
      numberField('apex_radius_mm', 'Apex radius (mm)', { placeholder: '50' }),
      h('div', { class: 'field' }, h('label', { for: fieldId('ascending_end') }, 'Ascending end'), ascendingEnd,
        h('small', { class: 'muted', id: `${fieldId('ascending_end')}-hint` }, 'closed: a hemispherical cap (the cecum, a blind pouch) that the tip meets'),
        errorEl('ascending_end'))),
    h('div', { class: 'field' }, h('label', { for: fieldId('motion') }, 'Motion profile'),
      motion, h('small', { class: 'muted', id: `${fieldId('motion')}-hint` },
        'One point a line: time (s), velocity (mm/s). Empty uses the default profile.'),
      errorEl('motion')),
    numberField('release_time_s', 'Release time (s)', { placeholder: '0.6' }),
    numberField('end_time_s', 'End time (s)', { placeholder: '1.7' }),
    numberField('friction', 'Friction coefficient', { placeholder: '0' }),
    h('div', { class: 'field' }, h('label', { for: fieldId('friction_law') }, 'Friction law'), frictionLaw,
      errorEl('friction_law')),
    numberField('sample_interval_s', 'Sample interval (s)', { placeholder: '0.001' }));

  const formError = h('div', { class: 'form-error', role: 'alert', id: 'form-error' });
  const status = h('p', { class: 'muted', role: 'status', 'aria-live': 'polite', id: 'form-status' });
  const submit = h('button', { type: 'submit', class: 'primary' }, 'Submit job');

  const form = h('form', { 'data-testid': 'job-form', novalidate: true, 'aria-labelledby': 'form-title' },
    h('div', { class: 'field' }, h('label', { for: fieldId('scope') }, 'Scope'), scope, errorEl('scope')),
    diameter,
    h('div', { class: 'field' }, h('label', { for: fieldId('beta_deg') }, 'β, transverse colon droop (°)'),
      h('div', { class: 'inline' }, betaRange, betaNum), h('small', { class: 'muted' }, '0° to 60°; paper: 0, 30, 45'),
      errorEl('beta_deg')),
    h('div', { class: 'field' }, h('label', { for: fieldId('material') }, 'Material set'), material, materialNote,
      errorEl('material')),
    h('div', { class: 'field' }, h('label', { for: fieldId('mesh') }, 'Mesh'), mesh, errorEl('mesh')),
    advanced, formError, h('div', { class: 'row' }, submit, status));

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    clearErrors(form, formError);
    const { body, errors, motionLines } = readForm(form);
    if (errors.length) { showErrors(form, formError, errors, advanced); return; }
    submit.disabled = true;
    status.textContent = 'Submitting…';
    try {
      const job = await api.submitJob(body);
      status.textContent = '';
      status.append('Queued ', h('a', { href: `#/jobs/${encodeURIComponent(job.id)}`, 'data-job-id': job.id }, `job ${job.id}`), '.');
      onSubmitted(job);
    } catch (e) {
      status.textContent = '';
      if (e.network) formError.textContent = 'Could not reach the daemon: the job was not sent. Check that colonsim serve is running, then submit again.';
      else if (e.errors && e.errors.length) showErrors(form, formError, e.errors.map((x) => onMotionLine(x, motionLines)), advanced, e.message);
      else formError.textContent = `The server refused the job: ${e.message}`;
    } finally {
      submit.disabled = false;
    }
  });

  card.append(h('h2', { id: 'form-title' }, 'New job'), form);
}

/**
 * Form -> API body. Empty advanced fields are left out so the server's defaults apply. A number
 * field that does not parse is an error at its pointer ("not a number"), never sent.
 * motionLines[k]: the 1-based textarea line of motion point k (blank lines are skipped).
 */
function readForm(form) {
  const v = (n) => form.elements[n].value.trim();
  const errors = [];
  const num = (n) => {
    const x = inputNumber(form.elements[n]);
    if (Number.isNaN(x)) {
      if (!errors.some((e) => e.pointer === POINTERS[n])) errors.push({ pointer: POINTERS[n], message: 'not a number' });
      return undefined;
    }
    return x;
  };
  const body = {};
  if (v('scope') === 'custom') {
    const d = num('diameter_mm');
    body.scope = { diameter_mm: d ?? null };
  } else body.scope = v('scope');
  body.beta_deg = num('beta_deg') ?? null;
  body.material = v('material');
  body.mesh = v('mesh');
  const colon = {};
  for (const k of ['inner_diameter_mm', 'wall_thickness_mm', 'apex_radius_mm']) {
    const x = num(k);
    if (x !== undefined) colon[k] = x;
  }
  if (v('ascending_end') && v('ascending_end') !== 'open') colon.ascending_end = v('ascending_end');
  if (Object.keys(colon).length) body.colon = colon;
  const motionLines = [];
  if (v('motion')) {
    const pts = [];
    // split('\n'), not /\n+/: line numbers must count blank lines.
    form.elements.motion.value.split('\n').forEach((line, i) => {
      if (!line.trim()) return;
      const nums = splitPoint(line);
      if (!nums) {
        errors.push({ pointer: '/motion', message: `line ${i + 1}: expected "time_s, velocity_mm_s"` });
      } else {
        motionLines.push(i + 1);
        pts.push({ t_s: nums[0], velocity_mm_s: nums[1] });
      }
    });
    body.motion = pts;
  }
  for (const k of ['release_time_s', 'end_time_s']) {
    const x = num(k);
    if (x !== undefined) body[k] = x;
  }
  const contact = {};
  const mu = num('friction');
  if (mu !== undefined) contact.friction = mu;
  if (v('friction_law')) contact.friction_law = v('friction_law');
  if (Object.keys(contact).length) body.contact = contact;
  const dt = num('sample_interval_s');
  if (dt !== undefined) body.output = { sample_interval_s: dt };
  return { body, errors, motionLines };
}

/** "0.3, 600", "0.3 600", "0.3;600" -> [0.3, 600]; null unless exactly two numbers. */
function splitPoint(line) {
  const parts = line.trim().split(/\s*[,;]\s*|\s+/).filter(Boolean).map(parseNumber);
  return parts.length === 2 && parts.every(Number.isFinite) ? parts : null;
}

/** A server error at /motion/N/... names the textarea line of point N. */
function onMotionLine(err, motionLines) {
  const m = /^\/motion\/(\d+)(\/|$)/.exec(err.pointer || '');
  if (!m || !motionLines || motionLines[Number(m[1])] === undefined) return err;
  return { ...err, message: `line ${motionLines[Number(m[1])]}: ${err.message}` };
}

function clearErrors(form, formError) {
  formError.replaceChildren();
  for (const p of form.querySelectorAll('.field-error')) p.textContent = '';
  for (const i of form.querySelectorAll('[aria-invalid]')) i.removeAttribute('aria-invalid');
}

/**
 * Puts each error beside the field whose pointer is the longest prefix of its pointer. Above the
 * submit button: "Fix the N highlighted fields", and only the errors that had no field.
 * detail: the server's summary, shown only when no error could be placed.
 */
function showErrors(form, formError, errors, advanced, detail) {
  const slots = [...form.querySelectorAll('.field-error[data-pointer]')]
    .filter((p) => !p.closest('[hidden]'));
  const unplaced = [];
  const placed = new Set();
  let first = null;
  for (const err of errors) {
    const ptr = err.pointer ?? '';
    let best = null;
    for (const s of slots) {
      const sp = s.dataset.pointer;
      if ((ptr === sp || ptr.startsWith(`${sp}/`)) && (!best || sp.length > best.dataset.pointer.length)) best = s;
    }
    if (!best) { unplaced.push(err); continue; }
    placed.add(best);
    best.textContent = best.textContent ? `${best.textContent}; ${err.message}` : err.message;
    const input = form.querySelector(`#${best.id.replace(/-error$/, '')}`);
    if (input) { input.setAttribute('aria-invalid', 'true'); first = first || input; }
    if (advanced.contains(best)) advanced.open = true;
  }
  const n = placed.size;
  if (n) formError.append(h('p', {}, `Fix the ${n} highlighted field${n === 1 ? '' : 's'}.`));
  if (unplaced.length) {
    formError.append(h('p', {}, n ? 'Also:' : `The job was not accepted${detail ? ` (${detail})` : ''}:`),
      h('ul', {}, unplaced.map((e) => h('li', {}, `${e.pointer || '(body)'}: ${e.message}`))));
  }
  if (first) first.focus();
}

// ---------------------------------------------------------------- list

const MAX_STREAMS = 3;  // SSE streams per page; browsers allow 6 HTTP/1.1 connections per host

function jobList(card) {
  // Spec filters (GET /jobs?scope=&beta_deg=): to find the runs to compare.
  const scopeFilter = h('select', { id: 'scope-filter', 'aria-label': 'Filter jobs by scope' },
    ['', 'UTC', 'PDC', 'SDC', 'custom'].map((s) => h('option', { value: s }, s || 'all scopes')));
  const betaFilter = h('input', { type: 'text', id: 'beta-filter', class: 'num', inputmode: 'decimal', placeholder: 'any',
    autocomplete: 'off', 'aria-label': 'Filter jobs by β (degrees)', size: 4 });
  const filterError = h('small', { class: 'form-error', id: 'filter-error', role: 'alert' });
  const filter = h('select', { id: 'state-filter', 'aria-label': 'Filter jobs by state' },
    ['', 'queued', 'running', 'succeeded', 'failed', 'cancelled'].map((s) => h('option', { value: s }, s || 'all states')));
  const tbody = h('tbody');
  const empty = h('p', { class: 'muted' });
  const more = h('button', { type: 'button', id: 'older-jobs', hidden: true }, 'Show older jobs');
  let pages = 1;
  more.addEventListener('click', () => { pages += 1; refresh(); });
  const selected = new Set();  // ids ticked for comparison, kept across refreshes
  const compare = h('button', { type: 'button', id: 'compare-selected', 'data-testid': 'compare-selected', disabled: true,
    'aria-describedby': 'compare-hint' }, 'Compare selected');
  const compareHint = h('small', { class: 'muted', id: 'compare-hint' });
  function syncCompare() {
    const n = selected.size;
    compare.disabled = n < 2 || n > MAX_COMPARE;
    compare.textContent = `Compare selected (${n})`;
    compareHint.textContent = n > MAX_COMPARE ? `at most ${MAX_COMPARE}` : n < 2 ? 'tick 2 or more simulations' : '';
  }
  compare.addEventListener('click', () => {
    // Oldest first; a ticked job the state filter hides stays ticked.
    const ids = [...selected].sort((x, y) => (x.length - y.length) || (x < y ? -1 : x > y ? 1 : 0));
    location.hash = compareHref(ids);
  });
  syncCompare();
  const table = h('table', { 'data-testid': 'job-list', 'aria-labelledby': 'list-title' },
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, h('span', { class: 'sr-only' }, 'Compare')), h('th', { scope: 'col' }, 'Job'), h('th', { scope: 'col', class: 'hide-narrow' }, 'Spec'),
      h('th', { scope: 'col' }, 'State'), h('th', { scope: 'col' }, 'Progress'), h('th', { scope: 'col' }, h('span', { class: 'sr-only' }, 'Actions')))),
    tbody);
  card.append(h('div', { class: 'row', style: 'justify-content:space-between' }, h('h2', { id: 'list-title' }, 'Job list'),
    h('label', { class: 'row' }, 'Show ', filter)),
    h('div', { class: 'row' }, scopeFilter, h('label', { class: 'row' }, 'β ', betaFilter, '°'), filterError),
    h('div', { class: 'table-wrap' }, table), empty, more,
    h('div', { class: 'row' }, compare, compareHint));

  const rows = new Map();   // id -> {tr, job}
  const streams = new Map(); // id -> close()
  let pollTimer = null;
  let gen = 0;
  let failures = 0;  // consecutive failed refreshes
  const view = viewToken();

  // Result warnings of succeeded simulation jobs (GET /jobs/{id}/result "warnings"), read once
  // per job: a result does not change. A failed read is tried again at the next refresh.
  const resultWarnings = new Map();  // id -> Promise<[{code, message}] | null>
  function showWarnings(r) {
    const job = r.job;
    if (job.kind === 'calibration' || job.state !== 'succeeded') { r.warnSlot.replaceChildren(); return; }
    if (!resultWarnings.has(job.id)) {
      resultWarnings.set(job.id, api.jobPart(job.id, 'result')
        .then((res) => (Array.isArray(res?.warnings) ? res.warnings : null))
        .catch(() => { resultWarnings.delete(job.id); return null; }));
    }
    resultWarnings.get(job.id).then((w) => {
      if (!view.alive || rows.get(job.id) !== r) return;
      if (!w || !w.length) { r.warnSlot.replaceChildren(); return; }
      const codes = w.map((x) => x.code);
      r.warnSlot.replaceChildren(h('span', { class: 'warn-badge', role: 'img', 'data-testid': 'warning-badge', 'data-codes': codes.join(' '),
        title: w.map((x) => `${x.code}: ${x.message}`).join('\n'),
        'aria-label': `${w.length} result warning${w.length === 1 ? '' : 's'}: ${codes.join(', ')}` }, `⚠ ${w.length}`));
    });
  }

  function updateRow(id, upd) {
    const r = rows.get(id);
    if (!r) return;
    Object.assign(r.job, upd);
    r.tr.dataset.state = r.job.state;
    r.stateCell.replaceChildren(stateBadge(r.job.state), r.warnSlot);
    showWarnings(r);
    setProgress(r.progress, r.job);
    r.cancel.hidden = !ACTIVE.has(r.job.state);
    if (filter.value && filter.value !== r.job.state) schedule(300);
  }

  function rowFor(job) {
    const warnSlot = h('span', { class: 'warn-slot' });
    const stateCell = h('td', {}, stateBadge(job.state), warnSlot);
    const progress = progressEl(job);
    const cancel = h('button', { type: 'button', 'aria-label': `Cancel job ${job.id}` }, 'Cancel');
    cancel.hidden = !ACTIVE.has(job.state);
    cancel.addEventListener('click', async () => {
      cancel.disabled = true;
      try { updateRow(job.id, await api.cancelJob(job.id)); } catch (e) { cancel.title = e.message; }
      cancel.disabled = false;
      schedule(200);
    });
    let tick = null;
    if (job.kind !== 'calibration') {
      tick = h('input', { type: 'checkbox', class: 'compare-tick', 'aria-label': `Compare job ${job.id}`, checked: selected.has(String(job.id)) });
      tick.addEventListener('change', () => {
        if (tick.checked) selected.add(String(job.id)); else selected.delete(String(job.id));
        syncCompare();
      });
    }
    const tr = h('tr', { 'data-job-id': job.id, 'data-state': job.state },
      h('td', {}, tick), h('td', {}, h('a', { href: jobHref(job) }, job.id)),
      h('td', { class: 'hide-narrow' }, specLine(job.spec, job.kind)), stateCell, h('td', {}, progress), h('td', {}, cancel));
    const r = { tr, job: { ...job }, stateCell, progress, cancel, warnSlot };
    showWarnings(r);
    return r;
  }

  function syncStreams() {
    for (const [id, close] of streams) {
      const r = rows.get(id);
      if (!r || !ACTIVE.has(r.job.state)) { close(); streams.delete(id); }
    }
    // Running jobs first, then queued, newest first within each.
    const want = [...rows.values()].filter((r) => r.job.state === 'running')
      .concat([...rows.values()].filter((r) => r.job.state === 'queued'));
    for (const r of want) {
      if (streams.size >= MAX_STREAMS) break;
      if (streams.has(r.job.id)) continue;
      const id = r.job.id;
      streams.set(id, api.followJob(id, (upd) => {
        updateRow(id, upd);
        if (upd.state && !ACTIVE.has(upd.state)) { streams.get(id)?.(); streams.delete(id); schedule(200); }
      }));
    }
  }

  async function refresh() {
    clearTimeout(pollTimer);
    const my = ++gen;
    try {
      // Pages 1..pages, following next_page_token (GET /jobs is newest first).
      const jobs = [];
      let token;
      let hasMore = false;
      for (let i = 0; i < pages; i++) {
        const beta = parseNumber(betaFilter.value);
        if (Number.isNaN(beta)) {
          filterError.textContent = 'β: not a number';
          return;
        }
        filterError.textContent = '';
        const data = await api.listJobs({ state: filter.value, scope: scopeFilter.value, beta_deg: beta, page_size: 50, page_token: token });
        if (my !== gen || !view.alive) return;
        for (const j of api.items(data, 'jobs')) if (!jobs.some((x) => x.id === j.id)) jobs.push(j);
        token = data && (data.next_page_token ?? data.next_token);
        hasMore = Boolean(token);
        if (!token) break;
      }
      more.hidden = !hasMore;
      const keep = new Set(jobs.map((j) => j.id));
      for (const [id, r] of rows) if (!keep.has(id)) { r.tr.remove(); rows.delete(id); }
      let prev = null;
      for (const j of jobs) {
        let r = rows.get(j.id);
        if (!r) { r = rowFor(j); rows.set(j.id, r); } else updateRow(j.id, { state: j.state, progress: j.progress });
        if (prev) prev.after(r.tr); else tbody.prepend(r.tr);
        prev = r.tr;
      }
      empty.textContent = jobs.length ? '' : (filter.value || scopeFilter.value || betaFilter.value.trim() ? 'No jobs match these filters.' : 'No jobs yet.');
      syncStreams();
      failures = 0;
    } catch (e) {
      if (my !== gen || !view.alive) return;
      failures += 1;
      const wait = backoffMs(failures, 3000, 30000);
      empty.textContent = e.network
        ? `Connection to the daemon lost; the list may be out of date. Retrying in ${Math.round(wait / 1000)} s…`
        : `Could not list jobs: ${e.message}`;
      pollTimer = setTimeout(refresh, wait);
      return;
    }
    const anyActive = [...rows.values()].some((r) => ACTIVE.has(r.job.state));
    pollTimer = setTimeout(refresh, anyActive ? 3000 : 10000);
  }
  function schedule(ms) { if (!view.alive) return; clearTimeout(pollTimer); pollTimer = setTimeout(refresh, ms); }

  filter.addEventListener('change', () => { pages = 1; refresh(); });
  scopeFilter.addEventListener('change', () => { pages = 1; refresh(); });
  betaFilter.addEventListener('change', () => { pages = 1; refresh(); });
  onCleanup(() => { clearTimeout(pollTimer); for (const c of streams.values()) c(); streams.clear(); });
  refresh();
  return { refresh: () => schedule(0) };
}
