/*
 * app.js: the pendulumd lab dashboard.
 *
 * One page over the daemon's /v1 API (fetch, JSON): lists of simulations
 * and models refreshed by polling (faster while a job runs), a form for
 * simulations and one for training, and a detail view per simulation or
 * model drawn with uPlot. No framework: a small element helper, one state
 * object, and render functions that rebuild their part of the page.
 *
 * Auth: when the daemon answers 401 the page asks for the token once, keeps
 * it in sessionStorage and sends it as "Authorization: Bearer"; a refused
 * token asks again. GET /v1/whoami tells the token's scope (read, write,
 * admin): the page shows it and offers only what the scope allows (can()),
 * the daemon still refusing the rest with 403. Every API error reaches the
 * user in plain words, with each invalid field named and marked in its form.
 */
(function () {
  'use strict';

  const TOKEN_KEY = 'pendulumd.token';
  const STATE = ['x', 'theta', 'v', 'omega'];
  const LABEL = { x: 'x', theta: 'θ', v: 'v', omega: 'ω' };
  const UNIT = { x: 'm', theta: 'rad', v: 'm/s', omega: 'rad/s' };
  const COLOR = { x: '#2457d6', theta: '#d9730d', v: '#16794c', omega: '#7a3fd1' };
  const REF = '#1d2330';
  const PINN = '#e0402b';
  const ACTIVE = ['queued', 'running'];
  const PARAMS = ['M', 'm', 'l', 'k1', 'k2', 'g', 'c_x', 'c_theta', 'F0', 'Omega'];
  /* The training form's fields (network.* or training.*, as the daemon's
   * field table says) and their labels; values and bounds come from
   * GET /v1/presets, never from here. */
  const TRAIN_FIELDS = [['hidden_layers', 'hidden layers'], ['width', 'width'], ['time_features', 'time features', 'harmonics'],
    ['windows', 'time windows'], ['pretrain_epochs', 'data epochs', 'AdamW'], ['physics_epochs', 'physics epochs', 'AdamW'],
    ['lbfgs_iterations', 'L-BFGS iters'], ['lr', 'learning rate'], ['n_collocation', 'collocation pts', 'per window'], ['seed', 'seed']];
  /* The token scopes, each allowing what the one before does and more (the
   * daemon's rule: GET, predict and compare read; create, cancel, patch and
   * import write; delete admin). */
  const SCOPES = ['read', 'write', 'admin'];

  const state = {
    token: sessionStorage.getItem(TOKEN_KEY) || null,
    cases: null,          // data/cases.json
    sims: null, models: null,   // pagedList()s, made at start
    selected: null,       // {kind: 'sim' | 'model' | a kind of VIEWS, id}
    detail: null,         // the selected document
    shown: false,         // state.detail has been drawn once
    charts: [],           // live uPlot instances of the detail view
    lossChart: null,
    historyN: -1,
    compareFor: null,     // model id whose comparison is drawn
    up: null,
    paged: {},            // every pagedList() by its path (compare.js reads their tags)
    listFilter: null,     // (path) -> '&tag=...' (compare.js: the filter of the lists)
    scope: null,          // the token's scope from /v1/whoami; null: not known yet
    presets: null,        // GET /v1/presets (a promise, once)
  };

  /* Views the other scripts add (data.js, sweeps.js), through
   * window.pendulumd.view(kind, v) and .list(l):
   *   v.load(id) -> Promise<doc>; v.render(doc) draws #detail; v.update(doc)
   *   (optional) refreshes it in place while the status stays; v.active(doc)
   *   asks for polling; v.what names it in errors ("the fit").
   *   l.refresh() -> Promise fetches its items (refreshLists awaits them
   *   all); l.render() draws its sidebar list (after a refresh, or when the
   *   selection moved); l.busy() asks for fast polling. */
  const VIEWS = {};
  const LISTS = [];
  /* Hooks of compare.js and plots.js: mounted(c) after each chart is made
   * ({u, el}), shown(sel, doc) after a detail view is drawn. */
  const HOOKS = { mounted: [], shown: [] };

  /* ---- DOM helpers ------------------------------------------------------ */

  const $ = (sel, root) => (root || document).querySelector(sel);

  function h(tag, attrs, ...children) {
    const el = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v == null || v === false) continue;
      if (k === 'class') el.className = v;
      else if (k === 'text') el.textContent = v;
      else if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
      else if (k === 'style') el.style.cssText = v;
      else el.setAttribute(k, v === true ? '' : v);
    }
    for (const c of children.flat()) if (c != null && c !== false) el.append(c instanceof Node ? c : String(c));
    return el;
  }

  const ICONS = {
    trash: 'M4 7h16M9 7V4h6v3M6 7l1 13h10l1-13M10 11v6M14 11v6',
    stop: 'M7 7h10v10H7z',
    download: 'M12 4v11M7 10l5 5 5-5M5 20h14',
    close: 'M6 6l12 12M18 6L6 18',
  };
  function icon(name) {
    const ns = 'http://www.w3.org/2000/svg';
    const svg = document.createElementNS(ns, 'svg');
    svg.setAttribute('viewBox', '0 0 24 24');
    const p = document.createElementNS(ns, 'path');
    p.setAttribute('d', ICONS[name]);
    svg.append(p);
    return svg;
  }
  /* An icon button that deletes needs an admin token, one that stops a job
   * a write token: for a token without that scope there is none (null). */
  const ICON_NEEDS = { trash: 'admin', stop: 'write' };
  function iconButton(name, title, onclick, cls) {
    if (ICON_NEEDS[name] && !can(ICON_NEEDS[name])) return null;
    return h('button', { type: 'button', class: 'icon-btn ' + (cls || ''), title, 'aria-label': title,
      onclick: (e) => { e.stopPropagation(); onclick(e); } }, icon(name));
  }
  /* A button of a detail view that needs scope `need`: disabled, saying
   * why, for a token without it. */
  function actionButton(need, attrs, ...children) {
    const b = h('button', Object.assign({ type: 'button', 'data-needs': need }, attrs), ...children);
    if (!can(need)) { b.disabled = true; b.title = needsText(need); }
    return b;
  }

  /* ---- formatting --------------------------------------------------------- */

  function fmt(v, digits) {
    if (v == null || !isFinite(v)) return '–';
    const a = Math.abs(v);
    if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential(digits == null ? 2 : digits);
    return (+v.toPrecision(digits == null ? 4 : digits + 2)).toString();
  }
  function duration(s) {
    if (s == null || !isFinite(s)) return '–';
    if (s < 1) return '<1 s';
    if (s < 60) return Math.round(s) + ' s';
    if (s < 3600) return Math.floor(s / 60) + ' min ' + String(Math.round(s % 60)).padStart(2, '0') + ' s';
    return Math.floor(s / 3600) + ' h ' + String(Math.round((s % 3600) / 60)).padStart(2, '0') + ' min';
  }
  function ago(iso) {
    const s = (Date.now() - Date.parse(iso)) / 1000;
    if (!isFinite(s)) return '';
    if (s < 45) return 'just now';
    if (s < 3600) return Math.round(s / 60) + ' min ago';
    if (s < 86400) return Math.round(s / 3600) + ' h ago';
    return new Date(iso).toLocaleDateString();
  }
  const count = (n) => (n == null ? '–' : n >= 1e6 ? +(n / 1e6).toFixed(2) + 'M' : n >= 1e4 ? +(n / 1e3).toFixed(1) + 'k' : String(n));
  /* metrics[component][name] (older daemons: metrics[name][component]). */
  function metric(ms, comp, name) {
    if (!ms) return null;
    if (ms[comp] && name in ms[comp]) return ms[comp][name];
    if (ms[name] && comp in ms[name]) return ms[name][comp];
    return undefined;
  }
  const shortId = (id) => id.replace(/^(sim|mdl)_/, '').slice(0, 8);

  /* ---- the API ---------------------------------------------------------- */

  class ApiError extends Error {
    constructor(status, problem) {
      super((problem && (problem.detail || problem.title)) || 'HTTP ' + status);
      this.status = status;
      this.problem = problem || {};
      this.errors = (problem && problem.errors) || [];
    }
  }

  /* What went wrong, for a person: a headline and the details. */
  function plainWords(err, doing) {
    const p = err.problem || {};
    const detail = p.detail || p.error || '';
    const what = doing ? 'Could not ' + doing : 'The request failed';
    switch (err.status) {
      case 0: return { title: 'The daemon cannot be reached', text: 'Is pendulumd still running at ' + location.host + '? (' + err.message + ')' };
      case 401: return { title: 'Access token needed', text: 'The daemon refused the request without a valid token.' };
      case 403: return { title: what + ': not allowed with this token', text: (detail ? detail.charAt(0).toUpperCase() + detail.slice(1) + '. ' : '') + 'Ask for a token with more scope.' };
      case 404: return { title: what + ': not found', text: 'It no longer exists; it may have been deleted. ' + detail };
      case 409: return { title: what, text: detail.charAt(0).toUpperCase() + detail.slice(1) + '.' };
      case 413: return { title: what + ': too large', text: detail };
      case 422: return { title: what + ': ' + (err.errors.length === 1 ? 'one field needs fixing' : err.errors.length + ' fields need fixing'),
                         list: err.errors.map((e) => e.message) };
      case 503: return { title: 'The daemon is busy', text: (detail || 'It is busy or shutting down') + '. Try again in a moment.' };
      default:
        if (err.status >= 500) return { title: what + ': internal error', text: (detail || 'The daemon hit an internal error') + '. It is in the daemon\'s log.' };
        return { title: what, text: detail || err.message };
    }
  }

  let tokenPrompt = null;   // one dialog at a time for every request that got 401

  async function api(method, path, body, opts) {
    opts = opts || {};
    for (let attempt = 0; ; attempt++) {
      const headers = { Accept: 'application/json' };
      if (state.token) headers.Authorization = 'Bearer ' + state.token;
      let init = { method, headers };
      if (body !== undefined) {
        // opts.type: a raw body of that type (a CSV upload); else JSON.
        headers['Content-Type'] = opts.type || 'application/json';
        init.body = opts.type ? body : JSON.stringify(body);
      }
      let res;
      try {
        res = await fetch(path, init);
      } catch (e) {
        setUp(false);
        throw new ApiError(0, { title: 'Network error', detail: e.message });
      }
      setUp(true);
      if (res.status === 401 && attempt < 3 && !opts.noPrompt) {
        const hadToken = !!state.token;
        if (await askToken(hadToken ? 'The daemon refused that token. Enter the right one.' : null)) continue;
      }
      if (res.status === 204) return null;
      const type = res.headers.get('Content-Type') || '';
      if (!res.ok) {
        let problem = null;
        try { problem = await res.json(); } catch (_) { problem = { detail: res.statusText }; }
        throw new ApiError(res.status, problem);
      }
      if (opts.blob) return res.blob();
      return type.includes('json') ? res.json() : res.text();
    }
  }

  /* Resolves true when a token was entered, false when the user declined. */
  function askToken(reason) {
    if (tokenPrompt) return tokenPrompt;
    const dlg = $('#token-dialog');
    $('#token-reason').textContent = reason || 'This daemon requires a bearer token (--api-token-file). Enter it to continue.';
    $('#token-input').value = '';
    tokenPrompt = new Promise((resolve) => {
      const done = (token) => {
        dlg.close();
        tokenPrompt = null;
        if (token) setToken(token);
        resolve(!!token);
      };
      $('#token-form').onsubmit = (e) => { e.preventDefault(); done($('#token-input').value.trim()); };
      $('#token-cancel').onclick = () => done(null);
      $('#token-forget').onclick = () => { setToken(null); done(null); };
      dlg.oncancel = (e) => { e.preventDefault(); done(null); };
      dlg.showModal();
      $('#token-input').focus();
    });
    return tokenPrompt;
  }

  function setToken(token) {
    state.token = token || null;
    if (token) sessionStorage.setItem(TOKEN_KEY, token);
    else sessionStorage.removeItem(TOKEN_KEY);
    $('#token-button').textContent = token ? 'Token set' : 'Set token';
  }

  /* ---- what the token may do ------------------------------------------- */

  /* true when the token's scope is at least `need` ('read', 'write',
   * 'admin'); true while the scope is unknown (a daemon without
   * /v1/whoami): the daemon then decides, with a 403. */
  function can(need) {
    return !state.scope || SCOPES.indexOf(state.scope) >= SCOPES.indexOf(need);
  }
  const needsText = (need) => 'Needs a token with ' + need + ' scope; this one has ' + state.scope + ' scope.';

  /* The token's scope from the daemon; the page redrawn for it. */
  async function loadScope() {
    let scope = null, auth = true;
    try {
      const w = await api('GET', '/v1/whoami');
      scope = SCOPES.includes(w.scope) ? w.scope : 'read';
      auth = w.auth !== false;
    } catch (err) {
      if (err.status !== 404 && err.status !== 401) showError(err, 'ask the daemon what this token may do');
    }
    const changed = scope !== state.scope;
    state.scope = scope;
    applyScope(auth);
    if (changed && state.sims) {
      renderLists();
      if (state.selected) select(state.selected.kind, state.selected.id);
    }
  }

  /* The parts of the page that stay: the scope badge by the token button,
   * the forms' submit buttons. */
  function applyScope(auth) {
    document.body.dataset.scope = state.scope || '';
    let badge = $('#scope-badge');
    if (!badge) {
      badge = h('span', { id: 'scope-badge', class: 'server-status' });
      $('#token-button').before(badge);
    }
    badge.hidden = !state.scope;
    badge.textContent = !auth ? 'no token needed · admin' : state.scope === 'read' ? 'read-only token'
      : state.scope + ' token' + (state.scope === 'write' ? ' · no delete' : '');
    badge.title = state.scope ? 'This token may ' + { read: 'read, predict and compare only',
      write: 'also create, cancel, import and edit, but not delete', admin: 'do everything, delete included' }[state.scope] + '.' : '';
    for (const [sel, what] of [['#run-sim', 'Running a simulation'], ['#upload-start', 'Uploading a dataset']]) {
      const b = $(sel);
      if (!b) continue;
      b.disabled = !can('write');
      let note = b.parentNode.querySelector('.scope-note');
      if (!note) { note = h('span', { class: 'hint scope-note', style: 'margin-right:auto' }); b.before(note); }
      note.hidden = can('write');
      note.textContent = can('write') ? '' : what + ' ' + needsText('write').replace(/^N/, 'n');
    }
  }

  function setUp(up) {
    if (state.up === up) return;
    state.up = up;
    const el = $('#server-status');
    el.className = 'server-status ' + (up ? 'up' : 'down');
    el.lastElementChild.textContent = up ? 'daemon online' : 'daemon unreachable';
  }

  /* ---- toasts and confirmation ------------------------------------------ */

  function toast(kind, title, text, list) {
    // The same error from every poll is shown once.
    if (kind === 'error' && [...document.querySelectorAll('#toasts .toast.error b')].some((b) => b.textContent === title)) return;
    const t = h('div', { class: 'toast ' + kind, role: kind === 'error' ? 'alert' : 'status' },
      h('b', { text: title }),
      iconButton('close', 'Dismiss', () => t.remove()),
      text ? h('p', { text }) : null,
      list && list.length ? h('ul', null, list.map((m) => h('li', { text: m }))) : null);
    $('#toasts').append(t);
    setTimeout(() => t.remove(), kind === 'error' ? 12000 : 4000);
  }
  function showError(err, doing) {
    if (!(err instanceof ApiError)) { console.error(err); err = new ApiError(-1, { detail: String(err.message || err) }); }
    const w = plainWords(err, doing);
    toast('error', w.title, w.text, w.list);
  }

  function confirmDialog(title, text, ok) {
    const dlg = $('#confirm-dialog');
    $('#confirm-title').textContent = title;
    $('#confirm-text').textContent = text;
    $('#confirm-ok').textContent = ok || 'Delete';
    return new Promise((resolve) => {
      dlg.onclose = () => resolve(dlg.returnValue === 'ok');
      dlg.returnValue = 'cancel';
      dlg.showModal();
    });
  }

  /* Field errors of a 422 into a form: inputs marked, messages listed. */
  function formErrors(form, box, err) {
    form.querySelectorAll('.invalid').forEach((el) => el.classList.remove('invalid'));
    box.hidden = true;
    box.replaceChildren();
    if (!err) return;
    const w = plainWords(err, null);
    for (const e of err.errors || []) {
      const f = e.field || '';
      form.querySelectorAll('input, select').forEach((el) => {
        const n = el.name, df = el.dataset.field;
        if (n === f || df === f || (df && f.startsWith(df + '[')) || (f.startsWith(n + '.'))
            || ('training.' + n) === f || ('network.' + n) === f) el.classList.add('invalid');
      });
    }
    box.append(h('b', { text: err.status === 422 ? w.title.replace(/^The request failed: /, '').replace(/^./, (c) => c.toUpperCase()) : w.title }));
    if (w.text) box.append(h('div', { text: w.text }));
    if (w.list) box.append(h('ul', null, w.list.map((m) => h('li', { text: m }))));
    box.hidden = false;
  }

  /* ---- the simulation form ---------------------------------------------- */

  function numberOrNull(s) {
    s = (s || '').trim();
    if (s === '') return null;
    const v = Number(s);
    return isFinite(v) ? v : s;   // a wrong value goes to the daemon, which names it
  }

  function fillForm(caseName) {
    const f = $('#sim-form');
    const c = state.cases;
    if (!c) return;
    const cs = c.cases.find((x) => x.name === caseName);
    if (!cs) return;
    STATE.forEach((k, i) => { f.elements['y0.' + k].value = cs.y0[i]; });
    f.elements.t0.value = c.t_span[0];
    f.elements.t1.value = c.t_span[1];
    f.elements.n_points.value = c.n_points;
    for (const p of PARAMS) f.elements['params.' + p].value = c.params[p] != null ? c.params[p] : '';
  }

  function simSpec() {
    const f = $('#sim-form').elements;
    const spec = { y0: STATE.map((k) => numberOrNull(f['y0.' + k].value)),
                   t_span: [numberOrNull(f.t0.value), numberOrNull(f.t1.value)] };
    if (f.name && f.name.value.trim()) spec.name = f.name.value.trim();
    const n = numberOrNull(f.n_points.value);
    if (n != null) spec.n_points = n;
    const params = {};
    for (const p of PARAMS) {
      const v = numberOrNull(f['params.' + p].value);
      if (v != null) params[p] = v;
    }
    if (Object.keys(params).length) spec.params = params;
    if (f.method.value !== 'dopri5') spec.method = f.method.value;
    for (const k of ['rtol', 'atol']) {
      const v = numberOrNull(f[k].value);
      if (v != null) spec[k] = v;
    }
    return spec;
  }

  /* Which standard case a simulation is, or null. */
  function caseOf(spec) {
    const c = state.cases;
    if (!c || !spec || !spec.y0) return null;
    const y0 = Array.isArray(spec.y0) ? spec.y0 : STATE.map((k) => spec.y0[k]);
    const p = spec.params || {};
    const same = (a, b) => Math.abs(a - b) < 1e-12;
    if (PARAMS.some((k) => p[k] != null && !same(p[k], c.params[k] != null ? c.params[k] : 0))) return null;
    const hit = c.cases.find((cs) => cs.y0.every((v, i) => same(v, y0[i])));
    return hit ? hit.name : null;
  }

  function setupSimForm() {
    const f = $('#sim-form');
    const sel = $('#case-select');
    const c = state.cases;
    sel.replaceChildren(
      ...(c ? c.cases.map((cs) => h('option', { value: cs.name, text: cs.name + ' · [' + cs.y0.join(', ') + ']' })) : []),
      h('option', { value: 'custom', text: 'Custom' }));
    if (c) { sel.value = c.cases[0].name; fillForm(sel.value); }
    sel.addEventListener('change', () => { if (sel.value !== 'custom') fillForm(sel.value); });
    f.addEventListener('input', (e) => {
      if (e.target === sel) return;
      e.target.classList.remove('invalid');
      if (sel.value !== 'custom' && caseOf(simSpec()) !== sel.value) sel.value = 'custom';
    });
    f.addEventListener('submit', async (e) => {
      e.preventDefault();
      const btn = $('#run-sim');
      btn.disabled = true;
      btn.textContent = 'Running…';
      try {
        const sim = await api('POST', '/v1/simulations', simSpec());
        formErrors(f, $('#sim-form-errors'), null);
        f.elements.name.value = '';   // a name is for one run
        toast('ok', 'Simulation finished', sim.n_points + ' points, ' + sim.status + ', energy drift ' + fmt(sim.energy.max_rel_drift) + '.');
        await refreshLists();
        select('sim', sim.id, sim);
      } catch (err) {
        if (err.status === 422 || err.status === 400) formErrors(f, $('#sim-form-errors'), err);
        else showError(err, 'run the simulation');
      } finally {
        btn.disabled = !can('write');
        btn.textContent = 'Run simulation';
      }
    });
  }

  /* ---- lists -------------------------------------------------------------- */

  async function refreshLists() {
    await Promise.all([state.sims.refresh(), state.models.refresh()].concat(LISTS.map((l) => l.refresh())));
    renderLists();
  }

  /* A list of the API, newest first, as the sidebar shows it: refresh()
   * reloads at least as many items as are shown (25 to 100), more() adds
   * the next page. */
  function pagedList(path) {
    const l = { items: [], cursor: null };
    state.paged[path] = l;
    l.refresh = async () => {
      const page = await api('GET', path + '?limit=' + Math.min(100, Math.max(25, l.items.length)) + filterOf(path));
      l.items = page.items;
      l.cursor = page.next_cursor;
    };
    l.more = async () => {
      const page = await api('GET', path + '?limit=25&cursor=' + encodeURIComponent(l.cursor) + filterOf(path));
      l.items = l.items.concat(page.items);
      l.cursor = page.next_cursor;
    };
    return l;
  }

  /* The list filters (compare.js sets state.listFilter): '&tag=...' or ''. */
  const filterOf = (path) => (state.listFilter ? state.listFilter(path) : '');

  /* The "Load more" button of a list. */
  async function loadMore(list) {
    try {
      await list.more();
      renderLists();
    } catch (err) { showError(err, 'load more'); }
  }

  /* A simulation's label: its name when it has one, else the standard case
   * its start state is (or "custom"), damped and forced marked. */
  function simTitle(s) {
    if (s.name) return s.name;
    const name = caseOf(s.spec);
    const p = (s.spec && s.spec.params) || {};
    const extra = (p.c_x || p.c_theta) ? ' · damped' : '';
    return (name || 'custom') + extra + ((p.F0) ? ' · forced' : '');
  }

  function simSub(s) {
    const sp = s.spec || {};
    const y0 = sp.y0 ? STATE.map((k) => fmt(Array.isArray(sp.y0) ? sp.y0[STATE.indexOf(k)] : sp.y0[k], 2)) : [];
    return 'y0 [' + y0.join(', ') + '] · t ∈ [' + (sp.t_span || []).join(', ') + '] · ' + s.n_points + ' pts · ' + ago(s.created_at);
  }

  function progressBar(m, compact) {
    const p = m.progress || {};
    const frac = m.status === 'queued' ? 0 : Math.max(0, Math.min(1, p.fraction || 0));
    const label = m.status === 'queued' ? (m.queue_position != null ? '#' + m.queue_position + ' in the queue' + (compact ? '' : ' · ' + startText(m)) : 'waiting for a worker')
      : Math.round(frac * 100) + '%' + (p.eta_s != null ? ' · ETA ' + duration(p.eta_s) : '');
    return h('div', { class: 'progress', 'data-role': 'progress' },
      h('div', { class: 'bar ' + m.status, role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100, 'aria-valuenow': Math.round(frac * 100) },
        h('i', { style: 'width:' + (frac * 100).toFixed(1) + '%' })),
      h('span', { class: 'eta', text: label }));
  }

  function renderLists() {
    const sel = state.selected || {};
    const sl = $('#sim-list');
    sl.replaceChildren(...state.sims.items.map((s) => h('li', {
      class: 'item' + (sel.kind === 'sim' && sel.id === s.id ? ' selected' : ''), 'data-id': s.id,
      onclick: () => select('sim', s.id) },
      h('div', { class: 'item-title' }, h('span', { text: simTitle(s) }), h('span', { class: 'mono', style: 'color:var(--faint);font-weight:400', text: shortId(s.id) }),
        s.status !== 'success' ? h('span', { class: 'badge ' + (s.status === 'event' ? 'event' : 'bad'), text: s.status }) : null),
      h('div', { class: 'item-sub', text: simSub(s) }),
      h('div', { class: 'item-actions' }, iconButton('trash', 'Delete simulation', () => deleteSim(s), 'danger')))));
    $('#sim-count').textContent = state.sims.items.length + (state.sims.cursor ? '+' : '');
    $('#sim-more').hidden = !state.sims.cursor;

    const ml = $('#model-list');
    ml.replaceChildren(...state.models.items.map((m) => {
      const active = ACTIVE.includes(m.status);
      return h('li', {
        class: 'item' + (sel.kind === 'model' && sel.id === m.id ? ' selected' : ''), 'data-id': m.id, 'data-status': m.status,
        onclick: () => select('model', m.id) },
        h('div', { class: 'item-title' }, h('span', { text: m.name || shortId(m.id) }), h('span', { class: 'badge ' + m.status, text: m.status })),
        active ? progressBar(m, true)
          : h('div', { class: 'item-sub', text: modelSub(m) }),
        h('div', { class: 'item-actions' },
          active ? iconButton('stop', 'Cancel training', () => cancelModel(m)) : null,
          iconButton('trash', 'Delete model', () => deleteModel(m), 'danger')));
    }));
    $('#model-count').textContent = state.models.items.length + (state.models.cursor ? '+' : '');
    $('#model-more').hidden = !state.models.cursor;
    for (const l of LISTS) l.render();
  }

  function modelSub(m) {
    const bits = [];
    if (metric(m.metrics, 'theta', 'rmse') != null) bits.push('RMSE θ ' + fmt(metric(m.metrics, 'theta', 'rmse'), 1));
    if (m.losses && m.losses.loss != null) bits.push('loss ' + fmt(m.losses.loss, 1));
    if (m.status === 'failed' && m.error) bits.push(m.error);
    bits.push(ago(m.updated_at || m.created_at));
    return bits.join(' · ');
  }

  function deleteSim(s) {
    const models = state.models.items.filter((m) => m.simulation_id === s.id);
    return removeItem({ what: 'simulation', id: s.id, path: '/v1/simulations/' + s.id, dependents: 'models', also: models.map((m) => m.id),
      text: 'Simulation ' + s.id + ' will be deleted' + (models.length ? ', with the ' + models.length + ' model(s) trained on it.' : '.') });
  }

  /* Delete one item after a confirmation: o = {what: 'model', id, label,
   * path, text}. Items others depend on name o.dependents ('models') and
   * o.also (the ids known to go with it): those go with ?cascade=true, and
   * a 409 (one the list did not know) asks once more. The view of anything
   * deleted closes. */
  async function removeItem(o) {
    const What = o.what.charAt(0).toUpperCase() + o.what.slice(1);
    const also = o.also || [];
    if (!(await confirmDialog('Delete ' + o.what + '?', o.text))) return;
    try {
      try {
        await api('DELETE', o.path + (also.length ? '?cascade=true' : ''));
      } catch (err) {
        if (err.status !== 409 || !o.dependents) throw err;
        if (!(await confirmDialog('Delete its ' + o.dependents + ' too?', err.problem.detail + '.', 'Delete all'))) return;
        await api('DELETE', o.path + '?cascade=true');
      }
      toast('ok', What + ' deleted', o.label || o.id);
      if (state.selected && (state.selected.id === o.id || also.includes(state.selected.id))) select(null);
      await refreshLists();
    } catch (err) { showError(err, 'delete the ' + o.what); }
  }

  function deleteModel(m) {
    return removeItem({ what: 'model', id: m.id, label: m.name, path: '/v1/models/' + m.id,
      text: 'Model ' + (m.name || m.id) + ' will be deleted' + (ACTIVE.includes(m.status) ? ' and its training stopped.' : '.') });
  }

  async function cancelModel(m) {
    try {
      const doc = await api('POST', '/v1/models/' + m.id + '/cancel');
      toast('ok', doc.status === 'cancelled' ? 'Training cancelled' : 'Cancelling…', m.name || m.id);
      await refreshLists();
      if (state.selected && state.selected.id === m.id) refreshDetail();
    } catch (err) { showError(err, 'cancel the training'); }
  }

  /* ---- charts ------------------------------------------------------------- */

  function destroyCharts() {
    state.charts.forEach((c) => c.u.destroy());
    state.charts = [];
    state.lossChart = null;
  }

  const clean = (a) => a.map((v) => (v == null || !isFinite(v) ? null : v));
  const positive = (a) => a.map((v) => (v == null || !(v > 0) || !isFinite(v) ? null : v));

  function axis(label, extra) {
    return Object.assign({ label, labelSize: 18, labelFont: '12px system-ui, sans-serif', font: '11px system-ui, sans-serif',
      stroke: '#667085', grid: { stroke: '#edf0f3', width: 1 }, ticks: { stroke: '#d5dae1', width: 1, size: 4 } }, extra || {});
  }
  const logAxis = (label) => axis(label, { values: (u, vals) => vals.map((v) => (v == null ? '' : v.toExponential(0).replace('e+', 'e'))), size: 54 });

  /* A chart in card `el`: opts without width/height; sized to its box. */
  function mount(el, opts, data, height) {
    el.replaceChildren();
    const width = Math.max(280, el.clientWidth || 600);
    const u = new uPlot(Object.assign({ width, height: height || 240 }, opts), data, el);
    const y = opts.scales && opts.scales.y;
    el.dataset.scale = y && y.distr === 3 ? 'log' : 'linear';   // for the browser test
    const c = { u, el, height: height || 240 };
    state.charts.push(c);
    HOOKS.mounted.forEach((f) => f(c));
    return u;
  }

  function resizeCharts() {
    for (const c of state.charts) {
      const w = Math.max(280, c.el.clientWidth);
      if (Math.abs(w - c.u.width) > 2) c.u.setSize({ width: w, height: c.height });
    }
  }

  function series(label, stroke, extra) {
    return Object.assign({ label, stroke, width: 1.5, points: { show: false }, value: (u, v) => fmt(v) }, extra || {});
  }

  function timeChart(el, t, cols, yLabel, opts) {
    opts = opts || {};
    const sync = opts.sync ? { key: opts.sync, setSeries: false } : undefined;
    return mount(el, {
      scales: { x: { time: false }, y: opts.log ? { distr: 3 } : {} },
      axes: [axis('t [s]'), opts.log ? logAxis(yLabel) : axis(yLabel, { size: 56 })],
      series: [{ label: 't', value: (u, v) => fmt(v) }].concat(cols.map((c) => series(c.label, c.color, c.opts))),
      cursor: { sync, drag: { x: true, y: false } },
      legend: { live: true },
      hooks: opts.draw ? { draw: [opts.draw] } : {},
    }, [t].concat(cols.map((c) => (opts.log ? positive(c.data) : clean(c.data)))), opts.height);
  }

  /* Phase portraits: curves that turn back on themselves, so uPlot's
   * mode 2 (x per series) with a path builder that joins the points in
   * order. Scales are set from the data with a little padding. */
  function tracePath(u, si) {
    const s = u.series[si];
    const [xs, ys] = u.data[si];
    const p = new Path2D();
    let pen = false;
    for (let i = 0; i < xs.length; i++) {
      if (xs[i] == null || ys[i] == null) { pen = false; continue; }
      const px = u.valToPos(xs[i], s.facets[0].scale, true), py = u.valToPos(ys[i], s.facets[1].scale, true);
      if (pen) p.lineTo(px, py); else p.moveTo(px, py);
      pen = true;
    }
    return { stroke: p, fill: null, clip: null, flags: 0 };
  }

  function padRange(arrs) {
    let lo = Infinity, hi = -Infinity;
    for (const a of arrs) for (const v of a) if (v != null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!isFinite(lo)) return [-1, 1];
    const pad = (hi - lo) * 0.06 || Math.abs(hi) * 0.1 || 1;
    return [lo - pad, hi + pad];
  }

  function phaseChart(el, curves, xLabel, yLabel, draw) {
    const xr = padRange(curves.map((c) => c.x)), yr = padRange(curves.map((c) => c.y));
    return mount(el, {
      mode: 2,
      scales: { x: { time: false, auto: false, range: () => xr }, y: { auto: false, range: () => yr } },
      axes: [axis(xLabel), axis(yLabel, { size: 56 })],
      series: [{}].concat(curves.map((c) => Object.assign({
        label: c.label, stroke: c.color, width: c.width || 1.5, paths: tracePath, points: { show: false },
        facets: [{ scale: 'x', auto: false }, { scale: 'y', auto: false }] }, c.opts || {}))),
      cursor: { show: false },
      legend: { live: false, show: curves.length > 1 },
      hooks: draw ? { draw: [draw] } : {},
    }, [null].concat(curves.map((c) => [clean(c.x), clean(c.y)])), 260);
  }

  function chartCard(title, note, full) {
    const body = h('div', { class: 'chart' });
    const card = h('section', { class: 'card chart-card' + (full ? ' full' : '') },
      h('header', null, h('h3', { text: title }), note ? h('span', { class: 'note', text: note }) : null), body);
    return { card, body };
  }

  /* ---- selection and detail views -------------------------------------- */

  function select(kind, id, doc) {
    destroyCharts();
    state.selected = kind ? { kind, id } : null;
    state.detail = doc || null;
    state.shown = false;
    state.historyN = -1;
    state.compareFor = null;
    // A new item is a history entry (back and forward); the same one keeps
    // its view state after the '?' (compare.js), a new one only the keys
    // that belong to the page rather than the view (the list filter).
    const base = kind ? '#' + kind + '/' + id : '';
    if (base !== (kind ? location.hash.split('?')[0] : location.hash.split('?')[0].replace(/^#$/, ''))) {
      const keep = window.pendulumd.viewState ? window.pendulumd.viewState.carry() : '';
      history.pushState(null, '', keep ? (base || '#') + '?' + keep : base || location.pathname + location.search);
    }
    renderLists();
    const main = $('#detail');
    if (!kind) {
      main.replaceChildren(h('div', { class: 'placeholder' }, h('h1', { text: 'No selection' }),
        h('p', { text: 'Run a simulation with the form, upload a dataset, or pick an item from the lists.' })));
      return;
    }
    main.replaceChildren(h('div', { class: 'placeholder' }, h('p', { text: 'Loading…' })));
    refreshDetail();
  }

  async function refreshDetail() {
    const sel = state.selected;
    if (!sel) return;
    try {
      if (sel.kind === 'sim') {
        const doc = state.detail && state.detail.t ? state.detail : await api('GET', '/v1/simulations/' + sel.id);
        if (state.selected !== sel) return;
        state.detail = doc;
        renderSim(doc);
      } else if (VIEWS[sel.kind]) {
        await refreshView(sel, VIEWS[sel.kind]);
      } else {
        const doc = await api('GET', '/v1/models/' + sel.id);   // an id, or a name (NAME@2): URL-safe characters
        if (state.selected !== sel) return;
        if (doc.id !== sel.id) resolved(sel, doc.id);
        const first = !state.detail || state.detail.id !== doc.id || !$('#model-view');
        const changed = first || state.detail.status !== doc.status;
        state.detail = doc;
        if (changed) renderModel(doc); else updateModel(doc);
        await refreshModelCharts(doc);
      }
      if (state.selected === sel) HOOKS.shown.forEach((f) => f(sel, state.detail));
    } catch (err) {
      if (err.status === 404) {
        toast('error', 'No longer there', whatOf(sel.kind).replace(/^the (.)/, (_, c) => c.toUpperCase()) + ' ' + sel.id + ' was deleted.');
        select(null);
        refreshLists().catch(() => {});
      } else showError(err, 'load ' + whatOf(sel.kind));
    }
  }

  /* A model named in the URL (#model/NAME, NAME@2, NAME@alias) is the
   * version the name means now: from here on the selection and the URL
   * hold its id (the view state after the '?' stays), so that the charts,
   * the list and back and forward all go by the id. */
  function resolved(sel, id) {
    sel.id = id;
    const q = location.hash.indexOf('?');
    history.replaceState(null, '', '#' + sel.kind + '/' + id + (q < 0 ? '' : location.hash.slice(q)));
    renderLists();
  }

  const whatOf = (kind) => (kind === 'sim' ? 'the simulation' : kind === 'model' ? 'the model' : (VIEWS[kind] && VIEWS[kind].what) || 'the item');

  /* A view of VIEWS: the document handed to select() is drawn first, then
   * each poll loads it again; a changed status redraws the whole view. */
  async function refreshView(sel, v) {
    const doc = state.detail && !state.shown ? state.detail : await v.load(sel.id);
    if (state.selected !== sel) return;
    const changed = !state.shown || !state.detail || state.detail.id !== doc.id || state.detail.status !== doc.status;
    state.detail = doc;
    state.shown = true;
    if (changed || !v.update) await v.render(doc); else await v.update(doc);
  }

  /* A figure of a view's head; `under`: the small text on a line of its
   * own (a long one). */
  function kpi(k, v, small, under) {
    return h('div', { class: 'kpi', 'data-kpi': k }, h('div', { class: 'k', text: k }),
      h('div', { class: 'v' }, v, small ? h('small', { text: ' ' + small, style: under ? 'display:block' : null }) : null));
  }

  function specLine(spec) {
    const p = spec.params || {};
    const y0 = Array.isArray(spec.y0) ? spec.y0 : STATE.map((k) => spec.y0[k]);
    const parts = [h('b', { text: 'y0 ' }), '[' + y0.map((v) => fmt(v)).join(', ') + ']   ',
      h('b', { text: 'params ' }), ['M', 'm', 'l', 'k1', 'k2', 'g'].map((k) => k + '=' + fmt(p[k])).join('  ')];
    const df = ['c_x', 'c_theta', 'F0', 'Omega'].filter((k) => p[k]);
    if (df.length) parts.push('   ', h('b', { text: 'damping/forcing ' }), df.map((k) => k + '=' + fmt(p[k])).join('  '));
    return h('div', { class: 'spec-line' }, parts);
  }

  async function download(path, filename) {
    try {
      const blob = await api('GET', path, undefined, { blob: true });
      const url = URL.createObjectURL(blob);
      const a = h('a', { href: url, download: filename });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 1000);
    } catch (err) { showError(err, 'download ' + filename); }
  }

  /* -- events on the plots -- */

  const EVENT_COLORS = ['#c11574', '#0e7490', '#8a5a00', '#4338ca', '#b93815', '#3f6212'];

  /* A result's events as [{name, color, t, y}], in the document's order. */
  function eventsOf(s) {
    return Object.entries(s.events || {}).map(([name, e], i) =>
      ({ name, color: EVENT_COLORS[i % EVENT_COLORS.length], t: (e && e.t) || [], y: (e && e.y) || {} }));
  }

  function marker(ctx, x, y) {
    const r = 4.5 * devicePixelRatio;
    ctx.beginPath();
    ctx.moveTo(x, y - r); ctx.lineTo(x + r, y); ctx.lineTo(x, y + r); ctx.lineTo(x - r, y);
    ctx.closePath();
    ctx.fill();
    ctx.stroke();
  }

  /* Draw hook of a time plot: a dashed line at each event time and a
   * marker on the curve where the event's state `key` is known. */
  function eventLines(evs, key) {
    return (u) => {
      const ctx = u.ctx, b = u.bbox, dpr = devicePixelRatio;
      ctx.save();
      for (const e of evs) {
        ctx.fillStyle = e.color;
        e.t.forEach((t, k) => {
          const x = Math.round(u.valToPos(t, 'x', true));
          if (t == null || x < b.left || x > b.left + b.width) return;
          ctx.strokeStyle = e.color;
          ctx.lineWidth = 1.2 * dpr;
          ctx.setLineDash([5 * dpr, 4 * dpr]);
          ctx.beginPath(); ctx.moveTo(x, b.top); ctx.lineTo(x, b.top + b.height); ctx.stroke();
          const v = key && e.y[key] ? e.y[key][k] : null;
          ctx.setLineDash([]);
          ctx.strokeStyle = '#fff';
          if (v != null) marker(ctx, x, u.valToPos(v, 'y', true));
        });
      }
      ctx.restore();
    };
  }

  /* Draw hook of a phase portrait: a marker at each event's (kx, ky). */
  function eventPoints(evs, kx, ky) {
    return (u) => {
      const ctx = u.ctx;
      ctx.save();
      ctx.strokeStyle = '#fff';
      ctx.lineWidth = 1.2 * devicePixelRatio;
      for (const e of evs) {
        const xs = e.y[kx] || [], ys = e.y[ky] || [];
        ctx.fillStyle = e.color;
        for (let k = 0; k < xs.length; k++) if (xs[k] != null && ys[k] != null) marker(ctx, u.valToPos(xs[k], 'x', true), u.valToPos(ys[k], 'y', true));
      }
      ctx.restore();
    };
  }

  function eventLegend(evs, stopped) {
    if (!evs.length) return null;
    return h('div', { class: 'event-legend' }, evs.map((e) => h('span', { class: 'event-key', 'data-event': e.name },
      h('i', { style: 'border-color:' + e.color + ';background:' + e.color }),
      e.name + ' · ' + e.t.length + (stopped === e.name ? ' · stopped the run' : ''))));
  }

  /* The event that ended a run with status "event": stop_event, else the
   * last one in time. */
  function stoppingEvent(s, evs) {
    if (s.status !== 'event') return null;
    if (s.stop_event) return s.stop_event;
    let best = null, tb = -Infinity;
    for (const e of evs) { const t = e.t[e.t.length - 1]; if (t != null && t >= tb) { tb = t; best = e.name; } }
    return best;
  }

  /* A simulation document: stored (s.id), or a sweep's run (opts.run =
   * {label, back}: no train, download or delete of its own). */
  function renderSim(s, opts) {
    opts = opts || {};
    destroyCharts();
    const sp = s.spec || {};
    const name = caseOf(sp);
    const en = s.energy || {};
    const st = s.stats || {};
    const evs = eventsOf(s);
    const stopped = stoppingEvent(s, evs);
    const badge = s.status === 'success' ? 'success' : s.status === 'event' ? 'event' : 'bad';
    const actions = opts.run
      ? [h('button', { type: 'button', class: 'btn', id: 'run-back', onclick: opts.run.back }, 'Back to the sweep')]
      : [actionButton('write', { class: 'btn primary', id: 'train-open', onclick: () => toggleTrain(s) }, 'Train a PINN…'),
         h('button', { type: 'button', class: 'btn', onclick: () => download('/v1/simulations/' + s.id + '?format=csv', s.id + '.csv') }, icon('download'), 'CSV'),
         actionButton('admin', { class: 'btn', onclick: () => deleteSim(s) }, icon('trash'), 'Delete')];
    const head = h('section', { class: 'card', id: 'sim-view', 'data-id': s.id || '', 'data-drift': en.max_rel_drift,
      'data-events': evs.reduce((n, e) => n + e.t.length, 0) },
      h('div', { class: 'detail-head' },
        h('div', null,
          h('div', { class: 'title' }, h('h1', { text: opts.run ? opts.run.label : 'Simulation ' + (s.name || name || 'custom') }),
            h('span', { class: 'badge ' + badge, id: 'sim-status', text: s.status })),
          h('div', { class: 'sub mono', text: [s.id, s.created_at && new Date(s.created_at).toLocaleString()].filter(Boolean).join(' · ') })),
        h('div', { class: 'detail-actions' }, actions)),
      h('div', { class: 'kpis' },
        kpi('points', String(s.n_points)),
        kpi('time span', '[' + (sp.t_span || []).join(', ') + ']', 's'),
        kpi('method', sp.method || 'dopri5', 'rtol ' + fmt(sp.rtol, 0)),
        kpi('steps', String(st.naccept), st.nreject + ' rejected'),
        kpi('f evals', String(st.nfev)),
        evs.length ? kpi('events', String(evs.reduce((n, e) => n + e.t.length, 0)), stopped ? 'stopped by ' + stopped : evs.length + ' kinds') : null,
        en.check === 'balance' ? kpi('energy balance', fmt(en.balance_max_rel, 1), 'max rel. residual') : kpi('energy drift', fmt(en.max_rel_drift, 1), 'max rel.'),
        kpi('solve time', s.seconds != null ? fmt(s.seconds * 1000, 1) : '–', 'ms')),
      s.spec ? specLine(sp) : null,
      h('div', { class: 'train-panel', id: 'train-panel', hidden: true }));
    const legend = () => eventLegend(evs, stopped);
    const c1 = chartCard('Block displacement x(t)', 'm');
    const c2 = chartCard('Pendulum angle θ(t)', 'rad');
    const c3 = chartCard('Phase portrait: block (x, v)');
    const c4 = chartCard('Phase portrait: pendulum (θ, ω)');
    const c5 = chartCard('Energy drift |E(t) − E(0)| / |E(0)|', 'log scale', true);
    for (const c of [c1, c2, c3, c4, c5]) if (evs.length) c.card.append(legend());
    $('#detail').replaceChildren(head, h('div', { class: 'charts', id: 'sim-charts' }, c1.card, c2.card, c3.card, c4.card, c5.card));
    if (!s.t) return;
    const y = s.y;
    timeChart(c1.body, s.t, [{ label: 'x', color: COLOR.x, data: y.x }], 'x [m]', { sync: 'sim', draw: eventLines(evs, 'x') });
    timeChart(c2.body, s.t, [{ label: 'θ', color: COLOR.theta, data: y.theta }], 'θ [rad]', { sync: 'sim', draw: eventLines(evs, 'theta') });
    phaseChart(c3.body, [{ label: 'x, v', color: COLOR.x, x: y.x, y: y.v }], 'x [m]', 'v [m/s]', eventPoints(evs, 'x', 'v'));
    phaseChart(c4.body, [{ label: 'θ, ω', color: COLOR.theta, x: y.theta, y: y.omega }], 'θ [rad]', 'ω [rad/s]', eventPoints(evs, 'theta', 'omega'));
    const E = en.values || [];
    const e0 = Math.max(Math.abs(en.initial), 1e-300);
    timeChart(c5.body, s.t, [{ label: 'relative drift', color: '#475467', data: E.map((e) => (e == null ? null : Math.abs(e - en.initial) / e0)) }],
      'drift', { log: true, sync: 'sim', height: 200, draw: eventLines(evs, null) });
  }

  /* GET /v1/presets, once per page (they do not change while the daemon
   * runs); null from a daemon that does not list them. */
  function presets() {
    if (!state.presets) {
      state.presets = api('GET', '/v1/presets').catch((err) => {
        state.presets = null;
        if (err.status === 404) return null;
        throw err;
      });
    }
    return state.presets;
  }

  /* One line on what a preset trains, from its own values. */
  function presetSummary(p) {
    const n = p.network || {}, t = p.training || {};
    const w = t.windows > 1 ? t.windows + ' windows, each ' : '';
    return p.name + ': ' + w + n.hidden_layers + ' × ' + n.width + ' tanh' + (n.time_features ? ' with ' + n.time_features + ' time harmonics' : '') +
      ', ' + count(t.pretrain_epochs) + ' + ' + count(t.physics_epochs) + ' AdamW epochs' + (t.lbfgs_iterations ? ' and ' + count(t.lbfgs_iterations) + ' L-BFGS iterations' : '') + '.';
  }

  /* The training form: a preset and its settings as the daemon has them
   * (GET /v1/presets); what the user changes is sent as an override. */
  async function toggleTrain(s) {
    const panel = $('#train-panel');
    if (!panel.hidden) { panel.hidden = true; return; }
    let pr;
    try { pr = await presets(); } catch (err) { showError(err, 'load the training presets'); return; }
    const fields = !pr ? [] : TRAIN_FIELDS.map(([name, label, hint]) => Object.assign({ label, hint }, pr.fields.find((f) => f.name === name)))
      .filter((f) => f.section);
    const errors = h('div', { class: 'form-errors', role: 'alert', hidden: true });
    const summary = h('span', { class: 'hint span-all', id: 'train-summary' });
    const presetSel = h('select', { name: 'preset', id: 'train-preset', 'data-field': 'preset' },
      (pr ? pr.items : []).map((p) => h('option', { value: p.name, text: p.name + (p.default ? ' (default)' : '') })));
    const form = h('form', { novalidate: true, autocomplete: 'off', id: 'train-form' },
      h('label', { class: 'field' }, h('span', null, 'name'), h('input', { name: 'name', placeholder: 'optional', 'data-field': 'name' })),
      pr ? h('label', { class: 'field' }, h('span', null, 'preset'), presetSel) : null,
      fields.map((f) => h('label', { class: 'field', title: f.description + ': ' + f.name + ' ' + f.rule },
        h('span', null, f.label, f.hint ? h('em', { text: ' ' + f.hint }) : null),
        h('input', { name: f.name, inputmode: f.type === 'number' ? 'decimal' : 'numeric', 'data-section': f.section }))),
      pr ? summary : h('span', { class: 'hint span-all', text: 'This daemon does not list its presets: the training takes its default preset.' }),
      errors,
      h('div', { class: 'form-actions' },
        h('span', { class: 'hint', style: 'margin-right:auto', text: 'Trains on this simulation (' + s.n_points + ' reference points) with the preset; a changed field overrides it.' }),
        h('button', { type: 'button', class: 'btn ghost', onclick: () => { panel.hidden = true; } }, 'Cancel'),
        h('button', { type: 'submit', class: 'btn primary', id: 'train-start' }, 'Start training')));
    const chosen = () => pr.items.find((p) => p.name === presetSel.value);
    const fill = () => {
      const p = chosen();
      for (const f of fields) form.elements[f.name].value = String((p[f.section] || {})[f.name]);
      summary.textContent = presetSummary(p);
    };
    if (pr) {
      presetSel.value = (pr.items.find((p) => p.default) || pr.items[0]).name;
      presetSel.addEventListener('change', fill);
      fill();
    }
    form.addEventListener('input', (e) => e.target.classList.remove('invalid'));
    form.addEventListener('submit', async (e) => {
      e.preventDefault();
      const body = { simulation_id: s.id };
      if (pr) {
        const p = chosen();
        body.preset = p.name;
        for (const f of fields) {
          const v = numberOrNull(form.elements[f.name].value);
          if (v == null || v === (p[f.section] || {})[f.name]) continue;   // the preset's own
          (body[f.section] = body[f.section] || {})[f.name] = v;
        }
      }
      const name = form.elements.name.value.trim();
      if (name) body.name = name;
      const btn = $('#train-start');
      btn.disabled = true;
      try {
        const m = await api('POST', '/v1/models', body);
        toast('ok', 'Training queued', (m.name || m.id) + ' is ' + m.status + '.');
        await refreshLists();
        select('model', m.id);
      } catch (err) {
        btn.disabled = false;
        if (err.status === 422 || err.status === 400) formErrors(form, errors, err);
        else showError(err, 'start the training');
      }
    });
    panel.replaceChildren(form);
    panel.hidden = false;
    form.elements.name.focus();
  }

  /* -- model view -- */

  /* Where a queued job stands: its place in the queue and the estimated
   * start (documents of queued models, fits and sweeps, and GET /v1/jobs's
   * rows, carry queue_position, estimated_start, estimated_start_in_s). */
  function queueText(d) {
    const pos = d.queue_position != null ? 'position ' + d.queue_position + ' in the queue' : 'in the queue';
    return pos + ' · ' + startText(d);
  }
  function startText(d) {
    if (d.estimated_start_in_s == null) return 'start not known yet';
    const at = Date.parse(d.estimated_start);
    return 'starts in about ' + duration(Math.max(0, d.estimated_start_in_s)) + (isFinite(at) ? ' (' + new Date(at).toLocaleTimeString() + ')' : '');
  }

  function phaseText(m) {
    const p = m.progress || {};
    if (m.status === 'queued') return 'Queued: ' + queueText(m);
    if (!p.phase) return 'Starting…';
    const names = { pretrain: 'data pre-training', physics: 'physics fine-tuning', lbfgs: 'L-BFGS' };
    let t = (names[p.phase] || p.phase) + ' · step ' + (p.phase_epoch || 0) + ' / ' + (p.phase_epochs_total || 0);
    if (p.n_windows > 1) t += ' · window ' + (p.window + 1) + ' / ' + p.n_windows;
    return t;
  }

  function jobBlock(m) {
    const p = m.progress || {};
    return h('div', { class: 'job', id: 'job-block', 'data-position': m.queue_position != null ? String(m.queue_position) : null,
      'data-start-in': m.estimated_start_in_s != null ? String(m.estimated_start_in_s) : null },
      h('div', { class: 'job-line' }, h('span', null, h('b', { text: phaseText(m) })),
        h('span', { text: 'epoch ' + (p.epoch || 0) + ' / ' + (p.epochs_total || 0) + (p.epochs_per_s ? ' · ' + fmt(p.epochs_per_s, 1) + ' epochs/s' : '') })),
      progressBar(m, m.status === 'queued'));   // queued: the line above says when
  }

  /* What a model document says about the model, trained or imported. A
   * trained model's spec is its training spec (network, training,
   * simulation); an import's is the file's shape (hidden_layers, width,
   * windows at the top, source "import") and, from files that carry them,
   * its preset, span and planned epochs. What is not there is null. */
  function modelInfo(m) {
    const sp = m.spec || {};
    const net = sp.network || sp, tr = sp.training || sp, sim = sp.simulation || {};
    const num = (v) => (typeof v === 'number' && isFinite(v) ? v : null);
    const pair = (a) => (Array.isArray(a) && a.length === 2 && a.every((v) => num(v) != null) ? a : null);
    const span = pair(sim.t_span) || pair(sp.t_span) || pair(sp.span) || pair(m.span)
      || (num(sp.t0) != null && num(sp.t1) != null ? [sp.t0, sp.t1] : null);
    let epochs = ['pretrain_epochs', 'physics_epochs', 'lbfgs_iterations'].map((k) => num(tr[k]));
    if (epochs.some((v) => v == null)) epochs = Array.isArray(sp.epochs) && sp.epochs.length === 3 && sp.epochs.every((v) => num(v) != null) ? sp.epochs : null;
    return { imported: sp.source === 'import', layers: num(net.hidden_layers), width: num(net.width),
             windows: num(tr.windows), preset: typeof sp.preset === 'string' ? sp.preset : null, span, epochs };
  }

  function renderModel(m) {
    destroyCharts();
    state.historyN = -1;
    state.compareFor = null;
    const active = ACTIVE.includes(m.status);
    const info = modelInfo(m);
    const known = (sim) => (state.sims.items.find((x) => x.id === sim) || {});
    const simLink = m.simulation_id ? h('a', { onclick: () => select('sim', m.simulation_id), text: known(m.simulation_id).name || m.simulation_id })
      : info.imported ? 'imported from a model file' : 'an inline simulation';
    const t = m.timings || {};
    const arch = info.layers != null && info.width != null ? info.layers + ' × ' + info.width : '–';
    const phases = (info.epochs || []).map((n) => count(n || 0)).join(' + ') + (info.windows > 1 ? ' a window' : '');
    const epochs = info.imported
      ? kpi('epochs', info.epochs ? count(info.epochs.reduce((a, b) => a + b, 0) * (info.windows || 1)) : 'imported',
        info.epochs ? phases + ', no history' : 'no training history', true)
      : kpi('epochs', count(m.progress && m.progress.epochs_total), phases, true);
    const head = h('section', { class: 'card', id: 'model-view', 'data-id': m.id, 'data-status': m.status, 'data-imported': info.imported ? '1' : null },
      h('div', { class: 'detail-head' },
        h('div', null,
          h('div', { class: 'title', id: 'model-title' }, modelTitle(m)),
          h('div', { class: 'sub' }, h('span', { class: 'mono', text: m.id }), info.imported ? ' · ' : ' · trained on ', simLink, ' · ' + new Date(m.created_at).toLocaleString())),
        h('div', { class: 'detail-actions' },
          active ? actionButton('write', { class: 'btn', onclick: () => cancelModel(m) }, icon('stop'), 'Cancel') : null,
          m.status === 'succeeded' ? h('button', { type: 'button', class: 'btn', onclick: () => download('/v1/models/' + m.id + '/export', (m.name || m.id) + '.pndmodel') }, icon('download'), 'Export') : null,
          actionButton('admin', { class: 'btn', onclick: () => deleteModel(m) }, icon('trash'), 'Delete'))),
      h('div', { class: 'kpis' },
        kpi('network', arch, arch === '–' ? 'not in the file' : 'tanh', arch === '–'),
        kpi('windows', info.windows != null ? String(info.windows) : '–'),
        kpi('preset', info.preset || '–'),
        kpi('span', info.span ? '[' + info.span.map((v) => fmt(v)).join(', ') + ']' : '–', info.span ? 's' : null),
        epochs,
        kpi('final loss', m.losses ? fmt(m.losses.loss, 2) : '–'),
        kpi('RMSE θ', fmt(metric(m.metrics, 'theta', 'rmse'), 2), 'rad'),
        kpi('wall time', t.wall_seconds != null ? duration(t.wall_seconds) : '–'),
        info.imported ? null : kpi('attempts', m.job ? String(m.job.attempts) : '–')),
      active ? jobBlock(m) : null,
      m.status === 'failed' ? h('div', { class: 'error-box', text: 'Training failed: ' + (m.error || 'no reason given') }) : null);

    const loss = chartCard('Loss curves', info.imported ? 'imported' : 'log scale · phases end to end', true);
    loss.body.id = 'loss-chart';
    const parts = [head, h('div', { class: 'charts' }, loss.card)];
    if (m.status === 'succeeded') {
      const cards = {};
      for (const k of STATE) {
        cards[k] = chartCard(LABEL[k] + '(t): PINN vs RK45', UNIT[k]);
        cards[k].body.id = 'cmp-' + k;
      }
      const cxv = chartCard('Phase portrait (x, v): PINN vs RK45', 'm, m/s');
      const cp = chartCard('Phase portrait (θ, ω): PINN vs RK45', 'rad, rad/s');
      const ce = chartCard('Absolute error |PINN − RK45|', 'log scale', true);
      const mt = h('section', { class: 'card chart-card', id: 'metrics-card' }, h('header', null, h('h3', { text: 'Metrics against RK45' }), h('span', { class: 'note', id: 'metrics-note' })), h('div', { id: 'metrics-table' }));
      cxv.body.id = 'cmp-phase-xv'; cp.body.id = 'cmp-phase'; ce.body.id = 'cmp-err';
      parts[1].append(...STATE.map((k) => cards[k].card), cxv.card, cp.card, ce.card, mt);
    }
    $('#detail').replaceChildren(...parts);
    loss.body.append(h('div', { class: 'chart-empty', id: 'loss-empty',
      text: active ? 'Waiting for the first losses…' : info.imported ? 'No training history (imported): this model was trained elsewhere and came in as a file.' : 'No loss history.' }));
  }

  function updateModel(m) {
    const job = $('#job-block');
    if (job) job.replaceWith(jobBlock(m));
    modelHeading(m);
  }

  /* The title of a model's view: the name with its version (name@v) and
   * the aliases that point at this version, or the short id of a model
   * without a name. */
  function modelTitle(m) {
    const info = modelInfo(m);
    const label = m.name ? m.name + (m.version ? '@' + m.version : '') : shortId(m.id);
    return [h('h1', { text: 'Model ' + label }),
      (m.aliases || []).length ? h('span', { class: 'chips title-aliases', id: 'model-aliases', title: 'Aliases of this version' },
        m.aliases.map((a) => h('span', { class: 'chip alias', 'data-alias': a, text: m.name + '@' + a }))) : null,
      h('span', { class: 'badge ' + m.status, id: 'model-status', text: m.status }),
      info.imported ? h('span', { class: 'badge warn', text: 'imported' }) : null];
  }

  /* Draw the title again (compare.js: after an alias moved). */
  function modelHeading(m) {
    const el = $('#model-title');
    if (el && $('#model-view') && $('#model-view').dataset.id === m.id) el.replaceChildren(...modelTitle(m).filter(Boolean));
  }

  const PHASES = ['pretrain', 'physics', 'lbfgs'];
  const PHASE_NAME = { pretrain: 'data pre-training', physics: 'physics', lbfgs: 'L-BFGS' };
  const PHASE_BAND = { pretrain: 'rgba(36,87,214,.07)', physics: 'rgba(217,115,13,.09)', lbfgs: 'rgba(22,121,76,.09)' };

  /* Epochs count within each phase and window: lay them end to end (each
   * phase as long as the spec says, as progress.epoch counts it, or as
   * its last row where the spec does not say), and remember where each
   * phase starts. A history with a global_epoch column is used as is. */
  function lossSeries(hist, m) {
    const c = hist.columns;
    const n = hist.n;
    const totals = modelInfo(m).epochs;
    const length = (phase, last) => Math.max(last, totals && PHASES.includes(phase) ? totals[PHASES.indexOf(phase)] : 0);
    const global = Array.isArray(c.global_epoch) && c.global_epoch.length === n ? c.global_epoch : null;
    const step = new Array(n);
    const starts = [];
    let offset = 0;
    for (let i = 0; i < n; i++) {
      if (i === 0 || c.phase[i] !== c.phase[i - 1] || c.window[i] !== c.window[i - 1]) {
        if (i) offset += length(c.phase[i - 1], c.epoch[i - 1]);
        starts.push({ at: global ? global[i] - c.epoch[i] : offset, phase: c.phase[i], window: c.window[i],
                      windowStart: i === 0 || c.window[i] !== c.window[i - 1] });
      }
      step[i] = global ? global[i] : offset + c.epoch[i];
    }
    const end = n ? (global ? global[n - 1] : offset + length(c.phase[n - 1], c.epoch[n - 1])) : 0;
    const cols = [{ key: 'loss', label: 'total', color: REF }, { key: 'loss_data', label: 'data', color: COLOR.x },
                  { key: 'loss_physics', label: 'physics', color: COLOR.theta }, { key: 'loss_ic', label: 'initial cond.', color: COLOR.omega }]
      .filter((s) => c[s.key] && c[s.key].some((v) => v > 0));
    return { step, starts, end, cols: cols.map((s) => Object.assign(s, { data: positive(c[s.key]) })) };
  }

  /* Hooks of the loss chart: each phase a faint band (drawClear, under the
   * curves), a line where a window (solid) or a phase (dashed) starts, and
   * labels in the strip above the plot (LOSS_LABEL_STRIP: they never hide a
   * curve): a window's number where there are several windows, else the
   * phase's name, each drawn only where it overlaps no label before it
   * (the legend under the chart names the phases in any case). The boxes
   * drawn go to el.dataset.labels, in CSS pixels of the canvas. */
  const LOSS_LABEL_STRIP = 20;
  function phaseBands(u) {
    const ls = u._phases;
    if (!ls) return;
    const ctx = u.ctx, b = u.bbox;
    ctx.save();
    ls.starts.forEach((s, k) => {
      const x0 = Math.max(b.left, u.valToPos(s.at, 'x', true));
      const x1 = Math.min(b.left + b.width, u.valToPos(k + 1 < ls.starts.length ? ls.starts[k + 1].at : ls.end, 'x', true));
      if (x1 <= x0) return;
      ctx.fillStyle = PHASE_BAND[s.phase] || 'rgba(16,24,40,.05)';
      ctx.fillRect(x0, b.top, x1 - x0, b.height);
    });
    ctx.restore();
  }

  function phaseMarkers(el) {
    return (u) => {
      const ls = u._phases;
      if (!ls) return;
      const ctx = u.ctx, b = u.bbox, dpr = devicePixelRatio;
      const multi = ls.starts.some((s) => s.window > 0);
      const inside = (x) => x >= b.left - 0.5 && x <= b.left + b.width + 0.5;
      ctx.save();
      ctx.lineWidth = 1;
      for (const s of ls.starts) {
        const x = Math.round(u.valToPos(s.at, 'x', true));
        if (!inside(x) || s.at === ls.starts[0].at) continue;
        ctx.strokeStyle = multi && s.windowStart ? '#667085' : '#98a2b3';
        ctx.setLineDash(multi && s.windowStart ? [] : [4 * dpr, 4 * dpr]);
        ctx.beginPath();
        ctx.moveTo(x, b.top);
        ctx.lineTo(x, b.top + b.height);
        ctx.stroke();
      }
      ctx.setLineDash([]);
      ctx.font = (11 * dpr) + 'px system-ui, sans-serif';
      ctx.textAlign = 'left';
      ctx.textBaseline = 'top';
      const pad = 3 * dpr, gap = 6 * dpr, hgt = 14 * dpr, y = b.top - hgt - 3 * dpr;
      const boxes = [];
      let right = -Infinity;
      const labelled = ls.starts.filter((x) => (multi ? x.windowStart : true));
      labelled.forEach((s, k) => {
        const text = multi ? 'w' + (s.window + 1) : PHASE_NAME[s.phase] || s.phase;
        const w = ctx.measureText(text).width + 2 * pad;
        // at its start, or at the left edge when it starts out of view (zoom)
        const until = k + 1 < labelled.length ? labelled[k + 1].at : ls.end;
        if (u.valToPos(until, 'x', true) <= b.left) return;
        let x = Math.max(b.left, u.valToPos(s.at, 'x', true) + 2 * dpr);
        if (!inside(x)) return;
        x = Math.min(x, b.left + b.width - w);
        if (x < right + gap) return;   // it would overlap the one before
        ctx.fillStyle = '#475467';
        ctx.fillText(text, x + pad, y + 2 * dpr);
        right = x + w;
        boxes.push({ text, x: x / dpr, y: y / dpr, w: w / dpr, h: hgt / dpr });
      });
      ctx.restore();
      el.dataset.labels = JSON.stringify(boxes);
    };
  }

  /* The legend under the loss chart: the phases as their bands, and what
   * the lines mean. */
  function lossLegend(ls) {
    const seen = PHASES.filter((p) => ls.starts.some((s) => s.phase === p));
    const multi = ls.starts.some((s) => s.window > 0);
    const key = (style, text, phase) => h('span', { class: 'event-key', 'data-phase': phase || null }, h('i', { style: 'transform:none;' + style }), text);
    return h('div', { class: 'event-legend', id: 'loss-legend' },
      seen.map((p) => key('background:' + PHASE_BAND[p].replace(/,\.0?\d+\)$/, ',.35)') + ';border-color:transparent', PHASE_NAME[p], p)),
      multi ? key('width:0;height:11px;border:0;border-left:1px solid #667085', 'window start (w1 … w' + (Math.max(...ls.starts.map((s) => s.window)) + 1) + ')') : null,
      key('width:0;height:11px;border:0;border-left:1px dashed #98a2b3', 'phase start'));
  }

  async function refreshModelCharts(m) {
    const el = $('#loss-chart');
    if (!el) return;
    const active = ACTIVE.includes(m.status);
    if (active || state.historyN < 0) {
      const hist = await api('GET', '/v1/models/' + m.id + '/history');
      if (state.selected == null || state.selected.id !== m.id) return;
      if (hist.n > 0 && hist.n !== state.historyN) {
        const ls = lossSeries(hist, m);
        const data = [ls.step].concat(ls.cols.map((s) => s.data));
        if (state.lossChart && state.lossChart.series.length === ls.cols.length + 1) {
          state.lossChart._phases = ls;
          state.lossChart.setData(data);
        } else {
          if (state.lossChart) { state.charts = state.charts.filter((c) => c.u !== state.lossChart); state.lossChart.destroy(); }
          const u = mount(el, {
            scales: { x: { time: false }, y: { distr: 3 } },
            padding: [LOSS_LABEL_STRIP + 4, null, null, null],
            axes: [axis('epoch (phases and windows end to end)'), logAxis('loss')],
            series: [{ label: 'epoch', value: (u, v) => (v == null ? '–' : String(v)) }].concat(ls.cols.map((s) => series(s.label, s.color))),
            hooks: { drawClear: [phaseBands], draw: [phaseMarkers(el)] },
            legend: { live: true },
          }, data, 260);
          u._phases = ls;
          u.redraw(false);
          state.lossChart = u;
        }
        const old = $('#loss-legend');
        if (old) old.replaceWith(lossLegend(ls)); else el.after(lossLegend(ls));
        state.historyN = hist.n;
      }
    }
    if (m.status === 'succeeded' && state.compareFor !== m.id) {
      state.compareFor = m.id;
      const cmp = await api('GET', '/v1/models/' + m.id + '/compare');
      if (state.selected == null || state.selected.id !== m.id) return;
      renderCompare(cmp);
    }
  }

  function renderCompare(cmp) {
    const ref = (k) => ({ label: 'RK45', color: 'rgba(29,35,48,.45)', data: cmp.reference[k], opts: { width: 3 } });
    const pinn = (k) => ({ label: 'PINN', color: PINN, data: cmp.pinn[k], opts: { width: 1.5, dash: [6, 4] } });
    for (const k of STATE) timeChart($('#cmp-' + k), cmp.t, [ref(k), pinn(k)], LABEL[k] + ' [' + UNIT[k] + ']', { sync: 'cmp' });
    timeChart($('#cmp-err'), cmp.t, STATE.map((k) => ({ label: '|Δ' + LABEL[k] + '| ' + UNIT[k], color: COLOR[k], data: cmp.abs_error[k] })),
      'absolute error', { log: true, sync: 'cmp' });
    const portrait = (el, kx, ky) => phaseChart(el, [
      { label: 'RK45', color: 'rgba(29,35,48,.45)', width: 3, x: cmp.reference[kx], y: cmp.reference[ky] },
      { label: 'PINN', color: PINN, width: 1.5, x: cmp.pinn[kx], y: cmp.pinn[ky], opts: { dash: [6, 4] } }],
      LABEL[kx] + ' [' + UNIT[kx] + ']', LABEL[ky] + ' [' + UNIT[ky] + ']');
    portrait($('#cmp-phase-xv'), 'x', 'v');
    portrait($('#cmp-phase'), 'theta', 'omega');
    // A model whose document does not say (an import of an older file):
    // the comparison's figures, labelled as such. Its reference run spans
    // the model's windows.
    const unknown = (k) => { const v = $('#model-view [data-kpi="' + k + '"] .v'); return v && v.textContent === '–' ? v : null; };
    const rmse = unknown('RMSE θ'), span = unknown('span');
    if (rmse && metric(cmp.metrics, 'theta', 'rmse') != null)
      rmse.replaceChildren(fmt(metric(cmp.metrics, 'theta', 'rmse'), 2), h('small', { text: ' rad, in the comparison', style: 'display:block' }));
    if (span && cmp.t && cmp.t.length > 1)
      span.replaceChildren('[' + fmt(cmp.t[0]) + ', ' + fmt(cmp.t[cmp.t.length - 1]) + ']', h('small', { text: ' s, of its windows', style: 'display:block' }));
    const rows = [['mae', 'MAE'], ['rmse', 'RMSE'], ['max_abs', 'max |error|'], ['rel_l2', 'relative L2']];
    const table = h('table', { class: 'metrics' },
      h('thead', null, h('tr', null, h('th', { text: 'metric' }), STATE.map((k) => h('th', null, h('span', { class: 'swatch', style: 'background:' + COLOR[k] }), LABEL[k] + ' [' + UNIT[k] + ']')))),
      h('tbody', null, rows.filter(([key]) => metric(cmp.metrics, 'x', key) !== undefined).map(([key, label]) => h('tr', null, h('td', { class: 'label', text: label }),
        STATE.map((k) => h('td', { text: fmt(metric(cmp.metrics, k, key), 2) }))))));
    $('#metrics-table').replaceChildren(table);
    $('#metrics-note').textContent = cmp.n_points + ' points';
  }

  /* ---- polling ------------------------------------------------------------ */

  let timer = null;
  function schedule() {
    clearTimeout(timer);
    const busy = state.models.items.some((m) => ACTIVE.includes(m.status)) || LISTS.some((l) => l.busy && l.busy());
    timer = setTimeout(tick, document.hidden ? 10000 : busy ? 1000 : 4000);
  }
  async function tick() {
    try {
      await refreshLists();
      const sel = state.selected;
      if (sel && sel.kind === 'model' && state.detail && (ACTIVE.includes(state.detail.status)
          || (state.models.items.find((m) => m.id === sel.id) || {}).status !== state.detail.status)) await refreshDetail();
      else if (sel && VIEWS[sel.kind] && state.detail && VIEWS[sel.kind].active && VIEWS[sel.kind].active(state.detail)) await refreshDetail();
    } catch (err) {
      if (err.status !== 0 && err.status !== 401) showError(err, 'refresh the lists');
    } finally {
      schedule();
    }
  }

  /* ---- what the other scripts use ---------------------------------------- */

  window.pendulumd = {
    STATE, LABEL, UNIT, COLOR, REF, PINN, ACTIVE, PARAMS, state,
    h, $, icon, iconButton, actionButton, can, fmt, duration, ago, count, shortId, kpi, chartCard, progressBar, queueText, startText, modelHeading,
    api, pagedList, loadMore, removeItem, toast, showError, confirmDialog, formErrors, numberOrNull, download,
    mount, axis, logAxis, series, clean, positive, padRange, timeChart, phaseChart, destroyCharts,
    select, refreshLists, renderLists, renderSim, eventsOf,
    view: (kind, v) => { VIEWS[kind] = v; },
    list: (l) => { LISTS.push(l); },
    hook: (name, f) => { HOOKS[name].push(f); },
  };

  /* ---- start ---------------------------------------------------------- */

  async function start() {
    setToken(state.token);
    $('#token-button').addEventListener('click', async () => {
      await askToken('Enter the bearer token of this daemon (or Forget to clear it).');
      await loadScope();
      tick();
    });
    state.sims = pagedList('/v1/simulations');
    state.models = pagedList('/v1/models');
    $('#sim-more').addEventListener('click', () => loadMore(state.sims));
    $('#model-more').addEventListener('click', () => loadMore(state.models));
    window.addEventListener('resize', () => { clearTimeout(start.rz); start.rz = setTimeout(resizeCharts, 120); });
    document.addEventListener('visibilitychange', () => { if (!document.hidden) tick(); });
    try {
      const r = await fetch('/dashboard/cases.json');
      if (r.ok) state.cases = await r.json();
    } catch (_) { /* the form still works with custom values */ }
    setupSimForm();
    await loadScope();
    try {
      await refreshLists();
    } catch (err) { showError(err, 'load the lists'); }
    const m = /^#([a-z]+)\/([\w.,\/@-]+)(\?.*)?$/.exec(location.hash);
    if (m && (m[1] === 'sim' || m[1] === 'model' || VIEWS[m[1]])) select(m[1], m[2]);
    schedule();
    document.body.dataset.ready = '1';
  }

  if (typeof uPlot === 'undefined') {
    document.addEventListener('DOMContentLoaded', () => toast('error', 'Charts unavailable', 'uPlot did not load (/dashboard/uPlot.iife.min.js).'));
  }
  // After DOMContentLoaded: the deferred scripts after this one (plots.js,
  // data.js, sweeps.js) have added their views by then.
  if (document.readyState === 'complete') start();
  else document.addEventListener('DOMContentLoaded', start);
})();
