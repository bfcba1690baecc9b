/*
 * sweeps.js: parameter sweeps in the dashboard: the list, and per sweep a
 * heatmap of any numeric column over its two grid axes (the stability map:
 * an event count or max |theta| over start angle and spring constant); a
 * click on a cell opens that run in the simulation view
 * (GET /v1/sweeps/{id}/runs/{i}). A daemon without sweeps (404 on the
 * list) hides the card. Built on app.js (window.pendulumd) and plots.js.
 */
(function () {
  'use strict';
  const P = window.pendulumd;
  const { h, $, api, fmt, ACTIVE } = P;

  const local = { sweeps: P.pagedList('/v1/sweeps'), missing: false, column: {}, log: {} };
  const active = (s) => ACTIVE.includes(s.status);

  async function refreshSweeps() {
    if (local.missing) return;
    try {
      await local.sweeps.refresh();
    } catch (err) {
      if (err.status !== 404 && err.status !== 405) throw err;
      local.missing = true;   // this daemon has no sweeps
    }
  }

  function axesOf(s) {
    const g = s.grid || {};
    return g.axes || Object.keys(s.vary || (s.spec && s.spec.vary) || {});
  }

  function sweepSub(s) {
    const ax = axesOf(s);
    return [s.n_runs + ' runs', s.mode, ax.join(' × '), P.ago(s.created_at)].filter(Boolean).join(' · ');
  }

  function renderSweeps() {
    $('#sweeps-card').hidden = local.missing;
    if (local.missing) return;
    const sel = P.state.selected || {};
    $('#sweep-list').replaceChildren(...local.sweeps.items.map((s) => h('li', {
      class: 'item' + (sel.kind === 'sweep' && sel.id === s.id ? ' selected' : ''), 'data-id': s.id, 'data-status': s.status || 'succeeded',
      onclick: () => P.select('sweep', s.id) },
      h('div', { class: 'item-title' }, h('span', { text: 'Sweep ' + P.shortId(s.id.replace(/^swp?_/, '')) }),
        s.status ? h('span', { class: 'badge ' + s.status, text: s.status }) : null),
      active(s) ? P.progressBar(s, true) : h('div', { class: 'item-sub', text: sweepSub(s) }),
      h('div', { class: 'item-actions' }, P.iconButton('trash', 'Delete sweep', () => deleteSweep(s), 'danger')))));
    $('#sweep-count').textContent = local.sweeps.items.length + (local.sweeps.cursor ? '+' : '');
  }

  function deleteSweep(s) {
    return P.removeItem({ what: 'sweep', id: s.id, path: '/v1/sweeps/' + s.id, text: 'Sweep ' + s.id + ' and its ' + s.n_runs + ' runs will be deleted.' });
  }

  /* The columns a heatmap can show: numbers in every run (nulls allowed). */
  function numericColumns(s) {
    return Object.entries(s.columns || {}).filter(([, v]) => Array.isArray(v) && v.some((x) => typeof x === 'number')
      && v.every((x) => x == null || typeof x === 'number')).map(([k]) => k);
  }

  function defaultColumn(s, cols) {
    const axes = axesOf(s);
    return cols.find((c) => /^events\..*\.count$/.test(c)) || cols.find((c) => c === 'max_abs.theta')
      || cols.find((c) => !axes.includes(c)) || cols[0];
  }

  /* Where each run sits on the grid: by its values of the two axes, so
   * the order the daemon lists the runs in does not matter. */
  function gridOf(s) {
    const axes = axesOf(s);
    const c = s.columns || {};
    if (axes.length !== 2 || !c[axes[0]] || !c[axes[1]]) return null;
    const uniq = (a) => [...new Set(a.filter((v) => v != null))].sort((p, q) => p - q);
    const xs = uniq(c[axes[0]]), ys = uniq(c[axes[1]]);
    const cell = new Map();
    c[axes[0]].forEach((a, i) => cell.set(xs.indexOf(a) + ',' + ys.indexOf(c[axes[1]][i]), i));
    return { axes, xs, ys, run: (i, j) => cell.get(i + ',' + j) };
  }

  function renderSweep(s) {
    P.destroyCharts();
    const cols = numericColumns(s);
    const col = local.column[s.id] && cols.includes(local.column[s.id]) ? local.column[s.id] : defaultColumn(s, cols);
    const statuses = (s.columns && s.columns.status) || [];
    const bad = statuses.filter((v) => v !== 'success' && v !== 'event').length;
    const head = h('section', { class: 'card', id: 'sweep-view', 'data-id': s.id, 'data-status': s.status || '' },
      h('div', { class: 'detail-head' },
        h('div', null,
          h('div', { class: 'title' }, h('h1', { text: 'Sweep ' + P.shortId(s.id.replace(/^swp?_/, '')) }),
            s.status ? h('span', { class: 'badge ' + s.status, text: s.status }) : null),
          h('div', { class: 'sub mono', text: s.id + (s.created_at ? ' · ' + new Date(s.created_at).toLocaleString() : '') })),
        h('div', { class: 'detail-actions' },
          h('button', { type: 'button', class: 'btn', onclick: () => P.download('/v1/sweeps/' + s.id + '?format=csv', s.id + '.csv') }, P.icon('download'), 'CSV'),
          P.actionButton('admin', { class: 'btn', onclick: () => deleteSweep(s) }, P.icon('trash'), 'Delete'))),
      h('div', { class: 'kpis' },
        P.kpi('runs', String(s.n_runs)), P.kpi('mode', s.mode || '–'),
        P.kpi('grid', s.grid && s.grid.shape ? s.grid.shape.join(' × ') : '–', axesOf(s).join(' × ')),
        P.kpi('runs not ok', String(bad), statuses.length ? 'of ' + statuses.length : null)),
      active(s) ? h('div', { class: 'job', id: 'sweep-job' }, P.progressBar(s)) : null);
    const pick = h('select', { id: 'sweep-column' }, cols.map((c) => h('option', { value: c, text: c })));
    pick.value = col || '';
    const logBox = h('input', { type: 'checkbox', id: 'sweep-log', checked: local.log[s.id] || null });
    const map = h('section', { class: 'card chart-card full', id: 'sweep-map-card' },
      h('header', null, h('h3', { text: 'Map over the grid' }),
        h('div', { class: 'map-controls' }, h('label', { class: 'field inline' }, h('span', { text: 'column' }), pick),
          h('label', { class: 'check' }, logBox, ' log colour scale'))),
      h('div', { class: 'plot', id: 'sweep-map' }), h('p', { class: 'hint', text: 'Click a cell to open that run.' }));
    $('#detail').replaceChildren(head, h('div', { class: 'charts' }, map));
    const draw = () => { local.column[s.id] = pick.value; local.log[s.id] = logBox.checked; drawMap(s, pick.value, logBox.checked); };
    pick.addEventListener('change', draw);
    logBox.addEventListener('change', draw);
    if (col) draw();
  }

  function drawMap(s, col, log) {
    const el = $('#sweep-map');
    const g = gridOf(s);
    if (!g) { el.replaceChildren(h('div', { class: 'chart-empty', text: 'A heatmap needs a grid over two values; this sweep is ' + (s.mode || 'not a grid') + '.' })); return; }
    const raw = s.columns[col];
    const positive = raw.every((v) => v == null || v > 0);
    const useLog = log && positive;
    const val = (i) => (raw[i] == null ? null : useLog ? Math.log10(raw[i]) : raw[i]);
    let lo = Infinity, hi = -Infinity;
    raw.forEach((_, i) => { const v = val(i); if (v != null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    // A column of both signs (a final displacement): a diverging scale
    // centred on 0, so that the sign reads at a glance.
    const signed = !useLog && lo < 0 && hi > 0;
    if (signed) { hi = Math.max(-lo, hi); lo = -hi; }
    el.dataset.column = col;
    el.dataset.scale = useLog ? 'log' : 'linear';
    P.heatmap(el, {
      nx: g.xs.length, ny: g.ys.length, value: (i, j) => { const r = g.run(i, j); return r == null ? null : val(r); },
      xNames: g.xs.map((v) => fmt(v, 2)), yNames: g.ys.map((v) => fmt(v, 2)), xTitle: g.axes[0], yTitle: g.axes[1],
      lo, hi, scale: signed ? 'diverging' : 'sequential', legend: useLog ? 'log10 ' + col : col, slant: false,
      text: (i, j) => { const r = g.run(i, j); return r == null || raw[r] == null ? '' : fmt(raw[r], 1); },
      tip: (i, j) => { const r = g.run(i, j); return r == null ? '' : 'run ' + r + ': ' + g.axes[0] + ' = ' + fmt(g.xs[i]) + ', ' + g.axes[1] + ' = ' + fmt(g.ys[j]) + ', ' + col + ' = ' + fmt(raw[r]); },
      onclick: (i, j) => { const r = g.run(i, j); if (r != null) P.select('run', s.id + '/' + r); },
      height: Math.max(300, Math.min(520, 18 * g.ys.length + 80)),
    });
  }

  /* A run of a sweep: a simulation document (its varied fields in
   * `values`), drawn by the simulation view. */
  function renderRun(doc) {
    const [sid, i] = P.state.selected.id.split('/');
    const where = Object.entries(doc.values || {}).map(([k, v]) => k + ' = ' + fmt(v)).join(', ');
    P.renderSim(doc, { run: { label: 'Sweep run ' + i + (where ? ' · ' + where : ''), back: () => P.select('sweep', sid) } });
    $('#sim-view').dataset.run = i;
  }

  P.view('sweep', { what: 'the sweep', load: (id) => api('GET', '/v1/sweeps/' + id), render: renderSweep, active });
  P.view('run', {
    what: 'the run',
    load: (id) => { const [sid, i] = id.split('/'); return api('GET', '/v1/sweeps/' + sid + '/runs/' + i); },
    render: renderRun,
  });
  P.list({ refresh: refreshSweeps, render: renderSweeps, busy: () => local.sweeps.items.some(active) });
})();
