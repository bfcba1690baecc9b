// e2e.mjs: the dashboard end to end in Debian's headless Chromium, driven by
// playwright-core. Run by run.sh with PENDULUMD_URL and PENDULUMD_TOKEN set
// (a real daemon started with --api-token-file; PENDULUMD_TOKEN_WRITE and
// PENDULUMD_TOKEN_READ are tokens of those scopes). Checks, in order: the
// page asks for the token once and keeps it in sessionStorage; a wrong form is
// answered with the field named and marked; case 4 runs through the form and
// its five charts are drawn; the training form offers the daemon's presets
// with their values; a long training shows a live progress bar and ETA and
// is cancelled with its button; a short 10-window training reaches succeeded
// with its loss curves (phase labels that do not overlap), PINN against RK45
// for all four states and both phase portraits, the errors and the metrics
// table; delete with confirmation; then measured.mjs (datasets, fits and a
// fit's place in the job queue, events, sweeps); an imported model; a named simulation; what a read and a write
// token are offered. Saves tests/artifacts/dashboard*.png. Prints "N passed,
// N failed" last. The API and the pixel count come from harness.mjs.
import { chromium } from 'playwright-core';
import { api, ink, token, url } from './harness.mjs';
import { measured } from './measured.mjs';
import { mkdtempSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const artifacts = join(here, '..', 'artifacts');
const tokens = { admin: token, write: process.env.PENDULUMD_TOKEN_WRITE, read: process.env.PENDULUMD_TOKEN_READ };
let passed = 0, failed = 0;
const T0 = Date.now();

function check(name, ok, detail) {
  if (ok) passed++; else failed++;
  console.log((process.env.E2E_TIMES ? ((Date.now() - T0) / 1000).toFixed(1) + ' ' : '') + (ok ? 'ok   ' : 'FAIL ') + name + (ok || detail === undefined ? '' : '  ' + JSON.stringify(detail)));
  return ok;
}

const BLUE = [0x24, 0x57, 0xd6], AMBER = [0xd9, 0x73, 0x0d], RED = [0xe0, 0x40, 0x2b], GREY = [0x47, 0x54, 0x67];

// Close the notifications (as a user would) so that they hide no chart.
async function dismissToasts(page) {
  for (const b of await page.$$('.toast button')) await b.click().catch(() => {});
  await page.waitForFunction(() => !document.querySelector('.toast'));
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

// The training form against GET /v1/presets: the presets offered, the
// default chosen, every field filled with the chosen preset's value.
async function checkPresets(page) {
  const pr = (await api('GET', '/v1/presets')).body;
  await page.click('#train-open');
  await page.waitForSelector('#train-form #train-preset');
  const offered = await page.$$eval('#train-preset option', (os) => os.map((o) => o.value));
  check('the training form offers the daemon\'s presets', JSON.stringify(offered) === JSON.stringify(pr.items.map((p) => p.name)), offered);
  check('the daemon\'s default preset is chosen', await page.inputValue('#train-preset') === pr.default, pr.default);
  const values = () => page.$$eval('#train-form input[data-section]', (is) => is.map((i) => [i.dataset.section, i.name, i.value]));
  const same = (rows, p) => rows.length >= 8 && rows.every(([sec, name, v]) => Number(v) === p[sec][name]);
  const byName = (n) => pr.items.find((p) => p.name === n);
  let rows = await values();
  check('its fields hold the default preset\'s values', same(rows, byName(pr.default)), rows);
  const other = pr.items.find((p) => p.name !== pr.default);
  await page.selectOption('#train-preset', other.name);
  rows = await values();
  check('another preset fills its own values (' + other.name + ')', same(rows, other) && !same(rows, byName(pr.default)), rows);
  await page.selectOption('#train-preset', pr.default);
  await page.click('#train-form button.ghost');   // closed again: fillTraining opens it
  return pr;
}

// Label boxes of the loss chart (CSS pixels of its canvas): none overlap,
// each inside the canvas.
async function lossLabels(page) {
  return page.evaluate(() => {
    const el = document.querySelector('#loss-chart');
    const c = el.querySelector('canvas');
    return { boxes: JSON.parse(el.dataset.labels || '[]'), w: c.width / devicePixelRatio, h: c.height / devicePixelRatio };
  });
}
function overlaps(boxes) {
  const bad = [];
  for (let i = 0; i < boxes.length; i++)
    for (let j = i + 1; j < boxes.length; j++) {
      const a = boxes[i], b = boxes[j];
      if (a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h) bad.push([a.text, b.text]);
    }
  return bad;
}

// An imported model (the trained one, exported and imported through the
// API): what the file says is shown, and the loss panel says there is no
// history instead of an empty chart.
async function imported(page) {
  const file = await api('GET', '/v1/models/e2e-case4/export', undefined, { bytes: true });
  const imp = await api('POST', '/v1/models/import?name=e2e-imported', file.body, { type: 'application/octet-stream' });
  if (!check('a model file imports (201)', imp.status === 201, imp.status)) return;
  const src = (await api('GET', '/v1/models/e2e-case4')).body;
  await refresh(page);
  await page.click(`#model-list .item[data-id="${imp.body.id}"]`);
  await page.waitForSelector(`#model-view[data-id="${imp.body.id}"][data-imported="1"]`);
  const kpis = await page.$$eval('#model-view .kpi', (ks) => Object.fromEntries(ks.map((k) => [k.dataset.kpi, k.querySelector('.v').textContent])));
  check('imported: the architecture from the file, never "?"', kpis.network.startsWith(src.spec.network.hidden_layers + ' × ' + src.spec.network.width) &&
        !Object.values(kpis).some((v) => v.includes('?')), kpis);
  check('imported: no "0 epochs" for a model trained elsewhere', !/^0\b/.test(kpis.epochs), kpis.epochs);
  const sp = imp.body.spec || {};
  const span = (sp.simulation && sp.simulation.t_span) || sp.t_span || sp.span;
  if (span) check('imported: the span the file carries', kpis.span.includes(String(span[1])), [kpis.span, span]);
  if (sp.preset) check('imported: the preset the file carries', kpis.preset === sp.preset, [kpis.preset, sp.preset]);
  if (imp.body.metrics) check('imported: the metrics the file carries', kpis['RMSE θ'].startsWith(String(+imp.body.metrics.theta.rmse.toExponential(2)).slice(0, 3)), kpis);
  const empty = await page.textContent('#loss-chart');
  check('imported: "no training history (imported)" in the loss panel, no chart', /no training history \(imported\)/i.test(empty) &&
        !(await page.$('#loss-chart canvas')), empty);
  await page.waitForFunction(() => document.querySelector('#cmp-theta canvas') && document.querySelector('#cmp-phase-xv canvas'));
  check('imported: PINN against RK45 drawn', Math.max(...await ink(page, '#cmp-theta', RED)) > 200);
  if (!span) {
    const shown = await page.textContent('#model-view [data-kpi="span"] .v');
    check('imported: the span of its windows once compared', shown.startsWith('[0, 10]'), shown);
  }
}

// A simulation named in the form is listed and shown by its name (a daemon
// that has no simulation names refuses the field: skipped).
async function namedSimulation(page) {
  await page.selectOption('#case-select', 'case2');
  await page.fill('#sim-name', 'e2e-named');
  await page.click('#run-sim');
  await page.waitForFunction(() => /e2e-named/.test(document.querySelector('#sim-view h1')?.textContent || '')
    || !document.querySelector('#sim-form-errors').hidden);
  if (!(await page.isHidden('#sim-form-errors'))) {
    console.log('skip simulation names: ' + (await page.innerText('#sim-form-errors')).replace(/\s+/g, ' ').slice(0, 160));
    await page.fill('#sim-name', '');
    return;
  }
  check('a named simulation is shown by its name', (await page.textContent('#sim-view h1')).includes('e2e-named'));
  check('and listed by its name', (await page.textContent('#sim-list .item:first-child .item-title')).includes('e2e-named'));
}

// The page as a read and a write token see it: the scope shown, and what
// the scope may not do hidden (list buttons) or disabled (forms, views).
async function scopes(page) {
  await page.evaluate(() => window.pendulumd.select(null));   // reloads draw no view
  const asToken = async (t) => {
    await page.evaluate((v) => sessionStorage.setItem('pendulumd.token', v), t);
    await page.reload();
    await page.waitForFunction(() => document.body.dataset.ready === '1');
  };
  const offered = () => page.evaluate(() => ({
    scope: document.body.dataset.scope, badge: document.querySelector('#scope-badge')?.textContent,
    run: !document.querySelector('#run-sim').disabled, upload: !document.querySelector('#upload-start').disabled,
    deletes: document.querySelectorAll('.sidebar button[title^="Delete"]').length,
    listed: document.querySelectorAll('#sim-list button[title^="Delete"], #model-list button[title^="Delete"]').length,
    items: document.querySelectorAll('#sim-list .item, #model-list .item').length }));
  // The buttons of an item's view that need a scope: {text: enabled}.
  const view = async (sel) => {
    const id = await page.getAttribute(sel, 'data-id');
    await page.click(sel);
    await page.waitForSelector(`#sim-view[data-id="${id}"], #model-view[data-id="${id}"]`);
    return page.$$eval('.detail-actions button[data-needs]', (bs) => Object.fromEntries(bs.map((b) => [b.textContent.trim(), !b.disabled])));
  };
  const simItem = '#sim-list .item:first-child', modelItem = '#model-list .item[data-status="succeeded"]';

  await asToken(tokens.read);
  let o = await offered();
  check('read token: shown as read-only', o.scope === 'read' && /read-only/.test(o.badge), o);
  check('read token: no delete or cancel in the lists, forms disabled', o.items > 2 && o.deletes === 0 && !o.run && !o.upload, o);
  check('read token: a simulation offers no training or delete', JSON.stringify(await view(simItem)) === '{"Train a PINN…":false,"Delete":false}');
  check('read token: a model offers no delete', JSON.stringify(await view(modelItem)) === '{"Delete":false}');
  const del = await api('DELETE', '/v1/models/e2e-imported', undefined, { token: tokens.read });
  check('read token: the daemon agrees (DELETE is 403)', del.status === 403, del.status);

  await asToken(tokens.write);
  o = await offered();
  check('write token: shown as write, no delete', o.scope === 'write' && /write/.test(o.badge), o);
  check('write token: forms enabled, no delete buttons in the lists', o.deletes === 0 && o.run && o.upload, o);
  check('write token: a simulation trains but is not deleted', JSON.stringify(await view(simItem)) === '{"Train a PINN…":true,"Delete":false}');

  await asToken(tokens.admin);
  o = await offered();
  check('admin token: shown as admin, every delete offered', o.scope === 'admin' && /admin/.test(o.badge) && o.listed === o.items && o.run, o);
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

    // -- the training form: the daemon's presets
    const pr = await checkPresets(page);
    const preset = pr.items.find((p) => p.name === pr.default);

    // -- a long training: live progress and ETA, then cancel
    const posted = page.waitForRequest((r) => r.method() === 'POST' && new URL(r.url()).pathname === '/v1/models');
    await fillTraining(page, { name: 'e2e-long', width: 16, pretrain_epochs: 1000000, physics_epochs: 10, lbfgs_iterations: 0 });
    const sent = JSON.parse((await posted).postData());
    check('the form sends the preset and only what was changed', sent.preset === pr.default &&
          JSON.stringify(sent.network) === '{"width":16}' &&
          JSON.stringify(sent.training) === '{"pretrain_epochs":1000000,"physics_epochs":10,"lbfgs_iterations":0}', sent);
    await page.waitForSelector('#model-view');
    const long = (await api('GET', '/v1/models/e2e-long')).body;
    check('the model trains the preset with the overrides', long.spec.preset === pr.default && long.spec.network.width === 16 &&
          long.spec.network.hidden_layers === preset.network.hidden_layers && long.spec.training.windows === preset.training.windows,
          long.spec);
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
    // the default preset's 10 windows, each short
    await fillTraining(page, { name: 'e2e-case4', hidden_layers: 2, width: 32, windows: 10, pretrain_epochs: 300,
                               physics_epochs: 150, lbfgs_iterations: 30 });
    await page.waitForSelector('#model-view');
    check('training starts from the simulation', (await page.textContent('#model-view h1')).includes('e2e-case4'));
    await page.waitForSelector('#model-view[data-status="succeeded"]', { timeout: 180000 });
    check('the model reaches succeeded', true);
    await page.waitForSelector('#metrics-table table');
    const cmpIds = ['cmp-x', 'cmp-theta', 'cmp-v', 'cmp-omega', 'cmp-phase-xv', 'cmp-phase', 'cmp-err'];
    await page.waitForFunction((ids) => ids.every((id) => document.querySelector('#' + id + ' canvas')), cmpIds);
    check('metrics table: 4 metrics x 4 components', await page.evaluate(() =>
      document.querySelectorAll('#metrics-table tbody tr').length === 4 &&
      document.querySelectorAll('#metrics-table tbody td').length === 20));
    for (const k of ['x', 'theta', 'v', 'omega'])
      check('PINN overlay on ' + k + '(t) drawn', Math.max(...await ink(page, '#cmp-' + k, RED)) > 200);
    check('absolute-error plot drawn', Math.max(...await ink(page, '#cmp-err', AMBER)) > 100);
    check('PINN phase portrait (x, v) drawn', Math.max(...await ink(page, '#cmp-phase-xv', RED)) > 200);
    check('PINN phase portrait (theta, omega) drawn', Math.max(...await ink(page, '#cmp-phase', RED)) > 200);
    const axes = await page.evaluate((ids) => Object.fromEntries(window.pendulumd.state.charts.filter((c) => ids.includes(c.el.id))
      .map((c) => [c.el.id, c.u.axes.map((a) => a.label)])), cmpIds);
    const units = { 'cmp-x': ['t [s]', 'x [m]'], 'cmp-theta': ['t [s]', 'θ [rad]'], 'cmp-v': ['t [s]', 'v [m/s]'],
                    'cmp-omega': ['t [s]', 'ω [rad/s]'], 'cmp-phase-xv': ['x [m]', 'v [m/s]'], 'cmp-phase': ['θ [rad]', 'ω [rad/s]'] };
    check('every comparison axis is labelled with its unit', Object.entries(units).every(([id, l]) => JSON.stringify(axes[id]) === JSON.stringify(l)), axes);
    // -- 10 windows: the loss chart's labels stay readable
    const legend = await page.$$eval('#loss-legend [data-phase]', (ks) => ks.map((k) => k.dataset.phase));
    check('the loss legend names the three phases', JSON.stringify(legend) === '["pretrain","physics","lbfgs"]', legend);
    let lab = await lossLabels(page);
    check('10 windows: one label per window, none overlapping', lab.boxes.length === 10 && overlaps(lab.boxes).length === 0 &&
          lab.boxes.every((b, i) => b.text === 'w' + (i + 1) && b.x >= 0 && b.x + b.w <= lab.w + 0.5), lab);
    await page.setViewportSize({ width: 360, height: 1000 });
    await page.waitForFunction((w) => Math.abs(document.querySelector('#loss-chart canvas').width / devicePixelRatio - w) > 50, lab.w);
    await page.waitForFunction(() => document.querySelector('#loss-chart').dataset.labels !== undefined);
    await page.waitForTimeout(300);
    lab = await lossLabels(page);
    check('on a narrow screen labels are thinned out, still none overlapping', lab.boxes.length >= 2 && lab.boxes.length < 10 &&
          overlaps(lab.boxes).length === 0 && lab.boxes.every((b) => b.x >= 0 && b.x + b.w <= lab.w + 0.5), lab);
    await page.setViewportSize({ width: 1440, height: 1000 });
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
    await imported(page);
    await namedSimulation(page);
    await scopes(page);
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
