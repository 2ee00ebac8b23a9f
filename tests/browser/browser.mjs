// The one way the browser tests start a browser: Debian's chromium, headless, with
// software WebGL (SwiftShader through ANGLE), driven by playwright-core from npm.
// CHROMIUM overrides the executable. Every page error or console error is collected so
// that a test can fail on it (`failOnPageErrors`).
import { chromium } from 'playwright-core';

export async function launch() {
  const executablePath = process.env.CHROMIUM || '/usr/bin/chromium';
  return chromium.launch({
    executablePath,
    headless: true,
    args: [
      '--use-angle=swiftshader',
      '--enable-unsafe-swiftshader',
      '--no-sandbox',
      '--disable-dev-shm-usage',
    ],
  });
}

// Collects the page's uncaught errors and console errors; call `check()` at the end. An
// error for which `excused(text)` is true when it arrives goes to `excused` instead.
export function failOnPageErrors(page, excused = () => false) {
  const errors = [];
  const kept = [];
  const push = (text) => (excused(text) ? kept : errors).push(text);
  page.on('pageerror', (error) => push(`page error: ${error.message}`));
  page.on('console', (message) => {
    if (message.type() !== 'error') return;
    const at = message.location()?.url;
    push(`console error: ${message.text()}${at ? ` (${at})` : ''}`);
  });
  return {
    errors,
    excused: kept,
    check() {
      if (errors.length > 0) throw new Error(errors.join('\n'));
    },
  };
}
