// Headless Chromium tests of the rayd web viewer. Run by tests/browser/test_browser.sh,
// which starts the daemon and passes RAYD_URL.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, writeFileSync } from 'node:fs';
import { until, launchChromium } from './lib.mjs';

const URL0 = process.env.RAYD_URL;
const ART = process.env.ARTIFACTS || 'build/browser';
mkdirSync(ART, { recursive: true });

let browser, page;
const consoleErrors = [];

const rayd = () => page.evaluate(() => ({
  frames: window.rayd.frames, lastFrame: window.rayd.lastFrame,
  status: window.rayd.status, session: window.rayd.session, errors: window.rayd.errors,
}));
async function status() {
  const { session } = await rayd();
  const r = await fetch(`${URL0}api/v1/sessions/${session.id}`,
    { headers: { Authorization: `Bearer ${session.token}` } });
  assert.equal(r.status, 200);
  return r.json();
}
async function post(path, body) {
  const { session } = await rayd();
  const r = await fetch(`${URL0}api/v1/sessions/${session.id}${path}`, { method: 'POST',
    headers: { Authorization: `Bearer ${session.token}`, 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  assert.equal(r.status, 202);
  return r.json();
}
async function canvasPixels() {
  return page.evaluate(() => {
    const c = document.getElementById('view');
    const gl = c.getContext('webgl2');
    const px = new Uint8Array(c.width * c.height * 4);
    gl.readPixels(0, 0, c.width, c.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
    let sum = 0; for (let i = 0; i < px.length; i += 4) sum += px[i] + px[i + 1] + px[i + 2];
    return { w: c.width, h: c.height, sum, sample: Array.from(px.subarray(0, 0)), hash: (() => {
      let h = 2166136261; for (let i = 0; i < px.length; i++) { h ^= px[i]; h = Math.imul(h, 16777619); } return h >>> 0; })() };
  });
}

before(async () => {
  assert.ok(URL0, 'RAYD_URL is set');
  browser = await launchChromium();
  page = await browser.newPage({ viewport: { width: 480, height: 320 } });
  page.setDefaultTimeout(20000);
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`pageerror: ${e.message}`));
});
after(async () => { if (browser) await browser.close(); });

test('page loads with no console errors', async () => {
  await page.goto(`${URL0}?fps=15`, { waitUntil: 'load', timeout: 20000 });
  await until(async () => (await rayd()).frames > 0, 'the first frame');
  await page.screenshot({ path: `${ART}/viewer-first.png` });
  const r = await rayd();
  assert.deepEqual(consoleErrors, []);
  assert.deepEqual(r.errors, []);
  assert.ok(r.session && r.session.id, 'a session was created');
});

test('frames arrive and the canvas changes as spp grows', async () => {
  const f0 = (await rayd()).frames;
  const a = await canvasPixels();
  const spp0 = (await rayd()).lastFrame.spp_mean;
  await page.screenshot({ path: `${ART}/viewer-spp-a.png` });
  await until(async () => {
    const r = await rayd();
    return r.frames >= f0 + 3 && r.lastFrame.spp_mean >= spp0 * 2 + 1;
  }, 'more frames with more samples');
  const b = await canvasPixels();
  await page.screenshot({ path: `${ART}/viewer-spp-b.png` });
  assert.ok(a.sum > 0, 'the canvas is not black');
  assert.notEqual(a.hash, b.hash, 'the canvas changed');
  const lf = (await rayd()).lastFrame;
  assert.ok(lf.width > 0 && lf.height > 0 && lf.sequence > 1);
});

test('the status panel follows the stream\'s status messages, without polling', async () => {
  // the service sends the status once a second on the stream; the viewer
  // asks over HTTP only when none has come for 2.5 s
  await until(async () => page.evaluate(() => window.rayd.streamStatuses >= 2), 'two stream statuses');
  const gets = [];
  const onReq = (r) => {
    if (r.method() === 'GET' && /^\/api\/v1\/sessions\/[^/]+$/.test(new URL(r.url()).pathname)) gets.push(r.url());
  };
  const snap = () => page.evaluate(() => ({ n: window.rayd.streamStatuses, polls: window.rayd.statusPolls,
    s: window.rayd.status, spp: document.getElementById('spp').textContent }));
  page.on('request', onReq);
  const a = await snap();
  await new Promise((r) => setTimeout(r, 3200));
  const b = await snap();
  page.off('request', onReq);
  assert.ok(b.n >= a.n + 2, `stream statuses ${a.n} -> ${b.n} in 3.2 s`);
  assert.equal(b.polls, a.polls, 'no status polls while the stream sends statuses');
  assert.deepEqual(gets, [], 'no HTTP status requests');
  assert.ok(b.s.spp.mean > a.s.spp.mean, `spp grows through stream statuses (${a.s.spp.mean} -> ${b.s.spp.mean})`);
  assert.equal(b.spp, `${b.s.spp.mean.toFixed(1)} (min ${b.s.spp.min})`, 'the panel shows the last stream status');
});

test('a mouse drag sends a camera edit that frames reflect', async () => {
  const s0 = await status();
  const box = await page.locator('#view').boundingBox();
  const x = box.x + box.width * 0.9, y = box.y + box.height * 0.85;
  assert.equal(await page.evaluate(([px, py]) => document.elementFromPoint(px, py).id, [x, y]), 'view');
  await page.mouse.move(x, y);
  await page.mouse.down();
  for (let i = 1; i <= 8; i++) { await page.mouse.move(x - i * 4, y - i); await page.waitForTimeout(40); }
  await page.mouse.up();
  const s1 = await until(async () => { const s = await status(); return s.edit_seq > s0.edit_seq && s; },
    'the status edit_seq to grow');
  assert.ok(s1.resets > s0.resets, 'the accumulation restarted');
  await until(async () => (await rayd()).lastFrame.edit_seq >= s1.edit_seq, 'a frame reflecting the edit');
  await page.screenshot({ path: `${ART}/viewer-after-drag.png` });
  assert.deepEqual(consoleErrors, []);
});

test('the exposure slider round-trips (the default scene: its EV100 from the service\'s listing)', async () => {
  const s0 = await status();
  assert.equal(s0.exposure_stops, 0);
  // a session of the daemon's default scene: the create request does not tell its EV100,
  // the service's scene listing does (cameras[0].ev100), and the EV100 box shows it
  const { session } = await rayd();
  const lr = await fetch(`${URL0}api/v1/sessions/${session.id}/scene`,
    { headers: { Authorization: `Bearer ${session.token}` } });
  assert.equal(lr.status, 200);
  const ev = (await lr.json()).cameras[0].ev100;
  assert.equal(typeof ev, 'number');
  await until(async () => !(await page.$eval('#ev100', (e) => e.disabled)), 'the EV100 box on');
  const shown = (await page.textContent('#ev100-scene')).match(/^scene EV100 (-?[0-9.]+) \(the service\)$/);
  assert.ok(shown, await page.textContent('#ev100-scene'));
  assert.ok(Math.abs(Number(shown[1]) - ev) <= 0.006, `shown ${shown[1]}, listed ${ev}`);
  await page.$eval('#exposure', (el) => { el.value = '1.5'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  const s1 = await until(async () => { const s = await status(); return s.exposure_stops === 1.5 && s; },
    'the status exposure_stops to become 1.5');
  assert.equal(s1.exposure_stops, 1.5);
  // another client's exposure edit comes back through the status to the slider
  await post('/edits', { type: 'exposure', stops: -0.75 });
  await until(async () => (await page.inputValue('#exposure')) === '-0.75' &&
    (await page.textContent('#exposure-out')) === '-0.75', 'the slider at -0.75 from the status');
  await page.$eval('#exposure', (el) => { el.value = '1.5'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await until(async () => (await status()).exposure_stops === 1.5, 'exposure_stops 1.5 again');
  await page.screenshot({ path: `${ART}/viewer-exposure.png` });
  writeFileSync(`${ART}/viewer-status.json`, JSON.stringify(s1, null, 2));
  assert.deepEqual(consoleErrors, []);
});

test('the viewer reconnects to the same session after the socket drops', async () => {
  const r0 = await page.evaluate(() => ({ connects: window.rayd.connects, id: window.rayd.session.id }));
  await page.evaluate(() => window.rayd.ws.close(4000, 'test drop'));
  await until(async () => (await page.evaluate(() => window.rayd.connects)) > r0.connects, 'a reconnect');
  const f0 = (await rayd()).frames;
  await until(async () => (await rayd()).frames > f0 + 2, 'frames after the reconnect');
  const r1 = await rayd();
  assert.equal(r1.session.id, r0.id, 'the same session');
  assert.deepEqual(consoleErrors, []);
});

test('daemon errors are shown in plain words', async () => {
  await page.evaluate(() => window.rayd.sendEdit({ type: 'no_such_edit' }));
  const text = await until(async () => page.evaluate(() => {
    const e = document.getElementById('error');
    return !e.hidden && e.textContent;
  }), 'the error element to show');
  assert.match(text, /bad_edit/);
  await page.screenshot({ path: `${ART}/viewer-error.png` });
});

// ---------- progress, accuracy, probe, controls ----------
const plotInfo = (id) => page.evaluate((cid) => {
  const c = document.getElementById(cid);
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let lit = 0, line = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i] + d[i + 1] + d[i + 2] > 30) lit++;
    if (Math.abs(d[i] - 0x66) < 40 && Math.abs(d[i + 1] - 0xcc) < 40 && d[i + 2] > 200) line++;
  }
  return { lit, line, points: window.rayd.plotPoints || 0 };
}, id);
async function openBox(id) { await page.evaluate((b) => { document.getElementById(b).open = true; }, id); }

test('the error-vs-time plot grows and is drawn', async () => {
  const p0 = await until(async () => { const p = await plotInfo('errplot'); return p.points >= 2 && p; },
    'a first error plot');
  const { session } = await rayd();
  const hist = async () => (await (await fetch(`${URL0}api/v1/sessions/${session.id}/history`,
    { headers: { Authorization: `Bearer ${session.token}` } })).json());
  const h0 = await hist();
  assert.equal(h0.seconds.length, h0.relmse.length);
  await until(async () => (await hist()).seconds.length > h0.seconds.length + 2, 'the history to grow');
  const p1 = await until(async () => { const p = await plotInfo('errplot'); return p.points > p0.points && p; },
    'the plot to show more points');
  assert.ok(p1.lit > 100, 'the plot canvas is not blank');
  assert.ok(p1.line > 10, 'the error curve is drawn');
  const hg = await until(async () => (await plotInfo('histplot')).lit > 50 &&
    page.evaluate(() => window.rayd.histogram), 'the histogram');
  assert.equal(hg.counts.length, 64);
  assert.deepEqual(consoleErrors, []);
});

test('a click on the image probes a pixel', async () => {
  const box = await page.locator('#view').boundingBox();
  const x = box.x + box.width * 0.75, y = box.y + box.height * 0.5;
  assert.equal(await page.evaluate(([px, py]) => document.elementFromPoint(px, py).id, [x, y]), 'view');
  const s0 = await status();
  await page.mouse.click(x, y);
  const pr = await until(async () => page.evaluate(() => window.rayd.probe), 'a probe answer', 10000);
  assert.equal(pr.radiance.length, 3);
  assert.ok(pr.samples > 0, 'samples > 0');
  assert.ok(pr.luminance_nits >= 0);
  const px = await page.evaluate(([cx, cy]) => window.rayd.clientToPixel(cx, cy), [x, y]);
  assert.deepEqual([pr.x, pr.y], px, 'the probed pixel is the one under the pointer');
  const lf = (await rayd()).lastFrame;
  assert.ok(Math.abs(px[0] - 0.75 * lf.width) <= 2 && Math.abs(px[1] - 0.5 * lf.height) <= 2);
  assert.equal(await page.$eval('#probe-n', (e) => e.textContent), String(pr.samples));
  assert.match(await page.$eval('#probe-rad', (e) => e.textContent), /nits/);
  // the standard error: three numbers, those of the answer to 4 significant digits
  assert.equal(pr.standard_error.length, 3);
  assert.ok(pr.standard_error.every((v) => v >= 0) && pr.standard_error.some((v) => v > 0), `SE ${pr.standard_error}`);
  const se = (await page.$eval('#probe-se', (e) => e.textContent)).trim().split(/\s+/).map(Number);
  assert.equal(se.length, 3);
  se.forEach((v, i) => assert.ok(Math.abs(v - pr.standard_error[i]) <= 5e-4 * Math.abs(pr.standard_error[i]) + 1e-12,
    `#probe-se ${se} shows ${pr.standard_error}`));
  const s1 = await status();
  assert.equal(s1.edit_seq, s0.edit_seq, 'a click is not a camera drag');
  await page.screenshot({ path: `${ART}/viewer-probe.png` });
  assert.deepEqual(consoleErrors, []);
});

async function lastAckAtLeast(n) {
  return until(async () => page.evaluate((k) => window.rayd.acks >= k && window.rayd.lastAck, n), 'an ack');
}
// the bottom row of the letterboxed image, at the centre of legend band k of 13
const legendPixel = (k) => page.evaluate((band) => {
  const L = window.rayd.layout, c = document.getElementById('view'), gl = c.getContext('webgl2');
  const px = new Uint8Array(4);
  gl.readPixels(L.ox + Math.floor(L.vw * (band + 0.5) / 13), L.oy + 1, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  return Array.from(px.subarray(0, 3));
}, k);
const near = (a, b, tol = 16) => a.every((v, i) => Math.abs(v - b[i]) <= tol);

test('the debug-view selector shows the luminance legend', async () => {
  await openBox('controls-box');
  const acks = await page.evaluate(() => window.rayd.acks);
  await page.selectOption('#debugview', 'luminance');
  const ack = await lastAckAtLeast(acks + 1);
  await until(async () => (await rayd()).lastFrame.edit_seq >= ack.edit_seq, 'a frame in the luminance view');
  await until(async () => near(await legendPixel(2), [0, 0, 200]) && near(await legendPixel(5), [0, 190, 0]),
    'the legend strip (blue 0.01 band, green 10 band) at the bottom', 5000);
  await page.screenshot({ path: `${ART}/viewer-debug-luminance.png` });
  const acks2 = await page.evaluate(() => window.rayd.acks);
  await page.selectOption('#debugview', 'none');
  const ack2 = await lastAckAtLeast(acks2 + 1);
  await until(async () => (await rayd()).lastFrame.edit_seq >= ack2.edit_seq, 'a frame in the normal view');
  await until(async () => !(near(await legendPixel(2), [0, 0, 200]) && near(await legendPixel(5), [0, 190, 0])),
    'the legend to go away', 5000);
  assert.deepEqual(consoleErrors, []);
});

test('the display, bloom and bounces controls round-trip', async () => {
  await openBox('controls-box');
  await page.selectOption('#display', 'sdr-rec709');
  await until(async () => (await status()).display === 'sdr-rec709', 'the status display to become sdr-rec709');
  await page.selectOption('#display', 'sdr-srgb');
  await until(async () => (await status()).display === 'sdr-srgb', 'the display back to sdr-srgb');
  let acks = await page.evaluate(() => window.rayd.acks);
  await page.$eval('#bloom', (el) => { el.value = '2'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await lastAckAtLeast(acks + 1);
  const s0 = await status();
  acks = await page.evaluate(() => window.rayd.acks);
  await page.fill('#bpt', '2'); await page.fill('#maxb', '6');
  await page.click('#render-set');
  await lastAckAtLeast(acks + 1);
  const s1 = await until(async () => { const s = await status(); return s.resets > s0.resets && s; },
    'the render edit to reset the accumulation');
  assert.equal(s1.last_edit_error, '');
  assert.equal(s1.bounces_per_tick, 2, 'bounces per tick read back from the status');
  assert.equal(s1.max_bounces, 6, 'max bounces read back from the status');
  // another client's render edit shows in the inputs (the status poll)
  await post('/edits', { type: 'render', bounces_per_tick: 3, max_bounces: 5 });
  await until(async () => (await page.inputValue('#bpt')) === '3' && (await page.inputValue('#maxb')) === '5',
    'the inputs at 3 and 5 from the status');
  await page.fill('#bpt', '1'); await page.fill('#maxb', '8');
  await page.click('#render-set');
  await until(async () => { const s = await status(); return s.bounces_per_tick === 1 && s.max_bounces === 8; },
    'the bounces back at 1 and 8');
  await page.$eval('#bloom', (el) => { el.value = '0'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  assert.deepEqual(consoleErrors, []);
});

test('an spp target makes the session done and the progress bar full', async () => {
  const s0 = await until(async () => { const s = await status(); return s.spp.mean >= 1 && s; }, 'some samples');
  assert.equal(s0.done, false);
  // stop targets compare the fewest samples of any pixel (spp.min), which lags the mean
  const target = s0.spp.min + 1;
  await page.selectOption('#target-kind', 'spp');
  await page.fill('#target-value', String(target));
  await page.click('#target-set');
  const s1 = await until(async () => { const s = await status(); return s.done && s; }, 'status.done', 20000);
  assert.equal(s1.target_spp, target);
  await until(async () => page.evaluate(() => window.rayd.progress === 100 &&
    document.getElementById('progress-fill').style.width === '100%'), 'the progress bar at 100 %');
  assert.match(await page.$eval('#progress-text', (e) => e.textContent), /100 %/);
  await page.screenshot({ path: `${ART}/viewer-target-done.png` });
  await page.click('#target-clear');
  await until(async () => !(await status()).done, 'the target cleared');
  assert.deepEqual(consoleErrors, []);
});

test('an error target: the bar shows target / estimate, the time to it is predicted, then reached', async () => {
  const s0 = await until(async () => { const s = await status(); return s.relmse_estimate > 0 && !s.done && s; },
    'a relMSE estimate');
  // relMSE falls as 1/time: a target of T / (T + 3) of the estimate, T the seconds rendered
  // since the last reset, is about 3 s of rendering away, so the viewer (one status a second
  // from the stream) sees statuses on the way; at most 0.7 of the estimate
  const T = s0.seconds > 0 ? s0.seconds : 1;
  const target = +(s0.relmse_estimate * Math.min(0.7, T / (T + 3))).toPrecision(4);
  await page.selectOption('#target-kind', 'error');
  await page.fill('#target-value', String(target));
  await page.click('#target-set');
  try {
  // the bar and the texts against the one status they were made from (one on the way: its
  // estimate still above the target)
  const v = await until(() => page.evaluate((tg) => {
    const s = window.rayd.status, t = (id) => document.getElementById(id).textContent;
    return s && s.target_error === tg && !s.done && s.relmse_estimate > tg && s.predicted_seconds_to_target >= 0 &&
      { s, pct: window.rayd.progress, width: document.getElementById('progress-fill').style.width,
        text: t('progress-text'), predicted: t('predicted') };
  }, target), 'progress toward the error target');
  const want = Math.round(100 * Math.min(1, v.s.target_error / v.s.relmse_estimate));
  assert.equal(v.pct, want, `progress ${v.pct} % = target / estimate (${v.s.target_error} / ${v.s.relmse_estimate})`);
  assert.ok(v.pct > 0 && v.pct < 100);
  assert.equal(v.width, `${want}%`);
  assert.equal(v.text, `${want} % (target relMSE ${v.s.target_error.toExponential(1)})`);
  const p = v.s.predicted_seconds_to_target;
  const words = p < 60 ? `${p.toFixed(1)} s` : p < 3600 ? `${Math.floor(p / 60)} min ${Math.round(p % 60)} s`
    : `${(p / 3600).toFixed(1)} h`;
  assert.equal(v.predicted, words, `the predicted time is the status's (${p} s)`);
  await until(async () => page.evaluate(() => window.rayd.status && window.rayd.status.done &&
    window.rayd.progress === 100 && document.getElementById('predicted').textContent === 'reached'),
  'the error target reached', 60000);
  } finally {
    // a failure above must not leave the session stopped for the tests after it
    await page.click('#target-clear');
    await until(async () => !(await status()).done, 'the target cleared');
    await page.selectOption('#target-kind', 'spp');
  }
  assert.deepEqual(consoleErrors, []);
});

test('rays/s, elapsed time and the NaN/Inf counter show the polled status', async () => {
  const read = () => page.evaluate(() => {
    const s = window.rayd.status, t = (id) => document.getElementById(id).textContent;
    return s && s.rays_per_second > 0 && s.seconds > 0 &&
      { s, rays: t('rays'), elapsed: t('elapsed'), nan: t('nan') };
  });
  const v = await until(read, 'a status with rays');
  const m = /^(\d+(?:\.\d+)?)(?: ([kMG]))?$/.exec(v.rays);
  assert.ok(m, `rays/s text ${v.rays}`);
  const k = { k: 1e3, M: 1e6, G: 1e9 }[m[2]] || 1;
  const half = m[2] === 'k' ? 0.05 : m[2] ? 0.005 : 0.5; // half the last digit shown
  assert.ok(Math.abs(Number(m[1]) * k - v.s.rays_per_second) <= half * k * 1.001,
    `${v.rays} shows ${v.s.rays_per_second} rays/s`);
  assert.equal(v.elapsed, `${v.s.seconds.toFixed(1)} s`);
  // the service counts the NaN/Inf samples it drops; none here (no client can make one: the
  // unit and hard tests inject them), so this checks the element shows the status's count
  assert.equal(v.nan, String(v.s.nan_inf_dropped));
  const v2 = await until(async () => { const r = await read(); return r && r.s.seconds >= v.s.seconds + 1 && r; },
    'a second more of rendering');
  assert.equal(v2.elapsed, `${v2.s.seconds.toFixed(1)} s`);
  assert.deepEqual(consoleErrors, []);
});

test('the panel collapses and expands', async () => {
  const h0 = (await page.locator('#panel').boundingBox()).height;
  await page.click('#panel-toggle');
  assert.equal(await page.isVisible('#status'), false);
  assert.equal(await page.isVisible('#errplot'), false);
  const h1 = (await page.locator('#panel').boundingBox()).height;
  assert.ok(h1 < h0 / 2, `the collapsed panel is small (${h1} < ${h0} / 2)`);
  await page.click('#panel-toggle');
  assert.equal(await page.isVisible('#status'), true);
  assert.deepEqual(consoleErrors, []);
});

// ---------- camera: pan, fly, keyboard, touch ----------
async function sceneCam() {
  const { session } = await rayd();
  const r = await fetch(`${URL0}api/v1/sessions/${session.id}/scene`,
    { headers: { Authorization: `Bearer ${session.token}` } });
  return (await r.json()).cameras[0];
}
const vsub = (a, b) => a.map((v, i) => v - b[i]);
const vlen = (a) => Math.hypot(...a);
const vdot = (a, b) => a.reduce((s, v, i) => s + v * b[i], 0);
async function editApplied(s0) {
  const s1 = await until(async () => { const s = await status(); return s.edit_seq > s0.edit_seq && s; },
    'the status edit_seq to grow');
  await until(async () => { const s = await status(); return s.edit_seq === (await status()).edit_seq && s; }, 'edits to settle');
  return s1;
}
// waits until the camera stops changing (the throttled edits have landed)
async function settledCam() {
  let prev = await sceneCam();
  for (let i = 0; i < 30; i++) {
    await page.waitForTimeout(150);
    const c = await sceneCam();
    if (vlen(vsub(c.origin, prev.origin)) < 1e-9 && vlen(vsub(c.target, prev.target)) < 1e-9) return c;
    prev = c;
  }
  return prev;
}

test('a shift-drag pans: origin and target move together, across the view', async () => {
  const c0 = await settledCam(), s0 = await status();
  const box = await page.locator('#view').boundingBox();
  const x = box.x + box.width * 0.9, y = box.y + box.height * 0.8;
  await page.keyboard.down('Shift');
  await page.mouse.move(x, y); await page.mouse.down();
  for (let i = 1; i <= 6; i++) { await page.mouse.move(x - i * 6, y - i * 3); await page.waitForTimeout(30); }
  await page.mouse.up();
  await page.keyboard.up('Shift');
  await editApplied(s0);
  const c1 = await settledCam();
  const d0 = vsub(c0.target, c0.origin), d1 = vsub(c1.target, c1.origin);
  assert.ok(vlen(vsub(d0, d1)) < 1e-4, 'the view direction and distance are kept');
  const move = vsub(c1.origin, c0.origin);
  assert.ok(vlen(move) > 1e-3, `the camera moved (${vlen(move)})`);
  assert.ok(Math.abs(vdot(move, d0)) / vlen(move) / vlen(d0) < 0.01, 'the move is across the view, not along it');
  // dragging left moves the scene left: the camera moves right (-x in the Cornell box)
  assert.ok(move[0] < 0 && move[1] < 0, `pointer up-left -> camera right and down (${move})`);
  assert.deepEqual(consoleErrors, []);
});

test('W flies forward, A strafes, and F turns drags into mouse look', async () => {
  const c0 = await settledCam();
  await page.locator('#view').focus();
  await page.keyboard.down('w'); await page.waitForTimeout(300); await page.keyboard.up('w');
  const c1 = await settledCam();
  const f0 = vsub(c0.target, c0.origin), move = vsub(c1.origin, c0.origin);
  assert.ok(vlen(move) > 0.02, `W moved the camera (${vlen(move)})`);
  assert.ok(vdot(move, f0) / vlen(move) / vlen(f0) > 0.999, 'W moves along the view direction');
  assert.ok(vlen(vsub(vsub(c1.target, c1.origin), f0)) < 1e-4, 'the target moves with it');
  await page.keyboard.down('ArrowLeft'); await page.waitForTimeout(200); await page.keyboard.up('ArrowLeft');
  const c2 = await settledCam();
  const m2 = vsub(c2.origin, c1.origin);
  assert.ok(vlen(m2) > 0.01 && Math.abs(vdot(m2, f0)) / vlen(m2) / vlen(f0) < 0.01 && m2[0] > 0,
    `the left arrow strafes left (+x here): ${m2}`);
  // mouse look: the origin stays, the target turns
  await page.keyboard.press('f');
  assert.equal(await page.evaluate(() => window.rayd.flyMode), true);
  const box = await page.locator('#view').boundingBox();
  const x = box.x + box.width * 0.9, y = box.y + box.height * 0.8;
  await page.mouse.move(x, y); await page.mouse.down();
  for (let i = 1; i <= 6; i++) { await page.mouse.move(x - i * 8, y); await page.waitForTimeout(30); }
  await page.mouse.up();
  const c3 = await settledCam();
  assert.ok(vlen(vsub(c3.origin, c2.origin)) < 1e-5, 'mouse look keeps the origin');
  const t3 = vsub(c3.target, c3.origin), t2 = vsub(c2.target, c2.origin);
  assert.ok(vdot(t3, t2) / vlen(t3) / vlen(t2) < 0.9995, 'mouse look turns the view');
  await page.keyboard.press('f');
  assert.equal(await page.evaluate(() => window.rayd.flyMode), false);
  // Home: back to the scene's camera
  await page.locator('#view').focus();
  await page.keyboard.press('Home');
  const c4 = await settledCam();
  assert.ok(vlen(vsub(c4.origin, [0.278, 0.273, -0.8])) < 1e-4, `Home resets the camera (${c4.origin})`);
  assert.deepEqual(consoleErrors, []);
});

test('a two-finger pinch dollies and a two-finger drag pans (touch)', async () => {
  const c0 = await settledCam();
  const cdp = await page.context().newCDPSession(page);
  const box = await page.locator('#view').boundingBox();
  const cx = box.x + box.width * 0.7, cy = box.y + box.height * 0.6;
  const touch = (type, pts) => cdp.send('Input.dispatchTouchEvent', { type,
    touchPoints: pts.map(([x, y], id) => ({ x, y, id, radiusX: 1, radiusY: 1, force: 1 })) });
  // pinch out: the fingers spread from 40 to 120 px apart
  await touch('touchStart', [[cx - 20, cy], [cx + 20, cy]]);
  for (let i = 1; i <= 8; i++) { await touch('touchMove', [[cx - 20 - i * 5, cy], [cx + 20 + i * 5, cy]]); await page.waitForTimeout(20); }
  await touch('touchEnd', []);
  const c1 = await settledCam();
  const l0 = vlen(vsub(c0.origin, c0.target)), l1 = vlen(vsub(c1.origin, c1.target));
  assert.ok(l1 < l0 * 0.6, `spreading the fingers dollies in (${l0} -> ${l1})`);
  // both fingers down-right: pans, the distance stays
  await touch('touchStart', [[cx - 30, cy], [cx + 30, cy]]);
  for (let i = 1; i <= 6; i++) { await touch('touchMove', [[cx - 30 + i * 4, cy + i * 4], [cx + 30 + i * 4, cy + i * 4]]); await page.waitForTimeout(20); }
  await touch('touchEnd', []);
  const c2 = await settledCam();
  const l2 = vlen(vsub(c2.origin, c2.target));
  assert.ok(Math.abs(l2 - l1) < 1e-4 * l1, 'a two-finger drag keeps the distance');
  assert.ok(vlen(vsub(c2.target, c1.target)) > 1e-3, 'and moves the target');
  await cdp.detach();
  await page.locator('#view').focus();
  await page.keyboard.press('Home');
  await settledCam();
  assert.deepEqual(consoleErrors, []);
});

const dist = (c) => vlen(vsub(c.origin, c.target));
const unit = (a) => a.map((v) => v / vlen(a));
test('the wheel and the = and - keys dolly along the view', async () => {
  const c0 = await settledCam();
  const box = await page.locator('#view').boundingBox();
  await page.mouse.move(box.x + box.width * 0.8, box.y + box.height * 0.7);
  await page.mouse.wheel(0, 300); // wheel down: out, the distance times e^(300 * 0.001)
  const c1 = await settledCam();
  assert.ok(Math.abs(dist(c1) / dist(c0) - Math.exp(0.3)) < 1e-4, `wheel 300: ${dist(c0)} -> ${dist(c1)}`);
  assert.ok(vlen(vsub(c1.target, c0.target)) < 1e-6, 'the target stays');
  assert.ok(vdot(unit(vsub(c1.origin, c1.target)), unit(vsub(c0.origin, c0.target))) > 1 - 1e-9, 'along the view');
  await page.mouse.wheel(0, -600);
  const c2 = await settledCam();
  assert.ok(Math.abs(dist(c2) / dist(c0) - Math.exp(-0.3)) < 1e-4, `wheel -600: ${dist(c0)} -> ${dist(c2)}`);
  await page.locator('#view').focus();
  await page.keyboard.press('=');
  const c3 = await settledCam();
  assert.ok(Math.abs(dist(c3) / dist(c2) - 0.9) < 1e-4, `= dollies in by 0.9: ${dist(c2)} -> ${dist(c3)}`);
  await page.keyboard.press('-');
  await page.keyboard.press('-');
  const c4 = await settledCam();
  assert.ok(Math.abs(dist(c4) / dist(c3) - 1 / 0.81) < 1e-4, `- - dollies out by 1/0.9 each: ${dist(c3)} -> ${dist(c4)}`);
  assert.ok(vlen(vsub(c4.target, c0.target)) < 1e-6, 'the target still stays');
  await page.keyboard.press('Home');
  await settledCam();
  assert.deepEqual(consoleErrors, []);
});

test('a one-finger drag orbits about the target (touch)', async () => {
  const c0 = await settledCam(), s0 = await status();
  const cdp = await page.context().newCDPSession(page);
  const box = await page.locator('#view').boundingBox();
  const cx = box.x + box.width * 0.8, cy = box.y + box.height * 0.6;
  const touch = (type, pts) => cdp.send('Input.dispatchTouchEvent', { type,
    touchPoints: pts.map(([x, y], id) => ({ x, y, id, radiusX: 1, radiusY: 1, force: 1 })) });
  await touch('touchStart', [[cx, cy]]);
  for (let i = 1; i <= 8; i++) { await touch('touchMove', [[cx - i * 5, cy]]); await page.waitForTimeout(20); }
  await touch('touchEnd', []);
  await cdp.detach();
  const c1 = await settledCam();
  assert.ok(vlen(vsub(c1.target, c0.target)) < 1e-6, 'the target stays');
  assert.ok(Math.abs(dist(c1) - dist(c0)) < 1e-5 * dist(c0), 'the distance stays');
  // 40 px left at 0.008 rad a pixel: a turn of 0.32 rad about the up vector (+y), no pitch
  const a = vsub(c0.origin, c0.target), b = vsub(c1.origin, c1.target);
  assert.ok(Math.abs(a[1] - b[1]) < 1e-5, `no pitch (${a[1]} -> ${b[1]})`);
  const yaw = Math.atan2(a[2] * b[0] - a[0] * b[2], a[0] * b[0] + a[2] * b[2]);
  assert.ok(Math.abs(yaw - 0.32) < 0.01, `yaw ${yaw} rad`);
  const s1 = await status();
  assert.ok(s1.resets > s0.resets, 'the camera edit reset the accumulation');
  assert.notEqual(await page.textContent('#probe-hint'), 'probing…', 'a drag is not a probe');
  await page.locator('#view').focus();
  await page.keyboard.press('Home');
  await settledCam();
  assert.deepEqual(consoleErrors, []);
});

// ---------- HDR math: PQ decode and Rec.2020 -> Rec.709, JS and GLSL ----------
// independent of clients/web: the normalised primary matrix from xy (SMPTE RP 177)
function npm(pr, w) {
  const X = ([x, y]) => [x / y, 1, (1 - x - y) / y];
  const P = [0, 1, 2].map((r) => [0, 1, 2].map((c) => X(pr[c])[r]));
  const S = solve3(P, X(w));
  return P.map((row) => row.map((v, j) => v * S[j]));
}
function inv3(m) {
  const [[a, b, c], [d, e, f], [g, h, i]] = m;
  const A = e * i - f * h, B = -(d * i - f * g), Cc = d * h - e * g, det = a * A + b * B + c * Cc;
  return [[A / det, -(b * i - c * h) / det, (b * f - c * e) / det],
    [B / det, (a * i - c * g) / det, -(a * f - c * d) / det],
    [Cc / det, -(a * h - b * g) / det, (a * e - b * d) / det]];
}
const solve3 = (m, v) => inv3(m).map((r) => r[0] * v[0] + r[1] * v[1] + r[2] * v[2]);
const mul3 = (a, b) => a.map((r) => [0, 1, 2].map((j) => r[0] * b[0][j] + r[1] * b[1][j] + r[2] * b[2][j]));
const D65 = [0.3127, 0.3290];
const REC709 = [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]], REC2020 = [[0.708, 0.292], [0.170, 0.797], [0.131, 0.046]];

test('PQ decode matches ST 2084 and Rec.2020 -> Rec.709 matches the matrix (JS reference)', async () => {
  const r = await page.evaluate(async () => {
    const m = await import('/colormath.js');
    return { pq100: m.pqToNits(0.508078421517399), pq0: m.pqToNits(0), pq1: m.pqToNits(1),
      inv100: m.nitsToPq(100), inv203: m.nitsToPq(203), inv1000: m.nitsToPq(1000),
      M: m.REC2020_TO_REC709, red: m.rec2020ToRec709([1, 0, 0]), white: m.SDR_WHITE_NITS,
      lin: m.pq2020ToLinear709([m.nitsToPq(203), m.nitsToPq(203), m.nitsToPq(203)]) };
  });
  // ST 2084 values (colour-science test_st_2084.py; color.md section d)
  assert.ok(Math.abs(r.pq100 - 100) < 1e-9, `PQ 0.508078421517399 -> ${r.pq100} nit`);
  assert.equal(r.pq0, 0);
  assert.ok(Math.abs(r.pq1 - 10000) < 1e-9, `PQ 1 -> ${r.pq1}`);
  assert.ok(Math.abs(r.inv100 - 0.508078421517399) < 1e-12);
  assert.ok(Math.abs(r.inv203 - 0.58068888) < 1e-8 && Math.abs(r.inv1000 - 0.75182710) < 1e-8);
  // the matrix against one derived here from the BT.709 and BT.2020 primaries
  const M = mul3(inv3(npm(REC709, D65)), npm(REC2020, D65));
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++)
    assert.ok(Math.abs(r.M[i][j] - M[i][j]) < 2e-6, `M[${i}][${j}] ${r.M[i][j]} vs ${M[i][j]}`);
  // the Rec.2020 red primary in Rec.709: the matrix's first column (BT.2087: 1.6605, -0.1246, -0.0182)
  assert.deepEqual(r.red.map((v) => +v.toFixed(4)), [1.6605, -0.1246, -0.0182]);
  // 203 nit grey is SDR white
  assert.equal(r.white, 203);
  r.lin.forEach((v) => assert.ok(Math.abs(v - 1) < 1e-6, `203 nit grey -> ${v}`));
});

// draws a texture of known values through the viewer's WebGL2 shader into a float target
const glRender = (frame, outLinear) => page.evaluate(async ([f, lin]) => {
  const m = await import('/colormath.js');
  let px;
  if (f.format === 2) px = new Uint32Array(f.codes.map(([r, g, b]) => (r | (g << 10) | (b << 20) | (3 << 30)) >>> 0));
  else px = new Uint16Array(new Float16Array(f.values.flat()).buffer);
  const h = { width: px.length / (f.format === 2 ? 1 : 4), height: 1, format: f.format, transfer: f.transfer, primaries: f.primaries };
  const out = Array.from(window.rayd.gl.renderToFloat(h, new Uint8Array(px.buffer), lin));
  // the JS reference on the same inputs
  const ref = [];
  const ins = f.format === 2 ? f.codes.map((c) => c.map((v) => v / 1023)) : f.values.map((v) => v.slice(0, 3));
  for (const s of ins) {
    const l = f.format === 2 ? m.pq2020ToLinear709(s) : m.scrgbToLinear(s.map((v) => Math.fround(v)));
    ref.push(lin ? l : m.tonemapSDR(l).map(m.srgbEncode));
  }
  return { out, ref };
}, [frame, outLinear]);
function closeTo(out, ref, rel, abs) {
  ref.forEach((px, i) => px.forEach((v, c) => {
    const o = out[4 * i + c];
    assert.ok(Math.abs(o - v) <= abs + rel * Math.abs(v), `pixel ${i} channel ${c}: shader ${o}, JS ${v}`);
  }));
}

test('the WebGL2 shader decodes RGB10A2 PQ and RGBA16F scRGB textures as the JS reference does', async () => {
  // 10-bit PQ codes: black, 100 nit (520), peak (1023), Rec.2020 red at 203 nit (594), a colour
  const pq = { format: 2, transfer: 16, primaries: 9,
    codes: [[0, 0, 0], [520, 520, 520], [1023, 1023, 1023], [594, 0, 0], [700, 400, 100]] };
  const a = await glRender(pq, true);
  closeTo(a.out, a.ref, 2e-3, 1e-6);
  assert.equal(a.out[0], 0, 'code 0 is black');
  assert.ok(Math.abs(a.out[4] * 203 - 100.23) < 0.05, `code 520 (PQ 0.50831) -> ${a.out[4] * 203} nit`);
  assert.ok(Math.abs(a.out[8] * 203 - 10000) < 10, `code 1023 -> ${a.out[8] * 203} nit`);
  assert.ok(a.out[13] < -0.1 && a.out[14] < 0, 'Rec.2020 red is outside Rec.709 (negative G, B kept)');
  const b = await glRender(pq, false); // tonemapped sRGB signal
  closeTo(b.out, b.ref, 2e-3, 2e-3);
  assert.ok(b.out[8] <= 1 && b.out[8] > 0.99, 'peak white tonemaps to just under 1');
  const sc = { format: 3, transfer: 8, primaries: 1,
    values: [[0, 0, 0, 1], [1, 1, 1, 1], [2.5375, 2.5375, 2.5375, 1], [3, 0.5, -0.125, 1]] };
  const c = await glRender(sc, true);
  closeTo(c.out, c.ref, 1e-3, 1e-6);
  assert.ok(Math.abs(c.out[8] - 1) < 2e-3, 'scRGB 2.5375 (203 nit) is SDR white');
  const d = await glRender(sc, false);
  closeTo(d.out, d.ref, 2e-3, 2e-3);
  assert.deepEqual(consoleErrors, []);
});

// ---------- HDR frames on the SDR surface, HDR10 metadata ----------
test('HDR10 and scRGB frames are shown on the SDR canvas and the HDR10 panel shows MaxCLL', async () => {
  await openBox('controls-box'); await openBox('hdr10');
  // every pixel sampled: below 1 spp the image brightens as its black pixels fill in
  await until(async () => (await status()).spp.min >= 1, 'one sample in every pixel', 30000);
  const sdr = await canvasPixels();
  await page.selectOption('#display', 'hdr10-1000');
  await until(async () => (await status()).display === 'hdr10-1000', 'the status display hdr10-1000');
  const f = await until(async () => { const f = (await rayd()).lastFrame; return f.format === 2 && f; }, 'an RGB10A2 frame');
  assert.equal(f.transfer, 16); assert.equal(f.primaries, 9);
  assert.ok(f.flags & 2, 'MaxCLL/MaxFALL are set');
  assert.ok(f.max_cll > 0 && f.max_cll <= 1100 && f.max_fall <= f.max_cll, `MaxCLL ${f.max_cll}, MaxFALL ${f.max_fall}`);
  await page.screenshot({ path: `${ART}/viewer-hdr10-on-sdr.png` });
  const a = await canvasPixels();
  // PQ through the viewer's simple tonemap vs ACES SDR: not the same curve, the same scene
  const ratio = a.sum / Math.max(1, sdr.sum);
  assert.ok(a.sum > 0 && ratio > 0.25 && ratio < 4, `the PQ frame is visible (${ratio} of the SDR frame's sum)`);
  await until(async () => (await page.textContent('#hdr-cll')) === `${(await rayd()).lastFrame.max_cll} cd/m²`, 'the panel MaxCLL');
  assert.ok(f.flags & 1, 'the mastering fields are meaningful (frame.md bit 0)');
  await until(async () => /1000/.test(await page.textContent('#hdr-lum')), 'the panel mastering 1000 cd/m²');
  assert.match(await page.textContent('#hdr-pri'), /0\.7080, 0\.2920/);
  await page.selectOption('#display', 'scrgb');
  const g = await until(async () => { const f = (await rayd()).lastFrame; return f.format === 3 && f; }, 'an RGBA16F frame');
  assert.equal(g.transfer, 8);
  const sc = await canvasPixels();
  // the same nits through the same white level (203 nit): hdr10 and scRGB look alike
  const r2 = sc.sum / Math.max(1, a.sum);
  assert.ok(r2 > 0.5 && r2 < 2, `the scRGB frame looks like the PQ one (${r2} of its sum)`);
  await page.selectOption('#display', 'sdr-srgb');
  await until(async () => (await rayd()).lastFrame.format === 1, 'back to RGBA8');
  assert.match(await page.textContent('#hdr-cll'), /not computed/);
  assert.deepEqual(consoleErrors, []);
});

// ---------- encodings ----------
// canvas pixels compared with the last capture in the page: mean and max |difference|
const capture = (keep) => page.evaluate((k) => {
  const c = document.getElementById('view'), gl = c.getContext('webgl2');
  const px = new Uint8Array(c.width * c.height * 4);
  gl.readPixels(0, 0, c.width, c.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const ref = window.__cap;
  let sum = 0, max = 0, se = 0;
  if (ref) for (let i = 0; i < px.length; i++) {
    if ((i & 3) === 3) continue;
    const d = Math.abs(px[i] - ref[i]); sum += d; se += d * d; if (d > max) max = d;
  }
  if (k) window.__cap = px;
  const n = px.length * 0.75;
  return { mean: sum / n, max, psnr: 10 * Math.log10(255 * 255 / Math.max(1e-9, se / n)) };
}, keep);
async function frameWith(pred, what) {
  const f0 = (await rayd()).frames;
  return until(async () => { const r = await rayd(); return r.frames >= f0 + 2 && pred(r.lastFrame) && r.lastFrame; }, what);
}

test('zstd, delta-zstd and JPEG frames show the same image (paused session)', async () => {
  await openBox('controls-box');
  // JPEG's error against the frame grows with the noise: a few samples first (frame.md: 36.5 dB at 8 spp, q90)
  await until(async () => (await status()).spp.mean >= 6, '6 spp', 30000);
  await page.evaluate(() => window.rayd.sendEdit({ type: 'pause' }));
  await until(async () => (await status()).paused, 'the session paused');
  const sizes = {};
  for (const display of ['sdr-srgb', 'hdr10-1000', 'scrgb']) {
    await page.selectOption('#display', display);
    await page.selectOption('#bandwidth', 'zstd');
    const fz = await frameWith((f) => f.encoding === 1 && (display === 'sdr-srgb' ? f.format === 1 : f.format !== 1), `${display} zstd`);
    await capture(true);
    await frameWith((f) => f.encoding === 1, 'another zstd frame');
    // the encoder dithers each frame anew, so two zstd frames of a paused session differ a
    // little (by a code or so; more after the PQ decode to 8-bit sRGB): that is the tolerance
    const same = await capture(false);
    assert.ok(same.mean < 1, `${display}: two frames of a paused session agree (mean ${same.mean}, max ${same.max})`);
    await page.selectOption('#bandwidth', 'delta-zstd');
    const fd = await frameWith((f) => f.encoding === 2, `${display} delta-zstd`);
    const d = await capture(false);
    // (two zstd frames are sometimes more alike than two dithers — scRGB's undithered halves
    // even identical —, so the bound is never under 0.6: two independent one-code dithers of
    // an 8-bit frame measured 0.35-0.42 apart; a decoding fault is far more)
    assert.ok(d.mean <= Math.max(same.mean * 1.5 + 0.05, 0.6) && d.max <= same.max + 2,
      `${display}: delta-zstd shows the zstd image (mean ${d.mean}, max ${d.max}; zstd-zstd ${same.mean}, ${same.max})`);
    sizes[display] = [fz.payload_bytes, fd.payload_bytes];
    if (display !== 'sdr-srgb') {
      assert.equal(await page.$eval('#bandwidth option[value=jpeg]', (o) => o.disabled), true, 'no JPEG for HDR');
      continue;
    }
    await page.selectOption('#bandwidth', 'jpeg');
    const fj = await frameWith((f) => f.encoding === 3, 'a JPEG frame');
    const j = await capture(false);
    // measured 29-33 dB at ~5 spp, 480x320 (4:2:0 chroma on Monte Carlo noise caps it, even at
    // q100); a decode one pixel off measures 22 dB, a wrong channel order far less
    assert.ok(j.psnr > 27 && j.mean < 6, `JPEG is close to the lossless frame (PSNR ${j.psnr.toFixed(1)} dB, mean ${j.mean})`);
    assert.ok(fj.payload_bytes * 3 < fz.payload_bytes, `JPEG is much smaller (${fj.payload_bytes} vs ${fz.payload_bytes})`);
    sizes.jpeg = fj.payload_bytes;
    await page.screenshot({ path: `${ART}/viewer-jpeg.png` });
    assert.match(await page.textContent('#frameinfo'), /JPEG .* \(lossy\)/);
  }
  writeFileSync(`${ART}/viewer-encoding-sizes.json`, JSON.stringify(sizes));
  await page.selectOption('#display', 'sdr-srgb');
  await page.selectOption('#bandwidth', 'zstd');
  await page.evaluate(() => window.rayd.sendEdit({ type: 'resume' }));
  await until(async () => !(await status()).paused, 'the session resumed');
  assert.deepEqual(consoleErrors, []);
});

test('a window resize resizes the session (debounced) and frames follow', async () => {
  const r0 = await page.evaluate(() => window.rayd.resizes || 0);
  await page.setViewportSize({ width: 400, height: 300 });
  await page.waitForTimeout(100);
  await page.setViewportSize({ width: 420, height: 280 });
  const s = await until(async () => { const s = await status(); return s.width === 420 && s.height === 280 && s; },
    'the session at 420x280', 10000);
  assert.equal(s.width, 420);
  await until(async () => { const f = (await rayd()).lastFrame; return f.width === 420 && f.height === 280; },
    'a 420x280 frame');
  const n = await page.evaluate(() => window.rayd.resizes) - r0;
  assert.equal(n, 1, 'two quick size changes give one resize edit');
  await page.setViewportSize({ width: 480, height: 320 });
  await until(async () => (await rayd()).lastFrame.width === 480, 'back at 480x320', 10000);
  assert.deepEqual(consoleErrors, []);
});
