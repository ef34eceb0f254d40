// The viewer after a daemon restart that lost its session: it says so and
// offers a new session with the same scene, camera and settings. This file
// runs its own daemon (RAYD_BIN) so it can kill it and start another on the
// same port.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { until, launchChromium } from './lib.mjs';

const ROOT = fileURLToPath(new URL('../..', import.meta.url));
const BIN = process.env.RAYD_BIN;
const ART = process.env.ARTIFACTS || 'build/browser';
let browser, page, daemon = null, url = null;
const consoleErrors = [];

// starts `rayd serve` on port (0: a free one); resolves to its URL
function startDaemon(port) {
  return new Promise((resolve, reject) => {
    const p = spawn(BIN, ['serve', '--bind', '127.0.0.1', '--port', String(port), '--threads', '2'],
      { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
    daemon = p;
    let out = '';
    const timer = setTimeout(() => { p.kill('SIGKILL'); reject(new Error(`rayd serve --port ${port} did not start in 10 s: ${out}`)); }, 10000);
    p.stdout.on('data', (d) => {
      out += d;
      const m = /listening on (http:\S+)/.exec(out);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    p.stderr.on('data', (d) => { out += d; });
    p.on('error', (e) => { clearTimeout(timer); reject(new Error(`cannot run ${BIN}: ${e.message}`)); });
    p.on('exit', (code) => { clearTimeout(timer); if (!/listening/.test(out)) reject(new Error(`rayd exited ${code}: ${out}`)); });
  });
}
function stopDaemon() {
  const p = daemon;
  daemon = null;
  if (!p || p.exitCode !== null) return Promise.resolve();
  return new Promise((resolve) => {
    const t = setTimeout(() => p.kill('SIGKILL'), 5000);
    p.on('exit', () => { clearTimeout(t); resolve(); });
    p.kill('SIGTERM');
  });
}
const api = async (path, session) => (await fetch(`${url}${path.slice(1)}`,
  { headers: { Authorization: `Bearer ${session.token}` } })).json();

before(async () => {
  assert.ok(BIN, 'RAYD_BIN is set');
  url = await startDaemon(0);
  browser = await launchChromium();
  page = await browser.newPage({ viewport: { width: 400, height: 260 } });
  page.setDefaultTimeout(20000);
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`pageerror: ${e.message}`));
});
after(async () => { if (browser) await browser.close(); await stopDaemon(); });

test('after a daemon restart the viewer offers a new session with the same camera and settings', async () => {
  const t0 = Date.now(), mark = (what) => console.log(`# ${what} at ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  await page.goto(`${url}?fps=15`, { waitUntil: 'load' });
  await until(() => page.evaluate(() => window.rayd.frames > 0), 'the first frame');
  mark('first frame');
  const old = await page.evaluate(() => window.rayd.session);
  // change the camera (a drag), the exposure and the bloom
  const box = await page.locator('#view').boundingBox();
  const x = box.x + box.width * 0.9, y = box.y + box.height * 0.8;
  await page.mouse.move(x, y); await page.mouse.down();
  for (let i = 1; i <= 6; i++) { await page.mouse.move(x - i * 6, y - i * 2); await page.waitForTimeout(30); }
  await page.mouse.up();
  await page.$eval('#exposure', (el) => { el.value = '1.5'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await page.evaluate(() => { document.getElementById('controls-box').open = true; });
  await page.$eval('#bloom', (el) => { el.value = '3'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await until(async () => { const s = await api(`/api/v1/sessions/${old.id}`, old); return s.exposure_stops === 1.5 && s.bloom === 3; },
    'the exposure and bloom edits');
  // an edit from another client: the viewer knows it from the service's record
  const w = await fetch(`${url}api/v1/sessions/${old.id}/edits`, { method: 'POST',
    headers: { Authorization: `Bearer ${old.token}`, 'Content-Type': 'application/json' },
    body: JSON.stringify({ type: 'weight', weight: 3 }) });
  assert.equal(w.status, 202);
  await until(() => page.evaluate(() => window.rayd.record && window.rayd.record.edits.some((e) => e.type === 'weight')),
    'the record with the other client\'s edit', 15000);
  mark('record has the edit');
  await page.waitForTimeout(300); // the last throttled camera edit
  const cam0 = (await api(`/api/v1/sessions/${old.id}/scene`, old)).cameras[0];
  assert.notDeepEqual(cam0.origin, [0.278, 0.273, -0.8], 'the drag moved the camera');

  // restart the daemon on the same port: the session is gone
  const port = new URL(url).port;
  await stopDaemon();
  await until(() => page.evaluate(() => !/streaming/.test(window.rayd.state)), 'the viewer to notice');
  mark('daemon stopped');
  const url2 = await startDaemon(port);
  assert.equal(url2, url);
  await until(() => page.isVisible('#lost'), 'the session-lost dialog', 30000);
  assert.match(await page.textContent('#lost'), /no longer has this session/);
  await page.screenshot({ path: `${ART}/viewer-session-lost.png` });
  mark('dialog shown');
  await page.click('#lost-new');
  const neu = await until(async () => {
    const s = await page.evaluate(() => window.rayd.session);
    return s && s.id !== old.id && s;
  }, 'a new session');
  await until(() => page.evaluate(() => window.rayd.state === 'streaming'), 'the new stream');
  assert.equal(await page.isVisible('#lost'), false, 'the dialog closes');
  const s1 = await until(async () => { const s = await api(`/api/v1/sessions/${neu.id}`, neu); return s.edit_seq >= 3 && s; },
    'the remembered edits applied');
  assert.equal(s1.exposure_stops, 1.5);
  assert.equal(s1.bloom, 3);
  assert.equal(s1.weight, 3, 'the other client\'s edit, from the record');
  const cam1 = (await api(`/api/v1/sessions/${neu.id}/scene`, neu)).cameras[0];
  for (let i = 0; i < 3; i++) {
    assert.ok(Math.abs(cam1.origin[i] - cam0.origin[i]) < 1e-4, `origin ${cam1.origin} = ${cam0.origin}`);
    assert.ok(Math.abs(cam1.target[i] - cam0.target[i]) < 1e-4, `target ${cam1.target} = ${cam0.target}`);
  }
  mark('new session set up');
  const f0 = await page.evaluate(() => window.rayd.frames);
  await until(() => page.evaluate((n) => window.rayd.frames > n + 1 && window.rayd.lastFrame.edit_seq >= 3, f0),
    'frames of the new session');
  assert.match(await page.evaluate(() => location.search), new RegExp(`session=${neu.id}`));
  await page.screenshot({ path: `${ART}/viewer-session-replaced.png` });
  // connection errors while the daemon was down are the browser's own
  // WebSocket messages; nothing else may appear
  assert.deepEqual(consoleErrors.filter((e) => !/WebSocket connection to|ERR_CONNECTION_REFUSED|404 \(Not Found\)/.test(e)), []);
});
