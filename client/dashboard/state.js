/*
 * state.js: the view's state in the URL, so that a link opens the same
 * view and back/forward move between views.
 *
 * The hash is "#KIND/ID" (app.js: the selected item; a history entry per
 * item) and, after a '?', the view's own state as a query string:
 * "#compare/mdl_a,mdl_b?tab=phase&zoom=0.5,1.25&sort=-rmse.theta".
 * Changes of the view (a tab) are history entries too; a zoom replaces the
 * current entry (a drag is no place to go back to). The list filter
 * ("tag", repeated, and "status": compare.js) is of the page, not of one
 * view: it stays when another item is opened ("#?tag=keep" with none).
 *
 * Zoom: every time plot (x axis "t [s]") keeps its x range in "zoom";
 * drawn again (a reload, a link) it starts from it, and a zoom of one time
 * plot of the view zooms the others with it. A double click (uPlot's reset)
 * clears it.
 */
(function () {
  'use strict';
  const P = window.pendulumd;

  /* The view state after the '?' as a URLSearchParams (a copy). */
  function get() {
    const i = location.hash.indexOf('?');
    return new URLSearchParams(i < 0 ? '' : location.hash.slice(i + 1));
  }

  /* Set (value a string, or an array: the key repeated) or drop (null,
   * '' or []) keys of the view state; push: a new history entry, else the
   * current one is replaced. */
  function set(changes, push) {
    const q = get();
    for (const [k, v] of Object.entries(changes)) {
      q.delete(k);
      if (Array.isArray(v)) v.forEach((x) => q.append(k, String(x)));
      else if (v != null && v !== '') q.set(k, String(v));
    }
    const base = location.hash.split('?')[0] || '#';
    const text = q.toString().replace(/%2C/gi, ',');
    const url = location.pathname + location.search + base + (text ? '?' + text : '');
    if (url === location.pathname + location.search + location.hash) return;
    history[push ? 'pushState' : 'replaceState'](null, '', url);
  }

  /* Keys of the page rather than of one view (the list filter): a new
   * item keeps them (app.js's select() asks carry()), where the view's own
   * keys (tab, zoom, ...) start afresh. */
  const sticky = new Set();
  function carry() {
    const q = get(), out = new URLSearchParams();
    for (const [k, v] of q) if (sticky.has(k)) out.append(k, v);
    return out.toString();
  }

  /* ---- zoom of the time plots -------------------------------------------- */

  const isTime = (u) => u.mode !== 2 && u.axes[0] && /^t \[s\]/.test(u.axes[0].label || '');
  let applying = false;

  function zoomOf() {
    const z = (get().get('zoom') || '').split(',').map(Number);
    return z.length === 2 && z.every(isFinite) && z[1] > z[0] ? z : null;
  }

  function fullRange(u) {
    const t = u.data[0] || [];
    return t.length ? [t[0], t[t.length - 1]] : null;
  }

  function applyZoom(u, z) {
    applying = true;
    try {
      const f = fullRange(u);
      if (z) u.setScale('x', { min: z[0], max: z[1] });
      else if (f) u.setScale('x', { min: f[0], max: f[1] });
    } finally { applying = false; }
  }

  /* A user's zoom (a drag or uPlot's double-click reset) as opposed to the
   * scale uPlot sets when it draws: the hook follows a mouse-up or a double
   * click on the plot. */
  function watch(c) {
    const u = c.u;
    if (!isTime(u)) return;
    let gesture = 0;
    const mark = () => { gesture = Date.now(); };
    // Capture: before uPlot's own listeners on the same element.
    u.over.addEventListener('mouseup', mark, true);
    u.over.addEventListener('dblclick', mark, true);
    (u.hooks.setScale = u.hooks.setScale || []).push((self, key) => {
      if (key !== 'x' || applying || Date.now() - gesture > 600) return;
      const f = fullRange(self), lo = self.scales.x.min, hi = self.scales.x.max;
      const whole = f && Math.abs(lo - f[0]) <= 1e-9 * (Math.abs(f[1] - f[0]) || 1) && Math.abs(hi - f[1]) <= 1e-9 * (Math.abs(f[1] - f[0]) || 1);
      const z = whole ? null : [lo, hi];
      set({ zoom: z ? z.map((v) => +v.toPrecision(6)).join(',') : null }, false);
      for (const o of P.state.charts) if (o.u !== self && isTime(o.u)) applyZoom(o.u, z);
    });
    const z = zoomOf();
    if (z) applyZoom(u, z);
  }

  P.hook('mounted', watch);

  /* ---- back and forward -------------------------------------------------- */

  const viewers = [];   // f(params) of views that follow their own state (compare.js)

  function parse() {
    // A model may be named (NAME@2): app.js resolves it to the id.
    const m = /^#([a-z]+)\/([\w.,/@-]+)(\?.*)?$/.exec(location.hash);
    return m ? { kind: m[1], id: m[2] } : null;
  }

  window.addEventListener('popstate', () => {
    const want = parse();
    const sel = P.state.selected;
    if (!want) { if (sel) P.select(null); return; }
    if (sel && sel.kind === want.kind && sel.id === want.id) {
      // Same item: only its view state moved (a tab, a zoom).
      viewers.forEach((f) => f(get()));
      const z = zoomOf();
      for (const c of P.state.charts) if (isTime(c.u)) applyZoom(c.u, z);
      return;
    }
    P.select(want.kind, want.id);
  });

  P.viewState = { get, set, carry, sticky: (keys) => keys.forEach((k) => sticky.add(k)), follow: (f) => viewers.push(f), zoom: zoomOf };
})();
