// The studio page in a real browser (issue 13, part 4), run by tests/suite/studio/page.rs:
//   node tests/browser/studio.mjs PAGE_URL TCP_ADDR STILL_JSON TRACK_JSON STILL_PNG OUT_DIR
// STILL_JSON is the bundled still's light document (JSON), TRACK_JSON a clip's track whose
// clip the studio can read, STILL_PNG a still to drop, OUT_DIR where screenshots and the
// downloaded exports go. Every check throws on failure (exit 1); a page error or console
// error fails the run too. The last line printed is a JSON report for the Rust side.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import net from 'node:net';
import path from 'node:path';
import { launch, failOnPageErrors } from './browser.mjs';

const [url, tcp, stillJson, trackJson, stillPng, outDir] = process.argv.slice(2);
const report = {};

// Sends one document over the live link; resolves with the studio's answer line.
function send(doc) {
  const [host, port] = [tcp.slice(0, tcp.lastIndexOf(':')), Number(tcp.slice(tcp.lastIndexOf(':') + 1))];
  return new Promise((resolve, reject) => {
    const socket = net.createConnection({ host, port }, () => socket.end(doc));
    let answer = '';
    socket.on('data', (d) => { answer += d; });
    socket.on('end', () => resolve(answer.trim()));
    socket.on('error', reject);
  });
}

// Mean luminance of the canvas, of its character box's left and right halves, and the
// whole-canvas standard deviation; computed in the page from the drawing buffer.
async function measure(page) {
  return page.evaluate(() => {
    const s = window.studio;
    const gl = s.renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const lum = (i) => 0.2126 * px[i] + 0.7152 * px[i + 1] + 0.0722 * px[i + 2];
    let sum = 0, sq = 0;
    for (let i = 0; i < px.length; i += 4) { const l = lum(i); sum += l; sq += l * l; }
    const n = w * h;
    const box = s.characterBox();
    const half = (x0, x1) => {
      let t = 0, c = 0;
      for (let y = box.y0; y < box.y1; y++) for (let x = x0; x < x1; x++) {
        // readPixels rows run bottom-up.
        t += lum(((h - 1 - y) * w + x) * 4); c += 1;
      }
      return c ? t / c : 0;
    };
    const mid = Math.round((box.x0 + box.x1) / 2);
    return {
      mean: sum / n, sd: Math.sqrt(Math.max(0, sq / n - (sum / n) ** 2)),
      left: half(box.x0, mid), right: half(mid, box.x1), box,
      // A coarse thumbnail to compare frames: 16 x 16 cell means.
      cells: Array.from({ length: 256 }, (_, k) => {
        const cx = k % 16, cy = Math.floor(k / 16);
        let t = 0, c = 0;
        for (let y = Math.floor(cy * h / 16); y < Math.floor((cy + 1) * h / 16); y += 2)
          for (let x = Math.floor(cx * w / 16); x < Math.floor((cx + 1) * w / 16); x += 2) { t += lum((y * w + x) * 4); c++; }
        return t / c;
      }),
    };
  });
}

const change = (a, b) => a.cells.reduce((t, v, i) => t + Math.abs(v - b.cells[i]), 0) / a.cells.length;

// Waits until the page has no request in flight; an update that never settles (a hung
// re-fit or render) fails the test after a minute rather than hanging it.
async function idle(page, ms = 60000) {
  let timer;
  const late = new Promise((_, reject) => {
    timer = setTimeout(() => reject(new Error(`the studio did not settle within ${ms} ms`)), ms);
  });
  try {
    await Promise.race([page.evaluate(() => window.studio.waitIdle()), late]);
  } finally {
    clearTimeout(timer);
  }
}

// Issue 21, item 7: the rig's remarks show inline, counted with the plural right.
async function checkRemarks(page) {
  const warnings = await page.evaluate(() => window.studio.rig.warnings);
  assert.equal(await page.locator('#remarks').isVisible(), warnings.length > 0);
  if (warnings.length) {
    assert.equal(await page.locator('#remarks-title').textContent(),
      `${warnings.length} ${warnings.length === 1 ? 'remark' : 'remarks'}`);
    assert.deepEqual(await page.locator('#remarks-list li').allTextContents(), warnings);
  }
  return warnings;
}

// The dial PREFIX-dial shows θ (issue 19, item 4: one convention with the contact sheet):
// the arrow is turned by -θ, and runs from the light to the subject, its shaft's far end
// (the tail) towards θ (from the right, y up) near the rim, its head near the centre.
async function checkDial(page, prefix, theta) {
  assert.equal(await page.locator(`#${prefix}-arrow`).getAttribute('transform'), `rotate(${-theta})`,
    `the ${prefix} arrow turned to θ ${theta}`);
  const dial = await page.locator(`#${prefix}-dial`).boundingBox();
  const shaft = await page.locator(`#${prefix}-arrow line`).boundingBox();
  const head = await page.locator(`#${prefix}-arrow path`).boundingBox();
  assert.ok(shaft && head && shaft.width * shaft.height > 4, 'the arrow is drawn');
  const rad = (theta * Math.PI) / 180;
  // How far along θ a box's centre lies from the dial's centre, in dial radii.
  const along = (b) => ((b.x + b.width / 2 - (dial.x + dial.width / 2)) * Math.cos(rad)
    + ((dial.y + dial.height / 2) - (b.y + b.height / 2)) * Math.sin(rad)) / (dial.width / 2);
  const at = { shaft: along(shaft), head: along(head) };
  assert.ok(at.shaft > 0.3, `the arrow's tail lies towards θ ${theta}: ${JSON.stringify(at)}`);
  assert.ok(at.head > 0 && at.head < 0.3 && at.head < at.shaft,
    `the arrow's head lies near the centre, on θ ${theta}'s side: ${JSON.stringify(at)}`);
  return at;
}

async function applyArrival(page, doc) {
  const before = await page.evaluate(() => window.studio.pending?.sequence ?? -1);
  const answer = await send(doc);
  assert.match(answer, /^ok: /, `the live link answers ok: ${answer}`);
  await page.waitForFunction((b) => (window.studio.pending?.sequence ?? -1) > b, before, { timeout: 30000 });
  assert.equal(await page.locator('#arrival').isVisible(), true, 'the page says a document arrived');
  // Its summary shows before Apply: θ (as text and as the arrow's turn), the setup.
  const pending = await page.evaluate(() => window.studio.pending.first);
  assert.equal(await page.locator('#arr-theta').textContent(),
    `${pending.theta.toFixed(1)}° (confidence ${pending.confidence.toFixed(2)})`);
  assert.equal(await page.locator('#arr-setup').textContent(), pending.setupText);
  await checkDial(page, 'arr', pending.theta);
  await page.getByRole('button', { name: 'Apply', exact: true }).click();
  await page.waitForFunction(() => window.studio.pending === null);
  await idle(page);
}

// Issue 21, item 5: "snapshot of this view" at the long side `size`: the request carries
// the orbit camera as it is, and the download is a PNG at the view's aspect with that long
// side (the other side rounded).
async function viewSnapshot(page, size, name) {
  await page.locator('#snapshot-size').selectOption(size);
  const shown = await page.evaluate(() => {
    const c = document.getElementById('view');
    return { eye: window.studio.camera.position.toArray(), target: window.studio.controls.target.toArray(), w: c.clientWidth, h: c.clientHeight };
  });
  const sent = page.waitForRequest((r) => r.url().includes('/api/export/view.png'));
  const download = page.waitForEvent('download', { timeout: 120000 });
  await page.getByRole('button', { name: 'snapshot of this view' }).click();
  const body = JSON.parse((await sent).postData());
  assert.deepEqual([body.view.eye, body.view.target], [shown.eye, shown.target], 'the snapshot asks for the view\'s camera');
  assert.equal(body.view.size, Number(size));
  assert.ok(Math.abs(body.view.aspect - shown.w / shown.h) < 1e-9, `the view's aspect: ${body.view.aspect} for ${shown.w}x${shown.h}`);
  const file = path.join(outDir, name);
  await (await download).saveAs(file);
  const png = fs.readFileSync(file);
  assert.equal(png.subarray(1, 4).toString('latin1'), 'PNG', 'the download is a PNG');
  const width = png.readUInt32BE(16), height = png.readUInt32BE(20);
  const long = Number(size);
  const want = shown.w >= shown.h ? [long, Math.round((long * shown.h) / shown.w)] : [Math.round((long * shown.w) / shown.h), long];
  assert.ok(Math.max(width, height) === long && Math.abs(width - want[0]) <= 1 && Math.abs(height - want[1]) <= 1,
    `a ${width}x${height} snapshot of a ${shown.w}x${shown.h} view at ${size} px (expected ${want.join('x')})`);
  return { file, width, height, view: [shown.w, shown.h], eye: shown.eye };
}

const browser = await launch();
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 }, acceptDownloads: true });
  const errors = failOnPageErrors(page);
  const t0 = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.studio && window.studio.rig, null, { timeout: 60000 });
  await idle(page);
  report.firstViewMs = Date.now() - t0;

  const base = JSON.parse(fs.readFileSync(stillJson, 'utf8'));
  const at0 = () => at(0);
  function at(theta) {
    const d = structuredClone(base);
    // The paper's θ drives the rig only where no light was read on the subject: drop it.
    for (const a of d.analyses) { a.direction.theta = theta; a.direction.beta = 0.8; a.direction.dominant = true; delete a.light; }
    return JSON.stringify(d);
  }
  // 1. The view is drawn: not blank, with light on the character.
  const first = await measure(page);
  assert.ok(first.sd > 8, `the view has structure (sd ${first.sd})`);
  assert.ok(first.mean > 10 && first.mean < 245, `the view is neither black nor white (mean ${first.mean})`);
  assert.ok(first.box.x1 - first.box.x0 > 20, 'the character is on screen');
  await page.screenshot({ path: path.join(outDir, 'studio-bundled.png') });
  // Before Apply, an arrival is only announced: the view stays as it was.
  const before = await measure(page);
  await send(at0());
  await page.waitForFunction(() => window.studio.pending !== null, null, { timeout: 30000 });
  await page.screenshot({ path: path.join(outDir, 'studio-arrival.png') });
  assert.ok(change(before, await measure(page)) < 0.05, 'an arrival is not applied before Apply');

  // 2. θ 0 over the live link, Apply: the view changes. Then θ 180.
  await applyArrival(page, at0());
  const right = await measure(page);
  report.applyChange = change(first, right);
  assert.ok(report.applyChange > 1, `Apply changes the view (mean cell change ${report.applyChange})`);
  assert.match(await page.locator('#sum-theta').textContent(), /^0\.0° \(confidence \d\.\d\d\)$/);
  await page.screenshot({ path: path.join(outDir, 'studio-theta0-three-point.png') });
  await applyArrival(page, at(180));
  const left = await measure(page);
  report.theta0 = { left: right.left, right: right.right };
  report.theta180 = { left: left.left, right: left.right };
  // Light from the right leaves the character's right (on screen) brighter than light
  // from the left does, and the other way round.
  assert.ok(right.right - right.left > left.right - left.left + 5,
    `θ 0 lights the right side more than θ 180: ${JSON.stringify(report.theta0)} vs ${JSON.stringify(report.theta180)}`);
  assert.ok(right.right > left.right, 'the right half is brighter under θ 0');
  assert.ok(left.left > right.left, 'the left half is brighter under θ 180');

  // 3. Sliders: the view follows each move, within the budget. A move shows the server's
  // draft first, and the whole fit once the slider rests.
  const moves = [];
  let previous = left;
  for (const v of ['40', '80', '120', '160', '200', '240', '280', '320']) {
    const drafts = await page.evaluate(() => window.studio.drafts ?? 0);
    await page.locator('#theta').fill(v);
    await idle(page);
    const now = await measure(page);
    const shown = await page.evaluate(() => ({ draft: window.studio.rig.draft, drafts: window.studio.drafts ?? 0, draftMs: window.studio.lastDraftMs }));
    assert.equal(shown.draft, false, `θ ${v}: the slider rests and the whole fit replaces the draft`);
    assert.equal(shown.drafts, drafts + 1, `θ ${v}: the move showed one draft first`);
    moves.push({ theta: v, change: change(previous, now), ms: await page.evaluate(() => window.studio.lastUpdateMs), draftMs: shown.draftMs, server: await page.evaluate(() => window.studio.lastServerMs) });
    previous = now;
  }
  for (const m of moves) assert.ok(m.change > 0.2, `the view follows θ ${m.theta} (change ${m.change})`);
  await page.locator('#ratio').fill('6');
  await idle(page);
  const hard = await measure(page);
  assert.ok(change(previous, hard) > 0.2, 'the view follows the ratio');
  const rig = await page.evaluate(() => window.studio.rig);
  assert.equal(rig.setup, 'three-point 6.00:1');
  const ms = moves.map((m) => m.ms).sort((a, b) => a - b);
  const draftMs = moves.map((m) => m.draftMs).sort((a, b) => a - b);
  report.sliderMs = { median: ms[Math.floor(ms.length / 2)], max: ms[ms.length - 1], server: moves.map((m) => m.server),
    draftMedian: draftMs[Math.floor(draftMs.length / 2)], draftMax: draftMs[draftMs.length - 1] };

  // 4. Both setups, for the eye.
  await page.locator('#setup-three').check();
  await idle(page);
  await page.screenshot({ path: path.join(outDir, 'studio-three-point.png') });
  await page.locator('#setup-cross').check();
  await idle(page);
  const cross = await page.evaluate(() => window.studio.rig);
  assert.equal(cross.setup, 'cross keys');
  assert.ok(cross.lights.filter((l) => l.role === 'cross_key').length >= 2, 'cross keys have two keys');
  assert.equal(await page.locator('#ratio').isDisabled(), true, 'no ratio for cross keys');
  await page.screenshot({ path: path.join(outDir, 'studio-cross-keys.png') });

  // 5. Colours and alternatives re-rig too.
  await page.locator('#setup-three').check();
  await idle(page);
  const beforeColour = await measure(page);
  await page.locator('#key-colour').fill('#ff2000');
  await idle(page);
  const red = await page.evaluate(() => window.studio.rig.lights.find((l) => l.role === 'key').colour);
  assert.equal(red, '#ff2000');
  assert.ok(change(beforeColour, await measure(page)) > 0.2, 'the view follows the key colour');
  const options = await page.locator('#alternative option').count();
  assert.ok(options >= 2, `a still offers alternatives (${options})`);
  await page.locator('#alternative').selectOption('1');
  await idle(page);
  assert.equal(await page.evaluate(() => window.studio.rig.alternative), 1);
  // The setup control follows the alternative shown, and the fit's residuals are shown.
  const shownSetup = await page.evaluate(() => window.studio.rig.setup);
  assert.equal(await page.locator('#setup-cross').isChecked(), shownSetup.startsWith('cross'),
    `the setup control follows alternative 1 (${shownSetup})`);
  const fitText = await page.locator('#fit-info').textContent();
  assert.ok(/^fit: .*exposure x/.test(fitText), `the fit's line is shown: ${fitText}`);

  // 5b. Issue 19, item 4: an analysis whose entropy lies in the setup selector's band gets
  // alternatives of both setups; picking one of the other setup sets the setup control
  // (and a three-point one's ratio the ratio control), and picking back sets it back.
  const near = structuredClone(base);
  for (const a of near.analyses) { a.direction.theta = 40; a.direction.dominant = true; a.entropy = 0.62; delete a.light; }
  await applyArrival(page, JSON.stringify(near));
  const offered = await page.evaluate(() => window.studio.rig.alternatives.map((a) => a.setup));
  const setupOf = async () => ({
    cross: await page.locator('#setup-cross').isChecked(),
    three: await page.locator('#setup-three').isChecked(),
    ratio: await page.locator('#ratio-out').textContent(),
  });
  const shows = (setup) => setup.startsWith('cross')
    ? { cross: true, three: false, ratio: '–' }
    : { cross: false, three: true, ratio: setup.replace('three-point ', '') };
  const firstSetup = offered[0];
  const other = offered.findIndex((x) => x.startsWith('cross') !== firstSetup.startsWith('cross'));
  assert.ok(other > 0, `the alternatives offer both setups: ${offered}`);
  assert.deepEqual(await setupOf(), shows(firstSetup), `the setup control shows alternative 1 (${firstSetup})`);
  await page.locator('#alternative').selectOption(String(other));
  await idle(page);
  assert.equal(await page.evaluate(() => window.studio.rig.setup), offered[other]);
  assert.deepEqual(await setupOf(), shows(offered[other]), `picking alternative ${other + 1} (${offered[other]}) sets the setup control`);
  await page.screenshot({ path: path.join(outDir, 'studio-alternative-other-setup.png') });
  await page.locator('#alternative').selectOption('0');
  await idle(page);
  assert.deepEqual(await setupOf(), shows(firstSetup), `picking alternative 1 (${firstSetup}) sets it back`);
  report.alternativeSetups = offered;

  // 6. Camera: orbit, then reset to the scene's camera.
  const home = await page.evaluate(() => window.studio.camera.position.toArray());
  const box = await page.locator('#view').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 150, box.y + box.height / 2, { steps: 5 });
  await page.mouse.up();
  const moved = await page.evaluate(() => window.studio.camera.position.toArray());
  assert.ok(Math.hypot(...moved.map((v, i) => v - home[i])) > 0.1, 'dragging orbits the camera');
  await page.getByRole('button', { name: 'Reset camera' }).click();
  const back = await page.evaluate(() => window.studio.camera.position.toArray());
  assert.ok(Math.hypot(...back.map((v, i) => v - home[i])) < 1e-6, 'Reset camera returns to the scene camera');
  // Issue 21, item 4: an orbit of about 84° (OrbitControls turns 2π per view height) and
  // a zoom out keep the camera inside the scene, and the page says so and offers Reset.
  const inside = () => page.evaluate(() => window.studio.bounds()?.containsPoint(window.studio.camera.position));
  assert.equal(await inside(), true, 'the scene camera is inside the bounds');
  report.orbit = [];
  for (const turn of [84, 84, 84]) {
    await page.mouse.move(box.x + box.width / 2 - 100, box.y + box.height / 2);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width / 2 - 100 + (turn / 360) * box.height, box.y + box.height / 2, { steps: 8 });
    await page.mouse.up();
    await page.mouse.wheel(0, 600);
    await idle(page);
    const m = await measure(page);
    report.orbit.push({ position: await page.evaluate(() => window.studio.camera.position.toArray()), mean: m.mean });
    assert.equal(await inside(), true, `the orbit stays inside the scene: ${JSON.stringify(report.orbit)}`);
    // Inside the room, the view is never black (behind a wall it would be).
    assert.ok(m.mean > 0.5, `the orbit's view is not black: ${JSON.stringify(report.orbit)}`);
  }
  assert.equal(await page.locator('#bounds-hint').isVisible(), true, 'the page says the view stopped at the walls');
  await page.screenshot({ path: path.join(outDir, 'studio-orbit-bounds.png') });
  await page.getByRole('button', { name: 'Reset view' }).click();
  const reset = await page.evaluate(() => window.studio.camera.position.toArray());
  assert.ok(Math.hypot(...reset.map((v, i) => v - home[i])) < 1e-6, 'Reset view returns to the scene camera');
  assert.equal(await page.locator('#bounds-hint').isVisible(), false, 'the hint goes with Reset');

  // 7. Exports: the rig as glTF, downloaded.
  const download = page.waitForEvent('download');
  await page.getByRole('button', { name: 'glTF', exact: true }).click();
  const file = path.join(outDir, 'studio-export.gltf');
  await (await download).saveAs(file);
  const exported = JSON.parse(fs.readFileSync(file, 'utf8'));
  assert.equal(exported.asset.version, '2.0');
  report.exported = file;

  // 7b. Issue 21, item 5: after an orbit, a snapshot of this view at 1920 px.
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 20, { steps: 5 });
  await page.mouse.up();
  await idle(page);
  const orbited = await page.evaluate(() => window.studio.camera.position.toArray());
  assert.ok(Math.hypot(...orbited.map((v, i) => v - home[i])) > 0.1, 'the view is orbited away from the scene camera');
  report.viewSnapshot = await viewSnapshot(page, '1920', 'studio-view-1920.png');
  await page.screenshot({ path: path.join(outDir, 'studio-view-orbited.png') });
  await page.getByRole('button', { name: 'Reset camera' }).click();

  // 8. A track: Apply, play, pause, scrub; the clip's frame beside the view.
  await applyArrival(page, fs.readFileSync(trackJson));
  assert.equal(await page.locator('#track').isVisible(), true, 'the track controls show');
  assert.equal(await page.locator('#clip-panel').isVisible(), true, 'the clip shows beside the view');
  const track = await page.evaluate(() => window.studio.applied);
  await page.getByRole('button', { name: 'Play' }).click();
  const startFrame = await measure(page);
  await page.waitForFunction((end) => window.studio.request.time >= end - 1e-6, track.end, { timeout: 30000 });
  await idle(page);
  assert.equal(await page.locator('#play').textContent(), 'Play', 'playback stops at the end');
  const endFrame = await measure(page);
  // Issue 19, item 4: the summary follows the time shown, here the track's end.
  const analyses = JSON.parse(fs.readFileSync(trackJson, 'utf8')).analyses.filter((a) => a.timing);
  const holding = (t) => analyses.filter((a) => a.timing.time <= t + 1e-9).pop() ?? analyses[0];
  async function checkSummaryAt(t) {
    const a = holding(t);
    const text = await page.locator('#sum-theta').textContent();
    assert.ok(text.startsWith(`${a.direction.theta.toFixed(1)}°`) && text.includes(`confidence ${a.direction.confidence.toFixed(2)}`),
      `the summary at ${t} s shows the analysis at ${a.timing.time} s (θ ${a.direction.theta}): ${text}`);
    assert.ok((await page.locator('#sum-source').textContent()).endsWith(`this one at ${a.timing.time.toFixed(2)} s)`));
    assert.equal(await page.locator('#sum-beta').textContent(), a.direction.beta.toFixed(2));
    return { t, at: a.timing.time, theta: a.direction.theta, text, dial: await checkDial(page, 'sum', a.direction.theta) };
  }
  report.summaryAt = [await checkSummaryAt(track.end)];
  report.trackChange = change(startFrame, endFrame);
  assert.ok(report.trackChange > 0.2, `the lights move along the track (${report.trackChange})`);
  await page.waitForFunction(() => document.getElementById('clip').naturalWidth > 0);
  const clipAtEnd = await page.evaluate(() => document.getElementById('clip').src);
  await page.locator('#scrub').fill(String(track.start));
  await idle(page);
  assert.ok(Math.abs(await page.evaluate(() => window.studio.request.time) - track.start) < 1e-6, 'scrubbing sets the time');
  await page.waitForFunction((s) => document.getElementById('clip').src !== s && document.getElementById('clip').complete, clipAtEnd);
  const scrubbed = await measure(page);
  assert.ok(change(endFrame, scrubbed) > 0.2, 'scrubbing back moves the lights back');
  await page.screenshot({ path: path.join(outDir, 'studio-track.png') });
  // A track's rig has a remark (no alternatives for a track): it shows inline.
  report.trackRemarks = await checkRemarks(page);
  assert.ok(report.trackRemarks.length > 0, 'a track\'s rig has a remark to show');
  await page.locator('#remarks').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(outDir, 'studio-remarks.png') });
  // Scrubbed to two times between analyses: the summary and its dial show the analysis
  // before each (not the first one, and not each other's).
  for (const k of [Math.floor(analyses.length / 3), analyses.length - 2]) {
    await page.locator('#scrub').fill(String((analyses[k].timing.time + analyses[k + 1].timing.time) / 2));
    await idle(page);
    report.summaryAt.push(await checkSummaryAt(await page.evaluate(() => window.studio.request.time)));
  }
  const thetas = report.summaryAt.slice(1).map((r) => r.theta);
  for (const theta of thetas) {
    assert.ok(Math.abs(theta - analyses[0].direction.theta) > 10, `a time whose θ is not the first's: ${thetas}`);
  }
  assert.ok(Math.abs(thetas[0] - thetas[1]) > 10, `two times with different θ: ${thetas}`);
  await page.locator('#summary').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(outDir, 'studio-track-summary.png') });

  // 9. A still dropped in (the file input is the keyboard's way to the same code): the
  // stencil shows, the threshold slider re-analyses, Apply lights the scene from it.
  await page.locator('#still-file').setInputFiles(stillPng);
  await page.waitForFunction(() => window.studio.pending && window.studio.pending.origin.startsWith('still'), null, { timeout: 30000 });
  const stencil1 = await page.locator('#stencil').getAttribute('src');
  assert.ok(stencil1.startsWith('data:image/png;base64,'), 'the stencil shows');
  const auto = await page.evaluate(() => window.studio.pending.first.threshold);
  const raised = String(Math.min(250, auto + 60));
  const pendingBefore = await page.evaluate(() => window.studio.pending.sequence);
  await page.locator('#threshold').fill(raised);
  await page.waitForFunction((b) => window.studio.pending.sequence > b && window.studio.pending.first.threshold === Number(document.getElementById('threshold').value), pendingBefore);
  const stencil2 = await page.locator('#stencil').getAttribute('src');
  assert.notEqual(stencil2, stencil1, 'a new threshold gives a new stencil');
  await page.screenshot({ path: path.join(outDir, 'studio-still.png') });
  await page.getByRole('button', { name: 'Apply', exact: true }).click();
  await idle(page);
  assert.equal(await page.evaluate(() => window.studio.applied.first.threshold), Number(raised));

  // 10. Issue 21, item 7: the panel says what its numbers mean.
  const cut = await page.evaluate(() => window.studio.applied.first.minConfidence);
  assert.equal(typeof cut, 'number', 'the document carries the analyser\'s confidence cut-off');
  function confident(confidence) {
    const d = structuredClone(base);
    // The sender claims a dominant direction: the page judges by the cut-off itself.
    for (const a of d.analyses) { a.direction.theta = 30; a.direction.confidence = confidence; a.direction.dominant = true; delete a.light; }
    return JSON.stringify(d);
  }
  async function arrive(doc) {
    const b = await page.evaluate(() => window.studio.pending?.sequence ?? -1);
    assert.match(await send(doc), /^ok: /);
    await page.waitForFunction((x) => (window.studio.pending?.sequence ?? -1) > x, b, { timeout: 30000 });
  }
  // Above the weak bar: the direction with its confidence, as the contact sheet prints it.
  const bar = await page.evaluate(() => window.studio.applied.first.weakConfidence);
  assert.ok(bar > cut, `the weak bar ${bar} lies above the cut-off ${cut}`);
  const fair = Number((bar * 1.6).toFixed(2));
  await arrive(confident(fair));
  assert.equal(await page.locator('#arr-theta').textContent(), `30.0° (confidence ${fair.toFixed(2)})`);
  assert.equal(await page.locator('#arr-dial').getAttribute('class'), 'theta-dial');
  // Between the cut-off and the bar (0.08, the example): a weak direction, uncertain.
  const faint = Number(((cut + bar) / 2).toFixed(3));
  await arrive(confident(faint));
  assert.equal(await page.locator('#arr-theta').textContent(),
    `30.0° uncertain: a weak direction (confidence ${faint.toFixed(2)}, under ${bar})`);
  assert.match(await page.locator('#arr-dial').getAttribute('class'), /\buncertain\b/);
  // Below it: marked uncertain in words, the arrow dimmed; after Apply too.
  const weak = Number((cut / 2).toFixed(3));
  await arrive(confident(weak));
  assert.equal(await page.locator('#arr-theta').textContent(),
    `30.0° uncertain: no dominant light (confidence ${weak.toFixed(2)}, under ${cut})`);
  assert.match(await page.locator('#arr-dial').getAttribute('class'), /\buncertain\b/);
  await page.getByRole('button', { name: 'Apply', exact: true }).click();
  await page.waitForFunction(() => window.studio.pending === null);
  await idle(page);
  assert.match(await page.locator('#sum-theta').textContent(), /uncertain: no dominant light/);
  assert.match(await page.locator('#sum-dial').getAttribute('class'), /\buncertain\b/);
  await checkRemarks(page);
  // One unit for levels, each figure labelled: what arrives at the character, the target.
  const info = await page.locator('#rig-info').textContent();
  const target = await page.evaluate(() => window.studio.rig.keyTargetLux);
  assert.match(info, /^at the character: /, info);
  assert.ok(info.endsWith(`; key target ${Math.round(target).toLocaleString('en-US')} lx (100 fc)`), info);
  assert.ok(!/lux/.test(await page.locator('#panel').textContent()), 'levels are written one way (lx)');
  await page.locator('#rig-info').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(outDir, 'studio-numbers.png') });
  await page.locator('#panel').evaluate((e) => { e.scrollTop = 0; });
  await page.screenshot({ path: path.join(outDir, 'studio-numbers-top.png') });

  // 11. Issue 21, item 6: the layout at 1280, 800 and 390 wide. On narrow screens the view
  // spans the page at a usable height, the controls lie below it, and nothing scrolls
  // sideways; the view is drawn at each size, and a snapshot of it at 390 wide has the
  // narrow view's aspect.
  await page.getByRole('button', { name: 'Reset camera' }).click();
  report.layout = {};
  for (const [width, height] of [[1280, 720], [800, 900], [390, 844]]) {
    await page.setViewportSize({ width, height });
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await page.evaluate(() => { window.scrollTo(0, 0); document.getElementById('panel').scrollTop = 0; });
    const m = await page.evaluate(() => {
      const v = document.getElementById('view').getBoundingClientRect();
      const p = document.getElementById('panel').getBoundingClientRect();
      return {
        innerWidth: window.innerWidth, scrollWidth: document.documentElement.scrollWidth,
        view: { left: v.left, top: v.top, width: v.width, height: v.height, bottom: v.bottom },
        panel: { left: p.left, top: p.top, width: p.width },
      };
    });
    const drawn = await measure(page);
    m.sd = drawn.sd;
    report.layout[width] = m;
    await page.screenshot({ path: path.join(outDir, `studio-layout-${width}.png`), fullPage: width < 1000 });
    const at = `at ${width}x${height}: ${JSON.stringify(m)}`;
    assert.ok(m.scrollWidth <= m.innerWidth, `no sideways scrolling ${at}`);
    assert.ok(drawn.sd > 8, `the view is drawn ${at}`);
    if (width < 1000) {
      assert.ok(m.view.width >= 0.9 * m.innerWidth, `the view spans the page ${at}`);
      assert.ok(m.view.height >= 200, `the view has a usable height ${at}`);
      assert.ok(m.panel.top >= m.view.bottom - 1, `the controls lie below the view ${at}`);
    } else {
      assert.ok(m.panel.left >= m.view.left + m.view.width - 1, `the controls lie beside the view ${at}`);
    }
  }
  report.narrowSnapshot = await viewSnapshot(page, '960', 'studio-view-390.png');

  errors.check();
  console.log(JSON.stringify(report));
} finally {
  await browser.close();
}
