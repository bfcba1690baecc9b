/*
 * queue.js: the job queue in the dashboard's sidebar (GET /v1/jobs): the
 * running jobs, then the queued ones in the order the workers will take
 * them, each with its kind, name or id, state, place in the queue, the
 * estimated start and, running, its progress. A click opens the item.
 * The card shows only while there are jobs (and never on a daemon without
 * /v1/jobs); with jobs listed the lists poll fast. A queued item's own view
 * shows its place and estimated start (app.js's queueText, from the
 * document's queue_position and estimated_start). Built on app.js
 * (window.pendulumd).
 */
(function () {
  'use strict';
  const P = window.pendulumd;
  const { h, $, api } = P;

  const LIMIT = 20;   // the card lists the first ones; the count says how many more
  const KIND = { model: 'training', fit: 'fit', sweep: 'sweep' };
  const local = { items: [], more: false, missing: false };

  async function refreshJobs() {
    if (local.missing) return;
    try {
      const page = await api('GET', '/v1/jobs?limit=' + LIMIT);
      local.items = page.items || [];
      local.more = !!page.next_cursor;
    } catch (err) {
      if (err.status !== 404 && err.status !== 405) throw err;
      local.missing = true;   // a daemon without the queue endpoint
    }
  }

  /* What a row says about where the job stands. */
  function where(j) {
    if (j.state === 'queued') return (j.queue_position != null ? '#' + j.queue_position + ' · ' : '') + P.startText(j);
    const p = j.progress || {};
    const frac = p.fraction != null ? Math.round(Math.max(0, Math.min(1, p.fraction)) * 100) + '%' : 'started';
    return frac + (p.eta_s != null ? ' · ETA ' + P.duration(p.eta_s) : '') + (j.cancel_requested ? ' · cancelling' : '');
  }

  function row(j) {
    const sel = P.state.selected || {};
    const p = j.progress || {};
    const running = j.state === 'running';
    const frac = running && p.fraction != null ? Math.max(0, Math.min(1, p.fraction)) : 0;
    return h('li', { class: 'item job-row' + (sel.id === j.id ? ' selected' : ''), 'data-id': j.id, 'data-kind': j.kind, 'data-state': j.state,
      'data-position': j.queue_position != null ? String(j.queue_position) : null,
      'data-start-in': j.estimated_start_in_s != null ? String(j.estimated_start_in_s) : null,
      onclick: () => P.select(j.kind, j.id) },
    h('div', { class: 'item-title' }, h('span', { class: 'job-kind', text: KIND[j.kind] || j.kind }),
      h('span', { text: j.name || P.shortId(j.id.replace(/^(fit|swp?)_/, '')) }), h('span', { class: 'badge ' + j.state, text: j.state })),
    h('div', { class: 'progress' },
      h('div', { class: 'bar ' + j.state, role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100, 'aria-valuenow': Math.round(frac * 100) },
        h('i', { style: 'width:' + (frac * 100).toFixed(1) + '%' })),
      h('span', { class: 'eta', text: where(j) })));
  }

  function renderJobs() {
    const card = $('#queue-card');
    if (!card) return;
    card.hidden = local.missing || !local.items.length;
    if (card.hidden) return;
    const queued = local.items.filter((j) => j.state === 'queued').length;
    $('#queue-count').textContent = (local.items.length - queued) + ' running · ' + queued + ' queued' + (local.more ? ' · more' : '');
    $('#queue-list').replaceChildren(...local.items.map(row));
  }

  P.list({ refresh: refreshJobs, render: renderJobs, busy: () => local.items.length > 0 });
})();
