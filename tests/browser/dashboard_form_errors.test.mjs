// The job form shows the API's problem+json validation errors beside the fields their JSON
// pointers name, and queues nothing. Reference: validation rules of jobs/src/spec.cpp
// (β in [0, 60], friction in [0, 2], diameter in [2, 30] mm) and the error format of docs/api.md,
// "Errors".
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { startDaemon, launchBrowser, artifactsDir, watchdog, api, unlabelledControls } from './lib/harness.mjs';

watchdog(300);
const bin = process.argv[2];
const art = artifactsDir('form_errors');
let daemon, browser;
after(async () => { await browser?.close(); await daemon?.stop(); });

test('invalid form input gets the API error beside its field', async () => {
  daemon = await startDaemon(bin);
  browser = await launchBrowser();
  const { page } = browser;
  await page.goto(`${daemon.base}/`);
  const form = page.getByTestId('job-form');
  await form.waitFor();

  // The diameter field shows only for a custom scope; advanced fields start folded away.
  assert.equal(await page.locator('#f-diameter_mm').isVisible(), false, 'diameter shown for a preset scope');
  assert.equal(await page.locator('#f-end_time_s').isVisible(), false, 'advanced fields not folded away');

  // Every control carries a label.
  assert.deepEqual(await unlabelledControls(page), [], 'controls without a label');

  // β out of range, typed with the keyboard, submitted with Enter.
  await page.locator('#f-beta_deg').focus();
  await page.keyboard.press('Control+A');
  await page.keyboard.type('75');
  await page.keyboard.press('Enter');
  const betaErr = page.locator('#f-beta_deg-error');
  await betaErr.filter({ hasText: /\S/ }).waitFor({ timeout: 10000 });
  const direct = await api(daemon.base, 'POST', '/jobs', { scope: 'SDC', beta_deg: 75, material: 'he2019', mesh: 'default' });
  assert.ok(direct.status >= 400 && direct.status < 500, `API accepted β = 75 (status ${direct.status})`);
  const apiErr = direct.body.errors.find((e) => e.pointer === '/beta_deg');
  assert.ok(apiErr, `API gave no /beta_deg error: ${JSON.stringify(direct.body)}`);
  assert.equal((await betaErr.textContent()).trim(), apiErr.message, 'field error differs from the API message');
  assert.equal(await page.locator('#f-beta_deg').getAttribute('aria-invalid'), 'true');
  assert.equal(await page.evaluate(() => document.activeElement.id), 'f-beta_deg', 'focus not moved to the invalid field');
  await page.screenshot({ path: join(art, 'beta-error.png'), fullPage: true });

  // A nested pointer inside the folded advanced section: /contact/friction. The section opens.
  await page.locator('#f-beta_deg').fill('30');
  await page.locator('#advanced summary').click();
  await page.locator('#f-friction').fill('5');
  await page.locator('#advanced summary').click(); // fold it again
  await form.getByRole('button', { name: 'Submit job' }).click();
  const fricErr = page.locator('#f-friction-error');
  await fricErr.filter({ hasText: /\S/ }).waitFor({ timeout: 10000 });
  assert.equal(await page.locator('#advanced').evaluate((d) => d.open), true, 'advanced section not opened');
  assert.equal((await betaErr.textContent()).trim(), '', 'stale β error kept');

  // A custom diameter out of range: /scope/diameter_mm.
  await page.locator('#f-friction').fill('');
  await page.locator('#f-scope').selectOption('custom');
  assert.equal(await page.locator('#f-diameter_mm').isVisible(), true, 'diameter hidden for a custom scope');
  await page.locator('#f-diameter_mm').fill('45');
  await form.getByRole('button', { name: 'Submit job' }).click();
  await page.locator('#f-diameter_mm-error').filter({ hasText: /\S/ }).waitFor({ timeout: 10000 });
  assert.equal((await fricErr.textContent()).trim(), '');
  await page.screenshot({ path: join(art, 'diameter-error.png'), fullPage: true });

  // Nothing was queued.
  const list = await api(daemon.base, 'GET', '/jobs');
  assert.equal(list.status, 200);
  const jobs = Array.isArray(list.body) ? list.body : list.body.jobs || list.body.items || [];
  assert.equal(jobs.length, 0, 'an invalid form queued a job');
  assert.deepEqual(browser.consoleErrors.filter((m) => !/Failed to load resource/.test(m)), [], 'console errors');
});
