// experiments.mjs: the experiments part of the dashboard (compare.js,
// state.js, the export of plots.js) in Debian's headless Chromium, driven
// by playwright-core, against its own daemon (run.sh starts it with
// PENDULUMD_URL and PENDULUMD_TOKEN). Three tiny trainings on a 2 s case
// (milliseconds each) are made through the API; then, in the page: three
// models overlaid (trajectories, phase portraits, errors, loss curves)
// with the metrics table of POST /v1/comparisons, sorted; the CSV export
// of a plot against the API's numbers and a PNG; zoom, tab and sort in the
// URL and restored by a reload; back and forward; the title's name@v; an
// alias set, moved and deleted (in the title too) and a retraining from a
// version, each read back over HTTP; #model/NAME@2 and #model/NAME drawing
// their charts; a tag added and the lists filtered by it and by status,
// the filter kept in the URL through a reload and undone by back; notes
// edited in place and read back; two simulations overlaid; the table
// beside the charts on a wide screen, under them on a narrow one; a tiny
// training queued behind a long one (the queue card against GET /v1/jobs,
// the estimated start in its row and its view). Prints "N passed, N failed".
import { api, checker, ink, launch, url, token } from './harness.mjs';
import { mkdirSync, readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const artifacts = join(here, '..', 'artifacts');
const { check, counts } = checker();

const hex = (s) => [1, 3, 5].map((i) => parseInt(s.slice(i, i + 2), 16));
const PALETTE = ['#2457d6', '#e0402b', '#16794c'].map(hex);

const TINY = { network: { hidden_layers: 1, width: 8 }, training: { physics_epochs: 20, lbfgs_iterations: 0, n_collocation: 50, windows: 1 } };
const tiny = (epochs) => ({ network: TINY.network, training: Object.assign({ pretrain_epochs: epochs }, TINY.training) });

async function succeeded(ref) {
  for (let i = 0; i < 300; i++) {
    const r = await api('GET', '/v1/models/' + ref);
    if (r.body && ['succeeded', 'failed', 'cancelled'].includes(r.body.status)) return r.body;
    await new Promise((ok) => setTimeout(ok, 50));
  }
  return null;
}

// The CSV a click saves, as rows of cells.
async function download(page, click) {
  const [dl] = await Promise.all([page.waitForEvent('download'), click()]);
  const path = await dl.path();
  return { name: dl.suggestedFilename(), bytes: readFileSync(path) };
}
const csvRows = (text) => text.trim().split('\n').map((l) => l.split(','));

const chartOf = (page, id) => page.evaluate((id) => {
  const c = window.pendulumd.state.charts.find((x) => x.el.id === id);
  return c ? { min: c.u.scales.x.min, max: c.u.scales.x.max, series: c.u.series.length } : null;
}, id);

async function main() {
  // -- set up through the API: a 2 s case, three tiny models (one a second version)
  const sim = (await api('POST', '/v1/simulations', { y0: [0.3, 1.0, 0, 0], t_span: [0, 2], n_points: 201 })).body;
  const sim2 = (await api('POST', '/v1/simulations', { y0: [0.2, 0.5, 0, 0], t_span: [0, 2], n_points: 201 })).body;
  const a1 = (await api('POST', '/v1/models', Object.assign({ simulation_id: sim.id, name: 'exp-a' }, tiny(200)))).body;
  await succeeded(a1.id);
  const a2 = (await api('POST', '/v1/models/exp-a/versions', Object.assign({ simulation_id: sim.id, init_from: 'exp-a@1' }, tiny(300)))).body;
  const b1 = (await api('POST', '/v1/models', Object.assign({ simulation_id: sim.id, name: 'exp-b' }, tiny(100)))).body;
  const done = await Promise.all([succeeded(a2.id), succeeded(b1.id)]);
  if (!check('three tiny trainings succeed (setup)', done.every((d) => d && d.status === 'succeeded'), done.map((d) => d && d.status))) return;
  const ids = [a1.id, a2.id, b1.id];

  let browser, close;
  try {
    ({ context: browser, close } = await launch());
    await browser.addInitScript((t) => sessionStorage.setItem('pendulumd.token', t), token);
    const page = browser.pages()[0] || await browser.newPage();
    page.setDefaultTimeout(15000);
    const pageErrors = [];
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    page.on('console', (m) => { if (m.type() === 'error' && !/Failed to load resource/.test(m.text())) pageErrors.push(m.text()); });

    await page.goto(url + '/');
    await page.waitForFunction(() => document.body.dataset.ready === '1');
    await page.waitForSelector(`#model-list .item[data-id="${b1.id}"] input.pick`);

    // -- three models overlaid
    for (const id of ids) await page.check(`#model-list .item[data-id="${id}"] input.pick`);
    check('the compare bar counts the three', /3 models selected/.test(await page.textContent('#compare-what')));
    await page.click('#compare-open');
    await page.waitForSelector('#compare-view[data-kind="model"]');
    check('the view compares the three (in the URL)', (await page.getAttribute('#compare-view', 'data-ids')) === ids.join(',') &&
          (await page.evaluate(() => location.hash)) === '#compare/' + ids.join(','));
    await page.waitForFunction(() => document.querySelectorAll('#compare-charts canvas').length >= 4);
    const trajInk = await Promise.all(PALETTE.map((c) => ink(page, '#cmp-traj-theta', c)));
    check('trajectories: each model drawn in its colour', trajInk.every((n) => Math.max(...n) > 100), trajInk);
    const axes = await page.evaluate(() => window.pendulumd.state.charts.map((c) => c.u.axes.map((a) => a.label)));
    check('trajectory axes carry units', JSON.stringify(axes).includes('"t [s]","θ [rad]"') && JSON.stringify(axes).includes('"ω [rad/s]"'), axes);

    // the metrics table: POST /v1/comparisons' numbers, sortable, with what differs
    const body = { models: ids, against: 'reference', n_points: 1001 };
    const cmp = (await api('POST', '/v1/comparisons', body)).body;
    const cells = await page.$$eval('#compare-metrics tbody tr', (trs) => trs.map((tr) => ({ id: tr.dataset.id,
      rmse: tr.querySelector('td[data-key="rmse.theta"]').textContent })));
    const fmt3 = (v) => { const a = Math.abs(v); return a !== 0 && (a < 1e-3 || a >= 1e5) ? v.toExponential(3) : String(+v.toPrecision(5)); };
    check('table rows: the API metrics of each model', cells.length === 3 && cells.every((c) => {
      const r = cmp.table.find((t) => t.model_id === c.id);
      return r && c.rmse === fmt3(r.metrics.theta.rmse);
    }), { cells, api: cmp.table.map((t) => t.metrics.theta.rmse) });
    check('the differing hyperparameter is a column', await page.isVisible('#compare-metrics th[data-key="params.training.pretrain_epochs"]'));
    await page.click('#compare-metrics th[data-key="rmse.theta"]');
    const order = await page.$$eval('#compare-metrics tbody tr', (trs) => trs.map((tr) => tr.dataset.id));
    const want = cmp.table.slice().sort((x, y) => x.metrics.theta.rmse - y.metrics.theta.rmse).map((t) => t.model_id);
    check('sorted by RMSE θ on a click', JSON.stringify(order) === JSON.stringify(want), { order, want });

    // -- export: CSV of a plot against the API's numbers, a PNG
    const csv = await download(page, () => page.click('#cmp-traj-theta >> xpath=.. >> [data-export="csv"]'));
    const rows = csvRows(csv.bytes.toString());
    const head = rows[0];
    let same = rows.length === cmp.t.length + 1 && head[0] === 't [s]' && head.length === 5;
    for (let j = 0; same && j < cmp.t.length; j++) {
      const r = rows[j + 1].map(Number);
      same = r[0] === cmp.t[j] && r[1] === cmp.reference.theta[j] && cmp.models.every((m, i) => r[i + 2] === m.y.theta[j]);
    }
    check('CSV of θ(t): t, the reference and each model, the API\'s numbers exactly', same, { head, n: rows.length, file: csv.name });
    const png = await download(page, () => page.click('#cmp-traj-theta >> xpath=.. >> [data-export="png"]'));
    check('PNG of the plot', png.bytes.slice(1, 4).toString() === 'PNG' && png.bytes.length > 5000, png.bytes.length);

    // -- tabs
    await page.click('#compare-view .tab[data-tab="phase"]');
    await page.waitForFunction(() => document.querySelector('#compare-charts').dataset.tab === 'phase' && document.querySelectorAll('#compare-charts canvas').length >= 2);
    check('phase portraits: each model drawn', (await Promise.all(PALETTE.map((c) => ink(page, '#cmp-phase-theta', c)))).every((n) => Math.max(...n) > 100));
    await page.click('#compare-view .tab[data-tab="error"]');
    await page.waitForSelector('#cmp-err-omega canvas');
    check('errors against the reference on a log scale', await page.getAttribute('#cmp-err-omega', 'data-scale') === 'log');
    await page.click('#compare-view .tab[data-tab="loss"]');
    await page.waitForSelector('#cmp-loss canvas');
    const lossInk = await Promise.all(PALETTE.map((c) => ink(page, '#cmp-loss', c)));
    check('loss curves: one per model', lossInk.every((n) => Math.max(...n) > 50), lossInk);
    await page.screenshot({ path: join(artifacts, 'dashboard-compare.png'), fullPage: true });

    // -- zoom, tab and sort in the URL; a reload restores them
    await page.click('#compare-view .tab[data-tab="traj"]');
    await page.waitForSelector('#cmp-traj-x canvas');
    const box = await page.locator('#cmp-traj-x .u-over').boundingBox();
    await page.mouse.move(box.x + box.width * 0.25, box.y + box.height / 2);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.6, box.y + box.height / 2, { steps: 5 });
    await page.mouse.up();
    const zx = await chartOf(page, 'cmp-traj-x'), zt = await chartOf(page, 'cmp-traj-omega');
    const hash = await page.evaluate(() => location.hash);
    check('a zoom is in the URL and zooms the other time plots', /zoom=/.test(hash) && zx.max - zx.min < 1.2 && Math.abs(zt.min - zx.min) < 1e-9, { hash, zx, zt });
    await page.reload();
    await page.waitForSelector('#compare-view');
    await page.waitForSelector('#cmp-traj-x canvas');
    const after = await chartOf(page, 'cmp-traj-x');
    const z = hash.match(/zoom=([^&]+)/)[1].split(',').map(Number);
    check('a reload restores the selection, tab, sort and zoom',
      (await page.getAttribute('#compare-view', 'data-ids')) === ids.join(',') &&
      (await page.getAttribute('#compare-view .tab.active', 'data-tab')) === 'traj' &&
      (await page.getAttribute('#compare-metrics', 'data-sort')) === 'rmse.theta' &&
      Math.abs(after.min - z[0]) < 1e-9 && Math.abs(after.max - z[1]) < 1e-9, { after, z });

    // -- back and forward
    await page.click('#compare-view .tab[data-tab="phase"]');
    await page.waitForSelector('#cmp-phase-x canvas');
    await page.goBack();
    await page.waitForFunction(() => document.querySelector('#compare-charts').dataset.tab === 'traj');
    check('back: the tab before', true);
    await page.click(`#compare-metrics tbody tr[data-id="${a2.id}"]`);
    await page.waitForSelector(`#model-view[data-id="${a2.id}"]`);
    await page.goBack();
    await page.waitForSelector('#compare-view');
    await page.goForward();
    await page.waitForSelector(`#model-view[data-id="${a2.id}"]`);
    check('back and forward between the comparison and a model', true);
    check('the model view\'s title names the version', (await page.textContent('#model-view h1')).trim() === 'Model exp-a@2' &&
      !(await page.$('#model-title .chip')), await page.textContent('#model-title'));

    // -- versions and aliases, read back over HTTP
    await page.waitForSelector('#versions-table tbody tr[data-version="1"]');
    check('the model view lists both versions with their metrics', (await page.$$('#versions-table tbody tr')).length === 2 &&
      (await page.textContent('#versions-table tr[data-version="1"] td[data-state="theta"]')).trim() !== '–');
    await page.check('#versions-table tr[data-version="1"] input[type=radio]');
    await page.fill('#alias-input', 'production');
    await page.click('#alias-set');
    await page.waitForSelector('#versions-table tr[data-version="1"] .chip[data-alias="production"]');
    const al1 = (await api('GET', '/v1/models/exp-a/aliases/production')).body;
    check('alias set from the page: the API answers version 1', al1 && al1.version === 1, al1);
    await page.screenshot({ path: join(artifacts, 'dashboard-versions.png') });
    await page.check('#versions-table tr[data-version="2"] input[type=radio]');
    await page.fill('#alias-input', 'production');
    await page.click('#alias-set');
    await page.waitForSelector('#versions-table tr[data-version="2"] .chip[data-alias="production"]');
    const al2 = (await api('GET', '/v1/models/exp-a/aliases/production')).body;
    check('alias moved: the API answers version 2', al2 && al2.version === 2 &&
      !(await page.$('#versions-table tr[data-version="1"] .chip[data-alias="production"]')), al2);
    check('the title of version 2 shows its alias', (await page.textContent('#model-title .chip[data-alias="production"]')) === 'exp-a@production');
    await page.click('#versions-table .chip[data-alias="production"] .chip-x');
    await page.waitForFunction(() => !document.querySelector('#versions-table .chip[data-alias="production"]'));
    check('alias deleted: the API answers 404, the title drops it', (await api('GET', '/v1/models/exp-a/aliases/production')).status === 404 &&
      !(await page.$('#model-title .chip')));

    // -- retrain from the selected version (a warm start)
    await page.check('#versions-table tr[data-version="2"] input[type=radio]');
    await page.click('#retrain-open');
    await page.fill('#retrain-form input[name="pretrain_epochs"]', '50');
    await page.click('#retrain-start');
    await page.waitForSelector('#model-view[data-id]:not([data-id="' + a2.id + '"])');
    const v3 = await succeeded('exp-a@3');
    check('retrain: version 3 warm-started from version 2', v3 && v3.init_from && v3.init_from.model_id === a2.id &&
      v3.spec.training.pretrain_epochs === 50, v3 && { init_from: v3.init_from, status: v3.status });

    // -- a model named in the URL (name@version, or the name): its charts drawn,
    // the URL then holding its id
    await page.goto(url + '/#model/exp-a@2');
    await page.waitForSelector(`#model-view[data-id="${a2.id}"]`);
    await page.waitForSelector('#loss-chart canvas');
    await page.waitForSelector('#cmp-theta canvas');
    check('#model/exp-a@2 draws version 2\'s charts, the URL then its id', (await page.evaluate(() => location.hash)) === '#model/' + a2.id &&
      Math.max(...await ink(page, '#cmp-theta', [0xe0, 0x40, 0x2b])) > 100);
    await page.evaluate(() => history.replaceState(null, '', '#model/exp-b'));
    await page.reload();
    await page.waitForSelector(`#model-view[data-id="${b1.id}"]`);
    await page.waitForSelector('#loss-chart canvas');
    await page.waitForSelector('#cmp-theta canvas');
    check('#model/exp-b (a reload) draws its charts', (await page.evaluate(() => location.hash)) === '#model/' + b1.id &&
      (await page.$$(`#model-list .item.selected[data-id="${b1.id}"]`)).length === 1);

    // -- tags: chips, and the lists filtered by tag and status
    await page.click(`#model-list .item[data-id="${b1.id}"]`);
    await page.waitForSelector(`#model-view[data-id="${b1.id}"] #meta-strip`);
    await page.fill('#tag-input', 'keep');
    await page.press('#tag-input', 'Enter');
    await page.waitForSelector('#meta-strip .chip[data-tag="keep"]');
    check('a tag added in the page is stored', JSON.stringify((await api('GET', '/v1/models/' + b1.id)).body.tags) === '["keep"]');
    await page.fill('#tag-input', 'not a tag!');
    await page.press('#tag-input', 'Enter');
    await page.waitForFunction(() => document.querySelector('#meta-strip .meta-error')?.textContent);
    const refused = await page.textContent('#meta-strip .meta-error');
    check('a refused tag shows the API\'s message naming the field', /tags\[1\]/.test(refused) &&
      JSON.stringify((await api('GET', '/v1/models/' + b1.id)).body.tags) === '["keep"]', refused);
    await page.waitForSelector(`#model-list .item[data-id="${b1.id}"] .chip[data-tag="keep"]`);
    await page.fill('#filter-tag', 'keep');
    await page.press('#filter-tag', 'Enter');
    await page.waitForFunction(() => document.querySelectorAll('#model-list .item').length === 1);
    check('tag filter: only the tagged model listed', (await page.getAttribute('#model-list .item', 'data-id')) === b1.id &&
      (await page.$$('#sim-list .item')).length === 0);
    await page.selectOption('#filter-status', 'failed');
    await page.waitForFunction(() => document.querySelectorAll('#model-list .item').length === 0);
    const fhash = await page.evaluate(() => location.hash);
    check('the filter is in the URL with the view', fhash === '#model/' + b1.id + '?tag=keep&status=failed', fhash);
    await page.reload();
    await page.waitForFunction(() => document.body.dataset.ready === '1');
    await page.waitForSelector(`#model-view[data-id="${b1.id}"]`);
    check('a reload keeps the filter: its chip, the status, the lists', (await page.inputValue('#filter-status')) === 'failed' &&
      (await page.$$('#filter-tags .chip[data-tag="keep"]')).length === 1 && (await page.$$('#model-list .item')).length === 0 &&
      (await page.$$('#sim-list .item')).length === 0);
    await page.goBack();
    await page.waitForFunction(() => document.querySelectorAll('#model-list .item').length === 1);
    check('back: the filter before (the tag alone)', (await page.inputValue('#filter-status')) === '' &&
      (await page.evaluate(() => location.hash)) === '#model/' + b1.id + '?tag=keep');
    await page.click('#filter-clear');
    await page.waitForFunction(() => document.querySelectorAll('#model-list .item').length === 4);
    await page.selectOption('#filter-status', 'failed');
    await page.waitForFunction(() => document.querySelectorAll('#model-list .item').length === 0);
    check('status filter: no failed model', (await page.$$('#sim-list .item')).length === 2);
    await page.selectOption('#filter-status', '');
    await page.waitForFunction(() => document.querySelectorAll('#model-list .item').length === 4);

    // -- notes edited in place, read back over HTTP and after a reload
    await page.click('#notes');
    await page.fill('#notes-input', 'best so far: 100 epochs');
    await page.click('#notes-save');
    await page.waitForFunction(() => /best so far/.test(document.querySelector('#notes')?.textContent || ''));
    check('notes saved (read back over HTTP)', (await api('GET', '/v1/models/' + b1.id)).body.notes === 'best so far: 100 epochs');
    await page.reload();
    await page.waitForSelector(`#model-view[data-id="${b1.id}"] #notes`);
    check('notes shown after a reload', /best so far: 100 epochs/.test(await page.textContent('#notes')));

    // -- every plot exports: the model view's loss chart as CSV
    await page.waitForSelector('#loss-chart canvas');
    const loss = await download(page, () => page.click('#loss-chart >> xpath=.. >> [data-export="csv"]'));
    const lrows = csvRows(loss.bytes.toString());
    const hist = (await api('GET', '/v1/models/' + b1.id + '/history')).body;
    check('the loss chart exports its data', /^epoch/.test(lrows[0][0]) && lrows.length === hist.n + 1 &&
      Number(lrows[1][1]) === hist.columns.loss[0], { head: lrows[0], n: lrows.length, want: hist.n });

    // -- two simulations overlaid
    await page.click('#compare-clear');
    await page.check(`#sim-list .item[data-id="${sim.id}"] input.pick`);
    await page.check(`#sim-list .item[data-id="${sim2.id}"] input.pick`);
    await page.click('#compare-open');
    await page.waitForSelector('#compare-view[data-kind="sim"]');
    await page.waitForFunction(() => document.querySelectorAll('#compare-charts canvas').length >= 4);
    check('two simulations overlaid, their differing y0 a column', (await Promise.all(PALETTE.slice(0, 2).map((c) => ink(page, '#cmp-traj-x', c)))).every((n) => Math.max(...n) > 100) &&
      await page.isVisible('#compare-metrics th[data-key="params.y0.theta"]'));

    // -- the metrics table beside the charts on a wide screen, under them on a narrow one
    const boxes = () => page.evaluate(() => ['#compare-charts', '#compare-table-card'].map((s) => {
      const r = document.querySelector(s).getBoundingClientRect();
      return { left: r.left, right: r.right, top: r.top, bottom: r.bottom };
    }));
    const [wc, wt] = await boxes();
    check('wide screen: the table beside the charts', wt.left >= wc.right - 1 && wt.top < wc.bottom, { wc, wt });
    await page.setViewportSize({ width: 900, height: 1000 });
    const [nc, nt] = await boxes();
    check('narrow screen: the table under the charts', nt.top >= nc.bottom - 1 && nt.left < nc.right, { nc, nt });
    await page.setViewportSize({ width: 1440, height: 1000 });

    // -- the queue: a long training runs, a tiny one waits behind it
    const long = (await api('POST', '/v1/models', Object.assign({ simulation_id: sim.id, name: 'exp-long' },
      { network: TINY.network, training: Object.assign({}, TINY.training, { pretrain_epochs: 10000000 }) }))).body;
    const waiting = (await api('POST', '/v1/models', Object.assign({ simulation_id: sim.id, name: 'exp-waiting' }, tiny(100)))).body;
    let jobs = null;
    for (let i = 0; i < 100; i++) {
      jobs = (await api('GET', '/v1/jobs')).body.items;
      if (jobs.length === 2 && jobs[1].estimated_start_in_s != null) break;
      await new Promise((ok) => setTimeout(ok, 100));
    }
    await page.evaluate(() => window.pendulumd.refreshLists());
    const qrows = await page.$$eval('#queue-list .item', (ls) => ls.map((l) => [l.dataset.id, l.dataset.state, l.dataset.position || null]));
    check('the job queue: the running training, then the waiting one at #1 (GET /v1/jobs)', jobs.length === 2 && jobs[0].id === long.id &&
      jobs[1].id === waiting.id && JSON.stringify(qrows) === JSON.stringify([[long.id, 'running', null], [waiting.id, 'queued', '1']]), { qrows, jobs });
    const qtext = await page.textContent(`#queue-list .item[data-id="${waiting.id}"] .eta`);
    check('its row: place and estimated start', jobs[1].estimated_start_in_s != null && /^#1 · starts in about /.test(qtext), { qtext, est: jobs[1].estimated_start_in_s });
    await page.click(`#queue-list .item[data-id="${waiting.id}"]`);
    await page.waitForSelector(`#model-view[data-id="${waiting.id}"] #job-block[data-position="1"]`);
    const jtext = await page.textContent('#job-block');
    check('the queued model\'s view: position 1 and the estimated start', /Queued: position 1 in the queue · starts in about/.test(jtext) &&
      (await page.getAttribute('#job-block', 'data-start-in')) !== null, jtext);
    await page.screenshot({ path: join(artifacts, 'dashboard-queue.png') });
    for (const m of [waiting, long]) await api('POST', '/v1/models/' + m.id + '/cancel');
    for (let i = 0; i < 100 && (await api('GET', '/v1/jobs')).body.items.length; i++) await new Promise((ok) => setTimeout(ok, 50));
    await page.evaluate(() => window.pendulumd.refreshLists());
    await page.waitForSelector('#queue-card', { state: 'hidden' });
    check('no jobs: the queue card goes', true);

    check('no script errors in the page', pageErrors.length === 0, pageErrors);
  } catch (e) {
    check('the run completed', false, String(e && e.stack || e).slice(0, 2000));
    try {
      const page = browser && browser.pages()[0];
      if (page) await page.screenshot({ path: join(artifacts, 'dashboard-experiments-failure.png'), fullPage: true });
    } catch (_) { /* nothing more to keep */ }
  } finally {
    if (close) await close();
  }
}

mkdirSync(artifacts, { recursive: true });
main().finally(() => {
  const n = counts();
  console.log(`${n.passed} passed, ${n.failed} failed`);
  process.exit(n.failed ? 1 : 0);
});
