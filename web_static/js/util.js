// Small DOM and formatting helpers.

/** h('div', {class: 'x', onclick: f}, child, ...) -> Element. Strings become text nodes. */
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on') && typeof v === 'function') el.addEventListener(k.slice(2), v);
    else if (k === 'class') el.className = v;
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (k in el && typeof v !== 'string') el[k] = v;
    else el.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

/** Fixed-decimal number, or an en dash for missing values. */
export function fmt(v, digits = 2) {
  if (v === undefined || v === null || Number.isNaN(v)) return '–';
  if (typeof v !== 'number') return String(v);
  if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e6)) return v.toExponential(digits);
  return v.toFixed(digits);
}

/** Signed fixed-decimal number (+0.37, −1.67), minus as U+2212. */
export function fmtSigned(v, digits = 2) {
  if (v === undefined || v === null || Number.isNaN(v)) return '–';
  const s = Math.abs(v).toFixed(digits);
  if (Number(s) === 0) return s;
  return (v > 0 ? '+' : '\u2212') + s;
}

/** An RFC 3339 timestamp as its UTC date "2026-12-17" ('' when missing or not a timestamp). */
export function isoDate(ts) {
  return typeof ts === 'string' && /^\d{4}-\d{2}-\d{2}/.test(ts) ? ts.slice(0, 10) : '';
}

/** An RFC 3339 timestamp as "2026-12-17 19:32 UTC" ('' when missing or not a timestamp). */
export function isoMinute(ts) {
  const d = typeof ts === 'string' ? new Date(ts) : null;
  if (!d || Number.isNaN(d.getTime())) return '';
  return `${d.toISOString().slice(0, 16).replace('T', ' ')} UTC`;
}

/** Seconds as "12 s", "3 min 4 s", "1 h 2 min". */
export function fmtDuration(s) {
  if (s === undefined || s === null || !Number.isFinite(s) || s < 0) return '–';
  const r = Math.round(s);  // whole seconds first, so that 119.6 s reads "2 min 0 s"
  if (r < 60) return `${r} s`;
  if (r < 3600) return `${Math.floor(r / 60)} min ${r % 60} s`;
  const m = Math.round(r / 60);
  return `${Math.floor(m / 60)} h ${m % 60} min`;
}

/**
 * Text of a number field -> number, undefined when empty, NaN when it is not a number.
 * A decimal comma is accepted ("0,8" -> 0.8); "0.3e", "1,2,3" and "Infinity" are not numbers.
 */
export function parseNumber(text) {
  const t = String(text ?? '').trim();
  if (t === '') return undefined;
  const dot = /^[+-]?\d+,\d+(e[+-]?\d+)?$/i.test(t) ? t.replace(',', '.') : t;
  if (!/^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/i.test(dot)) return NaN;
  return Number(dot);
}

/** Value of a numeric <input>: parseNumber of its text, NaN when the browser flags bad input. */
export function inputNumber(input) {
  if (input.validity && input.validity.badInput) return NaN;
  return parseNumber(input.value);
}

/** Back-off delay after `failures` consecutive failures: base × 2^(failures − 1), capped. */
export function backoffMs(failures, baseMs = 2000, maxMs = 30000) {
  return Math.min(maxMs, baseMs * 2 ** Math.max(0, failures - 1));
}

export function stateBadge(state) {
  return h('span', { class: `state state-${state}`, 'data-state': state }, state || 'unknown');
}

export const ACTIVE = new Set(['queued', 'running']);

/** Progress bar with ETA; update with setProgress. */
export function progressEl(job) {
  const bar = h('progress', { max: 1, value: 0 });
  const eta = h('span', { class: 'eta' });
  const el = h('div', { class: 'progress', 'data-testid': 'job-progress', role: 'group' }, bar, eta);
  setProgress(el, job);
  return el;
}

export function setProgress(el, job) {
  const bar = el.querySelector('progress');
  const eta = el.querySelector('.eta');
  const p = job.progress || {};
  let f = typeof p.fraction === 'number' ? p.fraction : 0;
  if (job.state === 'succeeded') f = 1;
  f = Math.max(0, Math.min(1, f));
  bar.value = f;
  const pct = `${Math.round(f * 100)} %`;
  bar.setAttribute('aria-label', `progress of job ${job.id ?? ''}: ${pct}`);
  el.dataset.fraction = String(f);
  el.dataset.state = job.state || '';
  let text = pct;
  if (job.state === 'running') {
    if (typeof p.sim_time_s === 'number') text += ` · t = ${p.sim_time_s.toFixed(3)} s`;
    text += ` · ETA ${typeof p.eta_s === 'number' ? fmtDuration(p.eta_s) : '–'}`;
  } else if (job.state === 'queued') text = 'queued';
  else if (job.state) text = `${pct} · ${job.state}`;
  eta.textContent = text;
}

/** Where a job's own view is: simulations at #/jobs/{id}, calibrations at #/calibrations/{id}. */
export function jobHref(job) {
  return `#/${job.kind === 'calibration' ? 'calibrations' : 'jobs'}/${encodeURIComponent(job.id)}`;
}

/** Describes a job spec in one line: "UTC · β 30° · he2019 · coarse". */
export function specLine(spec = {}, kind) {
  if (kind === 'calibration') {
    const n = Array.isArray(spec.tests) ? spec.tests.length : 0;
    const eff = Array.isArray(spec.effects) ? (spec.effects.join(', ') || 'base only') : (spec.effects || 'auto');
    return `calibration · ${n} test${n === 1 ? '' : 's'} · effects ${eff}`;
  }
  const scope = typeof spec.scope === 'string' ? spec.scope : spec.scope ? `⌀ ${fmt(spec.scope.diameter_mm, 1)} mm` : '?';
  const mat = typeof spec.material === 'string' ? spec.material : spec.material ? 'custom material' : '?';
  const mesh = typeof spec.mesh === 'string' ? spec.mesh : spec.mesh?.element_size_mm ? `h ${spec.mesh.element_size_mm} mm` : 'default';
  const beta = typeof spec.beta_deg === 'number' ? `β ${fmt(spec.beta_deg, 0)}°` : '';
  // A non-default stable-step fraction (e.g. a study replica) tells otherwise equal jobs apart.
  const dts = spec.numerics?.dt_safety;
  const step = typeof dts === 'number' && Math.abs(dts - 0.8) > 1e-9 ? `dt_safety ${fmt(dts, 3)}` : '';
  return [scope, beta, mat, mesh, step].filter(Boolean).join(' · ');
}

/** Removes every child, closing anything registered with onCleanup by the previous view. */
let cleanups = [];
export function onCleanup(fn) { cleanups.push(fn); }
export function runCleanups() {
  const c = cleanups;
  cleanups = [];
  for (const f of c) { try { f(); } catch (e) { console.error(e); } }
}

/** {alive}: false once the current view has been left (guards timers set after an await). */
export function viewToken() {
  const t = { alive: true };
  onCleanup(() => { t.alive = false; });
  return t;
}
