/*
 * plots.js: the two charts uPlot does not draw, on a plain canvas: a
 * heatmap (named or numeric axes, a colour scale with its legend, a click
 * per cell) and an error-bar plot (one row per estimate). Used by data.js
 * (the correlation matrix, the estimates) and sweeps.js (a sweep's map).
 * Both size to their box's width and redraw when asked (resize).
 *
 * Also the export of every plot, uPlot's and these: a PNG of its canvas
 * (on white, with the series named) and its data as CSV, two buttons in
 * the plot's card header (exportable(el, o)); uPlot charts get them from
 * app.js's mounted hook.
 */
(function () {
  'use strict';
  const P = window.pendulumd;
  const FONT = '11px system-ui, sans-serif';
  const INK = '#667085';

  /* Colour scales: stops from lo to hi, linear in between (sRGB). */
  const SCALES = {
    // blue, white, red: a correlation of -1, 0, +1
    diverging: ['#2457d6', '#8eaaf0', '#ffffff', '#f2a09a', '#c4320a'],
    // viridis at 8 stops
    sequential: ['#440154', '#46327e', '#365c8d', '#277f8e', '#1fa187', '#4ac16d', '#a0da39', '#fde725'],
  };

  function rgb(hex) { return [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)); }

  /* The colour of f in [0, 1] on a scale, as [r, g, b]. */
  function mix(scale, f) {
    const stops = SCALES[scale];
    const x = Math.max(0, Math.min(1, f)) * (stops.length - 1);
    const k = Math.min(stops.length - 2, Math.floor(x));
    const a = rgb(stops[k]), b = rgb(stops[k + 1]), u = x - k;
    return a.map((v, i) => Math.round(v + (b[i] - v) * u));
  }
  const colourAt = (scale, f) => 'rgb(' + mix(scale, f).join(', ') + ')';
  /* Text on a cell of that colour: white on dark, ink on light. */
  const textOn = (c) => (0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2] < 140 ? '#fff' : '#1d2330');

  /* Round ticks over [lo, hi], about n of them. */
  function ticks(lo, hi, n) {
    if (!(hi > lo)) return [lo];
    const raw = (hi - lo) / (n || 5);
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) || 10 * mag;
    const out = [];
    for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    return out;
  }

  /* A canvas the width of el, `height` CSS pixels tall, drawn in CSS pixels. */
  function canvasIn(el, height) {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(280, el.clientWidth || 600);
    const c = el.querySelector('canvas') || el.appendChild(document.createElement('canvas'));
    c.width = Math.round(w * dpr);
    c.height = Math.round(height * dpr);
    c.style.width = w + 'px';
    c.style.height = height + 'px';
    const ctx = c.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, height);
    ctx.font = FONT;
    return { c, ctx, w };
  }

  function label(ctx, text, x, y, align, base, colour) {
    ctx.fillStyle = colour || INK;
    ctx.textAlign = align || 'left';
    ctx.textBaseline = base || 'middle';
    ctx.fillText(text, x, y);
  }

  /* Axis labels along one side: names (one per cell) or numeric ticks
   * (values sorted; a tick per cell, thinned to what fits). */
  function axisLabels(names, room, gap) {
    const every = Math.max(1, Math.ceil(names.length / Math.max(1, Math.floor(room / gap))));
    return names.map((n, i) => (i % every === 0 || i === names.length - 1 ? n : null));
  }

  /*
   * heatmap(el, o): a grid of nx columns by ny rows in el.
   *   o.value(i, j): the number of column i, row j (null: no value, hatched grey)
   *   o.xNames, o.yNames: a label per column / row; o.xTitle, o.yTitle
   *   o.lo, o.hi, o.scale ('diverging' | 'sequential'), o.legend (its title)
   *   o.text(i, j): a label in the cell (small grids), o.tip(i, j): hover text
   *   o.onclick(i, j); o.yDown: row 0 at the top (a matrix), else at the bottom
   *   o.height (CSS pixels)
   * Sets el.dataset.grid = the geometry in CSS pixels, for tests:
   * {"left", "top", "cw", "ch", "nx", "ny", "yDown"}.
   */
  function heatmap(el, o) {
    const height = o.height || 320;
    const { c, ctx, w } = canvasIn(el, height);
    const yw = Math.max(...o.yNames.map((n) => ctx.measureText(n).width)) + 10;
    const xw = Math.max(...o.xNames.map((n) => ctx.measureText(n).width)) + 8;
    const tickW = Math.max(...legendTicks(o).map((v) => ctx.measureText(P.fmt(v, 2)).width));
    const left = Math.ceil(yw + (o.yTitle ? 18 : 4)), right = Math.ceil(16 + 12 + 4 + tickW + (o.legend ? 22 : 8)), top = 10;
    const pw = w - left - right;
    // Names wider than their cells are written slanted, under a taller margin.
    const geometry = (bottom) => {
      const ph = height - top - bottom;
      const square = o.square ? Math.min(pw / o.nx, ph / o.ny) : null;
      return { bottom, cw: square || pw / o.nx, ch: square || ph / o.ny };
    };
    let geo = geometry(o.xTitle ? 44 : 26);
    const slant = o.slant !== false && xw > geo.cw && xw > 0;
    if (slant) geo = geometry(Math.ceil(xw * 0.6) + 14 + (o.xTitle ? 18 : 0));
    const { cw, ch } = geo;
    const rowY = (j) => top + (o.yDown ? j : o.ny - 1 - j) * ch;
    for (let i = 0; i < o.nx; i++) {
      for (let j = 0; j < o.ny; j++) {
        const v = o.value(i, j);
        const x = left + i * cw, y = rowY(j);
        if (v == null || !isFinite(v)) {
          ctx.fillStyle = '#eef0f3';
          ctx.fillRect(x, y, cw, ch);
          continue;
        }
        const col = mix(o.scale, o.hi > o.lo ? (v - o.lo) / (o.hi - o.lo) : 0.5);
        ctx.fillStyle = 'rgb(' + col.join(', ') + ')';
        ctx.fillRect(x, y, Math.ceil(cw), Math.ceil(ch));
        const t = o.text && cw > 34 && ch > 16 ? o.text(i, j) : null;
        if (t) label(ctx, t, x + cw / 2, y + ch / 2, 'center', 'middle', textOn(col));
      }
    }
    ctx.strokeStyle = '#cfd4dc';
    ctx.strokeRect(left + 0.5, top + 0.5, cw * o.nx - 1, ch * o.ny - 1);
    axisLabels(o.xNames, cw * o.nx, slant ? 16 : xw).forEach((n, i) => {
      if (n == null) return;
      const x = left + (i + 0.5) * cw, y = top + ch * o.ny + 5;
      if (!slant) { label(ctx, n, x, y, 'center', 'top'); return; }
      ctx.save();
      ctx.translate(x, y);
      ctx.rotate(-0.65);
      label(ctx, n, 0, 0, 'right', 'top');
      ctx.restore();
    });
    axisLabels(o.yNames, ch * o.ny, 16).forEach((n, j) => { if (n != null) label(ctx, n, left - 6, rowY(j) + ch / 2, 'right'); });
    if (o.xTitle) label(ctx, o.xTitle, left + cw * o.nx / 2, height - 8, 'center', 'bottom', '#1d2330');
    if (o.yTitle) {
      ctx.save();
      ctx.translate(10, top + ch * o.ny / 2);
      ctx.rotate(-Math.PI / 2);
      label(ctx, o.yTitle, 0, 0, 'center', 'middle', '#1d2330');
      ctx.restore();
    }
    legendBar(ctx, o, left + cw * o.nx + 16, top, Math.min(ch * o.ny, 220));
    el.dataset.grid = JSON.stringify({ left, top, cw, ch, nx: o.nx, ny: o.ny, yDown: !!o.yDown });
    exportable(el, { canvas: () => withLegend(c, []), csv: () => heatmapCsv(o) });
    const cellAt = (e) => {
      const r = c.getBoundingClientRect();
      const i = Math.floor((e.clientX - r.left - left) / cw);
      const jr = Math.floor((e.clientY - r.top - top) / ch);
      if (i < 0 || i >= o.nx || jr < 0 || jr >= o.ny) return null;
      return [i, o.yDown ? jr : o.ny - 1 - jr];
    };
    c.onmousemove = (e) => {
      const at = cellAt(e);
      c.title = at && o.tip ? o.tip(at[0], at[1]) : '';
      c.style.cursor = at && o.onclick ? 'pointer' : 'default';
    };
    c.onclick = (e) => { const at = cellAt(e); if (at && o.onclick) o.onclick(at[0], at[1]); };
  }

  const legendTicks = (o) => (o.hi > o.lo ? ticks(o.lo, o.hi, 4) : [o.lo]);

  /* The colour scale: a bar from hi (top) to lo with ticks, its title
   * written upwards beside them. */
  function legendBar(ctx, o, x, y, hgt) {
    const n = 64;
    for (let k = 0; k < n; k++) {
      ctx.fillStyle = colourAt(o.scale, 1 - k / (n - 1));
      ctx.fillRect(x, y + (k * hgt) / n, 12, hgt / n + 1);
    }
    ctx.strokeStyle = '#cfd4dc';
    ctx.strokeRect(x + 0.5, y + 0.5, 11, hgt - 1);
    const span = o.hi - o.lo;
    let tw = 0;
    for (const v of legendTicks(o)) {
      const ty = y + hgt - (span > 0 ? ((v - o.lo) / span) * hgt : hgt / 2);
      label(ctx, P.fmt(v, 2), x + 16, ty, 'left');
      tw = Math.max(tw, ctx.measureText(P.fmt(v, 2)).width);
    }
    if (!o.legend) return;
    ctx.save();
    ctx.translate(x + 16 + tw + 12, y + hgt / 2);
    ctx.rotate(-Math.PI / 2);
    label(ctx, o.legend, 0, 0, 'center', 'middle', '#1d2330');
    ctx.restore();
  }

  /*
   * errorBars(el, rows, o): one row per estimate, on a common axis of the
   * deviation from the estimate in percent of |value|, so that estimates of
   * any size and unit compare: a bar over the 95% interval, caps at one
   * standard error, the estimate at 0, and the start value as a hollow
   * ring (an arrow at the edge when it lies off the axis).
   *   rows: [{name, value, stderr, lo, hi, start}] (stderr null: no bar)
   */
  function errorBars(el, rows, o) {
    o = o || {};
    const rowH = 26, top = 8, bottom = 36;
    const height = top + bottom + rowH * rows.length;
    const { c, ctx, w } = canvasIn(el, height);
    exportable(el, { canvas: () => withLegend(c, []), csv: () => csvText(['name', 'value', 'stderr', 'lo', 'hi', 'start'],
      rows.map((r) => [r.name, r.value, r.stderr, r.lo, r.hi, r.start])) });
    const rel = (v, r) => (v - r.value) / (Math.abs(r.value) || 1) * 100;
    let span = 0;
    for (const r of rows) if (r.lo != null && r.hi != null) span = Math.max(span, Math.abs(rel(r.lo, r)), Math.abs(rel(r.hi, r)));
    span = span > 0 ? span * 1.35 : 1;
    const nameW = Math.max(...rows.map((r) => ctx.measureText(r.name).width)) + 14;
    const left = nameW, right = 16, pw = w - left - right;
    const X = (p) => left + ((p + span) / (2 * span)) * pw;
    ctx.strokeStyle = '#edf0f3';
    const tk = ticks(-span, span, 6);
    for (const t of tk) { ctx.beginPath(); ctx.moveTo(X(t), top); ctx.lineTo(X(t), top + rowH * rows.length); ctx.stroke(); }
    ctx.strokeStyle = '#98a2b3';
    ctx.beginPath(); ctx.moveTo(X(0), top); ctx.lineTo(X(0), top + rowH * rows.length); ctx.stroke();
    for (const t of tk) label(ctx, P.fmt(t, 1) + '%', X(t), top + rowH * rows.length + 6, 'center', 'top');
    label(ctx, o.xTitle || 'deviation from the estimate, % of |value|', left + pw / 2, height - 4, 'center', 'bottom', '#1d2330');
    rows.forEach((r, k) => {
      const y = top + rowH * k + rowH / 2;
      label(ctx, r.name, left - 8, y, 'right', 'middle', '#1d2330');
      ctx.strokeStyle = ctx.fillStyle = o.colour || '#2457d6';
      if (r.lo != null && r.hi != null) {
        ctx.lineWidth = 3;
        ctx.beginPath(); ctx.moveTo(X(rel(r.lo, r)), y); ctx.lineTo(X(rel(r.hi, r)), y); ctx.stroke();
      }
      if (r.stderr != null) {
        ctx.lineWidth = 1.5;
        for (const s of [-1, 1]) {
          const x = X(rel(r.value + s * r.stderr, r));
          ctx.beginPath(); ctx.moveTo(x, y - 6); ctx.lineTo(x, y + 6); ctx.stroke();
        }
      }
      ctx.beginPath(); ctx.arc(X(0), y, 4, 0, 2 * Math.PI); ctx.fill();
      ctx.lineWidth = 1;
      if (r.start != null && isFinite(r.start)) startMark(ctx, rel(r.start, r), span, X, y);
    });
    ctx.lineWidth = 1;
  }

  function startMark(ctx, p, span, X, y) {
    ctx.strokeStyle = ctx.fillStyle = '#d9730d';
    if (Math.abs(p) <= span) {
      ctx.beginPath(); ctx.arc(X(p), y, 5, 0, 2 * Math.PI); ctx.stroke();
      return;
    }
    const x = X(Math.sign(p) * span), d = Math.sign(p) * 7;
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(x - d, y - 5); ctx.lineTo(x - d, y + 5); ctx.closePath(); ctx.fill();
  }

  /* ---- export: PNG and CSV of every plot ------------------------------- */

  /* One CSV cell: a number as JavaScript's shortest round-trip text (the
   * API's own digits), null as empty, text quoted when it must be. */
  function cell(v) {
    if (v == null || (typeof v === 'number' && !isFinite(v))) return '';
    if (typeof v === 'number') return String(v);
    const t = String(v);
    return /[",\n]/.test(t) ? '"' + t.replace(/"/g, '""') + '"' : t;
  }
  const csvText = (head, rows) => [head.map(cell).join(',')].concat(rows.map((r) => r.map(cell).join(','))).join('\n') + '\n';

  function heatmapCsv(o) {
    const rows = [];
    for (let j = 0; j < o.ny; j++) for (let i = 0; i < o.nx; i++) rows.push([o.xNames[i], o.yNames[j], o.value(i, j)]);
    return csvText([o.xTitle || 'column', o.yTitle || 'row', o.legend || 'value'], rows);
  }

  /* The unit of an axis label "θ [rad]" -> "rad", else null. */
  const unitOf = (label) => { const m = /\[([^\]]+)\]\s*$/.exec(label || ''); return m ? m[1] : null; };
  /* A series' column name: its label, with the unit of its axis when the
   * label has none. */
  function named(label, axisLabel) {
    const u = unitOf(axisLabel);
    const l = String(label == null ? '' : label).trim();
    if (!u || /\[[^\]]*\]/.test(l)) return l;
    if (!l) return axisLabel;
    const q = axisLabel.replace(/\s*\[[^\]]+\]\s*$/, '');
    return (l === q ? l : l + ' ' + q) + ' [' + u + ']';
  }

  /* A uPlot chart's data: x then one column per series (mode 1, one
   * shared x), or an x and a y column per series (mode 2, the phase
   * portraits). */
  function uplotCsv(u) {
    const ax = (k) => ((u.axes[k] && u.axes[k].label) || '');
    if (u.mode === 2) {
      const cols = [], head = [];
      for (let i = 1; i < u.series.length; i++) {
        const [xs, ys] = u.data[i] || [[], []];
        head.push(named(u.series[i].label, ax(0)), named(u.series[i].label, ax(1)));
        cols.push(xs, ys);
      }
      const n = Math.max(0, ...cols.map((c) => (c ? c.length : 0)));
      return csvText(head, [...Array(n).keys()].map((j) => cols.map((c) => (c ? c[j] : null))));
    }
    const head = [ax(0) || u.series[0].label || 'x'];
    for (let i = 1; i < u.series.length; i++) head.push(named(u.series[i].label, ax(1)));
    const xs = u.data[0] || [];
    return csvText(head, xs.map((x, j) => [x].concat(u.data.slice(1).map((c) => c[j]))));
  }

  /* The canvas on white with a line of series names above it (uPlot's
   * legend is HTML, not in its canvas). */
  function withLegend(src, names) {
    const dpr = window.devicePixelRatio || 1;
    const line = names.length ? Math.round(20 * dpr) : 0;
    const out = document.createElement('canvas');
    out.width = src.width;
    out.height = src.height + line;
    const ctx = out.getContext('2d');
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, out.width, out.height);
    ctx.font = (11 * dpr) + 'px system-ui, sans-serif';
    ctx.textBaseline = 'middle';
    let x = 8 * dpr;
    for (const n of names) {
      ctx.fillStyle = n.color || INK;
      ctx.fillRect(x, line / 2 - dpr, 12 * dpr, 3 * dpr);
      ctx.fillStyle = '#1d2330';
      ctx.fillText(n.label, x + 16 * dpr, line / 2);
      x += (24 + ctx.measureText(n.label).width / dpr) * dpr;
    }
    ctx.drawImage(src, 0, line);
    return out;
  }

  function uplotCanvas(u) {
    const names = u.series.slice(1).filter((s) => s.show !== false && s.label)
      .map((s) => ({ label: String(s.label), color: typeof s._stroke === 'string' ? s._stroke : typeof s.stroke === 'string' ? s.stroke : null }));
    return withLegend(u.ctx.canvas, names);
  }

  const slug = (t) => (t || 'plot').normalize('NFKD').replace(/[^\w.-]+/g, '-').replace(/^-+|-+$/g, '').toLowerCase() || 'plot';

  function save(blob, filename) {
    const url = URL.createObjectURL(blob);
    const a = P.h('a', { href: url, download: filename });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  /*
   * exportable(el, o): PNG and CSV buttons for the plot in el, in the
   * header of its card (or just above el when the card holds several).
   *   o.canvas() -> the canvas to save; o.csv() -> the CSV text;
   *   o.name: the file name (default: the card's title).
   * Drawing el again only swaps o: the buttons stay.
   */
  function exportable(el, o) {
    el._export = o;
    if (el._exportBar && el._exportBar.isConnected) return;
    const card = el.closest('.chart-card');
    const head = card && card.querySelector(':scope > header');
    const title = () => o.name || (head && head.querySelector('h3') ? head.querySelector('h3').textContent : el.id);
    const btn = (kind, text) => P.h('button', { type: 'button', class: 'btn ghost small', 'data-export': kind,
      title: kind === 'png' ? 'Save the plot as PNG' : 'Save the plotted data as CSV',
      onclick: (e) => { e.stopPropagation(); (kind === 'png' ? savePng : saveCsv)(el, title()); } }, text);
    const bar = P.h('span', { class: 'plot-export' }, btn('png', 'PNG'), btn('csv', 'CSV'));
    const taken = head && head.querySelector('.plot-export');
    if (head && !taken) head.append(bar);
    else el.before(bar);
    el._exportBar = bar;
  }

  function savePng(el, title) {
    const c = el._export.canvas();
    c.toBlob((b) => { if (b) save(b, slug(title) + '.png'); }, 'image/png');
  }
  function saveCsv(el, title) {
    save(new Blob([el._export.csv()], { type: 'text/csv' }), slug(title) + '.csv');
  }

  P.hook('mounted', (c) => exportable(c.el, { canvas: () => uplotCanvas(c.u), csv: () => uplotCsv(c.u) }));

  Object.assign(P, { heatmap, errorBars, colourAt, ticks, exportable, uplotCsv, csvText });
})();
