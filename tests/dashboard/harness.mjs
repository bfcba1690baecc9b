// harness.mjs: what a browser test of the dashboard needs (experiments.mjs
// takes all of it, e2e.mjs the API and the pixels): the count of checks,
// the API with the suite's token, the pixels of a colour in a canvas, and a
// headless Chromium with a throw-away profile. PENDULUMD_URL and
// PENDULUMD_TOKEN come from run.sh.
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export const url = process.env.PENDULUMD_URL;
export const token = process.env.PENDULUMD_TOKEN;

/* check(name, ok, detail): one line per check, with the seconds since the
 * start; counts() for the summary. */
export function checker() {
  const t0 = Date.now();
  const n = { passed: 0, failed: 0 };
  const check = (name, ok, detail) => {
    n[ok ? 'passed' : 'failed']++;
    const at = ((Date.now() - t0) / 1000).toFixed(1).padStart(5) + ' s  ';
    console.log((ok ? 'ok   ' : 'FAIL ') + at + name + (ok || detail === undefined ? '' : '  ' + JSON.stringify(detail).slice(0, 600)));
    return ok;
  };
  return { check, counts: () => n };
}

/* The API from the test, not the page: set-up and the numbers to compare.
 * opts.token: another token (a scope's); opts.type: `body` is sent as is
 * with that Content-Type (a file), else as JSON; opts.bytes: the answer as
 * a Buffer, else parsed JSON (or its text when it is not JSON). */
export async function api(method, path, body, opts) {
  opts = opts || {};
  const headers = { Authorization: 'Bearer ' + (opts.token || token) };
  if (body !== undefined) headers['Content-Type'] = opts.type || 'application/json';
  const raw = body === undefined || opts.type ? body : JSON.stringify(body);
  const r = await fetch(url + path, { method, headers, body: raw });
  if (opts.bytes) return { status: r.status, body: Buffer.from(await r.arrayBuffer()) };
  const text = await r.text();
  let doc = null;
  try { doc = text ? JSON.parse(text) : null; } catch (_) { doc = text; }
  return { status: r.status, body: doc };
}

/* Per canvas under `sel`: how many pixels are close to `rgb`. */
export async function ink(page, sel, rgb) {
  return page.evaluate(([s, c]) => [...document.querySelectorAll(s + ' canvas')].map((cv) => {
    const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data;
    let k = 0;
    for (let i = 0; i < d.length; i += 4)
      if (d[i + 3] > 100 && Math.abs(d[i] - c[0]) + Math.abs(d[i + 1] - c[1]) + Math.abs(d[i + 2] - c[2]) < 90) k++;
    return k;
  }), [sel, rgb]);
}

/* Debian's Chromium, headless, in a temporary profile; close() removes it. */
export async function launch() {
  const profile = mkdtempSync(join(tmpdir(), 'pendulumd-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: '/usr/bin/chromium', headless: true, acceptDownloads: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1440, height: 1000 }, deviceScaleFactor: 1,
  });
  const close = async () => {
    await context.close().catch(() => {});
    rmSync(profile, { recursive: true, force: true });
  };
  return { context, close };
}
