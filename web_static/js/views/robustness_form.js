// The robustness part of the study start form: samples, seed and the inputs to vary (POST
// /studies "robustness", docs/api.md "Robustness"). Each input is a JSON pointer into the job
// spec with a range (min, max) or a list of values; the he2019-robustness preset's six inputs
// are filled in and may be edited, removed or added to.
import { h, fmt, inputNumber } from '../util.js';

/**
 * The he2019-robustness preset's inputs and ranges: he2019_robustness_inputs() in
 * jobs/src/robustness.cpp, each range's source in docs/reproduction.md ("The robustness study").
 */
export const PRESET_INPUTS = [
  { pointer: '/colon/wall_thickness_mm', min: 1.5, max: 3, label: 'wall thickness, mm' },
  { pointer: '/contact/friction', min: 0, max: 0.1, label: 'friction μ' },
  { pointer: '/colon/inner_diameter_mm', min: 40, max: 60, label: 'lumen diameter, mm' },
  { pointer: '/colon/apex_radius_mm', min: 35, max: 70, label: 'V apex radius, mm' },
  { pointer: '/study/advance_scale', min: 0.9, max: 1, label: 'total advance ×' },
  { pointer: '/study/step_factor', min: 0.5, max: 1, label: 'time step ×' },
];
/** RobustnessRequest in api_schema/openapi.json: samples 2–64 (default 16), seed default 1, at most 16 inputs. */
export const SAMPLES_DEFAULT = 16;
export const SEED_DEFAULT = 1;
export const INPUTS_MAX = 16;
/** Pointers offered while typing (any job-spec field may be given). */
const SUGGESTED = [...PRESET_INPUTS.map((p) => p.pointer), '/colon/ascending_end', '/contact/friction_law',
  '/numerics/colon_damping_per_s', '/release_time_s', '/end_time_s'];

/** "open, closed" -> ["open", "closed"]; "1, 2.5" -> [1, 2.5]; true/false as booleans. */
export function splitValues(text) {
  return String(text || '').split(/[,;]/).map((s) => s.trim()).filter(Boolean).map((s) => {
    if (/^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/i.test(s)) return Number(s);
    if (s === 'true' || s === 'false') return s === 'true';
    return s;
  });
}

/**
 * Mean run-time factor of a study whose samples scale the time step by f ~ U[a, b]: a run takes
 * 1/f as long (the number of steps goes as 1/dt), and the mean of 1/f over [a, b] is
 * ln(b/a) / (b − a) (× 1.39 for the preset's 0.5–1). 1 without a usable range.
 */
export function stepTimeFactor(a, b) {
  if (!(a > 0) || !(b >= a)) return 1;
  return b - a < 1e-12 ? 1 / a : Math.log(b / a) / (b - a);
}

/**
 * The editor. Returns {el, read, fields, clear, presetComplete, runTimeFactor, samples, onChange}:
 * read() -> {robustness, errors} (a number that does not parse is an error at its pointer,
 * never sent); fields() -> [{pointer, el, slot}] for placing the API's errors.
 */
export function robustnessEditor() {
  const errSlot = (id, pointer) => h('p', { class: 'field-error', id, 'data-pointer': pointer, 'aria-live': 'polite' });
  const samples = h('input', { type: 'text', class: 'num', id: 'robustness-samples', name: 'robustness-samples', inputmode: 'numeric',
    autocomplete: 'off', value: String(SAMPLES_DEFAULT), 'aria-describedby': 'robustness-samples-error' });
  const seed = h('input', { type: 'text', class: 'num', id: 'robustness-seed', name: 'robustness-seed', inputmode: 'numeric',
    autocomplete: 'off', value: String(SEED_DEFAULT), 'aria-describedby': 'robustness-seed-error' });
  const samplesErr = errSlot('robustness-samples-error', '/robustness/samples');
  const seedErr = errSlot('robustness-seed-error', '/robustness/seed');
  const varyErr = errSlot('robustness-vary-error', '/robustness/vary');
  const generalErr = errSlot('robustness-error', '/robustness');
  const list = h('div', { class: 'rob-inputs', 'data-testid': 'robustness-inputs-form' });
  const datalist = h('datalist', { id: 'robustness-pointers' }, SUGGESTED.map((p) => h('option', { value: p })));
  const add = h('button', { type: 'button', id: 'robustness-add' }, 'Add an input');
  const reset = h('button', { type: 'button', id: 'robustness-reset' }, 'The preset’s inputs');
  const presetNote = h('p', { class: 'muted', 'data-testid': 'robustness-preset-note', 'aria-live': 'polite' });
  const listeners = [];
  const changed = () => { refreshNote(); for (const f of listeners) f(); };
  let rows = [];

  function makeRow(init = {}) {
    const kind = h('select', { 'data-role': 'kind' }, h('option', { value: 'range' }, 'range'), h('option', { value: 'list' }, 'list of values'));
    const pointer = h('input', { type: 'text', 'data-role': 'pointer', list: 'robustness-pointers', autocomplete: 'off', spellcheck: 'false',
      placeholder: '/colon/wall_thickness_mm', value: init.pointer || '' });
    const min = h('input', { type: 'text', class: 'num', 'data-role': 'min', inputmode: 'decimal', autocomplete: 'off', value: init.min ?? '' });
    const max = h('input', { type: 'text', class: 'num', 'data-role': 'max', inputmode: 'decimal', autocomplete: 'off', value: init.max ?? '' });
    const values = h('input', { type: 'text', 'data-role': 'values', autocomplete: 'off', placeholder: 'open, closed',
      value: Array.isArray(init.values) ? init.values.join(', ') : '' });
    const remove = h('button', { type: 'button', 'data-role': 'remove' }, 'Remove');
    const slots = { pointer: errSlot('', ''), min: errSlot('', ''), max: errSlot('', ''), values: errSlot('', ''), row: errSlot('', '') };
    const label = h('span', { class: 'rob-label muted' });
    const rangePart = h('span', { class: 'rob-range' }, h('span', { class: 'field-pair' }, min, slots.min), '–', h('span', { class: 'field-pair' }, max, slots.max));
    const listPart = h('span', { class: 'rob-list field-pair' }, values, slots.values);
    const el = h('div', { class: 'rob-row' },
      h('div', { class: 'row' }, h('span', { class: 'field-pair rob-pointer' }, pointer, slots.pointer), kind, rangePart, listPart, remove),
      label, slots.row);
    kind.value = Array.isArray(init.values) ? 'list' : 'range';
    const r = { el, kind, pointer, min, max, values, remove, slots, label, rangePart, listPart };
    const showKind = () => { rangePart.hidden = kind.value !== 'range'; listPart.hidden = kind.value !== 'list'; el.dataset.kind = kind.value; };
    const showLabel = () => {
      const p = PRESET_INPUTS.find((x) => x.pointer === pointer.value.trim());
      label.textContent = p ? `${p.label}; preset range ${fmt(p.min, p.min < 1 ? 2 : 1)}–${fmt(p.max, p.max < 1 ? 2 : 1)}` : '';
      label.hidden = !p;
    };
    showKind();
    showLabel();
    kind.addEventListener('change', () => { showKind(); changed(); });
    pointer.addEventListener('input', () => { showLabel(); changed(); });
    for (const x of [min, max, values]) x.addEventListener('input', changed);
    remove.addEventListener('click', () => {
      rows = rows.filter((x) => x !== r);
      el.remove();
      renumber();
      changed();
      (rows[0]?.pointer || add).focus();
    });
    return r;
  }
  /** Labels, ids and error pointers follow a row's place: the index of its "vary" entry. */
  function renumber() {
    rows.forEach((r, i) => {
      const n = i + 1;
      const base = `/robustness/vary/${i}`;
      r.el.dataset.row = String(i);
      for (const [role, input] of [['pointer', r.pointer], ['kind', r.kind], ['min', r.min], ['max', r.max], ['values', r.values]]) {
        input.id = `robustness-${i}-${role}`;
        input.name = input.id;
        const slot = r.slots[role];
        if (slot) { slot.id = `${input.id}-error`; slot.dataset.pointer = `${base}/${role}`; }
        input.setAttribute('aria-describedby', [slot ? slot.id : '', `robustness-${i}-row-error`].filter(Boolean).join(' '));
      }
      r.slots.row.id = `robustness-${i}-row-error`;
      r.slots.row.dataset.pointer = base;
      r.pointer.setAttribute('aria-label', `Input ${n}: JSON pointer into the job spec`);
      r.kind.setAttribute('aria-label', `Input ${n}: a range or a list of values`);
      r.min.setAttribute('aria-label', `Input ${n}: lowest value`);
      r.max.setAttribute('aria-label', `Input ${n}: highest value`);
      r.values.setAttribute('aria-label', `Input ${n}: values, separated by commas`);
      r.remove.setAttribute('aria-label', `Remove input ${n}`);
    });
    add.disabled = rows.length >= INPUTS_MAX;
  }
  function setRows(inits) {
    rows = inits.map(makeRow);
    list.replaceChildren(...rows.map((r) => r.el));
    renumber();
  }
  add.addEventListener('click', () => {
    const r = makeRow();
    rows.push(r);
    list.append(r.el);
    renumber();
    changed();
    r.pointer.focus();
  });
  reset.addEventListener('click', () => { setRows(PRESET_INPUTS); changed(); });
  for (const x of [samples, seed]) x.addEventListener('input', changed);
  setRows(PRESET_INPUTS);

  /** Every input of the preset is among the rows: the study can be he2019-robustness. */
  function presetComplete() {
    const given = new Set(rows.map((r) => r.pointer.value.trim()));
    return PRESET_INPUTS.every((p) => given.has(p.pointer));
  }
  function refreshNote() {
    const missing = PRESET_INPUTS.filter((p) => !rows.some((r) => r.pointer.value.trim() === p.pointer)).map((p) => p.pointer);
    presetNote.textContent = missing.length
      ? `Without ${missing.join(', ')} the study is sent as he2019-table1 with these inputs (the he2019-robustness preset would add them back).`
      : 'Sent as the he2019-robustness preset with these ranges.';
  }
  refreshNote();

  function read() {
    const errors = [];
    const robustness = {};
    for (const [key, input, pointer] of [['samples', samples, '/robustness/samples'], ['seed', seed, '/robustness/seed']]) {
      const x = inputNumber(input);
      if (Number.isNaN(x)) errors.push({ pointer, message: 'not a number' });
      else if (x !== undefined) robustness[key] = x;
    }
    robustness.vary = rows.map((r, i) => {
      const e = { pointer: r.pointer.value.trim() };
      if (r.kind.value === 'list') {
        e.values = splitValues(r.values.value);
        return e;
      }
      for (const [key, input] of [['min', r.min], ['max', r.max]]) {
        const x = inputNumber(input);
        if (Number.isNaN(x)) errors.push({ pointer: `/robustness/vary/${i}/${key}`, message: 'not a number' });
        else if (x !== undefined) e[key] = x;
      }
      return e;
    });
    return { robustness, errors };
  }
  /** The control and message slot of each pointer the API may name, longest first when matched. */
  function fields() {
    const out = [
      { pointer: '/robustness/samples', el: samples, slot: samplesErr },
      { pointer: '/robustness/seed', el: seed, slot: seedErr },
      { pointer: '/robustness/vary', el: rows[0]?.pointer || add, slot: varyErr },
      { pointer: '/robustness', el: rows[0]?.pointer || samples, slot: generalErr },
    ];
    rows.forEach((r, i) => {
      const base = `/robustness/vary/${i}`;
      out.push({ pointer: base, el: r.pointer, slot: r.slots.row });
      out.push({ pointer: `${base}/pointer`, el: r.pointer, slot: r.slots.pointer });
      out.push({ pointer: `${base}/min`, el: r.min, slot: r.slots.min });
      out.push({ pointer: `${base}/max`, el: r.max, slot: r.slots.max });
      out.push({ pointer: `${base}/values`, el: r.values, slot: r.slots.values });
    });
    return out;
  }
  function clear() {
    for (const f of fields()) { f.slot.textContent = ''; f.el.removeAttribute('aria-invalid'); }
  }
  /** The time-step range of the inputs ([min, max] of /study/step_factor), for the duration estimate. */
  function runTimeFactor() {
    const r = rows.find((x) => x.pointer.value.trim() === '/study/step_factor' && x.kind.value === 'range');
    if (!r) return { factor: 1, range: null };
    const a = inputNumber(r.min), b = inputNumber(r.max);
    if (!(a > 0) || !(b >= a)) return { factor: 1, range: null };
    return { factor: stepTimeFactor(a, b), range: [a, b] };
  }
  function sampleCount() {
    const x = inputNumber(samples);
    return Number.isInteger(x) && x > 0 ? x : null;
  }

  const el = h('fieldset', { class: 'robustness-form', id: 'robustness-fieldset', 'data-testid': 'robustness-form' },
    h('legend', {}, 'Robustness: Table I once per sample of the inputs'),
    h('p', { class: 'muted' }, 'A Latin hypercube over the inputs below; every scope and β of a sample share its inputs, so each difference is paired. Samples 2 to 64, at most 16 inputs; a pointer names a field of the job spec (GET /jobs/{id} spec), or /study/step_factor and /study/advance_scale.'),
    h('div', { class: 'row' },
      h('span', { class: 'field-pair' }, h('label', { for: 'robustness-samples' }, 'Samples'), samples, samplesErr),
      h('span', { class: 'field-pair' }, h('label', { for: 'robustness-seed' }, 'Seed'), seed, seedErr)),
    list, datalist, varyErr, generalErr,
    h('div', { class: 'row' }, add, reset),
    presetNote);
  return { el, read, fields, clear, presetComplete, runTimeFactor, samples: sampleCount, onChange: (f) => listeners.push(f) };
}
