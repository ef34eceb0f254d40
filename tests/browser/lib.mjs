// Helpers shared by the browser tests (tests/browser/*.test.mjs).
import { chromium } from 'playwright-core';

// Polls fn every 100 ms until it returns something truthy, and returns that;
// throws after timeout ms, naming what it waited for.
export async function until(fn, what, timeout = 20000) {
  const t0 = Date.now();
  while (Date.now() - t0 < timeout) {
    const v = await fn();
    if (v) return v;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`timed out after ${timeout} ms waiting for ${what}`);
}

// Debian's chromium, headless, with the flags the brief asks for (no GPU, no
// background network, no component updates or sync, no first-run UI).
export const CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--no-first-run'];
export function launchChromium() {
  return chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true,
    args: CHROMIUM_ARGS, timeout: 20000 });
}
