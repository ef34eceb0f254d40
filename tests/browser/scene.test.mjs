// The viewer on sessions whose scene it knows: an inline scene (Rec.2020
// rendering space, a camera at EV100 2, two emitters on black: a Rec.709
// orange and a Rec.2020 green outside Rec.709) for EV100, the light
// editor's rendering space and its shape fields (a spot behind the camera
// made a point and back), a pan whose next frame moves the emitters by
// the drag and changes nothing else, and the gamut debug view; and
// builtin:cornell at devicePixelRatio 2.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { until, launchChromium } from './lib.mjs';

const URL0 = process.env.RAYD_URL;
const ART = process.env.ARTIFACTS || 'build/browser';
const W = 480, H = 320;
let browser, page, sess;
const consoleErrors = [];
const made = [];

// quads wound to face the camera (at z = -5, looking +z: +x is on the image's left)
const quad = (x0, x1, y0, y1) => [[x0, y0, 0], [x0, y1, 0], [x1, y1, 0], [x1, y0, 0]];
const SCENE = {
  rendering_space: 'rec2020',
  camera: { origin: [0, 0, -5], target: [0, 0, 0], vfov_deg: 30, exposure: { ev100: 2 } },
  materials: {}, shapes: [],
  lights: [
    { type: 'quad', radiance: [8, 1.6, 0.8], color_space: 'rec709', quad: quad(-1.2, -0.4, -0.4, 0.4) },
    { type: 'quad', radiance: [0, 6, 0], color_space: 'rec2020', quad: quad(0.4, 1.2, -0.4, 0.4) },
    // behind the camera, pointing away, white: it lights nothing in view
    { type: 'spot', position: [0, 0, -10], direction: [0, 0, -1], intensity_cd: 1 },
  ],
};

async function call(method, path, body, s = sess) {
  const r = await fetch(`${URL0}api/v1/sessions/${s.id}${path}`, { method,
    headers: { Authorization: `Bearer ${s.token}`, 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body) });
  assert.ok(r.status < 300, `${method} ${path}: HTTP ${r.status}`);
  return r.json();
}
const status = (s) => call('GET', '', undefined, s);
async function acked(fn) {
  const n = await page.evaluate(() => window.rayd.acks);
  await fn();
  return until(() => page.evaluate((k) => window.rayd.acks > k && window.rayd.lastAck, n), 'an ack');
}
// a frame at full resolution (not a preview) reflecting every edit so far, with some samples
async function settledFrame(minSpp = 4) {
  const s = await status();
  return until(() => page.evaluate(([seq, spp]) => {
    const f = window.rayd.lastFrame;
    return f && f.edit_seq >= seq && !(f.flags & 8) && f.spp_mean >= spp && f;
  }, [s.edit_seq, minSpp]), 'a settled frame');
}
// The image on the canvas as top-down rows of [r, g, b] at the frame's pixels (the layout's
// letterbox, read back from WebGL2), kept in the page under a name; with the masks of the
// orange (R over G) and green (G over R) emitters and their centroids.
const grab = (name) => page.evaluate((nm) => {
  const c = document.getElementById('view'), gl = c.getContext('webgl2'), L = window.rayd.layout;
  const px = new Uint8Array(L.vw * L.vh * 4);
  gl.readPixels(L.ox, L.oy, L.vw, L.vh, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const w = L.vw, h = L.vh, img = new Uint8Array(w * h * 3);
  for (let y = 0; y < h; y++) for (let x = 0; x < w; x++)
    for (let k = 0; k < 3; k++) img[3 * (y * w + x) + k] = px[4 * ((h - 1 - y) * w + x) + k];
  const mask = { orange: new Uint8Array(w * h), green: new Uint8Array(w * h) }, cen = {};
  for (const kind of ['orange', 'green']) {
    let n = 0, sx = 0, sy = 0;
    for (let i = 0; i < w * h; i++) {
      const [r, g] = [img[3 * i], img[3 * i + 1]];
      const on = kind === 'orange' ? r > 100 && r > g + 40 : g > 100 && g > r + 40;
      if (on) { mask[kind][i] = 1; n++; sx += i % w; sy += Math.floor(i / w); }
    }
    cen[kind] = { n, x: sx / Math.max(1, n), y: sy / Math.max(1, n) };
  }
  (window.__img = window.__img || {})[nm] = { img, mask, w, h };
  return { w, h, cen, scale: L.vw / L.width };
}, name);

before(async () => {
  browser = await launchChromium();
  const r = await fetch(`${URL0}api/v1/sessions`, { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ scene: SCENE, width: W, height: H }) });
  assert.equal(r.status, 201);
  sess = await r.json();
  made.push(sess);
  page = await browser.newPage({ viewport: { width: W, height: H } });
  page.setDefaultTimeout(20000);
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`pageerror: ${e.message}`));
  await page.goto(`${URL0}?fps=15&session=${sess.id}&token=${sess.token}`, { waitUntil: 'load' });
  await until(() => page.evaluate(() => window.rayd.frames > 0 && window.rayd.sceneFacts), 'the first frame');
});
after(async () => {
  if (browser) await browser.close();
  // the sessions stop rendering: the other test files share the daemon's cores
  for (const s of made) await fetch(`${URL0}api/v1/sessions/${s.id}`,
    { method: 'DELETE', headers: { Authorization: `Bearer ${s.token}` } }).catch(() => {});
});

const value = (sel) => page.inputValue(sel);
const setRange = (sel, v) => page.$eval(sel, (el, x) => { el.value = x; el.dispatchEvent(new Event('input', { bubbles: true })); }, v);
// the mean colour of grab `name` over the `kind` emitter's mask of grab `maskOf`
const meanIn = (name, maskOf, kind) => page.evaluate(([nm, mo, k]) => {
  const { img } = window.__img[nm], { mask } = window.__img[mo];
  const m = [0, 0, 0]; let n = 0;
  for (let i = 0; i < mask[k].length; i++) if (mask[k][i]) { n++; for (let c = 0; c < 3; c++) m[c] += img[3 * i + c]; }
  return m.map((v) => v / Math.max(1, n));
}, [name, maskOf, kind]);

test('EV100: the scene\'s is shown, setting one sends the offset, and the status round-trips', async () => {
  const f = await page.evaluate(() => window.rayd.sceneFacts);
  assert.equal(f.ev100, 2); assert.equal(f.space, 'rec2020');
  assert.equal(await page.$eval('#ev100', (e) => e.disabled), false);
  assert.equal(await value('#ev100'), '2');
  assert.match(await page.textContent('#ev100-scene'), /^scene EV100 2 \(the service\)$/);
  // 1 / (1.2 * 2^2)
  assert.equal(await page.textContent('#ev100-scale'), 'display scale 0.208');
  await settledFrame();
  const a = await grab('ev2');
  assert.ok(a.cen.orange.n > 100 && a.cen.green.n > 100, `both emitters are seen (${JSON.stringify(a.cen)})`);
  const bright = await meanIn('ev2', 'ev2', 'orange');
  // one stop less light: EV100 3 is an offset of -1 stop on the scene's 2
  await page.fill('#ev100', '3');
  const ack = await acked(() => page.dispatchEvent('#ev100', 'change'));
  await until(async () => (await status()).exposure_stops === -1, 'exposure_stops -1 in the status');
  await until(() => page.evaluate((seq) => window.rayd.lastFrame.edit_seq >= seq, ack.edit_seq), 'a frame of it');
  assert.equal(await value('#exposure'), '-1');
  assert.equal(await page.textContent('#exposure-out'), '-1');
  assert.equal(await page.textContent('#ev100-scale'), 'display scale 0.104');
  await page.waitForTimeout(300);
  await grab('ev3');
  const dim = await meanIn('ev3', 'ev2', 'orange');
  assert.ok(dim[0] < bright[0] - 10, `EV100 3 is darker than 2 (R ${dim[0]} vs ${bright[0]})`);
  // another client's edit reaches the EV100 box through the status
  await call('POST', '/edits', { type: 'exposure', stops: 0.5 });
  await until(async () => (await value('#ev100')) === '1.5' && (await value('#exposure')) === '0.5', 'EV100 1.5 shown');
  // and the stops slider moves the EV100
  await setRange('#exposure', '0');
  await until(async () => (await status()).exposure_stops === 0, 'exposure_stops 0');
  assert.equal(await value('#ev100'), '2');
  // an EV100 over 64 stops from the scene's is refused here, before the service
  await page.fill('#ev100', '70');
  await page.dispatchEvent('#ev100', 'change');
  assert.match(await page.textContent('#error'), /within 64 stops/);
  assert.equal(await value('#ev100'), '2');
  assert.equal((await status()).exposure_stops, 0);
  assert.deepEqual(consoleErrors, []);
});

test('the light editor shows listed colours from the rendering space (Rec.2020) and the type of an area light read-only', async () => {
  await page.evaluate(() => { document.getElementById('lights-box').open = true; });
  const l0 = (await call('GET', '/scene')).lights[0];
  assert.equal(await page.textContent('#light-kind'), l0.kind);
  assert.equal(await page.isVisible('#light-kind-sel'), false);
  assert.match(await page.textContent('#lights-box'), /other types are the scene's/);
  assert.match(await page.textContent('#light-render-space'), /Rec\.2020 \(from the service\)/);
  const nums = async () => Promise.all(['r', 'g', 'b'].map(async (k) => Number(await value(`#light-${k}`))));
  // the listing's numbers are Rec.2020; as Rec.709 they are the scene's [8, 1.6, 0.8] at unit luminance
  await page.selectOption('#light-space', 'rec2020');
  (await nums()).forEach((v, i) => assert.ok(Math.abs(v - l0.color[i]) < 1e-4 * Math.max(1, l0.color[i]),
    `Rec.2020 numbers ${v} = the listing's ${l0.color[i]}`));
  await page.selectOption('#light-space', 'rec709');
  const y709 = 0.2126390059 * 8 + 0.7151686788 * 1.6 + 0.0721923154 * 0.8;
  const want = [8, 1.6, 0.8].map((v) => v / y709);
  const got = await nums();
  got.forEach((v, i) => assert.ok(Math.abs(v - want[i]) < 2e-4 * want[i], `Rec.709 numbers ${got} = ${want}`));
  // the swatch (sRGB) is the Rec.709 colour's hue: red over green over blue
  const hex = await value('#light-swatch');
  const [r, g, b] = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
  assert.ok(r === 255 && g < r && b < g, `swatch ${hex}`);
  // applying the numbers shown gives the light back unchanged
  const ack = await acked(() => page.click('#light-apply'));
  await until(async () => (await status()).edit_seq >= ack.edit_seq, 'the light edit');
  const l1 = (await call('GET', '/scene')).lights[0];
  l1.color.forEach((c, i) => assert.ok(Math.abs(c - l0.color[i]) < 5e-4 * l0.color[i], `colour ${l1.color} kept (${l0.color})`));
  assert.ok(Math.abs(l1.intensity - l0.intensity) < 1e-4 * l0.intensity);
  // the same space from the light colours alone (as for a scene file the listing does not describe)
  const inferred = await page.evaluate(async (ls) => (await import('/controls.js')).inferSpace(ls),
    (await call('GET', '/scene')).lights);
  assert.equal(inferred, 'rec2020');
  assert.deepEqual(consoleErrors, []);
});

test('the light editor sets a spot\'s cone and turns it into a point and back', async () => {
  await page.evaluate(() => { document.getElementById('lights-box').open = true; });
  // the editor reloads the listing 400 ms after an edit (the last test's
  // included), refilling the fields: only fill them after that
  await page.waitForTimeout(700);
  await page.selectOption('#light-index', '2');
  const l0 = (await call('GET', '/scene')).lights[2];
  assert.equal(l0.kind, 'spot');
  assert.equal(await page.isVisible('#light-kind-sel'), true);
  assert.equal(await value('#light-kind-sel'), 'spot');
  assert.equal(Number(await value('#light-cone')), 45); // the scene format's default
  assert.equal(Number(await value('#light-blend')), 0.15);
  assert.equal(await page.isVisible('#light-radius-l'), false);
  await page.fill('#light-cone', '30'); await page.fill('#light-blend', '0.5');
  const ack = await acked(() => page.click('#light-apply'));
  await until(async () => (await status()).edit_seq >= ack.edit_seq, 'the cone edit');
  const l1 = (await call('GET', '/scene')).lights[2];
  assert.ok(l1.kind === 'spot' && Math.abs(l1.cone_angle_deg - 30) < 1e-3 && Math.abs(l1.blend - 0.5) < 1e-4 &&
    Math.abs(l1.intensity - l0.intensity) < 1e-4 * l0.intensity, JSON.stringify(l1));
  await page.waitForTimeout(700); // the editor reloads the listing 400 ms after an edit
  await page.selectOption('#light-kind-sel', 'point');
  assert.equal(await page.isVisible('#light-cone-l'), false);
  const ack2 = await acked(() => page.click('#light-apply'));
  await until(async () => (await status()).edit_seq >= ack2.edit_seq, 'the kind edit');
  const l2 = (await call('GET', '/scene')).lights[2];
  assert.ok(l2.kind === 'point' && l2.cone_angle_deg === undefined, JSON.stringify(l2));
  await page.waitForTimeout(700);
  assert.equal(await value('#light-kind-sel'), 'point');
  await page.selectOption('#light-kind-sel', 'spot');
  assert.equal(Number(await value('#light-cone')), 45); // a point made a spot starts from the default
  const ack3 = await acked(() => page.click('#light-apply'));
  await until(async () => (await status()).edit_seq >= ack3.edit_seq, 'the second kind edit');
  const l3 = (await call('GET', '/scene')).lights[2];
  assert.ok(l3.kind === 'spot' && Math.abs(l3.cone_angle_deg - 45) < 1e-3 &&
    JSON.stringify(l3.direction) === '[0,0,-1]', JSON.stringify(l3));
  assert.deepEqual(consoleErrors, []);
});

test('a pan drag: the next frame has the emitters moved by the drag and nothing else changed', async () => {
  await settledFrame();
  await page.waitForTimeout(300);
  const a = await grab('before');
  const s0 = await status();
  const box = await page.locator('#view').boundingBox();
  const x = box.x + box.width * 0.85, y = box.y + box.height * 0.85;
  assert.equal(await page.evaluate(([px, py]) => document.elementFromPoint(px, py).id, [x, y]), 'view');
  // pointer 48 px left and 12 px up: the plane of the target (the emitters') follows it
  await page.keyboard.down('Shift');
  await page.mouse.move(x, y); await page.mouse.down();
  for (let i = 1; i <= 6; i++) { await page.mouse.move(x - i * 8, y - i * 2); await page.waitForTimeout(30); }
  await page.mouse.up();
  await page.keyboard.up('Shift');
  await until(async () => (await status()).edit_seq > s0.edit_seq, 'the camera edit');
  await page.waitForTimeout(400);
  await settledFrame();
  await page.waitForTimeout(300);
  const b = await grab('after');
  await page.screenshot({ path: `${ART}/viewer-scene-pan.png` });
  // canvas pixels a CSS pixel (the image fills the canvas height here)
  const k = await page.evaluate(() => { const v = document.getElementById('view'); return v.height / v.getBoundingClientRect().height; });
  const dx = -48 * k, dy = -12 * k;
  for (const kind of ['orange', 'green']) {
    const mx = b.cen[kind].x - a.cen[kind].x, my = b.cen[kind].y - a.cen[kind].y;
    assert.ok(Math.abs(mx - dx) < 1.5 && Math.abs(my - dy) < 1.5,
      `the ${kind} emitter moved (${mx.toFixed(2)}, ${my.toFixed(2)}) px, the drag (${dx}, ${dy})`);
    assert.ok(Math.abs(b.cen[kind].n - a.cen[kind].n) < 0.05 * a.cen[kind].n, `and kept its size (${a.cen[kind].n} -> ${b.cen[kind].n})`);
  }
  // where it should: the old frame shifted by the drag is the new one; unshifted it is not, and
  // every pixel that changed is on an emitter's old or new place
  const cmp = await page.evaluate(([sx, sy]) => {
    const A = window.__img.before, B = window.__img.after, w = A.w, h = A.h;
    let shifted = 0, same = 0, n = 0, stray = 0, changed = 0;
    const on = (m, x, y) => x >= 0 && y >= 0 && x < w && y < h && (m.orange[y * w + x] || m.green[y * w + x]);
    const near = (m, x, y) => { for (let v = -2; v <= 2; v++) for (let u = -2; u <= 2; u++) if (on(m, x + u, y + v)) return true; return false; };
    for (let y = 4; y < h - 4; y++) for (let x = 4; x < w - 4; x++) {
      const i = y * w + x, j = (y - sy) * w + (x - sx);
      if (x - sx < 0 || x - sx >= w || y - sy < 0 || y - sy >= h) continue;
      n++;
      let d0 = 0, d1 = 0;
      for (let c = 0; c < 3; c++) { d0 += Math.abs(B.img[3 * i + c] - A.img[3 * i + c]); d1 += Math.abs(B.img[3 * i + c] - A.img[3 * j + c]); }
      same += d0; shifted += d1;
      if (d0 > 60) { changed++; if (!near(A.mask, x, y) && !near(B.mask, x, y)) stray++; }
    }
    return { same: same / n, shifted: shifted / n, changed, stray };
  }, [Math.round(dx), Math.round(dy)]);
  assert.ok(cmp.changed > 500, `the frame changed (${cmp.changed} pixels)`);
  assert.equal(cmp.stray, 0, `pixels changed away from the emitters: ${cmp.stray}`);
  assert.ok(cmp.shifted < cmp.same / 5, `the old frame shifted by the drag matches the new one (mean |d| ${cmp.shifted} vs ${cmp.same} unshifted)`);
  await page.locator('#view').focus();
  await page.keyboard.press('Home');
  await until(async () => { const c = (await call('GET', '/scene')).cameras[0];
    return Math.hypot(c.origin[0], c.origin[1], c.origin[2] + 5) < 1e-6; }, 'the scene\'s camera back');
  assert.deepEqual(consoleErrors, []);
});

test('the gamut debug view shows the Rec.2020 green emitter (outside Rec.709) in cyan, the orange one grey', async () => {
  await page.evaluate(() => { document.getElementById('controls-box').open = true; });
  await settledFrame();
  await page.waitForTimeout(300);
  const a = await grab('normal');
  assert.ok(a.cen.green.n > 100 && a.cen.orange.n > 100);
  const ack = await acked(() => page.selectOption('#debugview', 'gamut'));
  await until(async () => (await status()).debug_view === 'gamut', 'debug_view gamut');
  await until(() => page.evaluate((seq) => window.rayd.lastFrame.edit_seq >= seq, ack.edit_seq), 'a gamut frame');
  await page.waitForTimeout(300);
  await grab('gamut');
  await page.screenshot({ path: `${ART}/viewer-gamut.png` });
  const v = await page.evaluate(() => {
    const N = window.__img.normal, G = window.__img.gamut;
    const out = { green: [0, 0, 0, 0], orange: [0, 0, 0, 0], cyanElsewhere: 0 };
    for (let i = 0; i < N.mask.green.length; i++) {
      const [r, g, b] = [G.img[3 * i], G.img[3 * i + 1], G.img[3 * i + 2]];
      const k = N.mask.green[i] ? 'green' : N.mask.orange[i] ? 'orange' : null;
      if (k) { out[k][0] += r; out[k][1] += g; out[k][2] += b; out[k][3]++; }
      else if (g > 200 && b > 200 && r < 30) out.cyanElsewhere++;
    }
    for (const k of ['green', 'orange']) out[k] = out[k].slice(0, 3).map((x) => x / out[k][3]);
    return out;
  });
  const [gr, gg, gb] = v.green, [or, og, ob] = v.orange;
  assert.ok(gr < 20 && gg > 235 && gb > 235, `the green emitter is cyan (${v.green})`);
  assert.ok(Math.abs(or - og) < 3 && Math.abs(og - ob) < 3 && og > 20, `the orange emitter is grey (${v.orange})`);
  // (the emitter's edge pixels under the mask's threshold are cyan too: about its perimeter)
  assert.ok(v.cyanElsewhere < 8 * Math.sqrt(a.cen.green.n), `no cyan but at the emitter's edge (${v.cyanElsewhere} pixels)`);
  await page.selectOption('#debugview', 'none');
  await until(async () => (await status()).debug_view === 'none', 'debug_view none');
  assert.deepEqual(consoleErrors, []);
});

test('at devicePixelRatio 2 the canvas backing store, the session and the probe use device pixels', async () => {
  const ctx = await browser.newContext({ viewport: { width: 300, height: 200 }, deviceScaleFactor: 2 });
  const p = await ctx.newPage();
  const errs = [];
  p.on('console', (m) => { if (m.type() === 'error') errs.push(m.text()); });
  p.on('pageerror', (e) => errs.push(`pageerror: ${e.message}`));
  await p.goto(`${URL0}?fps=15&scene=builtin:cornell`, { waitUntil: 'load' });
  await until(() => p.evaluate(() => window.rayd.frames > 0 && window.rayd.sceneFacts), 'a first frame at DPR 2');
  const s = await p.evaluate(() => window.rayd.session);
  made.push(s);
  const c = await p.evaluate(() => { const v = document.getElementById('view');
    return { dpr: devicePixelRatio, cw: v.clientWidth, ch: v.clientHeight, w: v.width, h: v.height }; });
  assert.equal(c.dpr, 2);
  assert.deepEqual([c.w, c.h], [2 * c.cw, 2 * c.ch], `the backing store is 2x the CSS size (${JSON.stringify(c)})`);
  const st = await status(s);
  assert.deepEqual([st.width, st.height], [c.w, c.h], 'the session renders the backing size');
  const L = await until(() => p.evaluate(() => { const f = window.rayd.lastFrame, L = window.rayd.layout;
    return f && f.width === 600 && L && { ...L, fw: f.width }; }), 'a 600x400 frame');
  assert.deepEqual([L.vw, L.vh, L.ox, L.oy], [600, 400, 0, 0], 'drawn one frame pixel a device pixel');
  // a built-in scene: the service lists its EV100 (no camera exposure: display scale 1)
  assert.equal(await p.inputValue('#ev100'), '-0.26');
  assert.match(await p.textContent('#ev100-scene'), /^scene EV100 -0\.26 \(the service\)$/);
  // a click 3/4 across and half down is device pixel (450, 200)
  await p.mouse.click(225, 100);
  const pr = await until(() => p.evaluate(() => window.rayd.probe), 'a probe');
  assert.ok(Math.abs(pr.x - 450) <= 1 && Math.abs(pr.y - 200) <= 1, `probed (${pr.x}, ${pr.y})`);
  // a resize follows in device pixels
  await p.setViewportSize({ width: 320, height: 200 });
  await until(async () => { const t = await status(s); return t.width === 640 && t.height === 400; }, 'the session at 640x400');
  await until(() => p.evaluate(() => window.rayd.lastFrame.width === 640), 'a 640x400 frame');
  await p.screenshot({ path: `${ART}/viewer-dpr2.png` });
  await ctx.close();
  assert.deepEqual(errs, []);
});
