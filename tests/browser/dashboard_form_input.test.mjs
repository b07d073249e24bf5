// What the forms do with input the API never sees or refuses: a number field that does not parse
// ("0.3e") is refused at its field and nothing is sent; a decimal comma ("0,8") is sent as 0.8;
// motion-profile errors name the textarea line, blank lines counted, also for the server's
// /motion/N/... pointers; "Fix the N highlighted fields" instead of the HTTP title; a network
// failure says the daemon could not be reached. The study starter puts its errors beside its
// inputs (form-error style, aria-invalid), without raw JSON pointers.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, waitFor } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('form_input');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

const text = async (loc) => (await loc.innerText()).trim();

test('job form: bad numbers, decimal comma, motion lines, error summary, network failure', async () => {
  daemon = await startDaemon(bin);
  browser = await launchBrowser({ width: 1280, height: 900 });
  const { page } = browser;
  const posts = [];
  page.on('request', (r) => { if (r.method() === 'POST') posts.push({ url: r.url(), body: r.postData() }); });
  await page.goto(`${daemon.base}/`);
  const form = page.getByTestId('job-form');
  await form.waitFor();
  const submit = form.getByRole('button', { name: 'Submit job' });
  const formError = page.locator('#form-error');
  await form.getByLabel('Mesh').selectOption('coarse');
  await page.locator('#advanced summary').click();

  // "0.3e" in friction: "not a number" at the field, nothing sent.
  await page.locator('#f-friction').fill('0.3e');
  await submit.click();
  const fricErr = page.locator('#f-friction-error');
  await fricErr.filter({ hasText: /\S/ }).waitFor({ timeout: 5000 });
  assert.equal(await text(fricErr), 'not a number');
  assert.equal(await page.locator('#f-friction').getAttribute('aria-invalid'), 'true');
  assert.equal(await text(formError), 'Fix the 1 highlighted field.');
  await page.waitForTimeout(300);
  assert.deepEqual(posts, [], 'a form with a bad number was sent');
  await page.screenshot({ path: join(art, 'not-a-number.png'), fullPage: true });

  // Two bad numbers: both fields, one summary line.
  await page.locator('#f-end_time_s').fill('1..2');
  await submit.click();
  await page.locator('#f-end_time_s-error').filter({ hasText: 'not a number' }).waitFor({ timeout: 5000 });
  assert.equal(await text(formError), 'Fix the 2 highlighted fields.');
  assert.deepEqual(posts, []);

  // Decimal comma: "0,8" is sent as 0.8 (not 8, not dropped).
  await page.locator('#f-friction').fill('0,8');
  await page.locator('#f-end_time_s').fill('0,2');
  const posted = page.waitForRequest((r) => r.method() === 'POST' && r.url().endsWith('/api/v1/jobs'));
  await submit.click();
  const body = JSON.parse((await posted).postData());
  assert.equal(body.contact.friction, 0.8);
  assert.equal(body.end_time_s, 0.2);
  await page.locator('#form-status a[data-job-id]').waitFor({ timeout: 10000 });
  assert.equal(await text(fricErr), '');
  assert.equal(await page.locator('#f-friction').getAttribute('aria-invalid'), null);

  // Motion: a client-side error names the textarea line, blank lines counted.
  const motion = page.locator('#f-motion');
  const motionErr = page.locator('#f-motion-error');
  await motion.fill('0, 600\n\nabc');
  await submit.click();
  await motionErr.filter({ hasText: /\S/ }).waitFor({ timeout: 5000 });
  assert.match(await text(motionErr), /^line 3: /);

  // Motion: the server's /motion/2/t_s (third point) is line 5 of the textarea.
  const n = posts.length;
  await motion.fill('0, 600\n\n0.3, 600\n\n0.2, 0');
  await submit.click();
  await waitFor(async () => /^line 5: /.test(await text(motionErr)), { timeoutMs: 10000, what: 'the server motion error on line 5' });
  assert.equal(posts.length, n + 1, 'the motion profile was not sent');
  const direct = await api(daemon.base, 'POST', '/jobs', { ...JSON.parse(posts[n].body) });
  assert.equal(direct.status, 422);
  assert.equal(direct.body.errors[0].pointer, '/motion/2/t_s');
  assert.equal(await text(motionErr), `line 5: ${direct.body.errors[0].message}`);
  // Every error is at its field: no HTTP title above Submit.
  assert.equal(await text(formError), 'Fix the 1 highlighted field.');
  assert.doesNotMatch(await text(formError), /Unprocessable/);
  await page.screenshot({ path: join(art, 'motion-line.png'), fullPage: true });

  // A network failure is not an API refusal.
  await motion.fill('');
  await page.route('**/api/v1/jobs', (r) => (r.request().method() === 'POST' ? r.abort('connectionrefused') : r.continue()));
  await submit.click();
  await formError.filter({ hasText: /\S/ }).waitFor({ timeout: 5000 });
  assert.match(await text(formError), /could not reach the daemon/i);
  assert.doesNotMatch(await text(formError), /refused|Failed to fetch/);
  await page.unroute('**/api/v1/jobs');
});

test('study starter: errors beside the input, no raw pointers, network failure', async () => {
  const { page } = browser;
  const posts = [];
  page.on('request', (r) => { if (r.method() === 'POST' && r.url().endsWith('/api/v1/studies')) posts.push(r.postData()); });
  await page.goto(`${daemon.base}/#/studies`);
  const start = page.getByTestId('start-study');
  await start.waitFor();
  const mu = page.locator('#study-friction');
  const muErr = page.locator('#study-friction-error');

  await mu.fill('x');
  await start.click();
  await muErr.filter({ hasText: /\S/ }).waitFor({ timeout: 5000 });
  assert.equal(await text(muErr), 'not a number');
  assert.equal(await mu.getAttribute('aria-invalid'), 'true');
  assert.deepEqual(posts, [], 'a bad friction was sent');

  // The server refuses μ = 5 at /contact/friction: shown beside μ, red, without the pointer.
  await mu.fill('5');
  await start.click();
  await waitFor(async () => /between/.test(await text(muErr)), { timeoutMs: 10000, what: 'the server error beside μ' });
  assert.equal(posts.length, 1);
  assert.doesNotMatch(await text(muErr), /\/contact/);
  assert.equal(await mu.getAttribute('aria-invalid'), 'true');
  const colour = await muErr.evaluate((e) => getComputedStyle(e).color);
  assert.equal(colour, 'rgb(207, 34, 46)', 'study error not in the form-error colour');
  assert.equal(await page.locator('#study-status').innerText(), '', 'error also in the grey status line');
  await page.screenshot({ path: join(art, 'study-error.png'), fullPage: true });

  // Network failure.
  await mu.fill('');
  await page.route('**/api/v1/studies', (r) => (r.request().method() === 'POST' ? r.abort('connectionrefused') : r.continue()));
  await start.click();
  const err = page.locator('#study-error');
  await err.filter({ hasText: /\S/ }).waitFor({ timeout: 5000 });
  assert.match(await text(err), /could not reach the daemon/i);
  assert.equal(await mu.getAttribute('aria-invalid'), null, 'stale aria-invalid');
  await page.unroute('**/api/v1/studies');
  const list = await api(daemon.base, 'GET', '/studies');
  assert.equal(list.body.studies.length, 0, 'a refused study was created');
});
