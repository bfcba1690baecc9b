/*
 * compare.js: experiments in the dashboard.
 *
 * - Many runs side by side: a checkbox on every simulation and model of the
 *   lists; "Compare" opens the view "#compare/ID,ID,..." with their
 *   trajectories, phase portraits, errors and (models) loss curves overlaid
 *   in tabs, and beside them a sortable table: for models the metrics of
 *   POST /v1/comparisons with the hyperparameters that differ
 *   (GET /v1/models?view=compare), for simulations the spec fields that
 *   differ with the solver's figures.
 * - Versions of a model (GET /v1/models/{name}/versions) in the model view:
 *   their metrics and changes, aliases set, moved and deleted, and a
 *   retraining from a version (POST .../versions with init_from).
 * - Tags as chips on every list item and detail view, notes edited in
 *   place (PATCH), and the lists filtered by tag and status.
 * The view's state (tab, metric, sort, against, zoom) is in the URL
 * (state.js), and so is the list filter (tag, status), kept from item to
 * item. Built on app.js (window.pendulumd), plots.js and state.js.
 */
(function () {
  'use strict';
  const P = window.pendulumd;
  const { h, $, api, fmt, STATE, LABEL, UNIT } = P;
  const VS = P.viewState;

  const MAX = 8;   // POST /v1/comparisons takes 1 to 8 models
  const PALETTE = ['#2457d6', '#e0402b', '#16794c', '#d9730d', '#7a3fd1', '#0e7490', '#c11574', '#8a5a00'];
  const REF_COLOR = 'rgba(29,35,48,.45)';
  const METRICS = { rmse: 'RMSE', mae: 'MAE', max_abs: 'max |error|', rel_l2: 'relative L2' };
  const MODEL_TABS = { traj: 'Trajectories', phase: 'Phase portraits', error: 'Errors', loss: 'Loss curves' };
  const SIM_TABS = { traj: 'Trajectories', phase: 'Phase portraits', error: 'Differences' };
  const PATHS = { sim: '/v1/simulations/', model: '/v1/models/', dataset: '/v1/datasets/', fit: '/v1/fits/' };
  const HEADS = { sim: '#sim-view', model: '#model-view', dataset: '#dataset-view', fit: '#fit-view' };
  const LIST_PATH = { sim: '/v1/simulations', model: '/v1/models', dataset: '/v1/datasets', fit: '/v1/fits' };
  const LIST_EL = { sim: '#sim-list', model: '#model-list', dataset: '#dataset-list', fit: '#fit-list' };

  // Checked ids, in the order checked; kept in the tab's sessionStorage so
  // that a reload keeps them.
  const PICK_KEY = 'pendulumd.picked';
  const picked = (() => {
    try { const p = JSON.parse(sessionStorage.getItem(PICK_KEY)); if (p && Array.isArray(p.sim) && Array.isArray(p.model)) return p; } catch (_) { /* none kept */ }
    return { sim: [], model: [] };
  })();
  const keepPicks = () => sessionStorage.setItem(PICK_KEY, JSON.stringify(picked));
  /* The list filter lives in the URL (state.js: "tag", repeated, and
   * "status", kept from item to item); filterNow() reads it. */
  VS.sticky(['tag', 'status']);
  const STATUSES = ['succeeded', 'running', 'queued', 'failed', 'cancelled'];
  const filterNow = () => {
    const q = VS.get();
    const status = q.get('status') || '';
    return { tags: [...new Set(q.getAll('tag').filter(Boolean))], status: STATUSES.includes(status) ? status : '' };
  };
  let shownFilter = '';   // the filter the lists were last loaded with

  const kindOf = (id) => (/^sim_/.test(id) ? 'sim' : 'model');
  const colour = (i) => PALETTE[i % PALETTE.length];
  const num = (v) => (v == null || !isFinite(v) ? null : v);

  /* ---- tags: chips and the editor ---------------------------------------- */

  function chips(tags, onremove) {
    return h('span', { class: 'chips' }, (tags || []).map((t) => h('span', { class: 'chip', 'data-tag': t },
      h('span', { text: t, onclick: (e) => { e.stopPropagation(); addFilterTag(t); }, title: 'Show only items tagged ' + t }),
      onremove ? h('button', { type: 'button', class: 'chip-x', title: 'Remove tag ' + t, 'aria-label': 'Remove tag ' + t,
        onclick: (e) => { e.stopPropagation(); onremove(t); } }, '×') : null)));
  }

  /* PATCH tags and/or notes; the answer (the GET document) updates the
   * detail shown, and the lists their chips. */
  async function patch(kind, id, body) {
    const doc = await api('PATCH', PATHS[kind] + encodeURIComponent(id), body);
    const d = P.state.detail;
    if (d && d.id === doc.id) { d.tags = doc.tags; d.notes = doc.notes; }
    await P.refreshLists();
    return doc;
  }

  /* The tags and notes of the item in a detail view's head card. */
  function metaStrip(kind, doc) {
    const strip = h('div', { class: 'meta-strip', id: 'meta-strip', 'data-for': doc.id });
    const draw = () => {
      const tags = doc.tags || [];
      const input = h('input', { class: 'tag-input', id: 'tag-input', placeholder: 'add a tag', maxlength: 32, 'aria-label': 'add a tag', 'data-field': 'tags' });
      const errors = h('span', { class: 'meta-error', role: 'alert' });
      const save = async (next, body) => {
        try {
          const d = await patch(kind, doc.id, body || { tags: next });
          doc.tags = d.tags; doc.notes = d.notes;
          draw();
        } catch (err) {
          if (err.status === 422) { errors.textContent = err.errors.map((e) => e.message).join('; ') || err.message; input.classList.add('invalid'); }
          else P.showError(err, 'save the tags');
        }
      };
      input.addEventListener('keydown', (e) => {
        if (e.key !== 'Enter') return;
        e.preventDefault();
        const t = input.value.trim();
        if (t && !tags.includes(t)) save(tags.concat([t]));
      });
      const notes = h('div', { class: 'notes', id: 'notes', title: 'Click to edit the notes', tabindex: 0 },
        doc.notes ? h('span', { class: 'notes-text', text: doc.notes }) : h('span', { class: 'notes-empty', text: 'No notes: click to add.' }));
      const edit = () => notesEditor(kind, doc, strip, draw);
      notes.addEventListener('click', edit);
      notes.addEventListener('keydown', (e) => { if (e.key === 'Enter') edit(); });
      strip.replaceChildren(h('div', { class: 'meta-tags' }, h('span', { class: 'meta-k', text: 'tags' }),
        chips(tags, (t) => save(tags.filter((x) => x !== t))), input, errors),
      h('div', { class: 'meta-notes' }, h('span', { class: 'meta-k', text: 'notes' }), notes));
    };
    draw();
    return strip;
  }

  function notesEditor(kind, doc, strip, done) {
    const box = strip.querySelector('.meta-notes');
    const area = h('textarea', { id: 'notes-input', rows: 3, maxlength: 4096, 'data-field': 'notes' });
    area.value = doc.notes || '';
    const err = h('span', { class: 'meta-error', role: 'alert' });
    const save = async () => {
      const text = area.value.trim();
      try {
        const d = await patch(kind, doc.id, { notes: text ? area.value : null });
        doc.notes = d.notes; doc.tags = d.tags;
        done();
      } catch (e) {
        if (e.status === 422) { err.textContent = e.errors.map((x) => x.message).join('; '); area.classList.add('invalid'); }
        else P.showError(e, 'save the notes');
      }
    };
    area.addEventListener('keydown', (e) => {
      if (e.key === 'Escape') done();
      if (e.key === 'Enter' && (e.ctrlKey || e.metaKey)) save();
    });
    box.replaceChildren(h('span', { class: 'meta-k', text: 'notes' }),
      h('div', { class: 'notes-edit' }, area,
        h('div', { class: 'form-actions' }, err,
          h('button', { type: 'button', class: 'btn ghost small', onclick: done }, 'Cancel'),
          h('button', { type: 'button', class: 'btn primary small', id: 'notes-save', onclick: save }, 'Save notes'))));
    area.focus();
  }

  /* After a detail view is drawn: its tags and notes (kept while the same
   * item stays, so that an edit in progress survives a poll), and for a
   * model its versions. */
  P.hook('shown', (sel, doc) => {
    const head = HEADS[sel.kind] && $(HEADS[sel.kind]);
    if (!head || !doc || !doc.id) return;
    const old = $('#meta-strip');
    if (!old || old.dataset.for !== doc.id || !head.contains(old)) {
      if (old) old.remove();
      head.append(metaStrip(sel.kind, doc));
    }
    if (sel.kind === 'model') versionsCard(doc);
  });

  /* ---- the sidebar: filter, checkboxes, chips --------------------------- */

  function listFilter(path) {
    const filter = filterNow();
    const q = new URLSearchParams();
    filter.tags.forEach((t) => q.append('tag', t));
    if (filter.status && (path === LIST_PATH.model || path === LIST_PATH.fit)) q.set('status', filter.status);
    const s = q.toString();
    return s ? '&' + s : '';
  }

  function addFilterTag(t) {
    const filter = filterNow();
    if (filter.tags.includes(t)) return;
    setFilter({ tag: filter.tags.concat([t]) });
  }

  /* A new filter is a history entry: back undoes it. */
  function setFilter(changes) {
    VS.set(changes, true);
    applyFilter();
  }

  async function applyFilter() {
    renderFilter();
    shownFilter = JSON.stringify(filterNow());
    try { await P.refreshLists(); } catch (err) { P.showError(err, 'filter the lists'); }
  }

  function renderFilter() {
    const box = $('#filter-tags');
    if (!box) return;
    const filter = filterNow();
    box.replaceChildren(chips(filter.tags, (t) => setFilter({ tag: filter.tags.filter((x) => x !== t) })));
    $('#filter-status').value = filter.status;
    $('#filter-clear').hidden = !filter.tags.length && !filter.status;
    $('#filter-card').classList.toggle('active', !!(filter.tags.length || filter.status));
  }

  // Back and forward (or a link followed in the page) may change the filter.
  window.addEventListener('popstate', () => { if (JSON.stringify(filterNow()) !== shownFilter) applyFilter(); });

  function setupFilter() {
    const input = $('#filter-tag');
    input.addEventListener('keydown', (e) => {
      if (e.key !== 'Enter') return;
      e.preventDefault();
      const t = input.value.trim();
      input.value = '';
      if (t) addFilterTag(t);
    });
    $('#filter-status').addEventListener('change', (e) => setFilter({ status: e.target.value }));
    $('#filter-clear').addEventListener('click', () => setFilter({ tag: [], status: null }));
    $('#compare-open').addEventListener('click', () => openCompare(picked.model.length >= 1 && picked.model.length >= picked.sim.length ? 'model' : 'sim'));
    $('#compare-clear').addEventListener('click', () => { picked.sim = []; picked.model = []; renderRows(); });
    renderFilter();
    shownFilter = JSON.stringify(filterNow());
  }

  function toggle(kind, id, on) {
    const l = picked[kind].filter((x) => x !== id);
    if (on) {
      if (l.length >= MAX) { P.toast('error', 'At most ' + MAX + ' at a time', 'Uncheck one first.'); renderRows(); return; }
      l.push(id);
    }
    picked[kind] = l;
    renderRows();
    // An open comparison of that kind follows the boxes.
    const sel = P.state.selected;
    if (sel && sel.kind === 'compare' && kindOf(sel.id.split(',')[0]) === kind && l.length) P.select('compare', l.join(','));
  }

  function openCompare(kind) {
    const ids = picked[kind];
    if (!ids.length) return;
    P.select('compare', ids.join(','));
  }

  /* Each list's rows after they are drawn: a checkbox (simulations and
   * models) and the item's tags as chips. */
  function renderRows() {
    for (const kind of Object.keys(LIST_EL)) {
      const list = P.state.paged[LIST_PATH[kind]];
      const ul = $(LIST_EL[kind]);
      if (!list || !ul) continue;
      const byId = new Map(list.items.map((it) => [it.id, it]));
      for (const li of ul.querySelectorAll(':scope > .item[data-id]')) {
        const it = byId.get(li.dataset.id);
        if (!it) continue;
        if (picked[kind]) {
          let box = li.querySelector('input.pick');
          if (!box) {
            box = h('input', { type: 'checkbox', class: 'pick', 'aria-label': 'Select for comparison', title: 'Select for comparison' });
            box.addEventListener('click', (e) => e.stopPropagation());
            box.addEventListener('change', () => toggle(kind, it.id, box.checked));
            li.querySelector('.item-title').prepend(box);
          }
          box.checked = picked[kind].includes(it.id);
          li.classList.toggle('picked', box.checked);
          if (kind === 'model' && it.version > 1 && !li.querySelector('.ver')) {
            li.querySelector('.item-title > span:not(.badge)').after(h('span', { class: 'ver', text: 'v' + it.version }));
          }
        }
        const old = li.querySelector('.item-tags');
        if (old) old.remove();
        if (it.tags && it.tags.length) li.append(h('div', { class: 'item-tags' }, chips(it.tags)));
      }
    }
    keepPicks();
    const n = picked.model.length, m = picked.sim.length;
    const bar = $('#compare-bar');
    if (!bar) return;
    bar.hidden = !n && !m;
    $('#compare-what').textContent = [n ? n + ' model' + (n > 1 ? 's' : '') : null, m ? m + ' simulation' + (m > 1 ? 's' : '') : null].filter(Boolean).join(' · ') + ' selected';
    $('#compare-open').textContent = 'Compare ' + (n >= 1 && n >= m ? 'models' : 'simulations');
  }

  P.list({ refresh: async () => {}, render: renderRows });
  // Set now, before app.js's first refresh of the lists.
  P.state.listFilter = listFilter;

  /* ---- the compare view: loading ----------------------------------------- */

  const modelLabel = (r) => (r.name ? r.name + (r.version ? '@' + r.version : '') : P.shortId(r.model_id || r.id));

  async function loadCompare(key) {
    const ids = key.split(',').filter(Boolean);
    if (!ids.length) throw new Error('nothing to compare');
    ids.forEach((id) => { const k = kindOf(id); if (!picked[k].includes(id) && picked[k].length < MAX) picked[k].push(id); });
    return kindOf(ids[0]) === 'sim' ? loadSims(ids) : loadModels(ids);
  }

  async function loadModels(ids) {
    const against = VS.get().get('against') || 'reference';
    const body = { models: ids, against, n_points: 1001 };
    const [cmp, page, hists] = await Promise.all([
      api('POST', '/v1/comparisons', body),
      api('GET', '/v1/models?view=compare&limit=100').catch(() => null),
      Promise.all(ids.map((id) => api('GET', '/v1/models/' + encodeURIComponent(id) + '/history?max_points=500').catch(() => null)))]);
    const rows = cmp.table.map((r, i) => Object.assign({ colour: colour(i) }, r));
    const params = await differing(rows, page);
    return { kind: 'model', key: ids.join(','), ids, body, cmp, rows, params, hists };
  }

  /* The hyperparameters that differ between the compared models: the
   * compare view's params of the newest 100 (the page), narrowed to these
   * rows; a model not on that page is read from its own spec. */
  async function differing(rows, page) {
    const byId = new Map(((page && page.items) || []).map((it) => [it.model_id, it]));
    const names = new Set((page && page.params) || []);
    for (const r of rows) {
      const it = byId.get(r.model_id);
      if (it) { r.params = it.params || {}; continue; }
      const doc = await api('GET', '/v1/models/' + encodeURIComponent(r.model_id));
      r.params = flatten(doc.spec || {});
      Object.keys(r.params).forEach((k) => names.add(k));
    }
    const same = (k) => rows.every((r) => JSON.stringify(r.params[k]) === JSON.stringify(rows[0].params[k]));
    // The name is the table's first column already.
    return [...names].filter((k) => k !== 'name' && !same(k));
  }

  /* A spec as dotted paths: {"training.lr": 0.001, "simulation.y0[1]": 1}. */
  function flatten(o, pre, out) {
    out = out || {};
    if (Array.isArray(o)) o.forEach((v, i) => flatten(v, pre + '[' + i + ']', out));
    else if (o && typeof o === 'object') Object.entries(o).forEach(([k, v]) => flatten(v, pre ? pre + '.' + k : k, out));
    else out[pre] = o;
    return out;
  }

  async function loadSims(ids) {
    const sims = await Promise.all(ids.map((id) => api('GET', '/v1/simulations/' + encodeURIComponent(id))));
    const flat = sims.map((s) => flatten(s.spec || {}));
    const names = [...new Set(flat.flatMap((f) => Object.keys(f)))];
    const params = names.filter((k) => flat.some((f) => JSON.stringify(f[k]) !== JSON.stringify(flat[0][k])));
    const rows = sims.map((s, i) => ({ id: s.id, colour: colour(i), params: flat[i], status: s.status, n_points: s.n_points,
      drift: s.energy && s.energy.max_rel_drift, steps: s.stats && s.stats.naccept, seconds: s.seconds, label: simLabel(s) }));
    return { kind: 'sim', key: ids.join(','), ids, sims, rows, params };
  }

  const simLabel = (s) => s.name || P.shortId(s.id);

  /* ---- the compare view: drawing ----------------------------------------- */

  function tabOf(doc) {
    const tabs = doc.kind === 'sim' ? SIM_TABS : MODEL_TABS;
    const t = VS.get().get('tab');
    return tabs[t] ? t : 'traj';
  }

  function renderCompare(doc) {
    P.destroyCharts();
    const tabs = doc.kind === 'sim' ? SIM_TABS : MODEL_TABS;
    const n = doc.ids.length;
    const what = doc.kind === 'sim' ? 'simulation' : 'model';
    const legend = h('div', { class: 'cmp-legend' }, doc.kind === 'model' ? h('span', { class: 'cmp-key' }, h('i', { style: 'background:' + REF_COLOR }), refName(doc)) : null,
      doc.rows.map((r) => h('span', { class: 'cmp-key', 'data-id': r.model_id || r.id }, h('i', { style: 'background:' + r.colour }),
        doc.kind === 'sim' ? r.label : modelLabel(r))));
    const head = h('section', { class: 'card', id: 'compare-view', 'data-kind': doc.kind, 'data-ids': doc.key },
      h('div', { class: 'detail-head' },
        h('div', null,
          h('div', { class: 'title' }, h('h1', { text: 'Comparing ' + n + ' ' + what + (n > 1 ? 's' : '') })),
          h('div', { class: 'sub' }, doc.kind === 'model'
            ? 'On ' + doc.cmp.n_points + ' points of one grid against ' + refName(doc) + ' (POST /v1/comparisons).'
            : 'Each on its own grid; differences against the first (' + doc.rows[0].label + ').')),
        h('div', { class: 'detail-actions' },
          doc.kind === 'model' ? againstPick(doc) : null,
          doc.kind === 'model' ? h('button', { type: 'button', class: 'btn', id: 'cmp-csv-table', onclick: () => saveComparison(doc, '') }, P.icon('download'), 'Table CSV') : null,
          doc.kind === 'model' ? h('button', { type: 'button', class: 'btn', id: 'cmp-csv-traj', onclick: () => saveComparison(doc, '&part=trajectories') }, P.icon('download'), 'Trajectories CSV') : null)),
      legend,
      h('nav', { class: 'tabs', role: 'tablist' }, Object.entries(tabs).map(([k, label]) => h('button', { type: 'button', role: 'tab', class: 'tab', 'data-tab': k,
        onclick: () => { VS.set({ tab: k === 'traj' ? null : k }, true); drawTab(doc); } }, label))));
    const charts = h('div', { class: 'charts', id: 'compare-charts' });
    // Beside the charts on a wide screen, under them on a narrow one (style.css).
    const table = h('section', { class: 'card chart-card full', id: 'compare-table-card' },
      h('header', null, h('h3', { text: doc.kind === 'model' ? 'Metrics against ' + refName(doc) : 'The runs' }),
        doc.kind === 'model' ? metricPick(doc) : h('span', { class: 'note', text: 'spec fields that differ, then the solver’s figures' })),
      h('div', { id: 'compare-table' }));
    $('#detail').replaceChildren(head, h('div', { class: 'compare-body' }, charts, table));
    drawTab(doc);
    drawTable(doc);
  }

  function refName(doc) {
    const a = doc.cmp.against;
    return a === 'reference' ? 'the RK45 reference' : a;
  }

  function againstPick(doc) {
    const cur = doc.body.against;
    const sims = (P.state.paged[LIST_PATH.sim] || { items: [] }).items.map((s) => s.id);
    const dss = (P.state.paged[LIST_PATH.dataset] || { items: [] }).items.map((d) => d.id);
    const opts = ['reference'].concat(sims, dss);
    if (!opts.includes(cur)) opts.push(cur);
    const sel = h('select', { id: 'cmp-against', 'aria-label': 'compare against' }, opts.map((o) => h('option', { value: o, text: o === 'reference' ? 'RK45 reference' : o })));
    sel.value = cur;
    sel.addEventListener('change', () => { VS.set({ against: sel.value === 'reference' ? null : sel.value }, true); reload(); });
    return h('label', { class: 'field inline' }, h('span', { text: 'against' }), sel);
  }

  function metricPick() {
    const sel = h('select', { id: 'cmp-metric', 'aria-label': 'metric' }, Object.entries(METRICS).map(([k, t]) => h('option', { value: k, text: t })));
    sel.value = metricOf();
    sel.addEventListener('change', () => { VS.set({ metric: sel.value === 'rmse' ? null : sel.value }, true); redrawTable(); });
    return h('label', { class: 'field inline' }, h('span', { text: 'metric' }), sel);
  }

  const metricOf = () => (METRICS[VS.get().get('metric')] ? VS.get().get('metric') : 'rmse');

  /* The comparison as the API's CSV (the table, or the trajectories). */
  async function saveComparison(doc, part) {
    try {
      const text = await api('POST', '/v1/comparisons?format=csv' + part, doc.body);
      const url = URL.createObjectURL(new Blob([text], { type: 'text/csv' }));
      const a = h('a', { href: url, download: 'comparison' + (part ? '-trajectories' : '') + '.csv' });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 1000);
    } catch (err) { P.showError(err, 'download the comparison'); }
  }

  async function reload() {
    const sel = P.state.selected;
    try {
      const doc = await loadCompare(sel.id);
      if (P.state.selected !== sel) return;
      P.state.detail = doc;
      renderCompare(doc);
    } catch (err) { P.showError(err, 'compare'); }
  }

  function drawTab(doc) {
    const tab = tabOf(doc);
    document.querySelectorAll('#compare-view .tab').forEach((b) => {
      b.classList.toggle('active', b.dataset.tab === tab);
      b.setAttribute('aria-selected', b.dataset.tab === tab ? 'true' : 'false');
    });
    P.destroyCharts();
    const box = $('#compare-charts');
    box.dataset.tab = tab;
    box.replaceChildren();
    if (doc.kind === 'model') drawModelTab(doc, tab, box); else drawSimTab(doc, tab, box);
  }

  function card(box, id, title, note, full) {
    const c = P.chartCard(title, note, full);
    c.body.id = id;
    box.append(c.card);
    return c.body;
  }

  function drawModelTab(doc, tab, box) {
    const cmp = doc.cmp;
    const comps = STATE.filter((k) => cmp.reference && Array.isArray(cmp.reference[k]));
    const ref = (k) => ({ label: 'reference', color: REF_COLOR, data: cmp.reference[k], opts: { width: 3 } });
    const mod = (k) => cmp.models.map((m, i) => ({ label: modelLabel(doc.rows[i]), color: doc.rows[i].colour, data: m.y[k] }));
    if (tab === 'traj') {
      for (const k of STATE) {
        const el = card(box, 'cmp-traj-' + k, LABEL[k] + '(t)', UNIT[k]);
        P.timeChart(el, cmp.t, (comps.includes(k) ? [ref(k)] : []).concat(mod(k)), LABEL[k] + ' [' + UNIT[k] + ']', { sync: 'compare' });
      }
    } else if (tab === 'phase') {
      for (const [a, b] of [['x', 'v'], ['theta', 'omega']]) {
        const el = card(box, 'cmp-phase-' + a, 'Phase portrait (' + LABEL[a] + ', ' + LABEL[b] + ')');
        const curves = [];
        if (comps.includes(a) && comps.includes(b)) curves.push({ label: 'reference', color: REF_COLOR, width: 3, x: cmp.reference[a], y: cmp.reference[b] });
        cmp.models.forEach((m, i) => curves.push({ label: modelLabel(doc.rows[i]), color: doc.rows[i].colour, x: m.y[a], y: m.y[b] }));
        P.phaseChart(el, curves, LABEL[a] + ' [' + UNIT[a] + ']', LABEL[b] + ' [' + UNIT[b] + ']');
      }
    } else if (tab === 'error') {
      for (const k of comps) {
        const el = card(box, 'cmp-err-' + k, '|model − reference| of ' + LABEL[k], UNIT[k] + ' · log scale');
        const cols = cmp.models.map((m, i) => ({ label: modelLabel(doc.rows[i]), color: doc.rows[i].colour,
          data: m.y[k].map((v, j) => (v == null || cmp.reference[k][j] == null ? null : Math.abs(v - cmp.reference[k][j]))) }));
        P.timeChart(el, cmp.t, cols, '|Δ' + LABEL[k] + '| [' + UNIT[k] + ']', { log: true, sync: 'compare' });
      }
    } else {
      const el = card(box, 'cmp-loss', 'Total loss per training', 'log scale · phases and windows end to end', true);
      drawLoss(el, doc);
    }
  }

  /* One total-loss curve per model, epochs laid end to end over the phases
   * and windows (as the model view does), on one log axis. */
  function drawLoss(el, doc) {
    const tables = [], series = [];
    doc.hists.forEach((hist, i) => {
      if (!hist || !hist.n) return;
      const c = hist.columns;
      let offset = 0;
      const pts = [];
      for (let j = 0; j < hist.n; j++) {
        if (j && (c.phase[j] !== c.phase[j - 1] || c.window[j] !== c.window[j - 1])) offset += c.epoch[j - 1];
        pts.push([offset + c.epoch[j], c.loss[j] > 0 && isFinite(c.loss[j]) ? c.loss[j] : null]);
      }
      pts.sort((a, b) => a[0] - b[0]);
      const xs = [], ys = [];
      for (const [x, y] of pts) if (!xs.length || x > xs[xs.length - 1]) { xs.push(x); ys.push(y); }
      tables.push([xs, ys]);
      series.push(P.series(modelLabel(doc.rows[i]), doc.rows[i].colour, { spanGaps: true }));
    });
    if (!tables.length) { el.append(h('div', { class: 'chart-empty', text: 'No loss history (imported models have none).' })); return; }
    P.mount(el, {
      scales: { x: { time: false }, y: { distr: 3 } },
      axes: [P.axis('epoch'), P.logAxis('total loss')],
      series: [{ label: 'epoch', value: (u, v) => (v == null ? '–' : String(v)) }].concat(series),
      cursor: { drag: { x: true, y: false } },
      legend: { live: true },
    }, tables.length > 1 ? uPlot.join(tables) : tables[0], 300);
  }

  /* Simulations: each on its own grid (joined by uPlot), differences
   * against the first run interpolated onto its grid. */
  function drawSimTab(doc, tab, box) {
    const sims = doc.sims;
    if (tab === 'traj') {
      for (const k of STATE) {
        const el = card(box, 'cmp-traj-' + k, LABEL[k] + '(t)', UNIT[k]);
        overlay(el, sims.map((s) => [s.t, P.clean(s.y[k])]), doc.rows, LABEL[k] + ' [' + UNIT[k] + ']', false);
      }
    } else if (tab === 'phase') {
      for (const [a, b] of [['x', 'v'], ['theta', 'omega']]) {
        const el = card(box, 'cmp-phase-' + a, 'Phase portrait (' + LABEL[a] + ', ' + LABEL[b] + ')');
        P.phaseChart(el, sims.map((s, i) => ({ label: doc.rows[i].label, color: doc.rows[i].colour, x: s.y[a], y: s.y[b] })),
          LABEL[a] + ' [' + UNIT[a] + ']', LABEL[b] + ' [' + UNIT[b] + ']');
      }
    } else {
      if (sims.length < 2) { box.append(h('div', { class: 'chart-empty', text: 'Select a second simulation to see differences.' })); return; }
      const base = sims[0];
      for (const k of STATE) {
        const el = card(box, 'cmp-err-' + k, '|run − ' + doc.rows[0].label + '| of ' + LABEL[k], UNIT[k] + ' · log scale');
        const cols = sims.slice(1).map((s, i) => ({ label: doc.rows[i + 1].label, color: doc.rows[i + 1].colour,
          data: base.t.map((t, j) => { const v = interp(s.t, s.y[k], t); return v == null || base.y[k][j] == null ? null : Math.abs(v - base.y[k][j]); }) }));
        P.timeChart(el, base.t, cols, '|Δ' + LABEL[k] + '| [' + UNIT[k] + ']', { log: true, sync: 'compare' });
      }
    }
  }

  /* Linear interpolation of (ts, ys) at t; null outside the run. */
  function interp(ts, ys, t) {
    if (!ts.length || t < ts[0] || t > ts[ts.length - 1]) return null;
    let lo = 0, hi = ts.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid; }
    const a = ys[lo], b = ys[hi];
    if (a == null || b == null) return null;
    return ts[hi] === ts[lo] ? a : a + (b - a) * (t - ts[lo]) / (ts[hi] - ts[lo]);
  }

  function overlay(el, tables, rows, yLabel) {
    P.mount(el, {
      scales: { x: { time: false }, y: {} },
      axes: [P.axis('t [s]'), P.axis(yLabel, { size: 56 })],
      series: [{ label: 't', value: (u, v) => fmt(v) }].concat(rows.map((r) => P.series(r.label, r.colour, { spanGaps: true }))),
      cursor: { sync: { key: 'compare', setSeries: false }, drag: { x: true, y: false } },
      legend: { live: true },
    }, tables.length > 1 ? uPlot.join(tables) : tables[0], 240);
  }

  /* ---- the compare view: the table --------------------------------------- */

  /* A model id as name@version when the list knows it (init_from). */
  function idLabel(id) {
    const m = ((P.state.paged[LIST_PATH.model] || {}).items || []).find((x) => x.id === id);
    return m && m.name ? m.name + '@' + (m.version || 1) : P.shortId(id);
  }

  function redrawTable() {
    const doc = P.state.detail;
    if (doc && doc.rows) drawTable(doc);
  }

  /* Columns as {key, label, get(row), text(row)}; the sort key in the URL
   * is a column key, '-' first for descending. */
  function columns(doc) {
    const cols = [{ key: 'name', label: doc.kind === 'model' ? 'model' : 'simulation', get: (r) => (doc.kind === 'model' ? modelLabel(r) : r.label) }];
    for (const p of doc.params) cols.push({ key: 'params.' + p, label: p, get: (r) => r.params[p], param: true });
    if (doc.kind === 'model') {
      const m = metricOf();
      for (const k of STATE) cols.push({ key: m + '.' + k, label: METRICS[m] + ' ' + LABEL[k] + (m === 'rel_l2' ? '' : ' [' + UNIT[k] + ']'), get: (r) => (r.metrics && r.metrics[k] ? r.metrics[k][m] : null) });
      cols.push({ key: 'training_seconds', label: 'training [s]', get: (r) => r.training_seconds },
        { key: 'epochs', label: 'epochs', get: (r) => r.epochs }, { key: 'parameters', label: 'parameters', get: (r) => r.parameters });
    } else {
      cols.push({ key: 'status', label: 'status', get: (r) => r.status }, { key: 'n_points', label: 'points', get: (r) => r.n_points },
        { key: 'drift', label: 'energy drift (rel.)', get: (r) => r.drift }, { key: 'steps', label: 'steps', get: (r) => r.steps },
        { key: 'seconds', label: 'solve [ms]', get: (r) => (r.seconds == null ? null : r.seconds * 1000) });
    }
    return cols;
  }

  function drawTable(doc) {
    const cols = columns(doc);
    const sort = VS.get().get('sort') || '';
    const desc = sort.startsWith('-');
    const col = cols.find((c) => c.key === sort.replace(/^-/, ''));
    const rows = doc.rows.slice();
    if (col) {
      rows.sort((a, b) => {
        const x = col.get(a), y = col.get(b);
        if (x == null && y == null) return 0;
        if (x == null) return 1;   // rows without the value go last
        if (y == null) return -1;
        const d = typeof x === 'number' && typeof y === 'number' ? x - y : String(x).localeCompare(String(y));
        return desc ? -d : d;
      });
    }
    const cellText = (c, r) => {
      const v = c.get(r);
      if (v == null) return '–';
      if (typeof v === 'string' && /^(mdl|sim)_/.test(v)) return idLabel(v);
      if (typeof v === 'number') return c.key === 'epochs' || c.key === 'parameters' || c.key === 'n_points' || c.key === 'steps' ? String(v) : fmt(v, 3);
      return typeof v === 'object' ? JSON.stringify(v) : String(v);
    };
    const th = (c) => h('th', { 'data-key': c.key, class: 'sortable' + (c.param ? ' param' : '') + (col === c ? (desc ? ' desc' : ' asc') : ''),
      title: 'Sort by ' + c.label, 'aria-sort': col === c ? (desc ? 'descending' : 'ascending') : null,
      onclick: () => { VS.set({ sort: col === c && !desc ? '-' + c.key : c.key }, true); drawTable(doc); } }, c.label);
    const table = h('table', { class: 'metrics compare-table', id: 'compare-metrics', 'data-sort': sort },
      h('thead', null, h('tr', null, cols.map(th))),
      h('tbody', null, rows.map((r) => h('tr', { 'data-id': r.model_id || r.id, class: 'link-row',
        onclick: () => P.select(doc.kind, r.model_id || r.id) },
      cols.map((c, i) => h('td', { 'data-key': c.key, class: i === 0 ? 'label' : c.param ? 'param' : null },
        i === 0 ? h('span', { class: 'swatch', style: 'background:' + r.colour }) : null, cellText(c, r)))))));
    const note = doc.params.length ? null : h('p', { class: 'hint', text: doc.kind === 'model' ? 'The hyperparameters are the same in every row.' : 'The specs are the same.' });
    $('#compare-table').replaceChildren(h('div', { class: 'table-scroll' }, table), note || '');
  }

  /* Back/forward within the view (same items): tab, metric, sort. */
  VS.follow(() => {
    const doc = P.state.detail;
    const sel = P.state.selected;
    if (!sel || sel.kind !== 'compare' || !doc || !doc.rows) return;
    const against = VS.get().get('against') || 'reference';
    if (doc.kind === 'model' && against !== doc.body.against) { reload(); return; }
    drawTab(doc);
    const m = $('#cmp-metric');
    if (m) m.value = metricOf();
    drawTable(doc);
  });

  P.view('compare', { what: 'the comparison', load: loadCompare, render: renderCompare });

  /* ---- versions, aliases and retraining (the model view) ---------------- */

  async function versionsCard(m) {
    if (!m.name) return;
    const mark = m.id + '/' + m.status + '/' + (m.aliases || []).join(',');
    const old = $('#versions-card');
    if (old && old.dataset.mark === mark) return;
    const sel = P.state.selected;
    let page;
    try {
      page = await api('GET', '/v1/models/' + encodeURIComponent(m.name) + '/versions?limit=100');
    } catch (err) {
      if (err.status !== 404) P.showError(err, 'load the versions');
      return;
    }
    if (P.state.selected !== sel || !$('#model-view')) return;
    const card = h('section', { class: 'card', id: 'versions-card', 'data-mark': mark, 'data-name': m.name });
    drawVersions(card, m, page.items);
    const cur = $('#versions-card');
    if (cur) cur.replaceWith(card); else $('#model-view').after(card);
  }

  function drawVersions(card, m, items) {
    let chosen = items.find((v) => v.id === m.id) || items[0];
    const compareBtn = h('button', { type: 'button', class: 'btn small', id: 'versions-compare', onclick: () => {
      const ok = items.filter((v) => v.status === 'succeeded').slice(0, MAX).map((v) => v.id);
      if (ok.length) { picked.model = ok; renderRows(); P.select('compare', ok.join(',')); }
    } }, 'Compare versions');
    const row = (v) => {
      const radio = h('input', { type: 'radio', name: 'version-pick', value: String(v.version), 'aria-label': 'version ' + v.version, checked: v === chosen || null });
      radio.addEventListener('change', () => { chosen = v; controls(); });
      const changes = (v.changes || []).map((c) => c.field + ' ' + short(c.from) + ' → ' + short(c.to)).join('; ');
      return h('tr', { 'data-version': String(v.version), 'data-id': v.id, class: v.id === m.id ? 'current' : null },
        h('td', null, radio),
        h('td', { class: 'label' }, h('a', { onclick: () => P.select('model', v.id), text: 'v' + v.version })),
        h('td', null, h('span', { class: 'badge ' + v.status, text: v.status })),
        STATE.map((k) => h('td', { 'data-state': k, text: fmt(v.metrics && v.metrics[k] ? v.metrics[k].rmse : null, 2) })),
        h('td', { class: 'aliases' }, (v.aliases || []).map((a) => h('span', { class: 'chip alias', 'data-alias': a }, h('span', { text: a }),
          h('button', { type: 'button', class: 'chip-x', title: 'Delete alias ' + a, 'aria-label': 'Delete alias ' + a, onclick: () => deleteAlias(m, a) }, '×')))),
        h('td', { class: 'changes', text: (v.init_from ? 'from ' + (v.init_from.name ? v.init_from.name + '@' + v.init_from.version : v.init_from.model_id) + (changes ? '; ' : '') : '') + (changes || (v.version === 1 ? 'first' : 'same spec')) }),
        h('td', { text: P.ago(v.created_at) }));
    };
    const table = h('table', { class: 'metrics versions', id: 'versions-table' },
      h('thead', null, h('tr', null, h('th'), h('th', { text: 'version' }), h('th', { text: 'status' }),
        STATE.map((k) => h('th', { text: 'RMSE ' + LABEL[k] + ' [' + UNIT[k] + ']' })), h('th', { text: 'aliases' }), h('th', { text: 'changes from the version before' }), h('th', { text: 'created' }))),
      h('tbody', null, items.map(row)));
    const ctl = h('div', { class: 'versions-controls', id: 'versions-controls' });
    const panel = h('div', { class: 'train-panel', id: 'retrain-panel', hidden: true });
    const controls = () => {
      const alias = h('input', { id: 'alias-input', placeholder: 'production', maxlength: 64, 'aria-label': 'alias', 'data-field': 'alias' });
      const err = h('span', { class: 'meta-error', role: 'alert' });
      const set = async () => {
        const a = alias.value.trim();
        if (!a) { alias.classList.add('invalid'); return; }
        try {
          await api('PUT', '/v1/models/' + encodeURIComponent(m.name) + '/aliases/' + encodeURIComponent(a), { version: chosen.version });
          P.toast('ok', 'Alias set', m.name + '@' + a + ' → v' + chosen.version);
          await refreshVersions(m);
        } catch (e) {
          if (e.status === 422 || e.status === 400) { err.textContent = e.errors.map((x) => x.message).join('; ') || e.message; alias.classList.add('invalid'); }
          else P.showError(e, 'set the alias');
        }
      };
      alias.addEventListener('keydown', (e) => { if (e.key === 'Enter') { e.preventDefault(); set(); } });
      ctl.replaceChildren(
        h('span', { class: 'hint', text: 'v' + chosen.version + ':' }),
        h('label', { class: 'field inline' }, h('span', { text: 'alias' }), alias),
        h('button', { type: 'button', class: 'btn small', id: 'alias-set', onclick: set }, 'Set alias on v' + chosen.version),
        err,
        h('button', { type: 'button', class: 'btn primary small', id: 'retrain-open', disabled: chosen.status !== 'succeeded' || null,
          title: chosen.status === 'succeeded' ? null : 'Only a succeeded version can be a warm start',
          onclick: () => retrainForm(panel, m, chosen) }, 'Retrain from v' + chosen.version + '…'),
        compareBtn);
    };
    controls();
    card.replaceChildren(h('div', { class: 'card-head' }, h('h2', { text: 'Versions of ' + m.name }), h('span', { class: 'count', text: items.length + ' version' + (items.length > 1 ? 's' : '') })),
      h('div', { class: 'table-scroll' }, table), ctl, panel);
  }

  const short = (v) => (v == null ? 'none' : typeof v === 'string' && /^mdl_/.test(v) ? P.shortId(v) : typeof v === 'object' ? JSON.stringify(v) : String(v));

  async function refreshVersions(m) {
    const old = $('#versions-card');
    if (old) old.dataset.mark = '';
    // The model's own aliases are in its document: read it again.
    const doc = await api('GET', '/v1/models/' + m.id);
    if (P.state.detail && P.state.detail.id === doc.id) P.state.detail.aliases = doc.aliases;
    P.modelHeading(doc);   // the title names the version's aliases
    await versionsCard(doc);
    await P.refreshLists();
  }

  async function deleteAlias(m, a) {
    try {
      await api('DELETE', '/v1/models/' + encodeURIComponent(m.name) + '/aliases/' + encodeURIComponent(a));
      P.toast('ok', 'Alias deleted', m.name + '@' + a);
      await refreshVersions(m);
    } catch (e) { P.showError(e, 'delete the alias'); }
  }

  /* The next version of the name from the chosen one's weights: the same
   * network and simulation, its training settings as the start. */
  async function retrainForm(panel, m, v) {
    if (!panel.hidden && panel.dataset.from === v.id) { panel.hidden = true; return; }
    let src;
    try { src = await api('GET', '/v1/models/' + v.id); } catch (e) { P.showError(e, 'read version ' + v.version); return; }
    const sp = src.spec || {};
    const tr = sp.training || {};
    const fields = [['pretrain_epochs', 'data epochs'], ['physics_epochs', 'physics epochs'], ['lbfgs_iterations', 'L-BFGS iters'], ['lr', 'learning rate']];
    const errors = h('div', { class: 'form-errors', role: 'alert', hidden: true });
    const form = h('form', { novalidate: true, autocomplete: 'off', id: 'retrain-form' },
      fields.map(([k, label]) => h('label', { class: 'field' }, h('span', { text: label }),
        h('input', { name: k, inputmode: 'decimal', value: tr[k] != null ? String(tr[k]) : '', 'data-field': 'training.' + k }))),
      h('div'),
      errors,
      h('div', { class: 'form-actions' },
        h('span', { class: 'hint', style: 'margin-right:auto', text: 'Version ' + ((v.version || 0) + 0) + '’s weights as the start (init_from), the same network (' +
          ((sp.network || {}).hidden_layers || '?') + ' × ' + ((sp.network || {}).width || '?') + ') and simulation; trains the next version of ' + m.name + '.' }),
        h('button', { type: 'button', class: 'btn ghost', onclick: () => { panel.hidden = true; } }, 'Cancel'),
        h('button', { type: 'submit', class: 'btn primary', id: 'retrain-start' }, 'Train v-next')));
    form.addEventListener('submit', async (e) => {
      e.preventDefault();
      // The whole training spec of the origin (windows, hard IC: its
      // architecture), with the fields of the form over it.
      const training = Object.assign({}, tr);
      for (const [k] of fields) { const x = P.numberOrNull(form.elements[k].value); if (x != null) training[k] = x; else delete training[k]; }
      const body = { init_from: v.id, training };
      if (src.simulation_id) body.simulation_id = src.simulation_id;
      else if (sp.simulation) body.simulation = sp.simulation;
      if (sp.preset) body.preset = sp.preset;
      if (sp.network) body.network = sp.network;
      const btn = $('#retrain-start');
      btn.disabled = true;
      try {
        const nm = await api('POST', '/v1/models/' + encodeURIComponent(m.name) + '/versions', body);
        P.toast('ok', 'Training queued', m.name + ' v' + nm.version + ' from v' + v.version + ' is ' + nm.status + '.');
        await P.refreshLists();
        P.select('model', nm.id);
      } catch (err) {
        btn.disabled = false;
        if (err.status === 422 || err.status === 400) P.formErrors(form, errors, err);
        else P.showError(err, 'start the training');
      }
    });
    panel.dataset.from = v.id;
    panel.replaceChildren(form);
    panel.hidden = false;
  }

  document.addEventListener('DOMContentLoaded', setupFilter);
})();
