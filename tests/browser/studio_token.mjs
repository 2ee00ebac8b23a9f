// The studio page opened with the URL a studio with a token prints (issue 27), run by
// tests/suite/studio/page_token.rs:
//   node tests/browser/studio_token.mjs PAGE_URL TCP_ADDR TOKEN TRACK_JSON OUT_DIR
// PAGE_URL carries ?token=…; the page must carry it into every API call it makes (JSON,
// the scene through GLTFLoader, the clip's frames as <img>, the long poll, exports). The
// same page without the token must say that the studio refused it. Every check throws on
// failure (exit 1); a page error or console error on the page with the token fails too.
import assert from 'node:assert/strict';
import net from 'node:net';
import fs from 'node:fs';
import path from 'node:path';
import { launch, failOnPageErrors } from './browser.mjs';

const [url, tcp, token, trackJson, outDir] = process.argv.slice(2);

// Sends one document over the live link, after the token line; the studio's answer.
function send(doc) {
  const [host, port] = [tcp.slice(0, tcp.lastIndexOf(':')), Number(tcp.slice(tcp.lastIndexOf(':') + 1))];
  return new Promise((resolve, reject) => {
    const socket = net.createConnection({ host, port }, () => socket.end(`token: ${token}\n${doc}`));
    let answer = '';
    socket.on('data', (d) => { answer += d; });
    socket.on('end', () => resolve(answer.trim()));
    socket.on('error', reject);
  });
}

const browser = await launch();
try {
  // Without the token: the API answers 401 and the page says so.
  const bare = await browser.newPage();
  await bare.goto(url.split('?')[0]);
  await bare.waitForFunction(() => /unauthorised/.test(document.getElementById('status').textContent), null, { timeout: 30000 });
  await bare.close();

  const page = await browser.newPage({ viewport: { width: 1280, height: 720 }, acceptDownloads: true });
  const errors = failOnPageErrors(page);
  await page.goto(url);
  await page.waitForFunction(() => window.studio && window.studio.rig, null, { timeout: 60000 });
  await page.evaluate(() => window.studio.waitIdle());
  // A track arrives (long poll), is applied, and its clip's frame shows (an <img>).
  const answer = await send(fs.readFileSync(trackJson, 'utf8'));
  assert.match(answer, /^ok: /, `the live link answers ok: ${answer}`);
  await page.waitForFunction(() => window.studio.pending !== null, null, { timeout: 30000 });
  await page.getByRole('button', { name: 'Apply', exact: true }).click();
  await page.waitForFunction(() => window.studio.pending === null);
  await page.evaluate(() => window.studio.waitIdle());
  await page.waitForFunction(() => document.getElementById('clip').naturalWidth > 0, null, { timeout: 30000 });
  // An export (POST) downloads.
  const download = page.waitForEvent('download');
  await page.locator('[data-export="rig.gltf"]').click();
  const file = path.join(outDir, 'token-export.gltf');
  await (await download).saveAs(file);
  assert.equal(JSON.parse(fs.readFileSync(file, 'utf8')).asset.version, '2.0');
  errors.check();
  console.log(JSON.stringify({ exported: file }));
} finally {
  await browser.close();
}
