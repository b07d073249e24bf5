// REST client for /api/v1 (docs/api.md). Errors carry the problem+json body.
import { backoffMs } from './util.js';

export const BASE = '/api/v1';

export class ApiError extends Error {
  constructor(status, problem) {
    super((problem && (problem.detail || problem.title)) || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || {};
    this.errors = Array.isArray(this.problem.errors) ? this.problem.errors : [];
  }
}

/** The daemon did not answer (fetch rejected: stopped, restarting, network down); status 0. */
export class NetworkError extends Error {
  constructor(cause) {
    super('could not reach the daemon');
    this.status = 0;
    this.network = true;
    this.problem = {};
    this.errors = [];
    this.cause = cause;
  }
}

async function request(method, path, body) {
  const init = { method, headers: { Accept: 'application/json, application/problem+json' } };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let res, text;
  try {
    res = await fetch(BASE + path, init);
    text = await res.text();
  } catch (e) {
    // fetch rejects with a TypeError only when no HTTP answer arrived.
    if (e instanceof TypeError) throw new NetworkError(e);
    throw e;
  }
  let data = null;
  if (text) { try { data = JSON.parse(text); } catch { data = { detail: text }; } }
  if (!res.ok) throw new ApiError(res.status, data);
  return data;
}

export const get = (path) => request('GET', path);
export const post = (path, body) => request('POST', path, body);

/** The list inside a collection response, whatever its member is called. */
export function items(data, key) {
  if (Array.isArray(data)) return data;
  if (!data) return [];
  for (const k of [key, 'items', 'data', 'results']) if (k && Array.isArray(data[k])) return data[k];
  return [];
}

export const listJobs = (q = {}) => {
  const p = new URLSearchParams();
  for (const [k, v] of Object.entries(q)) if (v !== undefined && v !== null && v !== '') p.set(k, v);
  const s = p.toString();
  return get(`/jobs${s ? `?${s}` : ''}`);
};
export const getJob = (id) => get(`/jobs/${encodeURIComponent(id)}`);
export const submitJob = (spec) => post('/jobs', spec);
export const cancelJob = (id) => post(`/jobs/${encodeURIComponent(id)}/cancel`);
export const jobPart = (id, part, q = '') => get(`/jobs/${encodeURIComponent(id)}/${part}${q}`);
export const startStudy = (body) => post('/studies', body);
export const getStudy = (id) => get(`/studies/${encodeURIComponent(id)}`);
export const getStudyTable = (id) => get(`/studies/${encodeURIComponent(id)}/table`);
export const cancelStudy = (id) => post(`/studies/${encodeURIComponent(id)}/cancel`);
/** One page of GET /studies (newest first): {studies, next_page_token}. */
export const listStudies = (q = {}) => {
  const p = new URLSearchParams();
  for (const [k, v] of Object.entries(q)) if (v !== undefined && v !== null && v !== '') p.set(k, v);
  const s = p.toString();
  return get(`/studies${s ? `?${s}` : ''}`);
};
export const getCalibration = (id) => get(`/calibrations/${encodeURIComponent(id)}`);

function query(q = {}) {
  const p = new URLSearchParams();
  for (const [k, v] of Object.entries(q)) if (v !== undefined && v !== null && v !== '') p.set(k, v);
  const s = p.toString();
  return s ? `?${s}` : '';
}

/** Whether an error means "this daemon has no such route" (an older daemon): 404 or 405. */
const noRoute = (e) => e instanceof ApiError && (e.status === 404 || e.status === 405);

/**
 * One page of calibrations, newest first: {calibrations, next_page_token, fallback}.
 * q: {state, page_size, page_token}. GET /calibrations gives summaries (selected_effect,
 * error_before_pa, error_after_pa, …). A daemon without that route (404/405) is asked GET /jobs
 * instead and its calibration-kind jobs are kept (fallback: true; no report numbers then).
 */
export async function listCalibrations(q = {}) {
  try {
    const data = await get(`/calibrations${query(q)}`);
    return { calibrations: items(data, 'calibrations'), next_page_token: data?.next_page_token ?? null, fallback: false };
  } catch (e) {
    if (!noRoute(e)) throw e;
  }
  const data = await get(`/jobs${query(q)}`);
  return {
    calibrations: items(data, 'jobs').filter((j) => j.kind === 'calibration'),
    next_page_token: data?.next_page_token ?? data?.next_token ?? null,
    fallback: true,
  };
}

/**
 * Succeeded calibrations, newest first: every page of GET /calibrations?state=succeeded up to
 * `cap` entries (a daemon without the route: its GET /jobs pages, filtered). [] when the daemon
 * cannot be asked; what was read before a failure is kept.
 */
export async function listFinishedCalibrations({ cap = 500 } = {}) {
  const out = [];
  let token;
  try {
    for (let i = 0; i < 50 && out.length < cap; i++) {
      const page = await listCalibrations({ state: 'succeeded', page_size: 100, page_token: token });
      for (const c of page.calibrations) if (!out.some((x) => String(x.id) === String(c.id))) out.push(c);
      token = page.next_page_token;
      if (!token) break;
    }
  } catch { /* keep what was read */ }
  return out.slice(0, cap);
}

/**
 * Follows a job's SSE stream. onUpdate receives partial job objects ({state, progress}).
 * Returns a close function. Falls back to polling GET /jobs/{id} when the stream fails
 * (e.g. 503 above the server's SSE cap). onConnection({ok, failures, retryMs}) is called after
 * each failed poll (consecutive count; polls back off from pollMs to maxPollMs) and once when a
 * poll succeeds again. While polling, the stream is reopened as soon as a poll succeeds after
 * failures (the daemon is back) and otherwise every sseRetryMs (the cap may have freed a slot).
 */
export function followJob(id, onUpdate, { pollMs = 1500, maxPollMs = 15000, sseRetryMs = 30000, onConnection = () => {} } = {}) {
  let closed = false;
  let es = null;
  let timer = null;
  let failures = 0;
  const stop = () => {
    closed = true;
    if (es) es.close();
    if (timer) clearTimeout(timer);
  };
  const finalState = (s) => s && !['queued', 'running'].includes(s);
  const handle = (ev) => {
    let d;
    try { d = JSON.parse(ev.data); } catch { return; }
    const upd = normaliseEvent(d, ev.type);
    onUpdate(upd);
    if (finalState(upd.state)) stop();
  };
  let sseOpenedAt = 0;
  const poll = async () => {
    if (closed) return;
    let wait = pollMs;
    try {
      const j = await getJob(id);
      if (closed) return;
      const recovered = failures > 0;
      if (recovered) { failures = 0; onConnection({ ok: true, failures: 0, retryMs: 0 }); }
      onUpdate(j);
      if (finalState(j.state)) { stop(); return; }
      if (recovered || Date.now() - sseOpenedAt >= sseRetryMs) { openStream(); return; }
    } catch (e) {
      if (closed) return;
      failures += 1;
      wait = backoffMs(failures, pollMs, maxPollMs);
      onConnection({ ok: false, failures, retryMs: wait, error: e });
    }
    timer = setTimeout(poll, wait);
  };
  const openStream = () => {
    sseOpenedAt = Date.now();
    try {
      es = new EventSource(`${BASE}/jobs/${encodeURIComponent(id)}/events`);
    } catch {
      es = null;
      timer = setTimeout(poll, pollMs);
      return;
    }
    for (const t of ['message', 'progress', 'state', 'done', 'end', 'final', 'queued', 'running', 'succeeded', 'failed', 'cancelled']) {
      es.addEventListener(t, handle);
    }
    es.onerror = () => {
      if (closed) return;
      es.close();
      es = null;
      poll();
    };
  };
  openStream();
  return stop;
}

/** SSE data -> {state?, progress?, error?}. Accepts {state, progress:{…}} or flat progress fields. */
export function normaliseEvent(d, type) {
  const out = {};
  if (d.state) out.state = d.state;
  else if (['succeeded', 'failed', 'cancelled', 'running', 'queued'].includes(type)) out.state = type;
  if (d.progress && typeof d.progress === 'object') out.progress = d.progress;
  else if (typeof d.fraction === 'number') {
    out.progress = { fraction: d.fraction, sim_time_s: d.sim_time_s, step: d.step, eta_s: d.eta_s };
  }
  if (d.error) out.error = d.error;
  return out;
}
