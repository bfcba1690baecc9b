// e2e.mjs: the dashboard end to end in Debian's headless Chromium, driven by
// playwright-core. Run by run.sh with PENDULUMD_URL and PENDULUMD_TOKEN set
// (a real daemon started with --api-token-file). Checks, in order: the page
// asks for the token once and keeps it in sessionStorage; a wrong form is
// answered with the field named and marked; case 4 runs through the form and
// its five charts are drawn; a long training shows a live progress bar and
// ETA and is cancelled with its button; a short training reaches succeeded
// with its loss, comparison and error charts and the metrics table; delete
// with confirmation; then measured.mjs (datasets, fits, events, sweeps).
// Saves tests/artifacts/dashboard*.png. Prints "N passed, N failed" last.
import { chromium } from 'playwright-core';
import { measured } from './measured.mjs';
import { mkdtempSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const artifacts = join(here, '..', 'artifacts');
const url = process.env.PENDULUMD_URL;
const token = process.env.PENDULUMD_TOKEN;
let passed = 0, failed = 0;

function check(name, ok, detail) {
  if (ok) passed++; else failed++;
  console.log((ok ? 'ok   ' : 'FAIL ') + name + (ok || detail === undefined ? '' : '  ' + JSON.stringify(detail)));
  return ok;
}

// Pixels of each canvas under `sel` close to `rgb` (the series colour).
async function ink(page, sel, rgb) {
  return page.evaluate(([sel, rgb]) => [...document.querySelectorAll(sel + ' canvas')].map((c) => {
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4)
      if (d[i + 3] > 100 && Math.abs(d[i] - rgb[0]) + Math.abs(d[i + 1] - rgb[1]) + Math.abs(d[i + 2] - rgb[2]) < 90) n++;
    return n;
  }), [sel, rgb]);
}

const BLUE = [0x24, 0x57, 0xd6], AMBER = [0xd9, 0x73, 0x0d], RED = [0xe0, 0x40, 0x2b], GREY = [0x47, 0x54, 0x67];

// Close the notifications (as a user would) so that they hide no chart.
async function dismissToasts(page) {
  for (const b of await page.$$('.toast button')) await b.click().catch(() => {});
  await page.waitForFunction(() => !document.querySelector('.toast'));
}

// The API from here, for setting up and for the numbers the page must show.
async function api(method, path, body) {
  const headers = { Authorization: 'Bearer ' + token };
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const r = await fetch(url + path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const text = await r.text();
  let doc = null;
  try { doc = text ? JSON.parse(text) : null; } catch (_) { doc = text; }
  return { status: r.status, body: doc };
}

// The lists now, not at the next poll (something made through the API).
async function refresh(page) {
  await page.evaluate(() => window.pendulumd.refreshLists());
}

async function fillTraining(page, values) {
  await page.click('#train-open');
  await page.waitForSelector('#train-form');
  for (const [name, v] of Object.entries(values)) await page.fill(`#train-form input[name="${name}"]`, String(v));
  await page.click('#train-start');
}

async function main() {
  const profile = mkdtempSync(join(tmpdir(), 'pendulumd-chromium-'));
  let browser;
  try {
    browser = await chromium.launchPersistentContext(profile, {
      executablePath: '/usr/bin/chromium',
      headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
             '--disable-background-networking', '--disable-component-update', '--disable-sync'],
      viewport: { width: 1440, height: 1000 },
      deviceScaleFactor: 1,
    });
    const page = browser.pages()[0] || await browser.newPage();
    page.setDefaultTimeout(30000);
    const pageErrors = [];
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    page.on('console', (m) => {
      // The browser logs every 4xx it receives (401 before the token, 422 on purpose).
      if (m.type() === 'error' && !/Failed to load resource/.test(m.text())) pageErrors.push(m.text());
    });
    let dialogs = 0;

    // -- the token, asked once
    await page.goto(url + '/');
    await page.waitForSelector('#token-dialog[open]');
    dialogs++;
    check('asks for the token (daemon runs with --api-token-file)', true);
    await page.fill('#token-input', token);
    await page.click('#token-form button[type=submit]');
    await page.waitForFunction(() => document.body.dataset.ready === '1');
    check('token kept in sessionStorage', await page.evaluate(() => sessionStorage.getItem('pendulumd.token')) === token);
    check('server status shows online', (await page.textContent('#server-status')).includes('online'));
    await page.reload();
    await page.waitForFunction(() => document.body.dataset.ready === '1');
    check('asks only once (no dialog after a reload)', !(await page.isVisible('#token-dialog[open]')));

    // -- the form: an invalid value is named and marked
    await page.selectOption('#case-select', 'case4');
    check('case 4 fills the initial state', await page.inputValue('input[name="y0.theta"]') === '1' &&
          await page.inputValue('input[name="y0.x"]') === '0.3');
    await page.fill('input[name="n_points"]', '0');
    await page.click('#run-sim');
    await page.waitForSelector('#sim-form-errors:not([hidden])');
    const errText = await page.textContent('#sim-form-errors');
    check('a wrong field is explained in plain words', /field needs fixing/i.test(errText) && errText.includes('n_points'), errText);
    check('the wrong input is marked', await page.getAttribute('input[name="n_points"]', 'class') === 'invalid');

    // -- case 4 through the form
    await page.fill('input[name="y0.theta"]', '0.9');
    check('editing the initial state switches the case to custom', await page.inputValue('#case-select') === 'custom');
    await page.selectOption('#case-select', 'case4');
    check('choosing case 4 again restores its values', await page.inputValue('input[name="y0.theta"]') === '1' &&
          await page.inputValue('input[name="n_points"]') === '1001');
    await page.click('#run-sim');
    await page.waitForSelector('#sim-view');
    await page.waitForFunction(() => document.querySelectorAll('#sim-charts canvas').length >= 5);
    check('the form errors are cleared', await page.isHidden('#sim-form-errors'));
    const title = await page.textContent('#sim-view h1');
    check('the simulation view shows case 4', title.includes('case4'), title);
    check('the list holds the new simulation', (await page.textContent('#sim-list')).includes('case4'));
    const [xInk, thInk, xvInk, twInk, eInk] = [
      await ink(page, '#sim-charts .chart-card:nth-child(1)', BLUE), await ink(page, '#sim-charts .chart-card:nth-child(2)', AMBER),
      await ink(page, '#sim-charts .chart-card:nth-child(3)', BLUE), await ink(page, '#sim-charts .chart-card:nth-child(4)', AMBER),
      await ink(page, '#sim-charts .chart-card:nth-child(5)', GREY)];
    check('x(t) drawn', Math.max(...xInk) > 300, xInk);
    check('theta(t) drawn', Math.max(...thInk) > 300, thInk);
    check('phase portrait (x, v) drawn', Math.max(...xvInk) > 300, xvInk);
    check('phase portrait (theta, omega) drawn', Math.max(...twInk) > 300, twInk);
    check('energy drift drawn', Math.max(...eInk) > 100, eInk);
    await dismissToasts(page);
    await page.screenshot({ path: join(artifacts, 'dashboard-simulation.png'), fullPage: true });

    // -- a long training: live progress and ETA, then cancel
    await fillTraining(page, { name: 'e2e-long', width: 16, pretrain_epochs: 1000000, physics_epochs: 10, lbfgs_iterations: 0 });
    await page.waitForSelector('#model-view');
    await page.waitForSelector('#model-list .item[data-status="running"] .progress');
    await page.waitForFunction(() => /ETA/.test(document.querySelector('#job-block')?.textContent || ''));
    const bar1 = await page.getAttribute('#job-block [role=progressbar]', 'aria-valuenow');
    check('running job: progress bar and ETA in the list and the view', true);
    await page.waitForFunction(() => document.querySelectorAll('#loss-chart canvas').length > 0);
    check('loss curves drawn while training', Math.max(...await ink(page, '#loss-chart', BLUE)) > 50);
    const n0 = await page.evaluate(() => document.querySelector('#job-block .eta').textContent);
    await page.waitForFunction((t) => document.querySelector('#job-block .eta')?.textContent !== t, n0);
    check('progress updates live', true, bar1);
    await dismissToasts(page);
    await page.screenshot({ path: join(artifacts, 'dashboard-training.png') });
    await page.click('#model-list .item[data-status="running"] button[title="Cancel training"]');
    await page.waitForSelector('#model-view[data-status="cancelled"]');
    check('cancel button: the job ends cancelled', true);

    // -- a short training from case 4's simulation: watch it succeed
    await page.click('#sim-list .item:first-child');
    await page.waitForSelector('#sim-view');
    await fillTraining(page, { name: 'e2e-case4', hidden_layers: 2, width: 32, pretrain_epochs: 3000,
                               physics_epochs: 1500, lbfgs_iterations: 300, n_collocation: 300 });
    await page.waitForSelector('#model-view');
    check('training starts from the simulation', (await page.textContent('#model-view h1')).includes('e2e-case4'));
    await page.waitForSelector('#model-view[data-status="succeeded"]', { timeout: 180000 });
    check('the model reaches succeeded', true);
    await page.waitForSelector('#metrics-table table');
    await page.waitForFunction(() => document.querySelectorAll('#cmp-x canvas, #cmp-theta canvas, #cmp-err canvas, #cmp-phase canvas').length >= 4);
    check('metrics table: 4 metrics x 4 components', await page.evaluate(() =>
      document.querySelectorAll('#metrics-table tbody tr').length === 4 &&
      document.querySelectorAll('#metrics-table tbody td').length === 20));
    check('PINN overlay on x(t) drawn', Math.max(...await ink(page, '#cmp-x', RED)) > 200);
    check('PINN overlay on theta(t) drawn', Math.max(...await ink(page, '#cmp-theta', RED)) > 200);
    check('absolute-error plot drawn', Math.max(...await ink(page, '#cmp-err', AMBER)) > 100);
    check('PINN phase portrait drawn', Math.max(...await ink(page, '#cmp-phase', RED)) > 200);
    check('loss curves drawn (log scale)', Math.max(...await ink(page, '#loss-chart', BLUE)) > 100 &&
          await page.getAttribute('#loss-chart', 'data-scale') === 'log');
    check('absolute errors on a log scale', await page.getAttribute('#cmp-err', 'data-scale') === 'log');
    // the list refreshes on its own timer, a moment after the view
    check('the list shows it succeeded', await page.waitForSelector('#model-list .item[data-status="succeeded"]',
                                                                   { timeout: 15000 }).then(() => true, () => false));

    // -- delete, with confirmation
    await page.click('#model-list .item[data-status="cancelled"] button[title="Delete model"]');
    await page.waitForSelector('#confirm-dialog[open]');
    await page.click('#confirm-ok');
    await page.waitForFunction(() => !document.querySelector('#model-list .item[data-status="cancelled"]'));
    check('delete button with confirmation removes the model', true);

    await page.click('#model-list .item[data-status="succeeded"]');
    await page.waitForSelector('#metrics-table table');
    await dismissToasts(page);
    mkdirSync(artifacts, { recursive: true });
    await page.screenshot({ path: join(artifacts, 'dashboard.png'), fullPage: true });
    check('screenshot saved to tests/artifacts/dashboard.png', true);

    // -- custom parameters: damping and forcing through the form
    await page.click('details.more:nth-of-type(2) > summary');
    await page.fill('input[name="params.c_x"]', '0.4');
    await page.fill('input[name="params.F0"]', '0.2');
    await page.fill('input[name="params.Omega"]', '2.2');
    await page.click('#run-sim');
    await page.waitForFunction(() => /custom/.test(document.querySelector('#sim-view h1')?.textContent || ''));
    const line = await page.textContent('#sim-view .spec-line');
    check('damping and forcing reach the daemon', /c_x=0\.4/.test(line) && /F0=0\.2/.test(line) && /Omega=2\.2/.test(line), line);
    check('the list marks it damped and forced', /damped · forced/.test(await page.textContent('#sim-list .item:first-child')));
    await page.waitForFunction(() => document.querySelectorAll('#sim-charts canvas').length >= 5);
    check('its energy is not conserved (drift > 1e-3)', Number(await page.getAttribute('#sim-view', 'data-drift')) > 1e-3);

    await measured(page, { check, ink, dismissToasts, api, artifacts, tmp: profile, refresh });
    check('no script errors in the page', pageErrors.length === 0, pageErrors);
    check('the token dialog was shown once', dialogs === 1 && !(await page.isVisible('#token-dialog[open]')));
  } catch (e) {
    check('the run completed', false, String(e && e.stack || e).slice(0, 2000));
    try {
      const page = browser && browser.pages()[0];
      if (page) await page.screenshot({ path: join(artifacts, 'dashboard-failure.png'), fullPage: true });
    } catch (_) { /* nothing more to keep */ }
  } finally {
    if (browser) await browser.close();
    rmSync(profile, { recursive: true, force: true });
  }
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}

mkdirSync(artifacts, { recursive: true });
main();
