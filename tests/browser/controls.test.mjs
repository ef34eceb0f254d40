// The viewer's scene and colour controls against a real daemon: the light
// editor, Y_MIN/Y_MAX, blue fix, gamut remap, resolution scale,
// regeneration, HDR10 mastering overrides and the SDR overlay. Each test
// checks the status (and where it shows, a frame or the canvas).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { until, launchChromium } from './lib.mjs';

const URL0 = process.env.RAYD_URL;
const ART = process.env.ARTIFACTS || 'build/browser';
let browser, page;
const consoleErrors = [];

const session = () => page.evaluate(() => window.rayd.session);
async function get(path) {
  const s = await session();
  const r = await fetch(`${URL0}api/v1/sessions/${s.id}${path}`, { headers: { Authorization: `Bearer ${s.token}` } });
  assert.equal(r.status, 200);
  return r.json();
}
const status = () => get('');
const lastFrame = () => page.evaluate(() => window.rayd.lastFrame);
async function acked(fn) {
  const n = await page.evaluate(() => window.rayd.acks);
  await fn();
  return until(() => page.evaluate((k) => window.rayd.acks > k && window.rayd.lastAck, n), 'an ack');
}
const frameAfter = (ack) => until(async () => (await lastFrame()).edit_seq >= ack.edit_seq && lastFrame(), 'a frame reflecting the edit');
// mean R, G, B of the canvas (or of its left/right half)
const canvasMean = (part) => page.evaluate((pt) => {
  const c = document.getElementById('view'), gl = c.getContext('webgl2'), L = window.rayd.layout;
  const x0 = pt === 'right' ? L.ox + (L.vw >> 1) : L.ox, w = pt ? L.vw >> 1 : L.vw;
  const px = new Uint8Array(w * L.vh * 4);
  gl.readPixels(x0, L.oy, w, L.vh, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const m = [0, 0, 0];
  for (let i = 0; i < px.length; i += 4) { m[0] += px[i]; m[1] += px[i + 1]; m[2] += px[i + 2]; }
  return m.map((v) => v / (px.length / 4));
}, part);
const open = (id) => page.evaluate((b) => { document.getElementById(b).open = true; }, id);

before(async () => {
  browser = await launchChromium();
  page = await browser.newPage({ viewport: { width: 360, height: 240 } });
  page.setDefaultTimeout(20000);
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`pageerror: ${e.message}`));
  await page.goto(`${URL0}?fps=15`, { waitUntil: 'load' });
  await until(() => page.evaluate(() => window.rayd.frames > 0 && window.rayd.status), 'the first frame');
});
after(async () => { if (browser) await browser.close(); });

test('the light editor sets intensity in the light\'s unit and a colour in a picker space', async () => {
  await open('lights-box');
  assert.equal(await page.isVisible('#lights-box'), true);
  const l0 = (await get('/scene')).lights[0];
  assert.equal(await page.textContent('#light-unit'), l0.unit);
  assert.equal(Number(await page.inputValue('#light-intensity')), +l0.intensity.toPrecision(6));
  const before = await canvasMean();
  await page.selectOption('#light-space', 'rec709');
  await page.fill('#light-intensity', String(+(l0.intensity * 3).toFixed(3)));
  await page.fill('#light-r', '1'); await page.fill('#light-g', '0.2'); await page.fill('#light-b', '0.1');
  const ack = await acked(() => page.click('#light-apply'));
  const l1 = await until(async () => { const l = (await get('/scene')).lights[0]; return Math.abs(l.intensity - l0.intensity * 3) < 0.01 && l; },
    'the listing intensity ×3');
  const rg = l1.color[0] / l1.color[1];
  assert.ok(rg > 3, `a red light (r/g ${rg})`);
  await frameAfter(ack);
  await until(async () => { const m = await canvasMean(); return m[0] / Math.max(1, m[1]) > 1.3 * before[0] / Math.max(1, before[1]) && m; },
    'the image to turn redder');
  await page.screenshot({ path: `${ART}/viewer-light-red.png` });
  // the same colour given as ACEScg numbers: the picker converts, the light stays the same
  await page.selectOption('#light-space', 'acescg');
  const v = await Promise.all(['r', 'g', 'b'].map(async (k) => Number(await page.inputValue(`#light-${k}`))));
  assert.ok(Math.abs(v[0] - 1) > 0.05 || Math.abs(v[1] - 0.2) > 0.05, `the numbers are ACEScg now (${v})`);
  const ack2 = await acked(() => page.click('#light-apply'));
  await until(async () => (await status()).edit_seq >= ack2.edit_seq, 'the second light edit');
  const l2 = (await get('/scene')).lights[0];
  l2.color.forEach((c, i) => assert.ok(Math.abs(c - l1.color[i]) < 2e-3 * Math.max(1, l1.color[i]),
    `colour via ACEScg ${l2.color} = via Rec.709 ${l1.color}`));
  assert.ok(Math.abs(l2.intensity - l1.intensity) < 0.01);
  // back to the scene's light
  await page.selectOption('#light-space', 'rec709');
  await page.fill('#light-intensity', String(l0.intensity));
  for (const [i, k] of ['r', 'g', 'b'].entries()) await page.fill(`#light-${k}`, String(l0.color[i]));
  await acked(() => page.click('#light-apply'));
  assert.deepEqual(consoleErrors, []);
});

test('Y_MIN/Y_MAX, blue fix and gamut remap round-trip through the status and frames', async () => {
  await open('controls-box');
  await page.fill('#y-min', '0.001'); await page.fill('#y-max', '2000');
  let ack = await acked(() => page.click('#tone-apply'));
  const s1 = await until(async () => { const s = await status(); return s.y_max === 2000 && s; }, 'y_max 2000');
  assert.equal(s1.y_min, 0.001);
  await frameAfter(ack);
  ack = await acked(() => page.$eval('#blue-fix', (el) => { el.value = '0.5'; el.dispatchEvent(new Event('input', { bubbles: true })); }));
  await until(async () => (await status()).blue_fix === 0.5, 'blue_fix 0.5');
  await frameAfter(ack);
  ack = await acked(() => page.selectOption('#remap', 'p3'));
  const s2 = await until(async () => { const s = await status(); return s.remap && s; }, 'a remap');
  assert.deepEqual(s2.remap.primaries[1], [0.265, 0.69]);
  await frameAfter(ack);
  await page.selectOption('#remap', 'adobergb');
  await until(async () => { const s = await status(); return s.remap && s.remap.primaries[1][0] === 0.21; }, 'AdobeRGB');
  await page.selectOption('#remap', 'none');
  await until(async () => (await status()).remap === null, 'no remap');
  await page.$eval('#blue-fix', (el) => { el.value = '0'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await until(async () => (await status()).blue_fix === 0, 'blue_fix 0');
  await page.fill('#y-min', '0.0001'); await page.fill('#y-max', '1000');
  await page.click('#tone-apply');
  await until(async () => { const s = await status(); return s.y_max === 1000 && s.y_min === 0.0001; }, 'the default tone scale');
  assert.deepEqual(consoleErrors, []);
});

test('resolution scale and regeneration mode', async () => {
  const s0 = await status();
  const ack = await acked(() => page.$eval('#res-scale', (el) => { el.value = '0.5'; el.dispatchEvent(new Event('input', { bubbles: true })); }));
  const s1 = await until(async () => { const s = await status(); return s.resolution_scale === 0.5 && s; }, 'scale 0.5');
  assert.equal(s1.render_width, Math.round(s0.width / 2));
  assert.ok(s1.resets > s0.resets);
  const f = await frameAfter(ack);
  assert.equal(f.width, s0.width, 'frames stay at the session size');
  await until(async () => /rendered/.test(await page.textContent('#res-px')), 'the rendered size shown');
  await page.$eval('#res-scale', (el) => { el.value = '1'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await until(async () => (await status()).render_width === s0.width, 'scale 1');
  await page.selectOption('#regen', 'sync');
  await until(async () => (await status()).regen === 'sync', 'regen sync');
  await page.selectOption('#regen', 'continuous');
  await until(async () => (await status()).regen === 'continuous', 'regen continuous');
  assert.deepEqual(consoleErrors, []);
});

test('HDR10 mastering overrides reach the status and the frame header, and reset', async () => {
  await open('hdr10');
  await page.selectOption('#display', 'hdr10-1000');
  await until(async () => (await lastFrame()).format === 2, 'HDR10 frames');
  await page.fill('#mdcv-max', '2000'); await page.fill('#mdcv-min', '0.001');
  await page.selectOption('#mdcv-pri', 'p3d65');
  const ack = await acked(() => page.click('#mdcv-apply'));
  const s = await until(async () => { const s = await status(); return s.hdr10.max_nits === 2000 && s; }, 'max_nits 2000');
  assert.equal(s.hdr10.min_nits, 0.001);
  assert.deepEqual(s.hdr10.primaries[1], [0.265, 0.69]);
  const f = await until(async () => { const f = await frameAfter(ack); return Math.abs(f.mdcv_max_nits - 2000) < 1e-6 && f; },
    'a frame with the new mastering display');
  assert.ok(f.flags & 1, `frame.md flag bit 0: the mastering fields are meaningful (flags ${f.flags})`);
  assert.ok(Math.abs(f.mdcv_min_nits - 0.001) < 1e-7, `min ${f.mdcv_min_nits}`);
  assert.ok(Math.abs(f.mdcv_xy[2] - 0.265) < 1e-4, `G x ${f.mdcv_xy[2]}`);
  await until(async () => /2000/.test(await page.textContent('#hdr-lum')), 'the panel shows it');
  assert.match(await page.textContent('#hdr-cll'), /cd\/m²/);
  await page.click('#mdcv-reset');
  await until(async () => (await status()).hdr10.max_nits === 1000, 'reset to the display');
  await page.selectOption('#display', 'sdr-srgb');
  const sdr = await until(async () => { const f = await lastFrame(); return f.format === 1 && f; }, 'SDR frames');
  // SDR frames carry no mastering display: the panel shows none
  assert.equal(sdr.flags & 1, 0);
  await until(async () => (await page.textContent('#hdr-lum')) === '–', 'no mastering shown for an SDR frame');
  assert.equal(await page.textContent('#hdr-pri'), '–');
  assert.deepEqual(consoleErrors, []);
});

test('an SDR overlay PNG is composited (opaque black half) and removed', async () => {
  await page.fill('#overlay-nits', '120');
  await page.dispatchEvent('#overlay-nits', 'change');
  await until(async () => (await status()).overlay_nits === 120, 'overlay_nits 120');
  const s0 = await status();
  const before = await canvasMean('left');
  assert.ok(before[0] + before[1] + before[2] > 30, 'the left half is lit');
  // a session-sized PNG: the left half opaque black, the right half transparent
  await page.evaluate(async ([w, h]) => {
    const c = new OffscreenCanvas(w, h), x = c.getContext('2d');
    x.fillStyle = '#000'; x.fillRect(0, 0, w >> 1, h);
    await window.rayd.uploadOverlay(await c.convertToBlob({ type: 'image/png' }));
  }, [s0.width, s0.height]);
  await until(async () => (await status()).overlay === true, 'the overlay on');
  const left = await until(async () => { const m = await canvasMean('left'); return m[0] + m[1] + m[2] < 3 && m; }, 'the left half black');
  const right = await canvasMean('right');
  assert.ok(right[0] + right[1] + right[2] > 30, `the right half still shows the image (${right}, left ${left})`);
  await page.screenshot({ path: `${ART}/viewer-overlay.png` });
  await page.click('#overlay-remove');
  await until(async () => (await status()).overlay === false, 'the overlay off');
  await until(async () => { const m = await canvasMean('left'); return m[0] + m[1] + m[2] > 30; }, 'the left half lit again');
  assert.deepEqual(consoleErrors, []);
});

test('the SDR/HDR split debug view shows two different halves', async () => {
  await open('controls-box');
  const ack = await acked(() => page.selectOption('#debugview', 'split'));
  await until(async () => (await status()).debug_view === 'split', 'debug_view split');
  const f = await frameAfter(ack);
  assert.equal(f.format, 1, 'split frames are RGBA8 sRGB');
  // the right half is the HDR display's PQ codes shown as they are: unlike the ACES SDR half
  await page.waitForTimeout(200);
  const l = await canvasMean('left'), r = await canvasMean('right');
  const d = Math.abs(l[0] - r[0]) + Math.abs(l[1] - r[1]) + Math.abs(l[2] - r[2]);
  assert.ok(d > 10, `the halves differ (${l} vs ${r})`);
  await page.screenshot({ path: `${ART}/viewer-split.png` });
  await page.selectOption('#debugview', 'luminance-display');
  await until(async () => (await status()).debug_view === 'luminance-display', 'luminance-display');
  await page.selectOption('#debugview', 'none');
  await until(async () => (await status()).debug_view === 'none', 'none');
  assert.deepEqual(consoleErrors, []);
});
