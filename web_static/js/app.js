// Hash router: #/ (form + job list), #/jobs/{id}, #/studies, #/studies/{id},
// #/calibrations, #/calibrations/{id}, #/compare?jobs=a,b[&ref=a].
import { runCleanups, h } from './util.js';
import { get } from './api.js';
import { renderHome } from './views/jobs.js';
import { renderJob } from './views/job.js';
import { renderStudies, renderStudy } from './views/study.js';
import { renderCalibrations, renderCalibration } from './views/calibration.js';
import { renderCompare } from './views/compare.js';

const routes = [
  [/^#?\/?$/, (m, el, q) => renderHome(el, q)],
  [/^#\/jobs\/?$/, (m, el, q) => renderHome(el, q)],
  [/^#\/jobs\/([^/]+)$/, (m, el) => renderJob(el, decodeURIComponent(m[1]))],
  [/^#\/studies\/?$/, (m, el) => renderStudies(el)],
  [/^#\/studies\/([^/]+)$/, (m, el) => renderStudy(el, decodeURIComponent(m[1]))],
  [/^#\/calibrations\/?$/, (m, el) => renderCalibrations(el)],
  [/^#\/calibrations\/([^/]+)$/, (m, el) => renderCalibration(el, decodeURIComponent(m[1]))],
  [/^#\/compare\/?$/, (m, el, q) => renderCompare(el, q)],
];

async function route() {
  runCleanups();
  const main = document.getElementById('main');
  main.replaceChildren();
  const [hash, query = ''] = (location.hash || '#/').split('?');
  for (const a of document.querySelectorAll('.top nav a')) {
    const target = a.getAttribute('href');
    const active = target === '#/' ? /^#\/?(jobs.*)?$/.test(hash) : hash.startsWith(target);
    if (active) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  }
  for (const [re, fn] of routes) {
    const m = hash.match(re);
    if (m) {
      try {
        await fn(m, main, new URLSearchParams(query));
      } catch (e) {
        console.error(e);
        main.append(h('div', { class: 'error-box', role: 'alert' }, `Could not show this page: ${e.message}`));
      }
      return;
    }
  }
  main.append(h('h1', {}, 'Not found'), h('p', {}, h('a', { href: '#/' }, 'Back to the jobs')));
}

const HEALTH_MS = 10000;
let healthTimer = null;
let version = null;

/** Header badge from GET /health, re-checked every HEALTH_MS (data-health = ok | down). */
async function health() {
  clearTimeout(healthTimer);
  const el = document.getElementById('health');
  try {
    if (!version) version = await get('/version').catch(() => null);
    await get('/health');
    el.textContent = `daemon ok${version && version.version ? ` · ${version.version}` : ''}`;
    el.dataset.health = 'ok';
  } catch (e) {
    el.textContent = e.network ? 'daemon unreachable, retrying' : `daemon unhealthy: ${e.message}`;
    el.dataset.health = 'down';
  }
  healthTimer = setTimeout(health, HEALTH_MS);
}
window.addEventListener('online', health);

window.addEventListener('hashchange', () => {
  route();
  document.getElementById('main').focus({ preventScroll: true });
});
route();
health();
