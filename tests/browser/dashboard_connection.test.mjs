// Losing the daemon is visible and recoverable: with the daemon stopped, the header badge turns to
// "unreachable" (re-checked every 10 s), the job view shows "connection lost, retrying", the study
// view keeps its last content under a temporary warning, and the job form says it could not reach
// the daemon (not "the server refused the job"). After a restart on the same port and database
// everything recovers without a reload, and the job view reopens its event stream. Then "Cancel
// study" cancels the study (POST /studies/{id}/cancel) and is disabled once it has finished.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor, textOf } from './lib/harness.mjs';

watchdog(400);
const bin = process.argv[2];
const art = artifactsDir('connection');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const text = textOf;

test('the dashboard shows a lost daemon and recovers when it is back', async () => {
  daemon = await startDaemon(bin, { extraArgs: ['--workers', '2', '--threads-per-job', '1', '--shutdown-grace-s', '0'] });
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { context, page } = browser;
  // Long jobs, so that both are still active across the outage (the synthetic runner takes 2 s of
  // wall time per simulated s; the real solver is far slower).
  const job = await api(daemon.base, 'POST', '/jobs', { scope: 'SDC', beta_deg: 0, material: 'he2019', mesh: 'coarse', end_time_s: 60 });
  assert.equal(job.status, 202, JSON.stringify(job.body));
  const study = await api(daemon.base, 'POST', '/studies', { preset: 'he2019-table1', mesh: 'coarse', end_time_s: 60 });
  assert.equal(study.status, 202, JSON.stringify(study.body));
  const jid = job.body.id;
  const sid = study.body.id;

  // Every EventSource request of the job view, to see the stream reopened after the outage.
  const streamOpens = [];
  page.on('request', (r) => { if (r.url().includes(`/jobs/${jid}/events`)) streamOpens.push(r.url()); });
  await page.goto(`${daemon.base}/#/jobs/${jid}`);
  await page.getByTestId('job-progress').waitFor();
  const health = page.locator('#health');
  await waitFor(async () => (await text(health)).startsWith('daemon ok'), { timeoutMs: 10000, what: 'health badge ok' });
  const studyPage = await context.newPage();
  await studyPage.goto(`${daemon.base}/#/studies/${sid}`);
  const rows = studyPage.locator('[data-testid=job-list] tr[data-job-id]');
  await waitFor(async () => (await rows.count()) === 9, { timeoutMs: 20000, what: '9 study rows' });
  const formPage = await context.newPage();
  await formPage.goto(`${daemon.base}/`);
  await formPage.getByTestId('job-form').waitFor();

  const opensBeforeOutage = streamOpens.length;
  await daemon.stop();
  const t0 = Date.now();

  // Job view: a visible notice from the follower's failed polls.
  const notice = page.getByTestId('connection-notice');
  await waitFor(async () => /connection to the daemon lost, retrying/i.test(await text(notice)),
    { timeoutMs: 20000, what: 'the job view\'s "connection lost" notice' });
  // Header badge: re-checked periodically, not only at load.
  await waitFor(async () => /unreachable/.test(await text(health)), { timeoutMs: 15000, what: 'the health badge to show the daemon unreachable' });
  assert.equal(await health.getAttribute('data-health'), 'down');
  console.log(`# outage visible after ${Date.now() - t0} ms`);
  await page.screenshot({ path: join(art, 'job-connection-lost.png'), fullPage: true });

  // Study view: keeps its rows, shows a temporary warning, no final error.
  const warning = studyPage.getByTestId('refresh-warning');
  await waitFor(async () => /connection to the daemon lost/i.test(await text(warning)), { timeoutMs: 20000, what: 'the study view\'s warning' });
  assert.equal(await rows.count(), 9, 'the study view dropped its content');
  assert.equal(await studyPage.locator('main .error-box').count(), 0, 'the study view gave up with an error');
  await studyPage.screenshot({ path: join(art, 'study-connection-lost.png'), fullPage: true });

  // Form: a network failure is not an API refusal.
  await formPage.getByTestId('job-form').getByRole('button', { name: 'Submit job' }).click();
  const formError = formPage.locator('#form-error');
  await formError.filter({ hasText: /\S/ }).waitFor({ timeout: 10000 });
  assert.match(await text(formError), /could not reach the daemon/i);
  assert.doesNotMatch(await text(formError), /refused|Failed to fetch/);

  await daemon.restart();
  await waitFor(async () => (await text(notice)) === '', { timeoutMs: 30000, what: 'the job view\'s notice to clear' });
  // The follower goes back to the event stream once a poll succeeds, not polling for good.
  await waitFor(async () => streamOpens.length > opensBeforeOutage, { timeoutMs: 10000, what: 'the job view to reopen its event stream' });
  await waitFor(async () => (await text(warning)) === '', { timeoutMs: 30000, what: 'the study view\'s warning to clear' });
  await waitFor(async () => (await text(health)).startsWith('daemon ok'), { timeoutMs: 15000, what: 'health badge ok again' });
  assert.equal(await rows.count(), 9);

  // Cancel study: enabled while active; cancels every job; disabled once finished.
  const cancel = studyPage.getByTestId('cancel-study');
  await waitFor(async () => !(await cancel.isDisabled()), { timeoutMs: 10000, what: 'Cancel study enabled' });
  const posted = studyPage.waitForRequest((r) => r.method() === 'POST' && r.url().endsWith(`/api/v1/studies/${sid}/cancel`));
  await cancel.click();
  await posted;
  await waitFor(async () => (await api(daemon.base, 'GET', `/studies/${sid}`)).body.state === 'cancelled',
    { timeoutMs: 30000, what: 'the study to be cancelled' });
  await waitFor(async () => (await rows.evaluateAll((trs) => trs.every((tr) => tr.dataset.state === 'cancelled'))),
    { timeoutMs: 20000, what: 'every study row cancelled' });
  await waitFor(async () => cancel.isDisabled(), { timeoutMs: 10000, what: 'Cancel study disabled after the end' });
  // A finished study opened afresh: the button is there, disabled.
  await studyPage.reload();
  await waitFor(async () => (await rows.count()) === 9, { timeoutMs: 20000, what: 'rows after reload' });
  assert.equal(await cancel.isDisabled(), true, 'Cancel study enabled on a finished study');
  await studyPage.screenshot({ path: join(art, 'study-cancelled.png'), fullPage: true });
  await api(daemon.base, 'POST', `/jobs/${jid}/cancel`);
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource|ERR_CONNECTION_REFUSED/.test(m)), [], 'console errors');
});
