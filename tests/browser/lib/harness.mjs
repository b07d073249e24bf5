// Shared set-up for the browser tests: a real `colonsim serve` on 127.0.0.1 with a free port and
// a temporary database, and headless Debian Chromium through playwright-core. Everything is
// bounded in time and torn down on exit (daemon killed, temp dirs removed).
import { spawn, spawnSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, rmSync, existsSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);

export const CHROMIUM = '/usr/bin/chromium';
// The flags of issue 6, plus --disable-dev-shm-usage: containers often give /dev/shm only 64 MiB.
export const CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-dev-shm-usage'];

const cleanups = [];
let cleaned = false;
export function onExit(fn) { cleanups.push(fn); }
function runCleanups() {
  if (cleaned) return;
  cleaned = true;
  for (const f of cleanups.reverse()) { try { f(); } catch { /* best effort */ } }
}
process.on('exit', runCleanups);
for (const sig of ['SIGINT', 'SIGTERM']) process.on(sig, () => { runCleanups(); process.exit(130); });

/** Fails the whole test file after `seconds` (ctest's own timeout is 600 s). */
export function watchdog(seconds) {
  const t = setTimeout(() => {
    console.error(`browser test: watchdog fired after ${seconds} s`);
    runCleanups();
    process.exit(1);
  }, seconds * 1000);
  t.unref();
}

export function artifactsDir(testName) {
  const base = process.env.COLONSIM_ARTIFACTS || join(tmpdir(), 'colonsim-test-artifacts');
  const dir = join(base, 'browser', testName);
  mkdirSync(dir, { recursive: true });
  return dir;
}

function freePort() {
  return new Promise((resolve, reject) => {
    const s = createServer();
    s.unref();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/** Polls fn() until it returns a truthy value or `timeoutMs` passes (then throws with `what`). */
export async function waitFor(fn, { timeoutMs = 30000, intervalMs = 200, what = 'condition' } = {}) {
  const end = Date.now() + timeoutMs;
  let last;
  while (Date.now() < end) {
    try {
      const v = await fn();
      if (v) return v;
    } catch (e) { last = e; }
    await sleep(intervalMs);
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}${last ? ` (last error: ${last.message})` : ''}`);
}

/**
 * `colonsim serve --help`: the tests need its test-only runner (jobs finish fast) and
 * --static-dir (the page under test is this checkout's web_static/). A binary without them
 * fails the suite rather than testing the compiled-in dashboard or the real solver.
 */
function serveHelp(bin) {
  const help = spawnSync(bin, ['serve', '--help'], { encoding: 'utf8', timeout: 20000 });
  return `${help.stdout || ''}${help.stderr || ''}`;
}
function requireFlag(help, flag) {
  if (!new RegExp(`${flag}\\b`).test(help)) throw new Error(`colonsim serve --help does not offer ${flag}`);
}
function fastRunnerArgs(help) {
  requireFlag(help, '--fake-runner');
  return ['--fake-runner'];
}
/** Serves this checkout's web_static/, so the page under test is the one in the tree. */
function staticDirArgs(help) {
  requireFlag(help, '--static-dir');
  return ['--static-dir', WEB_STATIC];
}
export const WEB_STATIC = join(dirname(fileURLToPath(import.meta.url)), '..', '..', '..', 'web_static');

/** Starts `<bin> serve` on a free loopback port with a temp db; resolves once /api/v1/health answers. */
export async function startDaemon(bin, { extraArgs = [], timeoutMs = 30000, fast = true } = {}) {
  if (!bin || !existsSync(bin)) throw new Error(`colonsim binary not found: ${bin} (pass it as argv[2])`);
  const dir = mkdtempSync(join(tmpdir(), 'colonsim-browser-'));
  onExit(() => rmSync(dir, { recursive: true, force: true }));
  const port = await freePort();
  const help = serveHelp(bin);
  const fastArgs = fast ? fastRunnerArgs(help) : [];
  const args = ['serve', '--host', '127.0.0.1', '--port', String(port), '--db', join(dir, 'colonsim.db'),
    ...staticDirArgs(help), ...fastArgs, ...extraArgs];
  const base = `http://127.0.0.1:${port}`;
  let log = '';
  let proc = null;
  let exited = null;
  const keep = (b) => { log += b.toString(); if (log.length > 200000) log = log.slice(-100000); };
  onExit(() => { if (proc && !exited) proc.kill('SIGKILL'); });
  /** Spawns the daemon and waits for /api/v1/health. */
  async function launch() {
    exited = null;
    const p = spawn(bin, args, { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, OMP_NUM_THREADS: '1' } });
    proc = p;
    p.stdout.on('data', keep);
    p.stderr.on('data', keep);
    p.on('exit', (code, sig) => { if (proc === p) exited = { code, sig }; });
    try {
      await waitFor(async () => {
        if (exited) throw new Error(`daemon exited early (${JSON.stringify(exited)}):\n${log}`);
        const r = await fetch(`${base}/api/v1/health`, { signal: AbortSignal.timeout(2000) });
        return r.ok;
      }, { timeoutMs, what: `colonsim serve on ${base}` });
    } catch (e) {
      if (!exited) p.kill('SIGKILL');
      throw new Error(`${e.message}\n--- daemon log ---\n${log.slice(-4000)}`);
    }
  }
  async function stop() {
    if (!proc || exited) return exited;
    proc.kill('SIGTERM');
    const end = Date.now() + 5000;
    while (!exited && Date.now() < end) await sleep(50);
    if (!exited) proc.kill('SIGKILL');
    while (!exited) await sleep(50);
    return exited;
  }
  await launch();
  console.log(`# daemon: ${bin} ${args.join(' ')}`);
  return {
    base, args,
    /** True when jobs run the service's synthetic runner instead of the solver. */
    fakeRunner: fastArgs.length > 0,
    log: () => log,
    /** SIGTERM, then SIGKILL after 5 s. */
    stop,
    /** Starts the daemon again on the same port and database (after stop()). */
    async restart() {
      if (proc && !exited) await stop();
      await launch();
    },
  };
}

/** JSON API call against the daemon; returns {status, body, headers}. */
export async function api(base, method, path, body) {
  const r = await fetch(`${base}/api/v1${path}`, {
    method,
    headers: body === undefined ? {} : { 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
    signal: AbortSignal.timeout(10000),
  });
  const text = await r.text();
  let parsed = null;
  try { parsed = text ? JSON.parse(text) : null; } catch { parsed = text; }
  return { status: r.status, body: parsed, headers: r.headers };
}

/** Headless Chromium with an empty user data dir. Returns {context, page, close}. */
export async function launchBrowser({ width = 1280, height = 900 } = {}) {
  if (!existsSync(CHROMIUM)) throw new Error(`${CHROMIUM} missing: run deploy/install-deps.sh (apt chromium)`);
  const { chromium } = require('playwright-core');
  const userDir = mkdtempSync(join(tmpdir(), 'colonsim-chromium-'));
  onExit(() => rmSync(userDir, { recursive: true, force: true }));
  const context = await chromium.launchPersistentContext(userDir, {
    executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS,
    viewport: { width, height }, timeout: 60000,
  });
  context.setDefaultTimeout(20000);
  const page = context.pages()[0] || (await context.newPage());
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`pageerror: ${e.message}`));
  let closed = false;
  const close = async () => { if (!closed) { closed = true; await context.close().catch(() => {}); } };
  onExit(() => { if (!closed) { try { context.browser()?.close(); } catch { /* exiting */ } } });
  return { context, page, consoleErrors, close };
}

/** Number of strongly coloured pixels in the canvases under `selector` (grid and axes are grey). */
export async function colouredPixels(page, selector) {
  return page.evaluate((sel) => {
    let n = 0;
    for (const c of document.querySelectorAll(`${sel} canvas`)) {
      if (!c.width || !c.height) continue;
      const tmp = document.createElement('canvas');
      tmp.width = c.width;
      tmp.height = c.height;
      const ctx = tmp.getContext('2d');
      ctx.drawImage(c, 0, 0);
      const d = ctx.getImageData(0, 0, c.width, c.height).data;
      for (let i = 0; i < d.length; i += 4) {
        const mx = Math.max(d[i], d[i + 1], d[i + 2]), mn = Math.min(d[i], d[i + 1], d[i + 2]);
        if (d[i + 3] > 128 && mx - mn > 60) n++;
      }
    }
    return n;
  }, selector);
}

/** Every form control on the page has a label (label[for], wrapping label, aria-label or -labelledby). */
export async function unlabelledControls(page) {
  return page.evaluate(() => [...document.querySelectorAll('input, select, textarea, button')]
    .filter((el) => el.type !== 'hidden' && !el.closest('[hidden]'))
    .filter((el) => !((el.labels && el.labels.length) || el.getAttribute('aria-label') || el.getAttribute('aria-labelledby')
      || (el.tagName === 'BUTTON' && el.textContent.trim())))
    .map((el) => el.outerHTML.slice(0, 120)));
}

/** Trimmed text of the first element a locator matches, '' when it matches none. */
export const textOf = async (loc) => ((await loc.count()) ? (await loc.first().innerText()).trim() : '');
