// The HDR path: a browser that reports an HDR display ((dynamic-range: high),
// faked with --force-color-profile=hdr10) and has WebGPU (SwiftShader's
// adapter). WebGPU canvases do not show in headless screenshots, so the
// WGSL is checked by rendering known textures into a float texture and
// reading it back, against the JS reference in colormath.js.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { until } from './lib.mjs';

const URL0 = process.env.RAYD_URL;
const ART = process.env.ARTIFACTS || 'build/browser';
let browser, page, gpuOk = false;
const consoleErrors = [];


before(async () => {
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true, timeout: 20000,
    ignoreDefaultArgs: ['--force-color-profile=srgb'],
    args: ['--headless', '--no-sandbox', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run', '--force-color-profile=hdr10',
      '--enable-unsafe-webgpu', '--enable-features=Vulkan', '--use-vulkan=swiftshader',
      '--use-webgpu-adapter=swiftshader', '--disable-vulkan-surface', '--use-angle=swiftshader'],
  });
  page = await browser.newPage({ viewport: { width: 400, height: 260 } });
  page.setDefaultTimeout(20000);
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`pageerror: ${e.message}`));
  await page.goto(`${URL0}?fps=15`, { waitUntil: 'load' });
  gpuOk = await page.evaluate(async () => !!(navigator.gpu && await navigator.gpu.requestAdapter()));
});
after(async () => { if (browser) await browser.close(); });

test('an HDR display with WebGPU gets the WebGPU surface and hdr10-1000 frames', async (t) => {
  assert.equal(await page.evaluate(() => window.rayd.hdrDisplay), true, '(dynamic-range: high) holds');
  if (!gpuOk) { t.skip('no WebGPU adapter in this browser'); return; }
  await until(() => page.evaluate(() => window.rayd.frames > 2), 'frames');
  const r = await page.evaluate(() => ({ surface: window.rayd.surface, err: window.rayd.gpuError || null,
    display: window.rayd.stream.display, f: window.rayd.lastFrame, s: window.rayd.session }));
  assert.equal(r.surface, 'webgpu', `the WebGPU surface (${r.err})`);
  assert.equal(r.display, 'hdr10-1000');
  assert.equal(r.f.format, 2); assert.equal(r.f.transfer, 16); assert.equal(r.f.primaries, 9);
  const st = await (await fetch(`${URL0}api/v1/sessions/${r.s.id}`, { headers: { Authorization: `Bearer ${r.s.token}` } })).json();
  assert.equal(st.display, 'hdr10-1000', 'the session default follows the display');
  assert.equal(await page.$eval('#display', (e) => e.value), 'hdr10-1000');
  assert.match(await page.textContent('#surface'), /WebGPU rgba16float/);
  const cfg = await page.evaluate(() => {
    const c = window.rayd.gpu.ctx.getConfiguration();
    return { format: c.format, tm: c.toneMapping && c.toneMapping.mode };
  });
  assert.deepEqual(cfg, { format: 'rgba16float', tm: 'extended' });
  assert.deepEqual(consoleErrors, []);
});

test('the WGSL shader decodes PQ and scRGB textures as the JS reference and the GLSL do', async (t) => {
  if (!gpuOk) { t.skip('no WebGPU adapter in this browser'); return; }
  const r = await page.evaluate(async () => {
    const m = await import('/colormath.js');
    const { GLDisplay } = await import('/display-gl.js');
    const gl = new GLDisplay(document.createElement('canvas'));
    const codes = [[0, 0, 0], [520, 520, 520], [1023, 1023, 1023], [594, 0, 0], [700, 400, 100]];
    const pq = new Uint32Array(codes.map(([r, g, b]) => (r | (g << 10) | (b << 20) | (3 << 30)) >>> 0));
    const hp = { width: codes.length, height: 1, format: 2, transfer: 16, primaries: 9 };
    const vals = [[0, 0, 0, 1], [1, 1, 1, 1], [2.5375, 2.5375, 2.5375, 1], [3, 0.5, -0.125, 1]];
    const sc = new Uint16Array(new Float16Array(vals.flat()).buffer);
    const hs = { width: vals.length, height: 1, format: 3, transfer: 8, primaries: 1 };
    const out = {};
    for (const lin of [true, false]) {
      out[`pq${lin}`] = Array.from(await window.rayd.gpu.renderToFloat(hp, new Uint8Array(pq.buffer), lin));
      out[`sc${lin}`] = Array.from(await window.rayd.gpu.renderToFloat(hs, new Uint8Array(sc.buffer), lin));
      out[`glpq${lin}`] = Array.from(gl.renderToFloat(hp, new Uint8Array(pq.buffer), true));
    }
    // the reference: linear Rec.709, and for the canvas the sign-symmetric sRGB encode (no tonemap: HDR keeps > 1)
    out.refpq = codes.map((c) => m.pq2020ToLinear709(c.map((v) => v / 1023)));
    out.refsc = vals.map((v) => m.scrgbToLinear(v.slice(0, 3)));
    out.enc = (a) => a;
    out.refpqEnc = out.refpq.map((p) => p.map(m.srgbEncode));
    out.refscEnc = out.refsc.map((p) => p.map(m.srgbEncode));
    delete out.enc;
    return out;
  });
  const close = (got, ref, rel, what) => ref.forEach((px, i) => px.forEach((v, c) => {
    const o = got[4 * i + c];
    assert.ok(Math.abs(o - v) <= 1e-6 + rel * Math.abs(v), `${what}: pixel ${i} channel ${c}: WGSL ${o}, JS ${v}`);
  }));
  close(r.pqtrue, r.refpq, 2e-3, 'PQ linear');
  close(r.glpqtrue, r.refpq, 2e-3, 'PQ linear (GLSL)');
  close(r.pqfalse, r.refpqEnc, 2e-3, 'PQ encoded');
  close(r.sctrue, r.refsc, 1e-3, 'scRGB linear');
  close(r.scfalse, r.refscEnc, 1e-3, 'scRGB encoded');
  // on the HDR canvas, peak white (10000 nit) is far above SDR white: 49.3 linear, not clipped
  assert.ok(Math.abs(r.pqtrue[8] - 10000 / 203) < 0.05, `peak ${r.pqtrue[8]}`);
  assert.ok(r.pqfalse[8] > 5, 'values above 1.0 reach the extended canvas');
  assert.ok(r.pqtrue[13] < -0.1, 'negative (out of Rec.709) values are kept');
  assert.deepEqual(consoleErrors, []);
});

test('an HDR display without WebGPU shows SDR frames on WebGL2', async () => {
  const p2 = await browser.newPage({ viewport: { width: 320, height: 200 } });
  const errs = [];
  p2.on('console', (m) => { if (m.type() === 'error') errs.push(m.text()); });
  await p2.goto(`${URL0}?surface=webgl2&fps=15`, { waitUntil: 'load' });
  await until(() => p2.evaluate(() => window.rayd.frames > 0), 'a frame');
  const r = await p2.evaluate(() => ({ surface: window.rayd.surface, display: window.rayd.stream.display,
    format: window.rayd.lastFrame.format }));
  assert.deepEqual(r, { surface: 'webgl2', display: 'sdr-srgb', format: 1 });
  assert.match(await p2.textContent('#surface'), /HDR display but no WebGPU/);
  await p2.close();
  assert.deepEqual(errs, []);
});
