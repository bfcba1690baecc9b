/*
 * data.js: measured data in the dashboard: datasets (a CSV upload from the
 * sidebar, the list, a view with the samples as points) and fits (a form on
 * a dataset, progress while the job runs, and the result: data against the
 * best-fit curve, residuals, the estimates with error bars, the correlation
 * matrix, and the states nobody measured, PINN against least squares).
 * Built on app.js (window.pendulumd) and plots.js.
 */
(function () {
  'use strict';
  const P = window.pendulumd;
  const { h, $, api, fmt, STATE, LABEL, UNIT, COLOR, ACTIVE, PARAMS } = P;

  const local = { datasets: P.pagedList('/v1/datasets'), fits: P.pagedList('/v1/fits'), names: {} };
  const LS_COLOR = '#7d8594';   // least squares: the trajectory others are read against
  const Y0 = STATE.map((k) => 'y0.' + k);
  const DEFAULT_FREE = ['k1', 'l', 'c_x', 'c_theta', 'y0.x', 'y0.theta'];
  const PARAM_UNIT = { M: 'kg', m: 'kg', l: 'm', k1: 'N/m', k2: 'N/m', g: 'm/s²', c_x: 'N·s/m', c_theta: 'N·m·s/rad', F0: 'N', Omega: 'rad/s' };

  const dsName = (id) => local.names[id] || P.shortId(id.replace(/^ds_/, ''));
  const active = (f) => ACTIVE.includes(f.status);
  const alpha = (hex, a) => 'rgba(' + [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)).join(',') + ',' + a + ')';
  /* A number for a table: `digits` significant figures, in exponent form
   * when small or large (tests read them back against the API's). */
  function sig(v, digits) {
    if (v == null || !isFinite(v)) return '–';
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e6) ? v.toExponential(digits - 1) : String(+v.toPrecision(digits));
  }

  /* ---- the sidebar: upload, datasets, fits ------------------------------ */

  function setupUpload() {
    const form = $('#upload-form');
    const box = $('#upload-errors');
    const name = form.elements.name;
    // The name follows the chosen file until the user types one.
    form.elements.file.addEventListener('change', () => {
      const f = form.elements.file.files[0];
      if (f && (!name.value.trim() || name.dataset.auto === '1')) { name.value = f.name.replace(/\.csv$/i, ''); name.dataset.auto = '1'; }
    });
    name.addEventListener('input', () => { name.dataset.auto = ''; });
    form.addEventListener('input', (e) => e.target.classList.remove('invalid'));
    form.addEventListener('submit', async (e) => {
      e.preventDefault();
      const file = form.elements.file.files[0];
      if (!file) {
        form.elements.file.classList.add('invalid');
        box.replaceChildren(h('b', { text: 'Choose a CSV file first' }));
        box.hidden = false;
        return;
      }
      const q = new URLSearchParams();
      if (name.value.trim()) q.set('name', name.value.trim());
      for (const k of STATE) {
        const v = form.elements['sigma.' + k].value.trim();
        if (v) q.set('sigma.' + k, v);
      }
      const btn = $('#upload-start');
      btn.disabled = true;
      try {
        const text = await file.text();
        const d = await api('POST', '/v1/datasets' + (q.toString() ? '?' + q : ''), text, { type: 'text/csv' });
        P.formErrors(form, box, null);
        form.reset();
        P.toast('ok', 'Dataset uploaded', (d.name || d.id) + ': ' + d.n_points + ' samples of ' + d.columns.join(', ') + '.');
        await P.refreshLists();
        P.select('dataset', d.id);
      } catch (err) {
        if (err.status === 422 || err.status === 400 || err.status === 415) P.formErrors(form, box, err);
        else P.showError(err, 'upload the dataset');
      } finally {
        btn.disabled = !P.can('write');
      }
    });
  }

  async function refreshDataLists() {
    await Promise.all([local.datasets.refresh(), local.fits.refresh()]);
    for (const d of local.datasets.items) local.names[d.id] = d.name || local.names[d.id];
  }

  function fitTitle(f) {
    const ids = f.dataset_ids || [];
    return (ids.length ? dsName(ids[0]) + (ids.length > 1 ? ' + ' + (ids.length - 1) : '') : 'inline data') + ' · ' + (f.method || 'least_squares').replace('_', ' ');
  }

  function fitSub(f) {
    if (f.status === 'failed') return f.error || 'failed';
    const bits = [];
    if (f.chi2_reduced != null) bits.push('χ²ᵣ ' + fmt(f.chi2_reduced, 2));
    if (f.iterations != null) bits.push(f.iterations + ' iterations');
    if (f.identifiable === false) bits.push('not identifiable');
    bits.push(P.ago(f.updated_at || f.created_at));
    return bits.join(' · ');
  }

  function renderDataLists() {
    const sel = P.state.selected || {};
    $('#dataset-list').replaceChildren(...local.datasets.items.map((d) => h('li', {
      class: 'item' + (sel.kind === 'dataset' && sel.id === d.id ? ' selected' : ''), 'data-id': d.id,
      onclick: () => P.select('dataset', d.id) },
      h('div', { class: 'item-title' }, h('span', { text: d.name || P.shortId(d.id.replace(/^ds_/, '')) }),
        h('span', { class: 'mono', style: 'color:var(--faint);font-weight:400', text: d.id.slice(3, 11) })),
      h('div', { class: 'item-sub', text: d.n_points + ' samples · ' + d.columns.map((c) => LABEL[c] || c).join(', ') + ' · ' + P.ago(d.created_at) }),
      h('div', { class: 'item-actions' }, P.iconButton('trash', 'Delete dataset', () => deleteDataset(d), 'danger')))));
    $('#dataset-count').textContent = local.datasets.items.length + (local.datasets.cursor ? '+' : '');
    $('#dataset-more').hidden = !local.datasets.cursor;
    $('#fit-list').replaceChildren(...local.fits.items.map((f) => h('li', {
      class: 'item' + (sel.kind === 'fit' && sel.id === f.id ? ' selected' : ''), 'data-id': f.id, 'data-status': f.status,
      onclick: () => P.select('fit', f.id) },
      h('div', { class: 'item-title' }, h('span', { text: fitTitle(f) }), h('span', { class: 'badge ' + f.status, text: f.status })),
      active(f) ? fitProgress(f, true) : h('div', { class: 'item-sub', text: fitSub(f) }),
      h('div', { class: 'item-actions' },
        active(f) ? P.iconButton('stop', 'Cancel fit', () => cancelFit(f)) : null,
        P.iconButton('trash', 'Delete fit', () => deleteFit(f), 'danger')))));
    $('#fit-count').textContent = local.fits.items.length + (local.fits.cursor ? '+' : '');
    $('#fit-more').hidden = !local.fits.cursor;
  }

  function deleteDataset(d) {
    const fits = local.fits.items.filter((f) => (f.dataset_ids || []).includes(d.id));
    return P.removeItem({ what: 'dataset', id: d.id, label: d.name, path: '/v1/datasets/' + d.id, dependents: 'fits', also: fits.map((f) => f.id),
      text: 'Dataset ' + (d.name || d.id) + ' will be deleted' + (fits.length ? ', with the ' + fits.length + ' fit(s) made on it.' : '.') });
  }

  function deleteFit(f) {
    return P.removeItem({ what: 'fit', id: f.id, path: '/v1/fits/' + f.id,
      text: 'Fit ' + f.id + ' will be deleted' + (active(f) ? ' and its job stopped.' : '.') });
  }

  async function cancelFit(f) {
    try {
      const doc = await api('POST', '/v1/fits/' + f.id + '/cancel');
      P.toast('ok', doc && doc.status === 'cancelled' ? 'Fit cancelled' : 'Cancelling…', f.id);
      await P.refreshLists();
    } catch (err) { P.showError(err, 'cancel the fit'); }
  }

  /* ---- charts of samples ----------------------------------------------- */

  /* Measured samples as points over a faint line that breaks where a
   * sample is missing (null). */
  function sampleSeries(label, color) {
    return P.series(label, alpha(color, 0.3), { width: 1, spanGaps: false,
      points: { show: true, size: 5, space: 0, fill: color, stroke: color, width: 1 } });
  }

  /* Points only (no line): samples over a curve on another grid. */
  function pointSeries(label, color, size) {
    return P.series(label, color, { paths: () => null, points: { show: true, size: size || 5, space: 0, fill: color, stroke: color, width: 1 } });
  }

  function chartOpts(yLabel, series, sync) {
    return {
      scales: { x: { time: false }, y: {} },
      axes: [P.axis('t [s]'), P.axis(yLabel, { size: 56 })],
      series: [{ label: 't', value: (u, v) => fmt(v) }].concat(series),
      cursor: { sync: sync ? { key: sync, setSeries: false } : undefined, drag: { x: true, y: false } },
      legend: { live: true },
    };
  }

  /* ---- the dataset view -------------------------------------------------- */

  function renderDataset(d) {
    P.destroyCharts();
    local.names[d.id] = d.name || local.names[d.id];
    const cols = d.columns || [];
    const sigma = d.sigma || {};
    const missing = d.missing || {};
    const head = h('section', { class: 'card', id: 'dataset-view', 'data-id': d.id, 'data-points': d.n_points },
      h('div', { class: 'detail-head' },
        h('div', null,
          h('div', { class: 'title' }, h('h1', { text: 'Dataset ' + (d.name || P.shortId(d.id)) }), h('span', { class: 'badge', text: 'measured' })),
          h('div', { class: 'sub mono', text: d.id + ' · ' + new Date(d.created_at).toLocaleString() })),
        h('div', { class: 'detail-actions' },
          P.actionButton('write', { class: 'btn primary', id: 'fit-open', onclick: () => toggleFitForm(d) }, 'Fit parameters…'),
          h('button', { type: 'button', class: 'btn', onclick: () => P.download('/v1/datasets/' + d.id + '?format=csv', (d.name || d.id) + '.csv') }, P.icon('download'), 'CSV'),
          P.actionButton('admin', { class: 'btn', onclick: () => deleteDataset(d) }, P.icon('trash'), 'Delete'))),
      h('div', { class: 'kpis' },
        P.kpi('samples', String(d.n_points)),
        P.kpi('columns', cols.map((c) => LABEL[c] || c).join(', ')),
        P.kpi('time span', '[' + (d.t_span || []).map((v) => fmt(v)).join(', ') + ']', 's'),
        P.kpi('noise σ', cols.filter((c) => sigma[c] != null).map((c) => LABEL[c] + ' ' + fmt(sigma[c], 1)).join(' · ') || 'not given'),
        P.kpi('missing', cols.map((c) => LABEL[c] + ' ' + (missing[c] || 0)).join(' · '))),
      d.notes ? h('div', { class: 'spec-line', text: d.notes }) : null,
      h('div', { class: 'fit-panel', id: 'fit-panel', hidden: true }));
    const cards = cols.map((c) => {
      const cc = P.chartCard(LABEL[c] + '(t): measured samples', UNIT[c] + ' · ' + (d.n_points - (missing[c] || 0)) + ' of ' + d.n_points + ' present');
      cc.body.id = 'ds-chart-' + c;
      return cc;
    });
    const fitsCard = h('section', { class: 'card chart-card full', id: 'dataset-fits' },
      h('header', null, h('h3', { text: 'Fits on this dataset' })), fitsTable(d));
    $('#detail').replaceChildren(head, h('div', { class: 'charts', id: 'dataset-charts' }, cards.map((c) => c.card), fitsCard));
    if (!d.t) return;
    cols.forEach((c, i) => P.mount(cards[i].body, chartOpts(LABEL[c] + ' [' + UNIT[c] + ']', [sampleSeries(LABEL[c], COLOR[c])], 'ds'),
      [d.t, P.clean(d.y[c])], 240));
  }

  function fitsTable(d) {
    const fits = local.fits.items.filter((f) => (f.dataset_ids || []).includes(d.id));
    if (!fits.length) return h('p', { class: 'hint', text: 'None yet: start one with “Fit parameters…”.' });
    return h('table', { class: 'metrics' },
      h('thead', null, h('tr', null, ['fit', 'method', 'status', 'free values', 'χ²ᵣ', 'created'].map((t) => h('th', { text: t })))),
      h('tbody', null, fits.map((f) => h('tr', { class: 'link-row', onclick: () => P.select('fit', f.id) },
        h('td', { class: 'mono', text: f.id }), h('td', { text: f.method }), h('td', null, h('span', { class: 'badge ' + f.status, text: f.status })),
        h('td', { text: ((f.spec && f.spec.free) || []).join(', ') }), h('td', { text: fmt(f.chi2_reduced, 2) }), h('td', { text: P.ago(f.created_at) })))));
  }

  /* ---- the fit form --------------------------------------------------- */

  /* Start values: the standard parameters, the run's first sample. */
  function fitRow(q, d) {
    const isY0 = q.startsWith('y0.');
    const key = isY0 ? q.slice(3) : q;
    const std = P.state.cases && P.state.cases.params ? P.state.cases.params : {};
    const measured = isY0 && (d.columns || []).includes(key);
    const free = DEFAULT_FREE.includes(q) && (!isY0 || measured);
    const val = h('input', { name: 'val.' + q, inputmode: 'decimal', value: isY0 ? (measured ? '' : '0') : String(std[key] != null ? std[key] : ''),
      placeholder: isY0 ? 'first sample' : '', 'data-field': (free ? 'initial.' : isY0 ? 'y0.' : 'params.') + (isY0 ? key : q) });
    const box = h('input', { type: 'checkbox', name: 'free.' + q, checked: free || null, 'aria-label': q + ' free' });
    const bound = (side) => (isY0 ? h('td') : h('td', null, h('input', { name: side + '.' + q, inputmode: 'decimal', 'data-field': 'bounds.' + q, placeholder: side === 'lo' ? 'lower' : 'upper' })));
    box.addEventListener('change', () => {
      if (!isY0) val.dataset.field = (box.checked ? 'initial.' : 'params.') + q;
      row.classList.toggle('free', box.checked);
    });
    const row = h('tr', { class: free ? 'free' : null, 'data-q': q },
      h('td', null, box), h('td', { class: 'label' }, isY0 ? LABEL[key] + '₀' : q, h('em', { text: ' ' + (isY0 ? UNIT[key] : PARAM_UNIT[q]) })),
      h('td', null, val), bound('lo'), bound('hi'));
    return row;
  }

  function fitRequest(form, d) {
    const el = form.elements;
    const num = (n) => (el[n] ? P.numberOrNull(el[n].value) : null);
    const body = { dataset_id: d.id, method: el.method.value, free: [] };
    const params = {}, y0 = {}, initial = {}, bounds = {};
    for (const q of PARAMS.concat(Y0)) {
      const free = el['free.' + q].checked;
      const v = num('val.' + q);
      if (free) body.free.push(q);
      if (q.startsWith('y0.')) { if (v != null) y0[q.slice(3)] = v; }
      else if (free) { if (v != null) initial[q] = v; }
      else if (v != null) params[q] = v;
      const lo = num('lo.' + q), hi = num('hi.' + q);
      if (free && (lo != null || hi != null)) bounds[q] = [lo, hi];
    }
    if (Object.keys(params).length) body.params = params;
    if (Object.keys(y0).length) body.y0 = y0;
    if (Object.keys(initial).length) body.initial = initial;
    if (Object.keys(bounds).length) body.bounds = bounds;
    if (num('max_iter') != null) body.max_iter = num('max_iter');
    return body;
  }

  /* A 422 on free[k] marks the k-th ticked box. */
  function markFree(form, err) {
    const ticked = [...form.querySelectorAll('input[type=checkbox]:checked')];
    for (const e of (err && err.errors) || []) {
      const m = /^free\[(\d+)\]$/.exec(e.field || '');
      if (m && ticked[+m[1]]) ticked[+m[1]].closest('tr').classList.add('invalid-row');
      if (e.field === 'free') ticked.forEach((b) => b.closest('tr').classList.add('invalid-row'));
    }
  }

  function toggleFitForm(d) {
    const panel = $('#fit-panel');
    if (!panel.hidden) { panel.hidden = true; return; }
    const errors = h('div', { class: 'form-errors', role: 'alert', hidden: true });
    const form = h('form', { novalidate: true, autocomplete: 'off', id: 'fit-form' },
      h('div', { class: 'fit-top' },
        h('label', { class: 'field' }, h('span', { text: 'method' }),
          h('select', { name: 'method', 'data-field': 'method' }, h('option', { value: 'least_squares', text: 'least squares (Levenberg-Marquardt)' }),
            h('option', { value: 'pinn', text: 'PINN (trainable parameters)' }))),
        h('label', { class: 'field' }, h('span', { text: 'max iterations' }), h('input', { name: 'max_iter', inputmode: 'numeric', placeholder: '200', 'data-field': 'max_iter' })),
        h('p', { class: 'hint', text: 'Tick the values to fit. A free value starts at its value (a start state left empty: the first measured sample, else 0); the others stay fixed. k1 and k2 enter only as k1 + k2: free one of them.' })),
      h('table', { class: 'metrics fit-table' },
        h('thead', null, h('tr', null, ['free', 'value', 'start / fixed value', 'lower bound', 'upper bound'].map((t) => h('th', { text: t })))),
        h('tbody', null, PARAMS.concat(Y0).map((q) => fitRow(q, d)))),
      errors,
      h('div', { class: 'form-actions' },
        h('button', { type: 'button', class: 'btn ghost', onclick: () => { panel.hidden = true; } }, 'Cancel'),
        h('button', { type: 'submit', class: 'btn primary', id: 'fit-start' }, 'Start the fit')));
    form.addEventListener('input', (e) => { e.target.classList.remove('invalid'); const r = e.target.closest('tr'); if (r) r.classList.remove('invalid-row'); });
    form.addEventListener('submit', async (e) => {
      e.preventDefault();
      const btn = $('#fit-start');
      btn.disabled = true;
      try {
        const f = await api('POST', '/v1/fits', fitRequest(form, d));
        P.toast('ok', 'Fit queued', f.id + ' is ' + f.status + '.');
        await P.refreshLists();
        P.select('fit', f.id);
      } catch (err) {
        btn.disabled = false;
        if (err.status === 422 || err.status === 400) { P.formErrors(form, errors, err); markFree(form, err); }
        else P.showError(err, 'start the fit');
      }
    });
    panel.replaceChildren(form);
    panel.hidden = false;
  }

  /* ---- the fit view ------------------------------------------------------- */

  /* Least squares reports its iteration and cost (no end known: a moving
   * bar); a PINN fit its epoch of epochs_total and loss (a filling bar). */
  function fitProgress(f, compact) {
    const p = f.progress || {};
    if (p.fraction != null) return P.progressBar(f, compact);
    const frac = p.epochs_total ? Math.max(0, Math.min(1, p.epoch / p.epochs_total)) : null;
    const text = f.status === 'queued' ? (f.queue_position != null ? '#' + f.queue_position + ' in the queue' + (compact ? '' : ' · ' + P.startText(f)) : 'waiting for a worker')
      : frac != null ? 'epoch ' + p.epoch + ' / ' + p.epochs_total + (p.loss != null ? ' · loss ' + fmt(p.loss, 3) : '')
      : p.iteration != null ? 'iteration ' + p.iteration + (p.cost != null ? ' · cost ' + fmt(p.cost, 3) : '') : 'starting…';
    const bar = frac != null
      ? h('div', { class: 'bar ' + f.status, role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100, 'aria-valuenow': Math.round(frac * 100) },
        h('i', { style: 'width:' + (frac * 100).toFixed(1) + '%' }))
      : h('div', { class: 'bar indeterminate ' + f.status, role: 'progressbar', 'aria-valuetext': text }, h('i'));
    return h('div', { class: 'progress', 'data-role': 'progress' }, bar, h('span', { class: 'eta', text }));
  }

  function fitJob(f) {
    return h('div', { class: 'job', id: 'fit-job' },
      h('div', { class: 'job-line' }, h('b', { text: f.status === 'queued' ? 'Queued: ' + P.queueText(f) : 'Fitting ' + ((f.spec && f.spec.free) || []).length + ' values' }),
        h('span', { text: f.method })),
      fitProgress(f));
  }

  function wall(f) {
    const j = f.job || {};
    const s = (Date.parse(j.finished_at) - Date.parse(j.started_at)) / 1000;
    return isFinite(s) ? (s < 1 ? fmt(s * 1000, 1) + ' ms' : P.duration(s)) : '–';
  }

  function renderFit(f) {
    P.destroyCharts();
    const ids = f.dataset_ids || [];
    const done = f.status === 'succeeded';
    const dsLinks = ids.length ? ids.flatMap((id, i) => [i ? ', ' : null, h('a', { onclick: () => P.select('dataset', id), text: dsName(id) })]) : ['inline data'];
    const head = h('section', { class: 'card', id: 'fit-view', 'data-id': f.id, 'data-status': f.status },
      h('div', { class: 'detail-head' },
        h('div', null,
          h('div', { class: 'title' }, h('h1', { text: 'Fit ' + fitTitle(f) }), h('span', { class: 'badge ' + f.status, id: 'fit-status', text: f.status })),
          h('div', { class: 'sub' }, h('span', { class: 'mono', text: f.id }), ' · on ', dsLinks, ' · ' + new Date(f.created_at).toLocaleString())),
        h('div', { class: 'detail-actions' },
          active(f) ? P.actionButton('write', { class: 'btn', onclick: () => cancelFit(f) }, P.icon('stop'), 'Cancel') : null,
          f.simulation_id ? h('button', { type: 'button', class: 'btn', onclick: () => P.select('sim', f.simulation_id) }, 'Best-fit simulation') : null,
          f.model_id ? h('button', { type: 'button', class: 'btn', onclick: () => P.select('model', f.model_id) }, 'PINN model') : null,
          P.actionButton('admin', { class: 'btn', onclick: () => deleteFit(f) }, P.icon('trash'), 'Delete'))),
      done ? h('div', { class: 'kpis', id: 'fit-kpis' },
        f.cost != null ? P.kpi('cost', fmt(f.cost, 3)) : null,
        f.losses ? P.kpi('data loss', fmt(f.losses.data, 2)) : null,
        f.losses ? P.kpi('physics loss', fmt(f.losses.physics, 2)) : null,
        P.kpi('χ² reduced', fmt(f.chi2_reduced, 3), f.absolute_sigma ? 'σ given' : f.cost != null ? 'σ from residuals' : null),
        f.epochs != null ? P.kpi('epochs', P.count(f.epochs), f.iterations != null ? '+ ' + f.iterations + ' L-BFGS' : null)
          : P.kpi('iterations', String(f.iterations), f.nfev != null ? f.nfev + ' f evals' : null),
        f.rank != null ? P.kpi('rank', f.rank + ' / ' + f.n_free, f.identifiable === false ? 'not identifiable' : 'identifiable')
          : P.kpi('free values', String(f.n_free), f.identifiable === false ? 'not identifiable' : null),
        Object.entries(f.residual_rms || {}).map(([k, v]) => P.kpi('RMS ' + (LABEL[k] || k), fmt(v, 2), UNIT[k])),
        P.kpi('wall time', wall(f))) : null,
      active(f) ? fitJob(f) : null,
      f.status === 'failed' ? h('div', { class: 'error-box', id: 'fit-error', text: 'The fit failed: ' + (f.error || 'no reason given') }) : null,
      (f.warnings || []).length ? h('div', { class: 'warn-box', id: 'fit-warnings' }, h('b', { text: 'Warnings' }), h('ul', null, f.warnings.map((w) => h('li', { text: w })))) : null,
      done && f.message ? h('div', { class: 'spec-line', text: f.message }) : null);
    const parts = [head];
    if (done) parts.push(resultCharts(f));
    $('#detail').replaceChildren(...parts);
    if (done) drawResult(f);
  }

  function updateFit(f) {
    const job = $('#fit-job');
    if (job) job.replaceWith(fitJob(f));
  }

  function resultCharts(f) {
    const runs = (f.dataset_ids || []).length;
    const pick = runs > 1 ? h('label', { class: 'field run-pick' }, h('span', { text: 'run' }),
      h('select', { id: 'fit-run' }, f.dataset_ids.map((id, i) => h('option', { value: String(i), text: (i + 1) + ': ' + dsName(id) })))) : null;
    const fitCard = h('section', { class: 'card chart-card full' },
      h('header', null, h('h3', { text: 'Measured samples against the best fit' }), pick), h('div', { class: 'charts inner', id: 'fit-curves' }));
    const resid = P.chartCard('Residuals (model − data)', null, true);
    resid.body.id = 'fit-resid';
    const est = h('section', { class: 'card chart-card full', id: 'fit-estimates' },
      h('header', null, h('h3', { text: 'Estimates' }), h('span', { class: 'note', text: ciNote(f) })), estimatesTable(f));
    const bars = h('section', { class: 'card chart-card', id: 'fit-errorbars-card' },
      h('header', null, h('h3', { text: 'Error bars' }), h('span', { class: 'note', text: 'relative to each estimate' })),
      h('div', { class: 'plot', id: 'fit-errorbars' }),
      h('p', { class: 'hint', text: (ensemble(f) ? 'Bars: the members’ range; caps: ± 1 spread' : 'Bars: the 95% interval; caps: ± 1 standard error')
        + '; orange ring: the start value (an arrow when off the axis).' }));
    const corr = h('section', { class: 'card chart-card', id: 'fit-corr-card' },
      h('header', null, h('h3', { text: 'Correlation of the estimates' })), h('div', { class: 'plot', id: 'fit-corr' }));
    const hidden = h('section', { class: 'card chart-card full', id: 'fit-hidden' },
      h('header', null, h('h3', { text: 'States nobody measured: PINN against least squares' }), h('span', { class: 'note', id: 'hidden-note' })),
      h('div', { class: 'hidden-controls', id: 'hidden-controls' }), h('div', { class: 'charts inner', id: 'hidden-charts' }), h('div', { id: 'hidden-table' }));
    return h('div', { class: 'charts', id: 'fit-charts' }, fitCard, resid.card, est, bars, corr, hidden);
  }

  /* A PINN fit's estimates: a seed ensemble (mean, spread), no covariance. */
  const ensemble = (f) => Object.values(f.estimates || {}).some((e) => e.stderr == null && e.spread != null);

  function ciNote(f) {
    if (ensemble(f)) {
      const u = f.uncertainty || {};
      return 'seed ensemble' + (u.members ? ' of ' + u.members : '') + ': the spread over trainings, not a standard error';
    }
    const c = f.ci95 || {};
    return c.distribution ? '95% interval: ' + (c.distribution === 'normal' ? 'normal' : "Student's t, " + c.dof + ' dof') + ', ± ' + fmt(c.quantile, 4) + ' σ' : '';
  }

  /* The start value of a free name: the request's initial, params or y0. */
  function startOf(f, name) {
    const sp = f.spec || {};
    if (sp.initial && sp.initial[name] != null) return sp.initial[name];
    if (name.startsWith('y0.')) { const y = Array.isArray(sp.y0) ? sp.y0[0] : sp.y0; return y ? y[name.slice(3)] : null; }
    return sp.params && sp.params[name] != null ? sp.params[name] : null;
  }

  /* Rows for the table and the error bars: the 95% interval and the
   * standard error, or for an ensemble the members' range and spread. */
  function estimateRows(f) {
    return Object.entries(f.estimates || {}).map(([name, e]) => {
      const m = e.members || [];
      const range = e.ci95 ? e.ci95 : m.length ? [Math.min(...m), Math.max(...m)] : [null, null];
      return { name, value: e.value, stderr: e.stderr != null ? e.stderr : e.spread != null ? e.spread : null,
        lo: range[0], hi: range[1], start: startOf(f, name) };
    });
  }

  function estimatesTable(f) {
    const ens = ensemble(f);
    const heads = ens ? ['free value', 'estimate (mean)', 'spread', 'members: min, max', 'rel. spread', 'start']
      : ['free value', 'estimate', 'std. error', '95% interval', 'rel. error', 'start'];
    return h('table', { class: 'metrics', id: 'estimates-table', 'data-kind': ens ? 'ensemble' : 'covariance' },
      h('thead', null, h('tr', null, heads.map((t) => h('th', { text: t })))),
      h('tbody', null, estimateRows(f).map((r) => h('tr', { 'data-name': r.name },
        h('td', { class: 'label', text: r.name }),
        h('td', { class: 'est-value', text: sig(r.value, 6) }),
        h('td', { class: 'est-stderr', text: sig(r.stderr, 3) }),
        h('td', { class: 'est-ci', text: r.lo != null ? '[' + sig(r.lo, 6) + ', ' + sig(r.hi, 6) + ']' : '–' }),
        h('td', { text: r.stderr != null && r.value ? sig(100 * r.stderr / Math.abs(r.value), 2) + '%' : '–' }),
        h('td', { text: r.start != null ? sig(r.start, 4) : r.name.startsWith('y0.') ? 'first sample' : 'standard' })))));
  }

  /* The data the result's charts need, per run: the dataset and the
   * best-fit simulation. */
  async function drawResult(f) {
    const sel = P.state.selected;
    P.errorBars($('#fit-errorbars'), estimateRows(f));
    drawCorrelation(f);
    const runs = (f.dataset_ids || []).length || 1;
    const docs = await Promise.all([...Array(runs).keys()].map((r) => Promise.all([
      f.dataset_ids && f.dataset_ids[r] ? api('GET', '/v1/datasets/' + f.dataset_ids[r]) : null,
      simOf(f, r) ? api('GET', '/v1/simulations/' + simOf(f, r)) : null])));
    if (P.state.selected !== sel) return;
    const draw = (r) => { const [ds, sim] = docs[r]; drawRun(f, r, ds, sim); };
    draw(0);
    const pick = $('#fit-run');
    if (pick) pick.addEventListener('change', () => draw(+pick.value));
    await drawHidden(f, docs[0][0], docs[0][1]);
  }

  const simOf = (f, r) => (f.simulation_ids && f.simulation_ids[r]) || (r === 0 ? f.simulation_id : null);

  /* One chart per measured column: the samples as points, the best-fit
   * trajectory as a line (two grids, joined by uPlot). */
  function drawRun(f, r, ds, sim) {
    const box = $('#fit-curves');
    P.state.charts = P.state.charts.filter((c) => { if (box.contains(c.el) || c.el.id === 'fit-resid') { c.u.destroy(); return false; } return true; });
    if (!ds) { box.replaceChildren(h('div', { class: 'chart-empty', text: 'The data was given inline; see the best-fit simulation.' })); return; }
    const cards = ds.columns.map((c) => { const cc = P.chartCard(LABEL[c] + '(t): data and best fit', UNIT[c]); cc.body.id = 'fit-' + c; return cc; });
    box.replaceChildren(...cards.map((c) => c.card));
    box.dataset.dataset = ds.id;
    ds.columns.forEach((c, i) => {
      const tables = [[ds.t, P.clean(ds.y[c])]];
      if (sim) tables.push([sim.t, P.clean(sim.y[c])]);
      const series = [pointSeries('measured', COLOR[c])];
      if (sim) series.push(P.series('best fit', LS_COLOR, { width: 2, spanGaps: true }));
      P.mount(cards[i].body, chartOpts(LABEL[c] + ' [' + UNIT[c] + ']', series, 'fit'), tables.length > 1 ? uPlot.join(tables) : tables[0], 260);
    });
    drawResiduals(f, r, ds);
  }

  /* Residuals in units of sigma when the dataset gives one, else as they
   * are (then each column in its own units). */
  function drawResiduals(f, r, ds) {
    const run = f.residuals && f.residuals.runs && f.residuals.runs[r];
    const el = $('#fit-resid');
    if (!run) { el.replaceChildren(h('div', { class: 'chart-empty', text: 'No residuals in the document.' })); return; }
    const cols = STATE.filter((c) => Array.isArray(run[c]));
    const sigma = ds.sigma || {};
    const scaled = cols.every((c) => sigma[c] > 0);
    el.dataset.units = scaled ? 'sigma' : 'raw';
    const data = [run.t].concat(cols.map((c) => P.clean(run[c]).map((v) => (v == null ? null : scaled ? v / sigma[c] : v))));
    const series = cols.map((c) => pointSeries(LABEL[c], COLOR[c], 4));
    const note = el.closest('.chart-card').querySelector('header');
    if (!note.querySelector('.note')) note.append(h('span', { class: 'note', text: scaled ? 'in units of each column’s σ' : 'in each column’s units' }));
    P.mount(el, chartOpts(scaled ? 'residual / σ' : 'residual', series, 'fit'), data, 220);
  }

  function drawCorrelation(f) {
    const c = f.correlation;
    const el = $('#fit-corr');
    if (!c || !c.names || !c.names.length) {
      el.replaceChildren(h('div', { class: 'chart-empty', text: ensemble(f) ? 'A seed ensemble has no covariance: the least-squares fit of this dataset has one.' : 'No correlation matrix.' }));
      return;
    }
    el.dataset.names = JSON.stringify(c.names);
    const n = c.names.length;
    P.heatmap(el, {
      nx: n, ny: n, yDown: true, square: true, value: (i, j) => c.matrix[j][i], xNames: c.names, yNames: c.names,
      lo: -1, hi: 1, scale: 'diverging', legend: 'correlation',
      text: (i, j) => (c.matrix[j][i] == null ? '' : c.matrix[j][i].toFixed(2)),
      tip: (i, j) => c.names[j] + ' · ' + c.names[i] + ': ' + fmt(c.matrix[j][i], 4),
      height: Math.max(220, Math.min(380, 44 * n + 50)),
    });
  }

  /* ---- the states nobody measured --------------------------------------- */

  /* The fits of the same (first) dataset, newest first. */
  function siblings(f) {
    const ds = (f.dataset_ids || [])[0];
    return local.fits.items.filter((g) => g.id !== f.id && g.status === 'succeeded' && (g.dataset_ids || [])[0] === ds);
  }

  /* The least-squares trajectory and the PINN: a PINN fit compares with a
   * least-squares fit of its dataset; a least-squares fit with the model of
   * a PINN fit of its dataset, or any trained model the user picks. */
  async function drawHidden(f, ds, sim) {
    const ctl = $('#hidden-controls');
    if (!ctl) return;
    const sel = P.state.selected;
    let lsFit = f.model_id ? siblings(f).find((g) => g.method !== 'pinn' && g.simulation_id) : f;
    const lsSim = f.model_id ? (lsFit ? await api('GET', '/v1/simulations/' + lsFit.simulation_id) : null) : sim;
    if (P.state.selected !== sel) return;
    const hiddenCols = STATE.filter((k) => !(ds ? ds.columns : []).includes(k));
    const states = hiddenCols.length ? hiddenCols : ['v', 'omega'];
    const pinnFits = siblings(f).filter((g) => g.model_id);
    const models = f.model_id ? [{ id: f.model_id, label: 'this fit’s PINN' }]
      : pinnFits.map((g) => ({ id: g.model_id, label: 'PINN fit ' + g.id }))
        .concat(P.state.models.items.filter((m) => m.status === 'succeeded').map((m) => ({ id: m.id, label: 'model ' + (m.name || P.shortId(m.id)) })));
    const pick = h('select', { id: 'hidden-model' }, h('option', { value: '', text: models.length ? 'choose a PINN…' : 'no trained PINN yet' }),
      models.map((m) => h('option', { value: m.id, text: m.label })));
    ctl.replaceChildren(h('label', { class: 'field' }, h('span', { text: 'PINN' }), pick),
      h('p', { class: 'hint', text: lsSim ? 'Least squares: the best-fit trajectory (' + (lsFit ? lsFit.id : f.id) + '). '
        + (hiddenCols.length ? 'Unmeasured here: ' + hiddenCols.map((k) => LABEL[k]).join(', ') + '.' : 'Every state was measured; v and ω shown.')
        : 'No least-squares fit of this dataset yet: the PINN is shown alone.' }));
    $('#hidden-charts').dataset.ls = lsSim ? (lsFit ? lsFit.id : f.id) : '';
    const draw = () => drawHiddenCharts(pick.value, lsSim, states, ds);
    pick.addEventListener('change', draw);
    if (models.length && (f.model_id || pinnFits.length)) pick.value = models[0].id;
    await draw();
  }

  async function drawHiddenCharts(modelId, lsSim, states, ds) {
    const box = $('#hidden-charts');
    const sel = P.state.selected;
    P.state.charts = P.state.charts.filter((c) => { if (box.contains(c.el)) { c.u.destroy(); return false; } return true; });
    $('#hidden-table').replaceChildren();
    if (!modelId && !lsSim) { box.replaceChildren(h('div', { class: 'chart-empty', text: 'Nothing to show yet.' })); return; }
    const t = lsSim ? lsSim.t : null;
    let pinn = null;
    if (modelId) {
      try {
        const span = ds && ds.t_span ? ds.t_span : [0, 10];
        pinn = await api('POST', '/v1/models/' + encodeURIComponent(modelId) + '/predict', t ? { t } : { t_span: span, n_points: 1000 });
      } catch (err) { P.showError(err, 'predict with the PINN'); }
      if (P.state.selected !== sel) return;
    }
    const tt = t || (pinn && pinn.t);
    if (!tt) { box.replaceChildren(h('div', { class: 'chart-empty', text: 'Nothing to show yet.' })); return; }
    const cards = states.map((k) => { const c = P.chartCard(LABEL[k] + '(t)', UNIT[k]); c.body.id = 'hidden-' + k; return c; });
    box.replaceChildren(...cards.map((c) => c.card));
    box.dataset.model = modelId || '';
    states.forEach((k, i) => {
      const cols = [];
      if (lsSim) cols.push({ label: 'least squares', color: LS_COLOR, data: lsSim.y[k], opts: { width: 3 } });
      if (pinn) cols.push({ label: 'PINN', color: P.PINN, data: pinn.y[k], opts: { width: 1.5, dash: [6, 4] } });
      P.timeChart(cards[i].body, tt, cols, LABEL[k] + ' [' + UNIT[k] + ']', { sync: 'hidden' });
    });
    if (pinn && lsSim) $('#hidden-table').replaceChildren(hiddenTable(states, lsSim, pinn));
    $('#hidden-note').textContent = tt.length + ' points';
  }

  /* Max and RMS of PINN − least squares per state, over the shared grid. */
  function hiddenTable(states, ls, pinn) {
    const stat = (k) => {
      let mx = 0, ss = 0, n = 0;
      ls.y[k].forEach((a, i) => { const b = pinn.y[k][i]; if (a != null && b != null) { const d = Math.abs(b - a); mx = Math.max(mx, d); ss += d * d; n++; } });
      return { max: n ? mx : null, rms: n ? Math.sqrt(ss / n) : null };
    };
    const s = states.map(stat);
    return h('table', { class: 'metrics', id: 'hidden-diff' },
      h('thead', null, h('tr', null, h('th', { text: '|PINN − least squares|' }), states.map((k) => h('th', { text: LABEL[k] + ' [' + UNIT[k] + ']' })))),
      h('tbody', null,
        h('tr', { 'data-stat': 'max' }, h('td', { class: 'label', text: 'max' }), s.map((v, i) => h('td', { 'data-state': states[i], text: sig(v.max, 4) }))),
        h('tr', { 'data-stat': 'rms' }, h('td', { class: 'label', text: 'RMS' }), s.map((v, i) => h('td', { 'data-state': states[i], text: sig(v.rms, 4) })))));
  }

  /* ---- registration ----------------------------------------------------- */

  P.view('dataset', { what: 'the dataset', load: (id) => api('GET', '/v1/datasets/' + id), render: renderDataset });
  P.view('fit', {
    what: 'the fit',
    load: (id) => api('GET', '/v1/fits/' + id + '?residuals=true'),
    render: renderFit, update: updateFit, active,
  });
  P.list({ refresh: refreshDataLists, render: renderDataLists, busy: () => local.fits.items.some(active) });
  document.addEventListener('DOMContentLoaded', () => {
    setupUpload();
    $('#dataset-more').addEventListener('click', () => P.loadMore(local.datasets));
    $('#fit-more').addEventListener('click', () => P.loadMore(local.fits));
  });
})();
