// measured.mjs: the dashboard's measured-data, events and sweeps sections,
// run by e2e.mjs on the same page and daemon. A noisy damped run made here
// (the daemon's own simulation at irregular times, Gaussian noise of known
// sigma on x and theta from a seeded generator, a gap and missing samples)
// is written to a CSV file and uploaded through the page; a fit is started
// from the form while the only worker is busy (so that its queued state
// shows), then runs; its panels are checked against the API's document:
// the estimates as shown, the correlation colours cell by cell, the
// residuals, and PINN against least squares on the unmeasured v and omega.
// Events and sweeps are checked when the daemon offers them; otherwise a
// "skip" line says so (it counts neither as passed nor failed).
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';

const TRUTH = { M: 1.3, m: 0.4, k1: 3.0, k2: 5.1, l: 1.0, g: 9.81, c_x: 0.05, c_theta: 0.03 };
const Y0 = { x: 0.1, theta: 0.55, v: 0, omega: 0 };
const SIGMA = { x: 0.001, theta: 0.002 };
const FREE = ['l', 'k1', 'c_x', 'c_theta', 'y0.x', 'y0.theta'];
const BLUE = [0x24, 0x57, 0xd6], AMBER = [0xd9, 0x73, 0x0d], RED = [0xe0, 0x40, 0x2b];
const LS_GREY = [0x7d, 0x85, 0x94];

// mulberry32: a small seeded generator, so that the data is the same every run.
function rng(seed) {
  return () => {
    seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}
const gauss = (u) => Math.sqrt(-2 * Math.log(1 - u())) * Math.cos(2 * Math.PI * u());

async function openFitForm(page) {
  await page.click('#fit-open');
  await page.waitForSelector('#fit-form');
}

// The values of the synthetic run: M, m, k2, g fixed at the truth, the
// others starting a few percent off, l bounded.
async function fillFit(page, extra) {
  const vals = Object.assign({ 'val.M': 1.3, 'val.m': 0.4, 'val.k2': 5.1, 'val.g': 9.81, 'val.k1': 2.9, 'val.l': 1.05,
    'val.c_x': 0.04, 'val.c_theta': 0.025, 'lo.l': 0.1, 'hi.l': 5 }, extra || {});
  for (const [k, v] of Object.entries(vals)) await page.fill(`#fit-form input[name="${k}"]`, String(v));
}

// The max and RMS of PINN - least squares the page shows for v and omega,
// against the API's: the model predicted at the trajectory's times.
async function hiddenDiff(page, api, simId, modelId) {
  const ls = (await api('GET', '/v1/simulations/' + simId)).body;
  const pred = (await api('POST', '/v1/models/' + modelId + '/predict', { t: ls.t })).body;
  const shown = await page.$$eval('#hidden-diff td[data-state]', (c) => c.map((x) => ({ stat: x.parentNode.dataset.stat, k: x.dataset.state, v: Number(x.textContent) })));
  const want = (k, stat) => {
    const d = ls.y[k].map((a, i) => Math.abs(pred.y[k][i] - a));
    return stat === 'max' ? Math.max(...d) : Math.sqrt(d.reduce((q, v) => q + v * v, 0) / d.length);
  };
  const ok = shown.length === 4 && shown.every((c) => Math.abs(c.v - want(c.k, c.stat)) <= 5e-4 * want(c.k, c.stat));
  return { ok, shown, want: ['v', 'omega'].map((k) => [want(k, 'max'), want(k, 'rms')]) };
}

export async function measured(page, t) {
  const { check, ink, dismissToasts, api, artifacts, tmp } = t;
  const skip = (what) => console.log('skip ' + what);

  // -- the synthetic measurement: truth from the daemon, noise from here
  const u = rng(7);
  const times = [0];
  while (times.length < 300) times.push(0.01 + 9.99 * u());
  times.sort((a, b) => a - b);
  const ts = times.filter((v) => v < 4 || v > 5);
  const truth = await api('POST', '/v1/simulations', { params: TRUTH, y0: Y0, t_span: [0, ts[ts.length - 1]], t_eval: ts,
    method: 'dop853', rtol: 1e-11, atol: 1e-13 });
  const xs = ts.map((_, i) => (i % 17 === 5 ? null : truth.body.y.x[i] + SIGMA.x * gauss(u)));
  const ths = ts.map((_, i) => truth.body.y.theta[i] + SIGMA.theta * gauss(u));
  const csv = 't,x,theta\n' + ts.map((v, i) => [v, xs[i] == null ? '' : xs[i], ths[i]].join(',')).join('\n') + '\n';
  const csvPath = join(tmp, 'bench-run-07.csv');
  writeFileSync(csvPath, csv);
  const badPath = join(tmp, 'bad.csv');
  writeFileSync(badPath, 't,x\n0,0.1\n0.2,0.1\n0.1,0.1\n');

  // -- a bad file: the refusal names the row
  await page.setInputFiles('#upload-file', badPath);
  await page.click('#upload-start');
  await page.waitForSelector('#upload-errors:not([hidden])');
  const upErr = await page.textContent('#upload-errors');
  check('a CSV with t going back is refused, t[2] named', /t\[2\]/.test(upErr), upErr);

  // -- the upload through the page
  await page.setInputFiles('#upload-file', csvPath);
  check('the name follows the chosen file', await page.inputValue('#upload-name') === 'bench-run-07');
  await page.fill('#upload-form input[name="sigma.x"]', String(SIGMA.x));
  await page.fill('#upload-form input[name="sigma.theta"]', String(SIGMA.theta));
  await page.click('#upload-start');
  await page.waitForSelector('#dataset-view');
  const dsId = await page.getAttribute('#dataset-view', 'data-id');
  const ds = (await api('GET', '/v1/datasets/' + dsId)).body;
  check('the upload is stored as sent (samples, missing x, sigma, name)', ds.n_points === ts.length && ds.name === 'bench-run-07'
    && ds.missing.x === xs.filter((v) => v == null).length && ds.sigma.x === SIGMA.x && ds.sigma.theta === SIGMA.theta
    && ds.y.x.every((v, i) => (v == null) === (xs[i] == null) && (v == null || Math.abs(v - xs[i]) <= 1e-15 * Math.max(1, Math.abs(xs[i])))),
  { n: ds.n_points, missing: ds.missing, sigma: ds.sigma });
  const kpis = await page.textContent('#dataset-view .kpis');
  check('the dataset view shows its samples and missing counts', kpis.includes(String(ds.n_points)) && kpis.includes('x ' + ds.missing.x), kpis);
  check('the list holds the dataset', (await page.textContent('#dataset-list')).includes('bench-run-07'));
  await page.waitForFunction(() => document.querySelectorAll('#dataset-charts canvas').length >= 2);
  check('the samples of x drawn as points', Math.max(...await ink(page, '#ds-chart-x', BLUE)) > 300);
  check('the samples of theta drawn as points', Math.max(...await ink(page, '#ds-chart-theta', AMBER)) > 300);
  await dismissToasts(page);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(artifacts, 'dashboard-dataset.png'), fullPage: true });

  // -- the only worker busy: a fit waits in the queue
  const blocker = await api('POST', '/v1/models', { simulation_id: truth.body.id, name: 'e2e-blocker', network: { hidden_layers: 1, width: 8 },
    training: { pretrain_epochs: 1000000, physics_epochs: 1, lbfgs_iterations: 0 } });
  for (let i = 0; i < 100 && (await api('GET', '/v1/models/' + blocker.body.id)).body.status !== 'running'; i++) await page.waitForTimeout(100);

  // -- the form: k2 free as well is refused and marked; then the real fit
  await openFitForm(page);
  const ticked = await page.$$eval('#fit-form input[type=checkbox]:checked', (b) => b.map((x) => x.name.slice(5)));
  check('the form ticks k1, l, c_x, c_theta and the measured start values', JSON.stringify(ticked.sort()) === JSON.stringify(FREE.slice().sort()), ticked);
  await fillFit(page);
  await page.check('#fit-form input[name="free.k2"]');
  await page.click('#fit-start');
  await page.waitForSelector('#fit-form .form-errors:not([hidden])');
  const fitErr = await page.textContent('#fit-form .form-errors');
  check('k1 and k2 both free: refused in plain words, the rows marked', /k1 \+ k2/.test(fitErr)
    && await page.$$eval('#fit-form tr.invalid-row', (r) => r.length) >= 2, fitErr);
  await page.uncheck('#fit-form input[name="free.k2"]');
  await page.click('#fit-start');
  await page.waitForSelector('#fit-view');
  const fitId = await page.getAttribute('#fit-view', 'data-id');
  await page.waitForSelector('#fit-job');
  const jobText = await page.textContent('#fit-job');
  const queuedFit = (await api('GET', '/v1/fits/' + fitId)).body;
  if ('queue_position' in queuedFit) {
    // its place and estimated start, as the document says (no fit has run
    // on this daemon yet, so the estimate is unknown)
    check('a queued fit shows its place in the queue and the estimated start', queuedFit.queue_position === 1 &&
      jobText.includes('position 1 in the queue') && (queuedFit.estimated_start_in_s == null ? /start not known yet/ : /starts in about/).test(jobText),
    { jobText, queue_position: queuedFit.queue_position, estimated_start_in_s: queuedFit.estimated_start_in_s });
    // the queue card: the blocker running, then the fit, as GET /v1/jobs lists them
    await t.refresh(page);
    const jobs = (await api('GET', '/v1/jobs')).body.items.map((j) => [j.id, j.state, j.queue_position == null ? null : String(j.queue_position)]);
    const rows = await page.$$eval('#queue-list .item', (ls) => ls.map((l) => [l.dataset.id, l.dataset.state, l.dataset.position || null]));
    check('the job queue lists the running training and the queued fit (GET /v1/jobs)', await page.isVisible('#queue-card') &&
      JSON.stringify(rows) === JSON.stringify(jobs) && jobs.length === 2 && jobs[0][0] === blocker.body.id && jobs[1][0] === fitId &&
      /#1/.test(await page.textContent(`#queue-list .item[data-id="${fitId}"]`)), { rows, jobs });
  } else {
    check('a queued fit shows that it waits for a worker', /waiting for a (free )?worker/.test(jobText), jobText);
  }
  check('the list shows the fit queued', await page.waitForSelector(`#fit-list .item[data-id="${fitId}"][data-status="queued"] .progress`,
                                                                     { timeout: 15000 }).then(() => true, () => false));
  const sent = (await api('GET', '/v1/fits/' + fitId)).body.spec;
  check('the form sent the fit as filled in', JSON.stringify(sent.free.slice().sort()) === JSON.stringify(FREE.slice().sort())
    && sent.params.M === 1.3 && sent.params.k2 === 5.1 && !('k1' in sent.params) && sent.initial.k1 === 2.9
    && sent.bounds.l[0] === 0.1 && sent.bounds.l[1] === 5 && sent.y0.v === 0 && sent.y0.omega === 0 && !('x' in sent.y0), sent);
  await api('POST', '/v1/models/' + blocker.body.id + '/cancel');
  await page.waitForSelector('#fit-view[data-status="succeeded"]', { timeout: 60000 });
  check('the fit runs once the worker is free, and succeeds', true);
  const fit = (await api('GET', '/v1/fits/' + fitId + '?residuals=true')).body;

  // -- the estimates as the API gives them
  await page.waitForSelector('#estimates-table tbody tr');
  const shown = await page.$$eval('#estimates-table tbody tr', (rows) => rows.map((r) => ({ name: r.dataset.name,
    value: Number(r.querySelector('.est-value').textContent), stderr: Number(r.querySelector('.est-stderr').textContent) })));
  const near = (a, b, rel) => Math.abs(a - b) <= rel * Math.abs(b);
  check('one row per free value', shown.length === fit.n_free && shown.every((r) => r.name in fit.estimates), shown.map((r) => r.name));
  check('estimates shown equal the API (6 significant digits)', shown.every((r) => near(r.value, fit.estimates[r.name].value, 5e-6)), shown);
  check('standard errors shown equal the API (3 significant digits)', shown.every((r) => near(r.stderr, fit.estimates[r.name].stderr, 5e-3)), shown);
  // Near the truth: the fixed values of the form reached the fit (a wrong M
  // or k2 would move k1 and l by far more). Calibration is tests/http's.
  check('the fit lands near the truth (k1, l within 1%, dampings within 10%)', ['k1', 'l', 'c_x', 'c_theta'].every((k) =>
    near(fit.estimates[k].value, TRUTH[k], k.startsWith('c_') ? 0.1 : 0.01)), fit.estimates);
  const fk = await page.textContent('#fit-kpis');
  check('the figures: iterations, rank and chi2', fk.includes(String(fit.iterations)) && fk.includes(fit.rank + ' / ' + fit.n_free)
    && fk.includes(String(+fit.chi2_reduced.toPrecision(5))), fk);

  // -- the plots of the result
  await page.waitForFunction(() => document.querySelectorAll('#fit-curves canvas').length >= 2 && document.querySelector('#fit-resid canvas'));
  check('x: samples and the best-fit curve drawn', Math.max(...await ink(page, '#fit-x', BLUE)) > 300 && Math.max(...await ink(page, '#fit-x', LS_GREY)) > 300);
  check('theta: samples and the best-fit curve drawn', Math.max(...await ink(page, '#fit-theta', AMBER)) > 300 && Math.max(...await ink(page, '#fit-theta', LS_GREY)) > 300);
  check('residuals in units of sigma, both columns drawn', await page.getAttribute('#fit-resid', 'data-units') === 'sigma'
    && Math.max(...await ink(page, '#fit-resid', BLUE)) > 200 && Math.max(...await ink(page, '#fit-resid', AMBER)) > 200);
  check('error bars drawn', Math.max(...await ink(page, '#fit-errorbars', BLUE)) > 200);
  check('correlation names as the API', await page.getAttribute('#fit-corr', 'data-names') === JSON.stringify(fit.correlation.names));
  const cells = await page.evaluate((m) => {
    const el = document.querySelector('#fit-corr');
    const g = JSON.parse(el.dataset.grid);
    const c = el.querySelector('canvas');
    const d = c.getContext('2d');
    const k = c.width / c.getBoundingClientRect().width;
    const bad = [];
    for (let j = 0; j < g.ny; j++) for (let i = 0; i < g.nx; i++) {
      const px = d.getImageData(Math.round((g.left + i * g.cw + 3) * k), Math.round((g.top + j * g.ch + 3) * k), 1, 1).data;
      const want = window.pendulumd.colourAt('diverging', (m[j][i] + 1) / 2).match(/\d+/g).map(Number);
      if (want.some((v, q) => Math.abs(v - px[q]) > 3)) bad.push([i, j, [...px].slice(0, 3), want]);
    }
    return { n: g.nx * g.ny, bad };
  }, fit.correlation.matrix);
  check('every correlation cell has the colour of its API value', cells.n === fit.n_free ** 2 && cells.bad.length === 0, cells);

  // -- the states nobody measured: least squares alone, then against a PINN
  await page.waitForFunction(() => document.querySelectorAll('#hidden-charts canvas').length >= 2);
  check('unmeasured v and omega: the least-squares trajectory drawn', Math.max(...await ink(page, '#hidden-v', LS_GREY)) > 300
    && Math.max(...await ink(page, '#hidden-omega', LS_GREY)) > 300);
  await page.click('#fit-view .detail-actions button:has-text("Best-fit simulation")');
  await page.waitForSelector(`#sim-view[data-id="${fit.simulation_id}"]`);
  await page.click('#train-open');
  await page.waitForSelector('#train-form');
  for (const [k, v] of Object.entries({ name: 'e2e-on-fit', hidden_layers: 2, width: 16, pretrain_epochs: 1500, physics_epochs: 300, lbfgs_iterations: 50, n_collocation: 200 }))
    await page.fill(`#train-form input[name="${k}"]`, String(v));
  await page.click('#train-start');
  await page.waitForSelector('#model-view[data-status="succeeded"]', { timeout: 180000 });
  const model = (await api('GET', '/v1/models/e2e-on-fit')).body;
  await page.click(`#fit-list .item[data-id="${fitId}"]`);
  await page.waitForSelector('#hidden-model');
  await page.waitForFunction((id) => [...document.querySelectorAll('#hidden-model option')].some((o) => o.value === id), model.id);
  await page.selectOption('#hidden-model', model.id);
  await page.waitForSelector('#hidden-diff');
  const diff = await hiddenDiff(page, api, fit.simulation_id, model.id);
  check('PINN against least squares: max and RMS of v and omega equal the API', diff.ok, diff);
  check('the PINN drawn over the least-squares v and omega', Math.max(...await ink(page, '#hidden-v', RED)) > 200 && Math.max(...await ink(page, '#hidden-omega', RED)) > 200);
  await dismissToasts(page);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(artifacts, 'dashboard-fit.png'), fullPage: true });

  // -- a fit that stops at max_iter fails, and the view says why
  await page.click(`#dataset-list .item[data-id="${dsId}"]`);
  await page.waitForSelector('#dataset-view');
  check('the dataset lists its fit', (await page.textContent('#dataset-fits')).includes(fitId));
  await openFitForm(page);
  await fillFit(page, { max_iter: 1 });
  await page.click('#fit-start');
  await page.waitForSelector('#fit-view[data-status="failed"]', { timeout: 60000 });
  const failed = (await api('GET', '/v1/fits/' + await page.getAttribute('#fit-view', 'data-id'))).body;
  check('a failed fit shows the engine\'s message', failed.status === 'failed' && failed.error
    && (await page.textContent('#fit-error')).includes(failed.error), failed.error);

  // -- one parameter set fitted to two runs: a run picker
  const run2 = await api('POST', '/v1/simulations', { params: TRUTH, y0: { x: -0.05, theta: 0.3, v: 0, omega: 0 }, t_span: [0, 6], n_points: 121,
    method: 'dop853', rtol: 1e-11, atol: 1e-13 });
  const ds2 = await api('POST', '/v1/datasets', { name: 'bench-run-08', t: run2.body.t, sigma: SIGMA,
    y: { x: run2.body.y.x.map((v) => v + SIGMA.x * gauss(u)), theta: run2.body.y.theta.map((v) => v + SIGMA.theta * gauss(u)) } });
  const two = await api('POST', '/v1/fits', { dataset_ids: [dsId, ds2.body.id], params: sent.params, free: sent.free, initial: sent.initial,
    y0: { v: 0, omega: 0 } });
  await t.refresh(page);
  await page.click(`#fit-list .item[data-id="${two.body.id}"]`);
  await page.waitForSelector(`#fit-view[data-id="${two.body.id}"][data-status="succeeded"]`, { timeout: 60000 });
  await page.waitForFunction((id) => document.querySelector('#fit-curves')?.dataset.dataset === id, dsId);
  await page.selectOption('#fit-run', '1');
  await page.waitForFunction((id) => document.querySelector('#fit-curves')?.dataset.dataset === id, ds2.body.id);
  check('a two-run fit: the picker draws the second run', Math.max(...await ink(page, '#fit-x', BLUE)) > 200
    && Math.max(...await ink(page, '#fit-x', LS_GREY)) > 200 && Math.max(...await ink(page, '#fit-resid', AMBER)) > 100);

  await pinnFit(page, t, skip, dsId, sent);

  // -- delete the dataset with its fits
  await page.click(`#dataset-list .item[data-id="${dsId}"] button[title="Delete dataset"]`);
  await page.waitForSelector('#confirm-dialog[open]');
  await page.click('#confirm-ok');
  await page.waitForFunction((id) => !document.querySelector(`#dataset-list .item[data-id="${id}"]`), dsId);
  check('deleting the dataset takes its fits (confirmed once)', (await api('GET', '/v1/fits/' + fitId)).status === 404
    && !(await page.$(`#fit-list .item[data-id="${fitId}"]`)));

  const withEvents = await events(page, t, skip);
  await sweeps(page, t, skip, withEvents);
}

// A PINN fit of the uploaded dataset, where the daemon has the route: two
// seeds of the default settings (smaller ones stop as not converged, which
// the view shows too). Its accuracy is tests/pinnfit's; the view's here.
async function pinnFit(page, t, skip, dsId, sent) {
  const { check, ink, dismissToasts, api, artifacts } = t;
  const near = (a, b, rel) => Math.abs(a - b) <= rel * Math.abs(b);
  const pf = await api('POST', '/v1/fits', { dataset_id: dsId, method: 'pinn', params: sent.params, y0: sent.y0, free: sent.free,
    initial: sent.initial, bounds: sent.bounds, pinn: { seeds: 2 } });
  if (pf.status === 501 || (pf.status === 422 && (pf.body.errors || []).some((e) => e.field === 'pinn'))) {
    skip('PINN fit view: this daemon answers method "pinn" with ' + pf.status + ' (' + (pf.body && pf.body.detail) + ')');
    return;
  }
  check('a PINN fit is accepted', pf.status === 202, pf);
  await t.refresh(page);
  await page.click(`#fit-list .item[data-id="${pf.body.id}"]`);
  await page.waitForSelector(`#fit-view[data-id="${pf.body.id}"]:is([data-status="succeeded"], [data-status="failed"])`, { timeout: 400000 });
  const pdoc = (await api('GET', '/v1/fits/' + pf.body.id)).body;
  if (pdoc.status === 'failed') {
    check('a PINN fit that did not converge shows why', (await page.textContent('#fit-error')).includes(pdoc.error), pdoc.error);
    skip('the PINN fit\'s result panels: the fit failed (' + pdoc.error + ')');
    return;
  }
  await page.waitForSelector('#hidden-diff');
  check('the PINN fit compares its own model with a least-squares fit of the dataset', pdoc.model_id
    && await page.inputValue('#hidden-model') === pdoc.model_id && await page.getAttribute('#hidden-charts', 'data-model') === pdoc.model_id);
  const rows = await page.$$eval('#estimates-table tbody tr', (r) => r.map((x) => ({ name: x.dataset.name,
    value: Number(x.querySelector('.est-value').textContent), spread: Number(x.querySelector('.est-stderr').textContent) })));
  check('the ensemble shown: mean and spread equal the API', await page.getAttribute('#estimates-table', 'data-kind') === 'ensemble'
    && rows.length === pdoc.n_free && rows.every((r) => near(r.value, pdoc.estimates[r.name].value, 5e-6)
    && near(r.spread, pdoc.estimates[r.name].spread, 5e-3)), rows);
  const lsId = await page.getAttribute('#hidden-charts', 'data-ls');
  const ls = (await api('GET', '/v1/fits/' + lsId)).body;
  const pd = await hiddenDiff(page, api, ls.simulation_id, pdoc.model_id);
  check('PINN fit against least squares: the differences of v and omega equal the API', ls.method === 'least_squares'
    && (ls.dataset_ids || [])[0] === dsId && pd.ok, pd);
  check('its unmeasured states drawn against least squares', Math.max(...await ink(page, '#hidden-v', RED)) > 200
    && Math.max(...await ink(page, '#hidden-v', LS_GREY)) > 200);
  await dismissToasts(page);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(artifacts, 'dashboard-pinnfit.png'), fullPage: true });
}

async function events(page, t, skip) {
  const { check, ink, dismissToasts, api, artifacts } = t;
  const spec = { y0: [0.3, 1.0, 0, 0], t_span: [0, 10], n_points: 1001,
    events: [{ name: 'theta_up', variable: 'theta', value: 0, direction: 1 }, { name: 'x_down', variable: 'x', value: 0, direction: -1 }] };
  const r = await api('POST', '/v1/simulations', spec);
  if (r.status === 422 && (r.body.errors || []).some((e) => /^events/.test(e.field))) {
    skip('events on the plots: this daemon refuses "events" (' + r.body.errors[0].message + ')');
    return false;
  }
  check('a simulation with events is accepted', r.status === 201 && r.body.events, r.status);
  await t.refresh(page);
  await page.click(`#sim-list .item[data-id="${r.body.id}"]`);
  await page.waitForSelector(`#sim-view[data-id="${r.body.id}"]`);
  await page.waitForFunction(() => document.querySelectorAll('#sim-charts canvas').length >= 5);
  const total = Object.values(r.body.events).reduce((n, e) => n + e.t.length, 0);
  check('the view counts the events of the document', Number(await page.getAttribute('#sim-view', 'data-events')) === total && total > 0, total);
  const keys = await page.$$eval('#sim-charts .chart-card:first-child .event-key', (k) => k.map((x) => x.textContent));
  check('a legend names each event with its count', keys.length === 2 && keys[0].startsWith('theta_up · ' + r.body.events.theta_up.t.length)
    && keys[1].startsWith('x_down · ' + r.body.events.x_down.t.length), keys);
  const MAGENTA = [0xc1, 0x15, 0x74], TEAL = [0x0e, 0x74, 0x90];
  check('event markers on x(t) and theta(t)', Math.max(...await ink(page, '#sim-charts .chart-card:nth-child(1)', MAGENTA)) > 100
    && Math.max(...await ink(page, '#sim-charts .chart-card:nth-child(2)', TEAL)) > 100);
  check('event points on both phase portraits', Math.max(...await ink(page, '#sim-charts .chart-card:nth-child(3)', MAGENTA)) > 20
    && Math.max(...await ink(page, '#sim-charts .chart-card:nth-child(4)', TEAL)) > 20);
  await dismissToasts(page);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(artifacts, 'dashboard-events.png'), fullPage: true });
  const stop = await api('POST', '/v1/simulations', Object.assign({}, spec, { events: [{ name: 'theta_up', variable: 'theta', direction: 1, terminal: 2 }] }));
  await t.refresh(page);
  await page.click(`#sim-list .item[data-id="${stop.body.id}"]`);
  await page.waitForSelector(`#sim-view[data-id="${stop.body.id}"]`);
  check('a terminal event: status "event" and the legend says it stopped the run', stop.body.status === 'event'
    && await page.textContent('#sim-status') === 'event' && /stopped the run/.test(await page.textContent('#sim-charts .event-legend')), stop.body.status);
  return true;
}

async function sweeps(page, t, skip, withEvents) {
  const { check, ink, dismissToasts, api, artifacts } = t;
  const base = { y0: [0.3, 1.0, 0, 0], t_span: [0, 10], n_points: 101 };
  if (withEvents) base.events = [{ name: 'theta_up', variable: 'theta', direction: 1 }];
  const r = await api('POST', '/v1/sweeps', { base,
    vary: { 'y0.theta': { linspace: [0.2, 2.0, 7] }, 'params.k1': { linspace: [2, 8, 5] } }, mode: 'grid' });
  if (r.status === 404 || r.status === 405) { skip('sweeps heatmap: this daemon has no /v1/sweeps (' + r.status + ')'); return; }
  check('a 7 x 5 sweep is accepted', r.status === 201 || r.status === 202, r);
  let s = r.body;
  for (let i = 0; i < 600 && s.status && !['succeeded', 'failed', 'cancelled'].includes(s.status); i++) {
    await page.waitForTimeout(200);
    s = (await api('GET', '/v1/sweeps/' + s.id)).body;
  }
  await t.refresh(page);
  await page.click(`#sweep-list .item[data-id="${s.id}"]`);
  await page.waitForSelector('#sweep-map canvas');
  const g = JSON.parse(await page.getAttribute('#sweep-map', 'data-grid'));
  check('the heatmap has the grid of the sweep', g.nx === 7 && g.ny === 5, g);
  const col = await page.getAttribute('#sweep-map', 'data-column');
  check('it starts on the event count (else max |theta|)', col === (withEvents ? 'events.theta_up.count' : 'max_abs.theta'), col);
  // Every cell the colour of its run's value: the run found by its axis
  // values in the API's columns, the scale from the column's min and max.
  const cells = await page.evaluate(([cols, col]) => {
    const el = document.querySelector('#sweep-map');
    const g = JSON.parse(el.dataset.grid);
    const c = el.querySelector('canvas'), d = c.getContext('2d'), k = c.width / c.getBoundingClientRect().width;
    const xs = [...new Set(cols['y0.theta'])].sort((a, b) => a - b), ys = [...new Set(cols['params.k1'])].sort((a, b) => a - b);
    const v = cols[col], lo = Math.min(...v), hi = Math.max(...v);
    const bad = [];
    for (let r = 0; r < v.length; r++) {
      const i = xs.indexOf(cols['y0.theta'][r]), j = ys.indexOf(cols['params.k1'][r]);
      const px = d.getImageData(Math.round((g.left + i * g.cw + 3) * k), Math.round((g.top + (g.ny - 1 - j) * g.ch + 3) * k), 1, 1).data;
      const want = window.pendulumd.colourAt('sequential', hi > lo ? (v[r] - lo) / (hi - lo) : 0.5).match(/\d+/g).map(Number);
      if (want.some((w, q) => Math.abs(w - px[q]) > 3)) bad.push([r, [...px].slice(0, 3), want]);
    }
    return { n: v.length, bad };
  }, [s.columns, col]);
  check('every cell has the colour of its run in the API columns', cells.n === 35 && cells.bad.length === 0, cells);
  await page.selectOption('#sweep-column', 'final.x');
  check('another column from the select', await page.getAttribute('#sweep-map', 'data-column') === 'final.x');
  await dismissToasts(page);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(artifacts, 'dashboard-sweep.png'), fullPage: true });
  // The cell of column 4, row 2 (from the bottom): the run with those axis values.
  const box = await (await page.$('#sweep-map canvas')).boundingBox();
  await page.mouse.click(box.x + g.left + 4.5 * g.cw, box.y + g.top + (g.ny - 1 - 2 + 0.5) * g.ch);
  await page.waitForSelector('#sim-view[data-run]');
  const run = Number(await page.getAttribute('#sim-view', 'data-run'));
  const th = [...new Set(s.columns['y0.theta'])].sort((a, b) => a - b)[4], k1 = [...new Set(s.columns['params.k1'])].sort((a, b) => a - b)[2];
  check('a click opens the run of that cell', s.columns['y0.theta'][run] === th && s.columns['params.k1'][run] === k1, { run, th, k1 });
  const doc = (await api('GET', '/v1/sweeps/' + s.id + '/runs/' + run)).body;
  await page.waitForFunction(() => document.querySelectorAll('#sim-charts canvas').length >= 5);
  check('the run is drawn in the simulation view', (await page.textContent('#sim-view .kpis')).includes(String(doc.n_points))
    && Math.max(...await ink(page, '#sim-charts .chart-card:nth-child(2)', AMBER)) > 200);
  await page.click('#run-back');
  await page.waitForSelector('#sweep-map canvas');
  check('back to the sweep keeps the column', await page.getAttribute('#sweep-map', 'data-column') === 'final.x');
}
