// Makes docs/viewer.png, the README's picture of the viewer: a daemon
// (RAYD_BIN, default build/rayd) on a free port, headless Chromium at
// 960x540, exposure +1.5, a few seconds of samples. Not a test; run by hand:
//   node tests/browser/screenshot.mjs [out.png]
import { spawn } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const ROOT = fileURLToPath(new URL('../..', import.meta.url));
const BIN = process.env.RAYD_BIN || `${ROOT}build/rayd`;
const OUT = process.argv[2] || `${ROOT}docs/viewer.png`;
const d = spawn(BIN, ['serve', '--bind', '127.0.0.1', '--port', '0', '--threads', '2'], { cwd: ROOT });
const url = await new Promise((resolve, reject) => {
  let out = '';
  const t = setTimeout(() => reject(new Error(`rayd did not start: ${out}`)), 10000);
  d.on('error', reject);
  d.stdout.on('data', (b) => { out += b; const m = /listening on (http:\S+)/.exec(out); if (m) { clearTimeout(t); resolve(m[1]); } });
});
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu'] });
try {
  const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
  await page.goto(`${url}?fps=10`);
  await page.waitForFunction(() => window.rayd.frames > 0, null, { timeout: 20000 });
  await page.$eval('#exposure', (el) => { el.value = '1.5'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await page.evaluate(() => { for (const id of ['hdr10']) document.getElementById(id).open = false; });
  for (let i = 0; i < 120; i++) {
    const s = await page.evaluate(() => window.rayd.status && window.rayd.status.spp.mean);
    if (s >= 48) break;
    await page.waitForTimeout(250);
  }
  await page.waitForTimeout(1200); // the plots' next poll
  await page.screenshot({ path: OUT });
  console.log(`wrote ${OUT}`);
} finally {
  await browser.close();
  d.kill('SIGTERM');
}
