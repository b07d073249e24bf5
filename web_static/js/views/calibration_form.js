// New calibration (#/calibrations): CSV files read in the browser, one test each, with the
// column and unit mapping chosen on the page; sent as POST /calibrations takes it (each file's
// text inline, "columns" by header name or 1-based number, "units"; docs/api.md "Calibrations",
// jobs/src/calibration_io.cpp). The server validates everything again and its 422 errors go to
// the field their pointer names.
import { h, fmt } from '../util.js';
import * as api from '../api.js';
import { lineChart } from '../plots.js';
import { fieldFor } from './study.js';

/** Units by column kind, as the server's unit table (calibration_io.cpp unit_table) offers them here. */
export const UNITS = {
  stress: ['Pa', 'kPa', 'MPa'],
  strain: ['1', '%'],
  stretch: ['1'],
  time: ['s', 'ms', 'min'],
};
/** Factors to SI of every unit the server knows, for reading a header's unit and the preview. */
const FACTORS = {
  time: { s: 1, ms: 1e-3, min: 60, h: 3600 },
  displacement: { m: 1, cm: 1e-2, mm: 1e-3, um: 1e-6, 'µm': 1e-6 },
  stretch: { 1: 1 },
  strain: { 1: 1, '%': 1e-2 },
  force: { N: 1, mN: 1e-3, kN: 1e3, gf: 9.80665e-3, kgf: 9.80665, lbf: 4.4482216152605 },
  stress: { Pa: 1, kPa: 1e3, MPa: 1e6, GPa: 1e9, 'N/mm2': 1e6, 'N/mm^2': 1e6, 'N/m2': 1, 'kgf/cm2': 98066.5, psi: 6894.757293168 },
};
const MODES = [['uniaxial', 'uniaxial tension'], ['equibiaxial', 'equibiaxial tension'], ['pure_shear', 'pure shear']];
const EFFECTS = ['viscoelastic', 'strain_stiffening', 'mullins', 'slack', 'compliance', 'anisotropy'];

/** A unit of `kind` as the server reads it (case-insensitive, except m/M); its spelling in FACTORS or null. */
export function unitOf(kind, u) {
  const t = FACTORS[kind];
  if (!t || !u) return null;
  if (u in t) return u;
  for (const k of Object.keys(t)) if (k.toLowerCase() === u.toLowerCase() && k !== 'mN' && k !== 'MPa') return k;
  return null;
}

/** The unit a header names: "Force [N]", "Force (N)", "stress_kPa" (calibration_io.cpp header_unit). */
export function headerUnit(hd) {
  const a = Math.max(hd.lastIndexOf('['), hd.lastIndexOf('(')), b = Math.max(hd.lastIndexOf(']'), hd.lastIndexOf(')'));
  if (a >= 0 && b > a) return stripQuotes(hd.slice(a + 1, b).trim());
  const u = hd.lastIndexOf('_');
  return u >= 0 ? hd.slice(u + 1).trim() : '';
}

function stripQuotes(s) {
  const t = s.trim();
  return t.length >= 2 && t[0] === '"' && t[t.length - 1] === '"' ? t.slice(1, -1) : t;
}
function splitLine(line, sep) {
  const out = [];
  let cur = '', quoted = false;
  for (const c of line) {
    if (c === '"') quoted = !quoted;
    if (c === sep && !quoted) { out.push(cur); cur = ''; } else cur += c;
  }
  out.push(cur);
  return out;
}
/** A cell as a number the way the server reads it (std::stod of the whole cell), NaN otherwise. */
export function cellNumber(s, decimalComma) {
  let t = stripQuotes(s);
  if (decimalComma) t = t.replace(/,/g, '.');
  if (!/^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/i.test(t)) return NaN;
  return Number(t);
}
function isUnitsRow(cells) {
  let any = false;
  for (const raw of cells) {
    let u = stripQuotes(raw);
    if (u.length >= 2 && '[('.includes(u[0]) && '])'.includes(u[u.length - 1])) u = u.slice(1, -1).trim();
    if (!u) continue;
    if (!Object.keys(FACTORS).some((k) => unitOf(k, u))) return false;
    any = true;
  }
  return any;
}

/**
 * CSV text -> {header, columns (numbers per column), rows, lines, sep, decimalComma} or {error},
 * read as jobs/src/calibration_io.cpp read_csv reads it: '#' lines and blank lines skipped; the
 * separator ';', tab or ',' of the first all-numeric line (';' and tab with a decimal comma);
 * the header the nearest line above with as many fields (a units row under the names merged
 * into "name [unit]"); every data line with as many fields.
 */
export function parseCsv(text) {
  const lines = [];
  String(text).split('\n').forEach((raw, i) => {
    let l = raw.endsWith('\r') ? raw.slice(0, -1) : raw;
    if (i === 0 && l.charCodeAt(0) === 0xfeff) l = l.slice(1);
    const t = l.trim();
    if (t && t[0] !== '#') lines.push({ no: i + 1, text: l });
  });
  if (!lines.length) return { error: 'the file is empty' };
  let sep = ',', first = -1, dc = false;
  for (const cand of [';', '\t', ',']) {
    for (let i = 0; i < lines.length; i++) {
      if (!lines[i].text.includes(cand)) continue;
      const d = cand !== ',';
      const f = splitLine(lines[i].text, cand);
      const cells = f.filter((c) => c.trim() !== '');
      if (f.length >= 2 && cells.length >= 1 && cells.every((c) => Number.isFinite(cellNumber(c, d)))) { sep = cand; first = i; dc = d; break; }
    }
    if (first >= 0) break;
  }
  if (first < 0) return { error: 'no numeric data rows found (separators tried: \';\', tab, \',\')' };
  const ncol = splitLine(lines[first].text, sep).length;
  let header = null, headerAt = -1;
  for (let i = first - 1; i >= 0; i--) {
    const f = splitLine(lines[i].text, sep);
    if (f.length === ncol) { header = f.map((x) => stripQuotes(x)); headerAt = i; break; }
  }
  const named = Boolean(header);
  if (header && headerAt > 0 && isUnitsRow(header)) {
    const names = splitLine(lines[headerAt - 1].text, sep);
    if (names.length === ncol && !isUnitsRow(names)) {
      header = header.map((u, c) => {
        const bare = u.length >= 2 && '[('.includes(u[0]) ? u.slice(1, -1) : u;
        return bare ? `${stripQuotes(names[c])} [${bare}]` : stripQuotes(names[c]);
      });
    }
  }
  if (!header) header = Array.from({ length: ncol }, (_, c) => `column ${c + 1}`);
  const columns = header.map(() => []);
  const rowLines = [];
  for (let i = first; i < lines.length; i++) {
    const f = splitLine(lines[i].text, sep);
    if (f.length !== ncol) return { error: `line ${lines[i].no} has ${f.length} fields, the header has ${ncol}` };
    rowLines.push(lines[i].no);
    f.forEach((x, c) => columns[c].push(cellNumber(x, dc)));
  }
  return { header, named, columns, rows: rowLines.length, lines: rowLines, sep, decimalComma: dc };
}

/** The column that looks like `kind` by its name, or -1. */
function guessColumn(header, kind) {
  const low = header.map((x) => x.toLowerCase());
  // English and German names (testing machines export both); a column in % is a strain.
  const pats = { stretch: [/stretch|lambda|λ|streckung/], strain: [/strain|dehnung|elongation|ε/], stress: [/stress|spannung|σ/],
    time: [/^t$|time|zeit/] }[kind] || [];
  for (const p of pats) { const i = low.findIndex((x) => p.test(x)); if (i >= 0) return i; }
  if (kind === 'strain') return header.findIndex((x) => headerUnit(x) === '%');
  return -1;
}

let testSeq = 0;

/** One test: a file's name, mode, the parsed columns, the mapping and a preview of the data as the server would read it. */
function testBlock(file, text, onRemove) {
  const k = testSeq++;
  const id = (s) => `cal-${k}-${s}`;
  const parsed = parseCsv(text);
  const errSlot = (s) => h('p', { class: 'field-error', id: `${id(s)}-error`, 'aria-live': 'polite' });
  const slots = { name: errSlot('name'), mode: errSlot('mode'), kin: errSlot('kin'), kinUnit: errSlot('kin-unit'), stress: errSlot('stress'),
    stressUnit: errSlot('stress-unit'), time: errSlot('time'), timeUnit: errSlot('time-unit'), csv: errSlot('csv'), test: errSlot('test'), columns: errSlot('columns') };
  const name = h('input', { type: 'text', id: id('name'), autocomplete: 'off', value: file.name.replace(/\.[^.]*$/, ''), 'aria-describedby': `${id('name')}-error` });
  const mode = h('select', { id: id('mode'), 'aria-describedby': `${id('mode')}-error` }, MODES.map(([v, t]) => h('option', { value: v }, t)));
  const remove = h('button', { type: 'button', 'data-role': 'remove' }, `Remove ${file.name}`);
  const el = h('fieldset', { class: 'cal-test', 'data-testid': 'calibration-test', 'data-file': file.name },
    h('legend', {}, file.name));
  remove.addEventListener('click', () => { el.remove(); onRemove(block); });
  const block = { el, file, text, parsed, slots, fields: () => [], read: () => null, k };
  if (parsed.error) {
    slots.csv.textContent = `Cannot read this file: ${parsed.error}.`;
    el.append(slots.csv, h('div', { class: 'row' }, remove));
    block.read = () => ({ error: { pointer: 'csv', message: parsed.error } });
    return block;
  }
  const colOptions = (withNone) => [withNone ? h('option', { value: '' }, '(none)') : null,
    ...parsed.header.map((hd, i) => h('option', { value: String(i) }, `${i + 1}: ${hd}`))];
  const kinCol = h('select', { id: id('kin'), 'aria-describedby': `${id('kin')}-error` }, colOptions(false));
  const kinKind = h('select', { id: id('kin-kind'), 'aria-label': 'the column holds a stretch or a strain' },
    h('option', { value: 'stretch' }, 'stretch λ'), h('option', { value: 'strain' }, 'strain λ − 1'));
  const kinUnit = h('select', { id: id('kin-unit'), 'aria-describedby': `${id('kin-unit')}-error`, 'aria-label': 'stretch or strain unit' });
  const stressCol = h('select', { id: id('stress'), 'aria-describedby': `${id('stress')}-error` }, colOptions(false));
  const stressUnit = h('select', { id: id('stress-unit'), 'aria-describedby': `${id('stress-unit')}-error`, 'aria-label': 'stress unit' });
  const timeCol = h('select', { id: id('time'), 'aria-describedby': `${id('time')}-error` }, colOptions(true));
  const timeUnit = h('select', { id: id('time-unit'), 'aria-describedby': `${id('time-unit')}-error`, 'aria-label': 'time unit' });
  // Initial mapping from the header's names and units.
  const gs = guessColumn(parsed.header, 'stretch'), ge = guessColumn(parsed.header, 'strain');
  kinKind.value = gs < 0 && ge >= 0 ? 'strain' : 'stretch';
  kinCol.value = String(Math.max(0, gs >= 0 ? gs : ge));
  const gp = guessColumn(parsed.header, 'stress');
  stressCol.value = String(gp >= 0 ? gp : Math.min(1, parsed.header.length - 1));
  const gt = guessColumn(parsed.header, 'time');
  timeCol.value = gt >= 0 && String(gt) !== kinCol.value && String(gt) !== stressCol.value ? String(gt) : '';
  /** The unit choices of a kind: this page's list, plus the header's own unit when it names another. */
  const fillUnits = (sel, kind, colIdx) => {
    const keep = sel.value;
    const hu = colIdx >= 0 ? unitOf(kind, headerUnit(parsed.header[colIdx])) : null;
    const list = [...UNITS[kind]];
    if (hu && !list.includes(hu)) list.push(hu);
    // A stress without a unit in its header has none until one is chosen: the server then asks for it.
    const none = kind === 'stress' && !hu ? [h('option', { value: '' }, 'unit?')] : [];
    sel.replaceChildren(...none, ...list.map((u) => h('option', { value: u }, u === '1' ? (kind === 'stretch' ? '1 (λ)' : '1 (fraction)') : u)));
    sel.value = hu || (list.includes(keep) || (keep === '' && none.length) ? keep : none.length ? '' : list[0]);
    sel.dataset.headerUnit = hu || '';
  };
  const preview = h('div', { class: 'plot', 'data-testid': 'calibration-preview' });
  const summary = h('p', { class: 'muted', 'data-testid': 'calibration-preview-summary', 'aria-live': 'polite' });
  const table = h('div', { class: 'table-wrap' }, h('table', { 'data-testid': 'calibration-columns' },
    h('caption', { class: 'muted' }, `${parsed.rows} data rows, separator ${parsed.sep === '\t' ? 'tab' : `'${parsed.sep}'`}${parsed.decimalComma ? ', decimal comma' : ''}${parsed.named ? '' : ', no header (columns by number)'}`),
    h('thead', {}, h('tr', {}, parsed.header.map((hd) => h('th', { scope: 'col', class: 'num' }, hd)))),
    h('tbody', {}, Array.from({ length: Math.min(4, parsed.rows) }, (_, r) => h('tr', {}, parsed.columns.map((c) => h('td', { class: 'num' }, fmt(c[r], 4))))))));
  let plot = null;
  /** The data as the server would read it with this mapping: stretch and nominal stress (kPa). */
  /** A column (or its kind) chosen: its units offered again, the header's own unit first. */
  const refill = () => {
    fillUnits(kinUnit, kinKind.value, Number(kinCol.value));
    fillUnits(stressUnit, 'stress', Number(stressCol.value));
    fillUnits(timeUnit, 'time', timeCol.value === '' ? -1 : Number(timeCol.value));
    timeUnit.disabled = timeCol.value === '';
    redraw();
  };
  const redraw = () => {
    const kf = FACTORS[kinKind.value][kinUnit.value] ?? 1, sf = FACTORS.stress[stressUnit.value] ?? NaN;
    const x = parsed.columns[Number(kinCol.value)].map((v) => (kinKind.value === 'strain' ? 1 + v * kf : v * kf));
    const y = parsed.columns[Number(stressCol.value)].map((v) => v * sf / 1000);
    if (!stressUnit.value) {
      summary.textContent = 'Choose the stress unit (the header does not name one).';
      plot?.dispose?.();
      preview.replaceChildren();
      return;
    }
    const ok = x.every(Number.isFinite) && y.every(Number.isFinite);
    const lo = Math.min(...x), hi = Math.max(...x), pmax = Math.max(...y);
    summary.textContent = ok
      ? `Read as: stretch ${fmt(lo, 3)} to ${fmt(hi, 3)}, nominal stress up to ${fmt(pmax, 2)} kPa (${parsed.rows} points).`
      : 'A chosen column has cells that are not numbers; the server will name them.';
    preview.dataset.stretchMax = ok ? String(hi) : '';
    preview.dataset.stressMaxPa = ok ? String(pmax * 1000) : '';
    plot?.dispose?.();
    preview.replaceChildren();
    if (!ok) return;
    const t = timeCol.value === '' ? null : parsed.columns[Number(timeCol.value)];
    const ascending = x.every((v, i) => i === 0 || v >= x[i - 1]);
    const xs = ascending ? x : (t || x.map((_, i) => i));
    plot = lineChart(preview, { x: xs, xLabel: ascending ? 'stretch (1)' : (t ? `t (${timeUnit.value})` : 'row'),
      series: [{ label: 'data (kPa)', values: y, points: true, width: 0, color: '#1b1f24' }],
      axes: [{ label: 'nominal stress (kPa)' }], height: 200, title: `${file.name} as read`, exportName: `preview-${k}` });
  };
  for (const s of [kinCol, kinKind, stressCol, timeCol]) s.addEventListener('change', refill);
  for (const s of [kinUnit, stressUnit, timeUnit]) s.addEventListener('change', redraw);
  const pair = (label, ctl, slot, ...more) => h('span', { class: 'field-pair' }, h('label', { for: ctl.id }, label), ctl, ...more, slot);
  el.append(
    h('div', { class: 'row' }, pair('Test name', name, slots.name), pair('Test kind', mode, slots.mode)),
    table,
    h('div', { class: 'row' }, pair('Stretch or strain column', kinCol, slots.kin, kinKind, kinUnit, slots.kinUnit)),
    h('div', { class: 'row' }, pair('Stress column (nominal)', stressCol, slots.stress, stressUnit, slots.stressUnit)),
    h('div', { class: 'row' }, pair('Time column', timeCol, slots.time, timeUnit, slots.timeUnit)),
    slots.columns, slots.csv, slots.test, summary, preview, h('div', { class: 'row' }, remove));
  block.mount = refill;
  /** This test in the request's form: columns by header name (by number without a header), units. */
  block.read = () => {
    const ref = (i) => (parsed.named ? parsed.header[i] : i + 1);
    const ki = Number(kinCol.value), si = Number(stressCol.value);
    const columns = { [kinKind.value]: ref(ki), stress: ref(si) };
    const units = stressUnit.value ? { stress: stressUnit.value } : {};
    if (kinKind.value === 'strain') units.strain = kinUnit.value;
    if (timeCol.value !== '') { columns.time = ref(Number(timeCol.value)); units.time = timeUnit.value; }
    const t = { name: name.value.trim() || undefined, mode: mode.value, csv: text, columns, units };
    if (!t.name) delete t.name;
    return { test: t };
  };
  /** Where each pointer under /tests/i goes (the kinematic column's pointer is its kind's). */
  block.fields = (i) => {
    const b = `/tests/${i}`;
    const kin = kinKind.value;
    return [
      { pointer: b, el: name, slot: slots.test },
      { pointer: `${b}/name`, el: name, slot: slots.name },
      { pointer: `${b}/mode`, el: mode, slot: slots.mode },
      { pointer: `${b}/csv`, el: kinCol, slot: slots.csv },
      { pointer: `${b}/columns`, el: kinCol, slot: slots.columns },
      { pointer: `${b}/columns/${kin}`, el: kinCol, slot: slots.kin },
      { pointer: `${b}/columns/stress`, el: stressCol, slot: slots.stress },
      { pointer: `${b}/columns/time`, el: timeCol, slot: slots.time },
      { pointer: `${b}/units`, el: stressUnit, slot: slots.stressUnit },
      { pointer: `${b}/units/${kin}`, el: kinUnit, slot: slots.kinUnit },
      { pointer: `${b}/units/stress`, el: stressUnit, slot: slots.stressUnit },
      { pointer: `${b}/units/time`, el: timeUnit, slot: slots.timeUnit },
    ];
  };
  return block;
}

/** The "New calibration" form; `onStarted(id)` after a 202. */
export function calibrationForm(onStarted) {
  const file = h('input', { type: 'file', id: 'cal-files', accept: '.csv,.txt,.tsv,text/csv,text/plain', multiple: true, 'aria-describedby': 'cal-files-hint' });
  const hint = h('small', { class: 'muted', id: 'cal-files-hint' }, 'One CSV file a test (tension, equibiaxial or pure shear). The file is read here to choose its columns and units, and sent as it is.');
  const tests = h('div', { 'data-testid': 'calibration-tests' });
  const effects = h('select', { id: 'cal-effects', 'aria-describedby': 'cal-effects-hint cal-effects-error' },
    h('option', { value: 'auto' }, 'auto'),
    h('option', { value: 'none' }, 'none (base model only)'),
    h('option', { value: 'list' }, 'these effects…'));
  const effectsHint = h('small', { class: 'muted', id: 'cal-effects-hint' },
    'auto: the residual of the Mooney–Rivlin (3-term) fit nominates effects, each kept only if it passes ΔAIC, BIC and the held-out check, one after another.');
  const effectBoxes = h('span', { class: 'row', hidden: true, 'data-testid': 'calibration-effect-list' },
    EFFECTS.map((e) => h('label', {}, h('input', { type: 'checkbox', value: e, name: 'cal-effect' }), ` ${e}`)));
  effects.addEventListener('change', () => { effectBoxes.hidden = effects.value !== 'list'; });
  const effectsErr = h('p', { class: 'field-error', id: 'cal-effects-error', 'aria-live': 'polite' });
  const submit = h('button', { type: 'button', class: 'primary', 'data-testid': 'calibration-submit', disabled: true }, 'Fit');
  const formError = h('div', { class: 'form-error', role: 'alert', 'data-testid': 'calibration-form-error' });
  const status = h('p', { class: 'muted', role: 'status', 'aria-live': 'polite' });
  let blocks = [];
  const refresh = () => { submit.disabled = !blocks.length; submit.textContent = blocks.length ? `Fit ${blocks.length} test${blocks.length === 1 ? '' : 's'}` : 'Fit'; };
  file.addEventListener('change', async () => {
    for (const f of [...file.files]) {
      const text = await f.text();
      const b = testBlock(f, text, (gone) => { blocks = blocks.filter((x) => x !== gone); refresh(); });
      blocks.push(b);
      tests.append(b.el);
      b.mount?.();
    }
    file.value = '';
    refresh();
  });
  const allFields = () => [{ pointer: '/effects', el: effects, slot: effectsErr }, ...blocks.flatMap((b, i) => b.fields(i))];
  const clear = () => {
    formError.replaceChildren();
    for (const f of allFields()) { f.slot.textContent = ''; f.el.removeAttribute('aria-invalid'); }
  };
  submit.addEventListener('click', async () => {
    clear();
    const body = { tests: [], effects: 'auto' };
    for (const b of blocks) {
      const r = b.read();
      if (r.error) { b.slots.csv.textContent = `Cannot read ${b.file.name}: ${r.error.message}; remove it or choose another file.`; return; }
      body.tests.push(r.test);
    }
    if (effects.value === 'none') body.effects = [];
    else if (effects.value === 'list') body.effects = [...effectBoxes.querySelectorAll('input:checked')].map((x) => x.value);
    submit.disabled = true;
    status.textContent = 'Sending…';
    try {
      const c = await api.post('/calibrations', body);
      status.textContent = '';
      onStarted(String(c.id));
    } catch (e) {
      status.textContent = '';
      submit.disabled = false;
      if (e.network) { formError.append(h('p', {}, 'Could not reach the daemon; check that colonsim serve is running, then try again.')); return; }
      const rest = [];
      let first = null;
      const list = allFields();
      for (const x of e.errors || []) {
        const hit = fieldFor(list, x.pointer || '');
        if (!hit) { rest.push(x); continue; }
        hit.slot.textContent = hit.slot.textContent ? `${hit.slot.textContent}; ${x.message}` : x.message;
        hit.el.setAttribute('aria-invalid', 'true');
        first = first || hit.el;
      }
      if (rest.length || !first) {
        formError.append(h('p', {}, `The calibration was not accepted: ${e.message}.`));
        if (rest.length) formError.append(h('ul', {}, rest.map((x) => h('li', {}, x.message))));
      }
      first?.focus();
    }
  });
  return h('div', { 'data-testid': 'calibration-form' },
    h('div', { class: 'field' }, h('label', { for: 'cal-files' }, 'CSV files'), file, hint),
    tests,
    h('div', { class: 'row' }, h('span', { class: 'field-pair' }, h('label', { for: 'cal-effects' }, 'Effects'), effects, effectsErr), effectBoxes),
    effectsHint,
    h('div', { class: 'row' }, submit, status), formError);
}
