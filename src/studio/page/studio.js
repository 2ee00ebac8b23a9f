// The studio page (docs/studio.md): the scene in three.js with the rig's lights, the
// lighting that arrives over the live link (applied with Apply, as in the paper), tweaks
// that re-rig on the server, track playback, still analysis and exports.
//
// Every rig comes from the server (POST /api/rig): the page never places a light itself.
// The rig arrives as the small glTF `elum rig --lights-only` writes, and is loaded with
// three.js's GLTFLoader, so the page shows exactly what a user's own three.js viewer shows
// of the exported file, at the exposure hint the file carries.
import * as THREE from 'three';
import { GLTFLoader } from '/vendor/three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from '/vendor/three/examples/jsm/controls/OrbitControls.js';

const $ = (id) => document.getElementById(id);

// A studio started with a token (--public, --token) prints the page's URL with
// ?token=…; every API request carries it on (as ?token=, which works for <img> and
// GLTFLoader too).
const token = new URLSearchParams(window.location.search).get('token');
const api = (path) => (token ? `${path}${path.includes('?') ? '&' : '?'}token=${encodeURIComponent(token)}` : path);
const canvas = $('view');
const loader = new GLTFLoader();

// ---------------------------------------------------------------------------------------
// The 3D view
// ---------------------------------------------------------------------------------------

const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 1.5));
renderer.outputColorSpace = THREE.SRGBColorSpace;
renderer.toneMapping = THREE.ACESFilmicToneMapping;
// docs/rig.md, "Physical levels": candela and lux at real levels need 1/683 in three.js.
renderer.toneMappingExposure = 1 / 683;
renderer.shadowMap.enabled = true;
renderer.shadowMap.type = THREE.PCFShadowMap;

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x050505);
const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 200);
const controls = new OrbitControls(camera, canvas);
controls.enableDamping = false;
controls.screenSpacePanning = true;
controls.addEventListener('change', () => {
  keepInside();
  requestRender();
});

let sceneCamera = null; // { position, quaternion, fov, target } from the scene's glTF
let character = null; // { min, max } in scene coordinates, from /api/status
let rigGroup = null;
// Where the orbit may take the camera: the scene's meshes' box, a little inside (the
// room's walls), grown to hold the scene camera. Outside it the view would go black.
let bounds = null;

const studio = {
  renderer, scene, camera, controls,
  renders: 0,
  lastUpdateMs: null, // from a change of a control to the frame that shows its rig
  lastServerMs: null, // what the server spent on that rig
  applied: null, // the applied document's description
  pending: null, // a document waiting for Apply
  request: { document: 0, alternative: 0, time: null, tweaks: {} },
  rig: null, // the last rig answer (without its glTF)
  errors: [],
  characterBox,
  waitIdle,
  view: currentView,
  bounds: () => bounds,
};
window.studio = studio;

let renderQueued = false;
function requestRender() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => {
    renderQueued = false;
    renderNow();
  });
}

function renderNow() {
  resize();
  renderer.render(scene, camera);
  studio.renders += 1;
}

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  const size = renderer.getSize(new THREE.Vector2());
  if (w > 0 && h > 0 && (size.x !== w || size.y !== h)) {
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
}
window.addEventListener('resize', () => requestRender());

// The view as a snapshot of it asks for it (docs/studio.md, "Export"): the orbit camera in
// the scene's frame (metres, glTF's right-handed Y up, which the page shows as it is), its
// vertical field of view in degrees, the view's aspect, and the long side chosen.
function currentView() {
  resize();
  const w = canvas.clientWidth, h = canvas.clientHeight;
  return {
    eye: camera.position.toArray(),
    target: controls.target.toArray(),
    up: camera.up.toArray(),
    fov: camera.fov,
    aspect: w > 0 && h > 0 ? w / h : camera.aspect,
    size: Number($('snapshot-size').value),
  };
}

function enableShadows(root) {
  root.traverse((o) => {
    if (o.isMesh) {
      o.castShadow = true;
      o.receiveShadow = true;
    }
    if (o.isLight && o.shadow) {
      o.castShadow = true;
      o.shadow.mapSize.set(1024, 1024);
      o.shadow.bias = -0.004;
      o.shadow.normalBias = 0.06;
      if (o.shadow.camera) {
        o.shadow.camera.near = 0.05;
        o.shadow.camera.far = 60;
      }
    }
  });
}

// The character's box on the canvas, in drawing-buffer pixels (y down).
function characterBox() {
  if (!character) return null;
  const [x0, y0, z0] = character.min, [x1, y1, z1] = character.max;
  const w = renderer.domElement.width, h = renderer.domElement.height;
  let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
  for (const x of [x0, x1]) for (const y of [y0, y1]) for (const z of [z0, z1]) {
    const p = new THREE.Vector3(x, y, z).project(camera);
    const sx = (p.x + 1) / 2 * w, sy = (1 - p.y) / 2 * h;
    minX = Math.min(minX, sx); maxX = Math.max(maxX, sx);
    minY = Math.min(minY, sy); maxY = Math.max(maxY, sy);
  }
  const clamp = (v, hi) => Math.max(0, Math.min(hi, Math.round(v)));
  return { x0: clamp(minX, w), y0: clamp(minY, h), x1: clamp(maxX, w), y1: clamp(maxY, h), width: w, height: h };
}

// Keeps the camera (and the point it orbits) inside `bounds`; when it had to, says so
// over the view and offers Reset view.
let keeping = false;
function keepInside() {
  if (!bounds || keeping) return;
  const outside = !bounds.containsPoint(camera.position) || !bounds.containsPoint(controls.target);
  if (!outside) return;
  // Clamped 1 mm inside, so that the controls' update (which rebuilds the position from
  // the target and an offset) cannot round it back out.
  const inner = bounds.clone().expandByScalar(-1e-3);
  inner.clampPoint(camera.position, camera.position);
  inner.clampPoint(controls.target, controls.target);
  keeping = true;
  controls.update();
  keeping = false;
  $('bounds-hint').hidden = false;
}

function resetCamera() {
  $('bounds-hint').hidden = true;
  if (sceneCamera) {
    camera.position.copy(sceneCamera.position);
    camera.quaternion.copy(sceneCamera.quaternion);
    camera.fov = sceneCamera.fov;
    camera.updateProjectionMatrix();
    controls.target.copy(sceneCamera.target);
  } else {
    camera.position.set(0, 1.5, 5);
    controls.target.set(0, 1, 0);
  }
  controls.update();
  requestRender();
}

async function loadScene() {
  const status = await getJson(api('/api/status'));
  character = status.character;
  $('scene-name').textContent = status.scene;
  const gltf = await loader.loadAsync(api('/api/scene.glb'));
  scene.add(gltf.scene);
  enableShadows(gltf.scene);
  gltf.scene.updateMatrixWorld(true);
  const cam = gltf.cameras && gltf.cameras[0];
  if (cam) {
    const position = cam.getWorldPosition(new THREE.Vector3());
    const quaternion = cam.getWorldQuaternion(new THREE.Quaternion());
    const forward = new THREE.Vector3(0, 0, -1).applyQuaternion(quaternion);
    let distance = 5;
    if (character) {
      const centre = new THREE.Vector3(...character.min).add(new THREE.Vector3(...character.max)).multiplyScalar(0.5);
      distance = Math.max(0.1, centre.distanceTo(position));
    }
    sceneCamera = {
      position, quaternion, fov: cam.isPerspectiveCamera ? cam.fov : 45,
      target: position.clone().addScaledVector(forward, distance),
    };
  }
  const box = new THREE.Box3().setFromObject(gltf.scene);
  if (!box.isEmpty()) {
    const size = box.getSize(new THREE.Vector3());
    box.expandByScalar(-Math.min(0.15, Math.min(size.x, size.y, size.z) / 10));
    if (sceneCamera) box.expandByPoint(sceneCamera.position).expandByPoint(sceneCamera.target);
    bounds = box;
  }
  resetCamera();
  return status;
}

// ---------------------------------------------------------------------------------------
// Talking to the server
// ---------------------------------------------------------------------------------------

async function getJson(url, init) {
  const r = await fetch(url, init);
  const text = await r.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch { body = { error: text }; }
  if (!r.ok) throw new Error((body && body.error) || `${url}: HTTP ${r.status}`);
  return body;
}

function say(text, isError = false) {
  const s = $('status');
  s.textContent = text;
  s.style.color = isError ? '#f66' : '';
}

// One rig request in flight at a time; changes meanwhile are sent once it returns, with the
// latest state (a slider dragged fast sends what it ends on, not every step).
let inFlight = null;
let again = false;
let changedAt = null;
let idleWaiters = [];

function rigNow(changeTime = performance.now()) {
  if (changedAt === null) changedAt = changeTime;
  if (inFlight) { again = true; return inFlight; }
  inFlight = sendRig().finally(() => {
    inFlight = null;
    if (again) { again = false; rigNow(); } else {
      const waiters = idleWaiters; idleWaiters = [];
      requestAnimationFrame(() => waiters.forEach((w) => w()));
    }
  });
  return inFlight;
}

function waitIdle() {
  if (!inFlight && !again) return new Promise((r) => requestAnimationFrame(() => r()));
  return new Promise((r) => idleWaiters.push(r));
}

async function sendRig() {
  const started = changedAt ?? performance.now();
  changedAt = null;
  const body = JSON.stringify(studio.request);
  let answer;
  try {
    answer = await getJson(api('/api/rig'), { method: 'POST', headers: { 'content-type': 'application/json' }, body });
  } catch (e) {
    say(`rig: ${e.message}`, true);
    return;
  }
  const group = await new Promise((resolve, reject) =>
    loader.parse(JSON.stringify(answer.gltf), '', (g) => resolve(g.scene), reject));
  const hint = answer.gltf.asset?.extras?.exposure?.threejs?.toneMappingExposure;
  if (typeof hint === 'number' && hint > 0) renderer.toneMappingExposure = hint;
  // The lights-only glTF carries the scene's cameras too; only its lights are wanted.
  const cameras = [];
  group.traverse((o) => { if (o.isCamera) cameras.push(o); });
  for (const c of cameras) c.removeFromParent();
  const lights = group;
  lights.name = 'elumination_rig';
  if (rigGroup) {
    scene.remove(rigGroup);
    rigGroup.traverse((o) => { if (o.isLight && o.shadow && o.shadow.map) o.shadow.map.dispose(); });
  }
  rigGroup = lights;
  enableShadows(rigGroup);
  scene.add(rigGroup);
  delete answer.gltf;
  studio.rig = answer;
  studio.lastServerMs = answer.ms;
  showRig(answer);
  // A track's summary follows the time shown: the analysis at or before it.
  const doc = studio.applied;
  if (doc?.timed && answer.document === doc.sequence && answer.analysis) showSummary(doc, 'sum', answer.analysis);
  renderNow();
  studio.lastUpdateMs = performance.now() - started;
  if (answer.draft) {
    studio.drafts = (studio.drafts ?? 0) + 1;
    studio.lastDraftMs = studio.lastUpdateMs;
  }
  const draft = answer.draft ? 'draft · ' : '';
  say(`rig: ${draft}${answer.setup ?? ''} · ${answer.lights.length} lights · ${studio.lastUpdateMs.toFixed(0)} ms`);
}

// ---------------------------------------------------------------------------------------
// Documents: the applied one, the pending one, Apply
// ---------------------------------------------------------------------------------------

// A document's summary into the elements named PREFIX-…: θ as an arrow on a dial (the
// arrow runs from the light to the subject: its tail on the rim at θ, its head at the
// centre; θ counter-clockwise from the image's right), β, the setup and the hues. `f` is
// the analysis shown: the document's first, or a track's at the time shown (the rig
// answer's `analysis`).
function showSummary(doc, prefix = 'sum', f = doc.first || {}) {
  const set = (id, text) => { const e = $(`${prefix}-${id}`); if (e) e.textContent = text; };
  const at = doc.timed && Number.isFinite(f.time) ? `; this one at ${f.time.toFixed(2)} s` : '';
  set('source', `${doc.source ?? ''}${doc.timed ? ` (track, ${doc.analyses} analyses${at})` : ''}`);
  // θ with its confidence, as the contact sheet prints it; below the analyser's cut-off
  // (the answer's minConfidence, the sheet's) it is marked uncertain and the arrow dimmed.
  // Between the cut-off and the answer's weakConfidence it is a weak direction, uncertain too.
  const c = f.confidence;
  const none = f.dominant === false || (Number.isFinite(c) && Number.isFinite(f.minConfidence) && c < f.minConfidence);
  const weak = !none && Number.isFinite(c) && Number.isFinite(f.weakConfidence) && c < f.weakConfidence;
  const uncertain = none || weak;
  const confidence = Number.isFinite(c) ? `confidence ${c.toFixed(2)}` : '';
  const bar = none ? f.minConfidence : f.weakConfidence;
  const under = uncertain && Number.isFinite(bar) ? `, under ${bar}` : '';
  const what = none ? ' uncertain: no dominant light' : weak ? ' uncertain: a weak direction' : '';
  set('theta', `${f.theta?.toFixed(1)}°${what}` + (confidence || under ? ` (${confidence}${under})` : ''));
  $(`${prefix}-theta`)?.classList.toggle('uncertain', uncertain);
  $(`${prefix}-dial`)?.classList.toggle('uncertain', uncertain);
  set('beta', f.beta?.toFixed(2) ?? '');
  set('setup', f.setupText ?? '');
  const hues = $(`${prefix}-hues`);
  hues.replaceChildren();
  for (const h of f.hues || []) {
    const s = document.createElement('span');
    s.className = 'swatch';
    s.style.background = `hsl(${h.degrees}, 80%, 50%)`;
    s.title = `${h.degrees.toFixed(0)}°, ${(h.weight * 100).toFixed(0)} %`;
    hues.append(s);
  }
  if (!(f.hues || []).length) hues.textContent = 'none';
  pointArrow(prefix, f.theta ?? 0);
}

// Both dials from the one drawing in <template id="dial"> (inside an <svg> there, so that
// it is parsed as SVG: self-closed elements stay siblings).
for (const svg of document.querySelectorAll('svg.theta-dial')) {
  svg.setAttribute('viewBox', '-50 -50 100 100');
  svg.replaceChildren(...$('dial').content.firstElementChild.cloneNode(true).childNodes);
  svg.querySelector('.arrow').id = svg.id.replace('-dial', '-arrow');
}

function pointArrow(prefix, theta) {
  $(`${prefix}-arrow`).setAttribute('transform', `rotate(${-theta})`);
  $(`${prefix}-dial`).setAttribute('aria-label', `light from θ ${Number(theta).toFixed(0)}°`);
}

function showPending(doc) {
  studio.pending = doc;
  $('arrival').hidden = false;
  $('arrival-title').textContent = doc.origin === 'link' ? 'New lighting arrived' : 'Analysed still';
  $('arrival-summary').textContent = `#${doc.sequence} ${doc.source ?? ''}: ${doc.summary}`;
  showSummary(doc, 'arr');
}

function applyDocument(doc) {
  studio.applied = doc;
  studio.pending = null;
  $('arrival').hidden = true;
  stopPlaying();
  const f = doc.first || {};
  studio.request = { document: doc.sequence, alternative: 0, time: doc.timed ? doc.start : null, tweaks: {} };
  showSummary(doc);
  // Tweaks of a track are shifts of its θ and β (docs/studio.md).
  $('theta-label').textContent = doc.timed ? 'θ shift' : 'θ';
  $('beta-label').textContent = doc.timed ? 'β shift' : 'β';
  setControls(f, doc.timed);
  colourFromRig = true;
  $('track').hidden = !doc.timed;
  $('clip-panel').hidden = !doc.clip;
  if (doc.timed) {
    const scrub = $('scrub');
    scrub.min = doc.start; scrub.max = doc.end; scrub.value = doc.start;
    const cuts = $('cuts');
    cuts.replaceChildren();
    for (const c of doc.cuts) {
      const m = document.createElement('span');
      m.style.left = `${((c - doc.start) / Math.max(1e-9, doc.end - doc.start)) * 100}%`;
      m.title = `cut at ${c.toFixed(2)} s`;
      cuts.append(m);
    }
    showTime(doc.start);
  }
  requestRender();
  return rigNow();
}

function setControls(f, timed) {
  const cross = f.setup?.type === 'CrossKeys';
  $('setup-three').checked = !cross;
  $('setup-cross').checked = cross;
  const ratio = cross ? 2 : f.setup?.keyFillRatio ?? 2;
  $('ratio').value = ratio;
  $('ratio').disabled = cross;
  $('ratio-out').textContent = cross ? '–' : `${Number(ratio).toFixed(2)}:1`;
  const theta = $('theta');
  if (timed) { theta.min = -180; theta.max = 180; theta.value = 0; } else { theta.min = 0; theta.max = 359; theta.value = Math.round(f.theta ?? 0); }
  $('theta-out').textContent = `${theta.value}°`;
  const beta = $('beta');
  beta.value = timed ? 0 : f.beta ?? 0;
  $('beta-out').textContent = Number(beta.value).toFixed(2);
}

let colourFromRig = true;
function showRig(answer) {
  const select = $('alternative');
  const n = answer.alternatives.length;
  select.disabled = n <= 1;
  select.replaceChildren();
  if (n === 0) {
    const o = document.createElement('option');
    o.textContent = 'one rig per moment (track)';
    select.append(o);
  }
  answer.alternatives.forEach((a, i) => {
    const o = document.createElement('option');
    o.value = i;
    const key = a.key ? `, key at ${a.key.azimuth.toFixed(0)}°/${a.key.elevation.toFixed(0)}°` : '';
    o.textContent = `${a.rank}. ${a.setup}${key} (score ${a.score.toFixed(3)})`;
    select.append(o);
  });
  if (n > 0) select.value = String(answer.alternative);
  // The setup control follows the rig shown: an alternative may be the other setup, and
  // a three-point one has its own ratio (unless the user set the ratio).
  const t = studio.request.tweaks;
  if (typeof answer.setup === 'string') {
    const cross = answer.setup.startsWith('cross');
    $('setup-three').checked = !cross;
    $('setup-cross').checked = cross;
    $('ratio').disabled = cross;
    const ratio = t.key_fill_ratio ?? answer.keyFillRatio;
    if (!cross && Number.isFinite(answer.keyFillRatio) && t.key_fill_ratio === undefined) $('ratio').value = ratio;
    $('ratio-out').textContent = cross || !Number.isFinite(ratio) ? '–' : `${ratio.toFixed(2)}:1`;
  }
  for (const role of ['key', 'fill', 'back']) {
    const input = $(`${role}-colour`);
    const light = answer.lights.find((l) => l.role === role || (role === 'key' && l.role === 'cross_key'));
    input.disabled = !light;
    if (light && (colourFromRig || !t[`${role}_colour`])) input.value = light.colour;
  }
  colourFromRig = false;
  // One unit, one way of writing it: what each light delivers at the character, and the
  // level the key aims at for a mid-scale need (docs/rig.md, "The key target").
  $('rig-info').textContent = `at the character: ${answer.lights
    .map((l) => `${l.name} ${lux(l.illuminance)}`)
    .join(' · ')}` + (Number.isFinite(answer.keyTargetLux) ? `; key target ${lux(answer.keyTargetLux)} (100 fc)` : '');
  showRemarks(answer.warnings);
  // What the fit to the reference left: the preview render's residuals.
  $('fit-info').textContent = answer.fitText ? `fit: ${answer.fitText}` : 'not fitted';
}

function lux(v) {
  return `${Math.round(v).toLocaleString('en-US')} lx`;
}

// The rig's remarks, inline under a count with its plural right.
function showRemarks(warnings) {
  const n = warnings.length;
  $('remarks').hidden = n === 0;
  $('remarks-title').textContent = `${n} ${n === 1 ? 'remark' : 'remarks'}`;
  $('remarks-list').replaceChildren(...warnings.map((w) => {
    const li = document.createElement('li');
    li.textContent = w;
    return li;
  }));
}

$('apply').addEventListener('click', () => {
  if (studio.pending) applyDocument(studio.pending);
});

// The live link's arrivals, by long poll (GET /api/wait answers when a document arrives).
async function watchArrivals(after) {
  for (;;) {
    try {
      const r = await fetch(api(`/api/wait?after=${after}`));
      if (r.status === 200) {
        const doc = await r.json();
        after = doc.sequence;
        showPending(doc);
        say(`lighting #${doc.sequence} arrived: click Apply`);
      } else if (r.status !== 204) {
        throw new Error(`HTTP ${r.status}`);
      }
    } catch (e) {
      say('the studio is not answering; retrying…', true);
      await new Promise((r) => setTimeout(r, 1000));
    }
  }
}

// ---------------------------------------------------------------------------------------
// Tweaks
// ---------------------------------------------------------------------------------------

// A slider that moves asks for a draft (the server's lighter fit, about half the cost); when
// it rests ('change'), the whole fit is asked for and replaces the draft.
function tweak(change, draft = false) {
  const now = performance.now();
  change(studio.request.tweaks);
  studio.request.draft = draft;
  rigNow(now);
}

function rest() {
  if (!studio.request.draft) return;
  studio.request.draft = false;
  rigNow();
}

for (const input of document.querySelectorAll('input[name=setup]')) {
  input.addEventListener('change', () => tweak((t) => {
    t.setup = input.value;
    const cross = input.value === 'cross-keys';
    $('ratio').disabled = cross;
    if (cross) { delete t.key_fill_ratio; $('ratio-out').textContent = '–'; }
    else $('ratio-out').textContent = `${Number($('ratio').value).toFixed(2)}:1`;
  }));
}
$('ratio').addEventListener('input', (e) => tweak((t) => {
  t.setup = 'three-point';
  t.key_fill_ratio = Number(e.target.value);
  $('ratio-out').textContent = `${t.key_fill_ratio.toFixed(2)}:1`;
}, true));
$('theta').addEventListener('input', (e) => tweak((t) => {
  t.theta = Number(e.target.value);
  $('theta-out').textContent = `${t.theta}°`;
  if (!studio.applied?.timed) pointArrow('sum', t.theta);
}, true));
$('beta').addEventListener('input', (e) => tweak((t) => {
  t.beta = Number(e.target.value);
  $('beta-out').textContent = t.beta.toFixed(2);
}, true));
for (const name of ['ratio', 'theta', 'beta']) $(name).addEventListener('change', rest);
for (const role of ['key', 'fill', 'back']) {
  $(`${role}-colour`).addEventListener('input', (e) => tweak((t) => { t[`${role}_colour`] = e.target.value; }));
}
$('alternative').addEventListener('change', (e) => {
  studio.request.alternative = Number(e.target.value) || 0;
  rigNow();
});
$('reset-tweaks').addEventListener('click', () => {
  if (studio.applied) applyDocument(studio.applied);
});
$('reset-camera').addEventListener('click', resetCamera);
$('reset-view').addEventListener('click', resetCamera);

// ---------------------------------------------------------------------------------------
// Tracks: play, pause, scrub; the source clip beside the view, in step
// ---------------------------------------------------------------------------------------

let playing = false;
let playFrom = 0, playStartedAt = 0;
let clipLoading = false, clipWanted = null;

function showTime(t) {
  $('time-out').textContent = `${t.toFixed(2)} s`;
  studio.request.time = t;
  const doc = studio.applied;
  if (doc && doc.clip) showClipFrame(doc.sequence, t);
}

function showClipFrame(sequence, t) {
  clipWanted = { sequence, t };
  if (clipLoading) return;
  clipLoading = true;
  const { sequence: s, t: at } = clipWanted;
  clipWanted = null;
  const img = $('clip');
  const done = () => {
    clipLoading = false;
    if (clipWanted) showClipFrame(clipWanted.sequence, clipWanted.t);
  };
  img.onload = done;
  img.onerror = done;
  img.src = api(`/api/documents/${s}/frame?t=${at.toFixed(3)}`);
}

function stopPlaying() {
  playing = false;
  $('play').textContent = 'Play';
}

function tick() {
  if (!playing) return;
  const doc = studio.applied;
  let t = playFrom + (performance.now() - playStartedAt) / 1000;
  if (t >= doc.end) { t = doc.end; stopPlaying(); }
  $('scrub').value = t;
  showTime(t);
  rigNow();
  if (playing) requestAnimationFrame(tick);
}

$('play').addEventListener('click', () => {
  const doc = studio.applied;
  if (!doc || !doc.timed) return;
  if (playing) { stopPlaying(); return; }
  let from = Number($('scrub').value);
  if (from >= doc.end) from = doc.start;
  playFrom = from;
  playStartedAt = performance.now();
  playing = true;
  $('play').textContent = 'Pause';
  requestAnimationFrame(tick);
});
$('scrub').addEventListener('input', (e) => {
  stopPlaying();
  showTime(Number(e.target.value));
  rigNow();
});

// ---------------------------------------------------------------------------------------
// A still dropped on the page: analysed on the server, the stencil shown, re-analysed as
// the threshold slider moves
// ---------------------------------------------------------------------------------------

let stillId = null;
let thresholdBusy = false, thresholdWanted = null;

async function takeStill(file) {
  say(`analysing ${file.name}…`);
  try {
    const { id } = await getJson(api('/api/stills'), { method: 'POST', headers: { 'x-file-name': file.name }, body: file });
    stillId = id;
    const doc = await analyseStill('auto');
    $('still-panel').hidden = false;
    $('threshold').value = doc.first.threshold;
    $('threshold-out').textContent = `${doc.first.threshold} (auto)`;
  } catch (e) {
    say(`${file.name}: ${e.message}`, true);
  }
}

// The subject the light was read on, outlined over the stencil (its box is in the
// still's pixels; the picture is scaled, so the box is placed in percent).
function showSubject(first) {
  const box = $('subject-box');
  const light = first && first.light;
  if (!light || !first.width || !first.height) {
    box.hidden = true;
    $('subject-info').textContent = '';
    return;
  }
  const s = light.subject;
  box.style.left = `${(100 * s.x) / first.width}%`;
  box.style.top = `${(100 * s.y) / first.height}%`;
  box.style.width = `${(100 * s.w) / first.width}%`;
  box.style.height = `${(100 * s.h) / first.height}%`;
  box.hidden = false;
  $('subject-info').textContent =
    `on the subject: θ ${light.theta.toFixed(0)}°, ${light.offAxis.toFixed(0)}° off axis, ` +
    `ratio ${light.keyFillRatio.toFixed(1)}, ${light.kelvin.toFixed(0)} K`;
}

async function analyseStill(threshold) {
  const doc = await getJson(api(`/api/stills/${stillId}?threshold=${threshold}`));
  $('stencil').src = doc.stencil;
  showSubject(doc.first);
  showPending(doc);
  say(`${doc.source}: θ ${doc.first.theta.toFixed(1)}°, ${doc.first.setupText} (${doc.ms.toFixed(0)} ms): click Apply`);
  return doc;
}

$('threshold').addEventListener('input', async (e) => {
  $('threshold-out').textContent = e.target.value;
  thresholdWanted = e.target.value;
  if (thresholdBusy || stillId === null) return;
  thresholdBusy = true;
  try {
    while (thresholdWanted !== null) {
      const t = thresholdWanted;
      thresholdWanted = null;
      await analyseStill(t);
    }
  } catch (err) {
    say(`threshold: ${err.message}`, true);
  } finally {
    thresholdBusy = false;
  }
});
$('still-file').addEventListener('change', (e) => { if (e.target.files[0]) takeStill(e.target.files[0]); });
document.addEventListener('dragover', (e) => { e.preventDefault(); $('drop-hint').hidden = false; });
document.addEventListener('dragleave', (e) => { if (!e.relatedTarget) $('drop-hint').hidden = true; });
document.addEventListener('drop', (e) => {
  e.preventDefault();
  $('drop-hint').hidden = true;
  const file = e.dataTransfer?.files?.[0];
  if (file) takeStill(file);
});

// ---------------------------------------------------------------------------------------
// Exports
// ---------------------------------------------------------------------------------------

for (const button of document.querySelectorAll('[data-export]')) {
  button.addEventListener('click', async () => {
    const name = button.dataset.export;
    say(`exporting ${name}…`);
    button.disabled = true;
    try {
      const body = name === 'view.png' ? { ...studio.request, view: currentView() } : studio.request;
      const r = await fetch(api(`/api/export/${name}`), {
        method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(body),
      });
      if (!r.ok) throw new Error((await r.json()).error);
      const file = /filename="([^"]+)"/.exec(r.headers.get('content-disposition') || '')?.[1] || name;
      const url = URL.createObjectURL(await r.blob());
      const a = document.createElement('a');
      a.href = url; a.download = file;
      document.body.append(a); a.click(); a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
      say(`exported ${file}`);
    } catch (e) {
      say(`export ${name}: ${e.message}`, true);
    } finally {
      button.disabled = false;
    }
  });
}

// ---------------------------------------------------------------------------------------
// Start: the scene, the current document, then wait for the live link
// ---------------------------------------------------------------------------------------

studio.ready = (async () => {
  const status = await loadScene();
  const current = status.current;
  await applyDocument(current);
  say(current.origin === 'link' ? `lighting #${current.sequence} applied` : 'showing the bundled still\'s lighting; waiting for the analyser');
  watchArrivals(current.sequence);
})().catch((e) => { say(e.message, true); throw e; });
