// rayd browser viewer: session, frame stream, display surface (WebGL2, or
// WebGPU HDR), camera (orbit, pan, dolly, fly; mouse, touch, keyboard),
// status panel, controls, reconnect and session recovery. Plain ES module,
// no build step.
import { GLDisplay } from './display-gl.js';
import * as C from './camera.js';
import { initControls, sceneFacts } from './controls.js';

const $ = (id) => document.getElementById(id);
const canvas = $('view');
const errorEl = $('error');

const rayd = (window.rayd = {
  frames: 0, lastFrame: null, status: null, session: null,
  errors: [], acks: 0, connects: 0, state: 'starting', sessionsCreated: 0,
  // status messages and events from the stream; HTTP status requests made
  streamStatuses: 0, lastStreamStatus: 0, events: [], lastEvent: null, statusPolls: 0,
});

// ---------- errors in plain words ----------
function showError(text) {
  rayd.errors.push(text);
  errorEl.textContent = text;
  errorEl.hidden = false;
}
function clearError() { errorEl.hidden = true; errorEl.textContent = ''; }
function setConn(s) { rayd.state = s; $('conn').textContent = s; }

// ---------- HTTP ----------
async function api(method, path, body, raw) {
  const headers = {};
  if (rayd.session) headers.Authorization = `Bearer ${rayd.session.token}`;
  if (body !== undefined && !raw) headers['Content-Type'] = 'application/json';
  if (raw) headers['Content-Type'] = raw;
  const r = await fetch(path, { method, headers,
    body: body === undefined ? undefined : raw ? body : JSON.stringify(body) });
  let j = null;
  try { j = await r.json(); } catch { /* not JSON */ }
  if (!r.ok) {
    const e = new Error(j && j.message ? `${j.code}: ${j.message}` : `HTTP ${r.status}`);
    e.status = r.status; e.code = j && j.code;
    throw e;
  }
  return j;
}

// ---------- frame header (protocol/frame.md) ----------
const FORMAT_BYTES = { 1: 4, 2: 4, 3: 8 };
export function parseHeader(buf) {
  if (buf.byteLength < 128) throw new Error('frame shorter than its header');
  const d = new DataView(buf);
  const magic = String.fromCharCode(d.getUint8(0), d.getUint8(1), d.getUint8(2), d.getUint8(3));
  if (magic !== 'RAYD') throw new Error('not a rayd frame (bad magic)');
  const version = d.getUint16(4, true);
  if (version !== 1) throw new Error(`frame version ${version}: this viewer is too old, please update it`);
  const headerBytes = d.getUint16(6, true);
  if (headerBytes < 128 || headerBytes > buf.byteLength) throw new Error('bad header_bytes');
  let session = '';
  for (let i = 8; i < 40; i++) { const c = d.getUint8(i); if (!c) break; session += String.fromCharCode(c); }
  const mdcv = [];
  for (let i = 0; i < 8; i++) mdcv.push(d.getUint16(100 + 2 * i, true) * 0.00002);
  const h = {
    session,
    sequence: Number(d.getBigUint64(40, true)),
    edit_seq: Number(d.getBigUint64(48, true)),
    width: d.getUint32(56, true), height: d.getUint32(60, true),
    format: d.getUint8(64), transfer: d.getUint8(65), primaries: d.getUint8(66),
    encoding: d.getUint8(67), filter: d.getUint8(68), level: d.getInt8(69),
    flags: d.getUint16(70, true),
    spp_min: d.getUint32(72, true), spp_mean: d.getFloat32(76, true),
    error: d.getFloat32(80, true), render_ms: d.getFloat32(84, true),
    encode_ms: d.getFloat32(88, true),
    payload_bytes: d.getUint32(92, true), raw_bytes: d.getUint32(96, true),
    mdcv_xy: mdcv, // R x,y, G x,y, B x,y, white x,y (CIE 1931)
    mdcv_max_nits: d.getUint32(116, true) * 0.0001, mdcv_min_nits: d.getUint32(120, true) * 0.0001,
    max_cll: d.getUint16(124, true), max_fall: d.getUint16(126, true),
    header_bytes: headerBytes,
  };
  if (headerBytes + h.payload_bytes !== buf.byteLength) throw new Error('frame length does not match its header');
  const bpp = FORMAT_BYTES[h.format];
  if (!bpp) throw new Error(`unknown pixel format ${h.format}`);
  if (h.raw_bytes !== h.width * h.height * bpp) throw new Error('raw_bytes does not match the size');
  return h;
}

// ---------- display surface ----------
// HDR: a WebGPU rgba16float canvas (display-gpu.js) over the WebGL2 one,
// where the display reports a high dynamic range and WebGPU works;
// otherwise WebGL2, which shows HDR frames tonemapped to SDR.
const hdrDisplay = matchMedia('(dynamic-range: high)').matches;
let glDisplay = null, surface = null;
rayd.hdrDisplay = hdrDisplay;
async function initSurface() {
  try { glDisplay = new GLDisplay(canvas); surface = glDisplay; } catch (e) { showError(`WebGL setup failed: ${e.message}`); }
  rayd.gl = glDisplay;
  const q = new URLSearchParams(location.search);
  if (hdrDisplay && navigator.gpu && q.get('surface') !== 'webgl2') {
    try {
      const { GPUDisplay } = await import('./display-gpu.js');
      const c = document.createElement('canvas');
      c.id = 'view-hdr'; c.setAttribute('aria-hidden', 'true');
      canvas.after(c);
      surface = await GPUDisplay.create(c);
      rayd.gpu = surface;
    } catch (e) {
      const c = $('view-hdr'); if (c) c.remove();
      rayd.gpuError = String(e.message || e);
      surface = glDisplay;
    }
  }
  rayd.surface = surface ? surface.kind : 'none';
  $('surface').textContent = surface === glDisplay
    ? (hdrDisplay ? 'WebGL2 (SDR; HDR display but no WebGPU)' : 'WebGL2 (SDR)')
    : 'WebGPU rgba16float, extended (HDR)';
}

function fitCanvas() {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  for (const c of [canvas, $('view-hdr')]) {
    if (c && (c.width !== w || c.height !== h)) { c.width = w; c.height = h; }
  }
  return [w, h];
}

function draw(h, pixels) {
  if (!surface) return;
  const [cw, ch] = fitCanvas();
  try {
    rayd.layout = surface.draw(h, pixels, cw, ch);
  } catch (e) {
    showError(`Could not show a frame: ${e.message}`);
  }
}

// ---------- decode worker (one frame in flight, latest wins) ----------
const worker = new Worker(new URL('./decode-worker.js', import.meta.url), { type: 'module' });
let inFlight = null, pending = null, nextId = 1;
const FORMAT_NAMES = { 1: 'RGBA8', 2: 'RGB10A2 PQ', 3: 'RGBA16F linear' };
const ENCODING_NAMES = { 1: 'zstd', 2: 'delta-zstd', 3: 'JPEG' };
worker.onmessage = (ev) => {
  const job = inFlight; inFlight = null;
  if (ev.data.error) showError(`Could not decode a frame: ${ev.data.error}`);
  else if (job) {
    const h = job.h;
    draw(h, new Uint8Array(ev.data.pixels));
    rayd.lastFrame = { sequence: h.sequence, spp_mean: h.spp_mean, spp_min: h.spp_min,
      edit_seq: h.edit_seq, width: h.width, height: h.height, error: h.error,
      flags: h.flags, format: h.format, transfer: h.transfer, primaries: h.primaries,
      encoding: h.encoding, payload_bytes: h.payload_bytes, max_cll: h.max_cll, max_fall: h.max_fall,
      mdcv_xy: h.mdcv_xy, mdcv_max_nits: h.mdcv_max_nits, mdcv_min_nits: h.mdcv_min_nits };
    rayd.frames++;
    $('framecount').textContent = String(rayd.frames);
    $('frameinfo').textContent = `${h.width}×${h.height} ${FORMAT_NAMES[h.format] || h.format}, ` +
      `${ENCODING_NAMES[h.encoding] || h.encoding} ${(h.payload_bytes / 1024).toFixed(0)} KiB` +
      (h.encoding === 3 ? ' (lossy)' : '') + (h.flags & 8 ? ', preview' : '');
    updateHdrPanel(h);
  }
  pump();
};
worker.onerror = (e) => showError(`The decoder failed to start: ${e.message || e}`);
function pump() {
  if (inFlight || !pending) return;
  inFlight = pending; pending = null;
  const { h, buf } = inFlight;
  const payload = buf.slice(h.header_bytes);
  worker.postMessage({ id: nextId++, payload, rawBytes: h.raw_bytes, encoding: h.encoding,
    filter: h.filter, format: h.format, width: h.width, height: h.height }, [payload]);
}
let framesStopped = false;
function onFrame(buf) {
  if (framesStopped) return;
  let h;
  try { h = parseHeader(buf); } catch (e) {
    if (/version/.test(e.message)) framesStopped = true;
    showError(`Bad frame from the server: ${e.message}`); return;
  }
  pending = { h, buf };
  pump();
}

// ---------- HDR10 metadata of the last frame ----------
function updateHdrPanel(h) {
  const el = $('hdr10');
  if (!el) return;
  const xy = (i) => `${h.mdcv_xy[i].toFixed(4)}, ${h.mdcv_xy[i + 1].toFixed(4)}`;
  $('hdr-cll').textContent = h.flags & 2 ? `${h.max_cll} cd/m²` : 'not computed (SDR frame)';
  $('hdr-fall').textContent = h.flags & 2 ? `${h.max_fall} cd/m²` : '–';
  // bit 0: the mastering-display fields are meaningful (frame.md); without
  // it they are not shown, whatever they hold
  if (h.flags & 1) {
    $('hdr-lum').textContent = `${+h.mdcv_min_nits.toFixed(4)} – ${+h.mdcv_max_nits.toFixed(1)} cd/m²`;
    $('hdr-pri').textContent = `R ${xy(0)}  G ${xy(2)}  B ${xy(4)}`;
    $('hdr-white').textContent = xy(6);
  } else {
    $('hdr-lum').textContent = '–'; $('hdr-pri').textContent = '–'; $('hdr-white').textContent = '–';
  }
}

// ---------- stream + reconnect ----------
let ws = null, retries = 0, retryTimer = null, closing = false, editId = 1;
const MAX_RETRIES = 12;
const stream = { display: 'sdr-srgb', encoding: 'zstd', quality: 85, fps: 30 };
rayd.stream = stream;
function streamURL() {
  const { id, token } = rayd.session;
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  let q = `?token=${encodeURIComponent(token)}&display=${encodeURIComponent(stream.display)}&fps=${stream.fps}` +
    `&encoding=${stream.encoding}`;
  if (stream.encoding === 'jpeg') q += `&quality=${stream.quality}`;
  return `${proto}//${location.host}/api/v1/sessions/${encodeURIComponent(id)}/stream${q}`;
}
function connect() {
  retryTimer = null;
  if (sessionIsLost) return;
  setConn(retries ? `reconnecting (try ${retries})` : 'connecting');
  const s = new WebSocket(streamURL());
  s.binaryType = 'arraybuffer';
  ws = s; rayd.ws = s;
  s.onopen = () => { retries = 0; rayd.connects++; setConn('streaming');
    if (rayd.errors.length && /connection/i.test(errorEl.textContent)) clearError(); };
  s.onmessage = (ev) => {
    if (typeof ev.data !== 'string') { onFrame(ev.data); return; }
    let m; try { m = JSON.parse(ev.data); } catch { return; }
    if (m.type === 'error') showError(`The renderer refused a request (${m.code}): ${m.message}`);
    else if (m.type === 'ack') { rayd.acks++; rayd.lastAck = m; }
    else if (m.type === 'status' && m.status) {
      // the stream's own status, once a second: the panel needs no polling
      rayd.streamStatuses++; rayd.lastStreamStatus = Date.now(); applyStatus(m.status);
    } else if (m.type === 'event') { rayd.events.push(m.event); rayd.lastEvent = m; }
  };
  s.onclose = (ev) => {
    if (ws !== s) return;
    ws = null;
    if (closing) { setConn('closed'); return; }
    scheduleReconnect(ev.code);
  };
}
// A new stream with the current display/encoding (the old one is closed
// without counting as a drop).
function resubscribe() {
  if (!rayd.session || sessionIsLost) return;
  const old = ws;
  ws = null;
  if (old) { old.onclose = null; old.close(1000, 'resubscribe'); }
  if (retryTimer) { clearTimeout(retryTimer); retryTimer = null; }
  retries = 0;
  connect();
}
async function scheduleReconnect(code) {
  if (sessionIsLost) return;
  if (retries >= MAX_RETRIES) {
    setConn('disconnected');
    showError('The connection to the renderer was lost and could not be re-established. Reload the page to try again.');
    return;
  }
  const delay = Math.min(4000, 250 * 2 ** retries) * (0.75 + Math.random() * 0.5);
  retries++;
  setConn(`connection lost (code ${code}); retrying in ${(delay / 1000).toFixed(1)} s`);
  retryTimer = setTimeout(async () => {
    try { await api('GET', sessionPath()); }
    catch (e) {
      if (e.status === 404) { sessionLost(); return; }
    }
    connect();
  }, delay);
}
function sendEdit(edit) {
  remember(edit);
  if (!ws || ws.readyState !== WebSocket.OPEN) {
    // not streaming (yet): the edit goes by REST
    if (rayd.session && !sessionIsLost) api('POST', `${sessionPath()}/edits`, edit)
      .catch((e) => showError(`The renderer refused a request (${e.code || e.status}): ${e.message}`));
    return false;
  }
  ws.send(JSON.stringify({ ...edit, id: editId++ }));
  return true;
}
rayd.sendEdit = sendEdit;

// ---------- what a new session needs to look the same ----------
// The create request and the last edit of each kind (camera from its
// state), kept in localStorage so a reload after a daemon restart still
// knows them.
const memory = { create: {}, edits: {} };
rayd.memory = memory;
function editKey(e) {
  if (e.type === 'light') return `light:${e.index}`;
  if (e.type === 'material') return `material:${e.name}`;
  if (e.type === 'object') return `object:${e.id}`;
  return e.type;
}
function remember(e) {
  if (['pause', 'resume', 'camera', 'object'].includes(e.type)) return; // camera: from cam; object: REST-only
  const k = editKey(e);
  memory.edits[k] = e.type === 'display' || e.type === 'light' || e.type === 'material' || e.type === 'render' ||
    e.type === 'hdr10' || e.type === 'target' ? { ...(memory.edits[k] || {}), ...e } : { ...e };
  if (e.type === 'hdr10' && e.reset) memory.edits[k] = { type: 'hdr10', reset: true };
  saveMemory();
}
function saveMemory() {
  if (!rayd.session) return;
  try {
    localStorage.setItem('rayd.memory', JSON.stringify({ id: rayd.session.id, create: memory.create,
      edits: memory.edits, camera: cam.origin ? cam : null, stream }));
  } catch { /* storage full or off: the recovery offer just knows less */ }
}
function loadMemory(id) {
  try {
    const m = JSON.parse(localStorage.getItem('rayd.memory') || 'null');
    if (m && m.id === id) {
      Object.assign(memory.create, m.create || {}); Object.assign(memory.edits, m.edits || {});
      if (m.camera && m.camera.origin) Object.assign(cam, m.camera);
      if (m.stream) Object.assign(stream, m.stream);
    }
  } catch { /* ignore */ }
}

// The service's record of the session (GET .../record), refreshed now and
// then while it lives: after a restart it is what a new session replays.
let record = null, recordAt = 0;
async function refreshRecord() {
  if (!rayd.session || sessionIsLost || performance.now() - recordAt < 2000) return;
  recordAt = performance.now();
  try {
    const r = await api('GET', `${sessionPath()}/record`);
    record = { id: rayd.session.id, create: r.create, edits: r.edits };
    rayd.record = record;
  } catch { /* an older daemon has no record: the viewer's own memory serves */ }
}

// A record's edits as few edits with the same end state: one per kind (and
// light, material, object), fields merged in order; the last kind last.
function collapseEdits(list) {
  const m = new Map();
  for (const e of list) {
    // object moves may be relative: each is kept
    const k = e.type === 'pause' || e.type === 'resume' ? 'run' : e.type === 'object' ? Symbol('object') : editKey(e);
    const merged = e.type === 'hdr10' && e.reset ? { ...e } : { ...(m.get(k) || {}), ...e };
    m.delete(k);
    m.set(k, merged);
  }
  return [...m.values()];
}

// ---------- the session was lost (daemon restart) ----------
let sessionIsLost = false;
function sessionLost() {
  if (sessionIsLost) return;
  sessionIsLost = true;
  if (retryTimer) { clearTimeout(retryTimer); retryTimer = null; }
  if (ws) { const s = ws; ws = null; s.onclose = null; s.close(1000, 'session lost'); }
  setConn('session lost');
  rayd.lost = true;
  $('lost').hidden = false;
  $('lost-new').disabled = false;
  $('lost-new').focus();
}
async function startReplacement() {
  $('lost-new').disabled = true;
  $('lost-text').textContent = 'Starting a new session…';
  const oldId = rayd.session && rayd.session.id;
  try {
    rayd.session = null;
    const create = record && record.id === oldId && record.create ? { ...record.create, ...memory.create } : memory.create;
    const c = await api('POST', '/api/v1/sessions', create);
    rayd.session = { id: c.id, token: c.token };
    rayd.sessionsCreated++;
    const u = new URL(location.href);
    u.searchParams.set('session', c.id); u.searchParams.set('token', c.token);
    history.replaceState(null, '', u);
    // the remembered camera and settings, by REST before the stream opens
    const edits = [];
    // the service's record of the lost session (every edit applied, also
    // other clients'), then this viewer's own latest settings on top
    if (record && record.id === oldId) edits.push(...collapseEdits(record.edits || []));
    if (cam.origin) edits.push({ type: 'camera', origin: cam.origin, target: cam.target, up: cam.up,
      ...(cam.vfov_deg ? { vfov_deg: cam.vfov_deg } : {}) });
    for (const e of Object.values(memory.edits)) edits.push(e);
    const failed = [];
    for (const e of edits) {
      for (let tries = 0; ; tries++) {
        try { await api('POST', `${sessionPath()}/edits`, e); break; } catch (err) {
          if (err.status === 429 && tries < 50) { await new Promise((r) => setTimeout(r, 50)); continue; }
          failed.push(`${e.type}: ${err.message}`); break;
        }
      }
    }
    saveMemory();
    sessionIsLost = false; rayd.lost = false; framesStopped = false; retries = 0;
    $('lost').hidden = true;
    $('lost-text').textContent = LOST_TEXT;
    clearError();
    if (failed.length) showError(`The new session could not take every setting: ${failed.join('; ')}`);
    rayd.replacedFrom = oldId;
    connect();
    loadScene();
  } catch (e) {
    $('lost-new').disabled = false;
    $('lost-text').textContent = `${LOST_TEXT} (The last try failed: ${e.message})`;
    rayd.session = rayd.session || { id: oldId, token: '' };
  }
}
const LOST_TEXT = 'The renderer restarted and no longer has this session, so its samples are gone. ' +
  'You can start a new session with the same scene, camera and settings.';
$('lost-new').addEventListener('click', startReplacement);
$('lost-dismiss').addEventListener('click', () => { $('lost').hidden = true; });

// ---------- camera: orbit, pan, dolly, fly ----------
const cam = { origin: null, target: null, up: [0, 1, 0], vfov_deg: 40 };
let cam0 = null; // the scene's camera, for Home
rayd.cam = cam;
function setCam(c) { Object.assign(cam, c); queueCamera(); }
let camTimer = null, camLast = 0, camDirty = false;
const CAM_INTERVAL = 33; // ~30 edits/s
function queueCamera() {
  camDirty = true;
  if (camTimer) return;
  const wait = Math.max(0, camLast + CAM_INTERVAL - performance.now());
  camTimer = setTimeout(flushCamera, wait);
}
const r6 = (v) => v.map((x) => +x.toFixed(6));
function flushCamera() {
  camTimer = null;
  if (!camDirty || !cam.origin) return;
  camDirty = false; camLast = performance.now();
  sendEdit({ type: 'camera', origin: r6(cam.origin), target: r6(cam.target) });
  saveMemory();
}
let flyMode = false;
function setFly(on) {
  flyMode = on; rayd.flyMode = on;
  $('fly').checked = on;
  canvas.classList.toggle('fly', on);
}
$('fly').addEventListener('change', () => setFly($('fly').checked));

const ORBIT_RAD_PER_PX = 0.008;
const pointers = new Map();
function dragKind(e) {
  if (e.pointerType === 'touch') return 'touch';
  if (e.button === 1 || e.button === 2 || e.shiftKey) return 'pan';
  return flyMode ? 'look' : 'orbit';
}
canvas.addEventListener('contextmenu', (e) => e.preventDefault());
canvas.addEventListener('pointerdown', (e) => {
  canvas.setPointerCapture(e.pointerId);
  canvas.focus({ preventScroll: true });
  pointers.set(e.pointerId, { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY,
    t0: performance.now(), kind: dragKind(e), button: e.button });
  canvas.classList.add('dragging');
});
function imageHeightCss() {
  const L = rayd.layout, r = canvas.getBoundingClientRect();
  return L ? L.vh * (r.height / canvas.height) : r.height;
}
canvas.addEventListener('pointermove', (e) => {
  const p = pointers.get(e.pointerId);
  if (!p || !cam.origin) return;
  if (pointers.size === 2) { // two fingers: pinch dollies, the midpoint pans
    const [a, b] = [...pointers.values()];
    const d0 = Math.hypot(a.x - b.x, a.y - b.y), m0 = [(a.x + b.x) / 2, (a.y + b.y) / 2];
    p.x = e.clientX; p.y = e.clientY; p.moved = true;
    const d1 = Math.hypot(a.x - b.x, a.y - b.y), m1 = [(a.x + b.x) / 2, (a.y + b.y) / 2];
    let c = { ...cam };
    if (d0 > 0 && d1 > 0) c = C.dolly(c, d0 / d1);
    const hh = imageHeightCss();
    c = C.pan(c, (m1[0] - m0[0]) / hh, (m1[1] - m0[1]) / hh);
    setCam(c);
    return;
  }
  if (!p.moved && Math.hypot(e.clientX - p.x0, e.clientY - p.y0) < 4) return; // still a click
  const dx = e.clientX - p.x, dy = e.clientY - p.y;
  p.moved = true;
  p.x = e.clientX; p.y = e.clientY;
  if (!dx && !dy) return;
  const kind = p.kind === 'touch' ? (flyMode ? 'look' : 'orbit') : p.kind;
  if (kind === 'pan') { const hh = imageHeightCss(); setCam(C.pan(cam, dx / hh, dy / hh)); }
  else if (kind === 'look') setCam(C.look(cam, dx * 0.004, dy * 0.004));
  else setCam(C.orbit(cam, dx * ORBIT_RAD_PER_PX, dy * ORBIT_RAD_PER_PX));
});
const endPointer = (e) => { pointers.delete(e.pointerId); if (!pointers.size) canvas.classList.remove('dragging'); };
canvas.addEventListener('pointerup', (e) => {
  const p = pointers.get(e.pointerId);
  const single = pointers.size === 1;
  endPointer(e);
  if (p && single && !p.moved && p.button === 0 && Math.hypot(e.clientX - p.x0, e.clientY - p.y0) < 4 &&
      performance.now() - p.t0 < 800) probeAt(e.clientX, e.clientY);
});
canvas.addEventListener('pointercancel', endPointer);
canvas.addEventListener('wheel', (e) => {
  e.preventDefault();
  // pixels; lines (Firefox) and pages scaled to about as many pixels
  const dy = e.deltaY * (e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1);
  if (cam.origin) setCam(C.dolly(cam, Math.exp(dy * 0.001)));
}, { passive: false });

// Keyboard: WASD / arrows move (fly), Q/E down/up, +/- dolly, F toggles
// mouse look, Home goes back to the scene's camera. Shift moves 4x.
const held = new Set();
const MOVE_KEYS = { KeyW: [0, 0, 1], ArrowUp: [0, 0, 1], KeyS: [0, 0, -1], ArrowDown: [0, 0, -1],
  KeyA: [-1, 0, 0], ArrowLeft: [-1, 0, 0], KeyD: [1, 0, 0], ArrowRight: [1, 0, 0],
  KeyQ: [0, -1, 0], KeyE: [0, 1, 0] };
const typing = (e) => e.target && /^(INPUT|SELECT|TEXTAREA|BUTTON)$/.test(e.target.tagName) && e.target.id !== 'view';
let moveRaf = 0, moveLast = 0, moveShift = false;
function moveStep(t) {
  moveRaf = 0;
  if (!held.size || !cam.origin) return;
  const dt = Math.min(0.1, moveLast ? (t - moveLast) / 1000 : 1 / 60);
  moveLast = t;
  const v = [0, 0, 0];
  for (const k of held) { const m = MOVE_KEYS[k]; v[0] += m[0]; v[1] += m[1]; v[2] += m[2]; }
  // speed: the camera-target distance a second (4x with shift)
  const sp = C.len(C.sub(cam.target, cam.origin)) * (moveShift ? 4 : 1) * dt;
  if (v[0] || v[1] || v[2]) setCam(C.fly(cam, v[0] * sp, v[1] * sp, v[2] * sp));
  moveRaf = requestAnimationFrame(moveStep);
}
window.addEventListener('keydown', (e) => {
  if (typing(e) || e.ctrlKey || e.metaKey || e.altKey) return;
  moveShift = e.shiftKey;
  if (MOVE_KEYS[e.code]) {
    e.preventDefault();
    held.add(e.code);
    if (!moveRaf) { moveLast = 0; moveRaf = requestAnimationFrame(moveStep); }
  } else if (e.code === 'KeyF') setFly(!flyMode);
  else if ((e.key === '+' || e.key === '=') && cam.origin) setCam(C.dolly(cam, 0.9));
  else if ((e.key === '-' || e.key === '_') && cam.origin) setCam(C.dolly(cam, 1 / 0.9));
  else if (e.code === 'Home' && cam0) setCam({ ...cam0 });
});
window.addEventListener('keyup', (e) => { held.delete(e.code); moveShift = e.shiftKey; });
window.addEventListener('blur', () => held.clear());

// ---------- resize: the session follows the canvas size ----------
let resizeTimer = null;
const RESIZE_DEBOUNCE_MS = 400;
function wantedSize() {
  let [w, h] = fitCanvas();
  const k = Math.min(1, 3840 / w, 2160 / h);
  return [Math.max(1, Math.floor(w * k)), Math.max(1, Math.floor(h * k))];
}
function onResize() {
  if (resizeTimer) clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {
    resizeTimer = null;
    if (!rayd.session || !$('follow-size').checked) return;
    const [w, h] = wantedSize();
    const cur = rayd.lastFrame || rayd.status;
    if (cur && cur.width === w && cur.height === h) return;
    memory.create.width = w; memory.create.height = h;
    sendEdit({ type: 'resize', width: w, height: h });
    rayd.resizes = (rayd.resizes || 0) + 1;
  }, RESIZE_DEBOUNCE_MS);
}
new ResizeObserver(onResize).observe(canvas);

// ---------- status panel ----------
const fmt = (v, d = 2) => (typeof v === 'number' && isFinite(v) ? v.toFixed(d) : '–');
function fmtRate(v) {
  if (typeof v !== 'number') return '–';
  if (v >= 1e9) return (v / 1e9).toFixed(2) + ' G';
  if (v >= 1e6) return (v / 1e6).toFixed(2) + ' M';
  if (v >= 1e3) return (v / 1e3).toFixed(1) + ' k';
  return v.toFixed(0);
}
function sessionPath() { return `/api/v1/sessions/${encodeURIComponent(rayd.session.id)}`; }
// The status panel. The stream sends the status once a second; the viewer
// asks for it over HTTP only while no stream status has come for 2.5 s (no
// stream yet, a reconnect, or a daemon that does not send them).
function applyStatus(s) {
  rayd.status = s;
  $('spp').textContent = `${fmt(s.spp && s.spp.mean, 1)} (min ${s.spp ? s.spp.min : '–'})`;
  $('rays').textContent = fmtRate(s.rays_per_second);
  $('elapsed').textContent = `${fmt(s.seconds, 1)} s`;
  $('relmse').textContent = s.relmse_estimate >= 0 ? s.relmse_estimate.toExponential(2) : 'not yet';
  $('nan').textContent = String(s.nan_inf_dropped ?? '–');
  $('editseq').textContent = String(s.edit_seq ?? '–');
  updateProgress(s);
  if (controls.fromStatus) controls.fromStatus(s);
  if (s.last_edit_error) showError(`An edit could not be applied: ${s.last_edit_error}`);
}
async function pollStatus() {
  if (!rayd.session || sessionIsLost) return;
  if (Date.now() - rayd.lastStreamStatus < 2500) return;
  try {
    rayd.statusPolls++;
    applyStatus(await api('GET', sessionPath()));
  } catch (e) {
    if (e.status) rayd.statusError = e.message;
    if (e.status === 404) sessionLost();
  }
}

// ---------- progress toward the target ----------
function fmtSeconds(t) {
  if (!(t >= 0) || !isFinite(t)) return '–';
  if (t < 60) return `${t.toFixed(1)} s`;
  if (t < 3600) return `${Math.floor(t / 60)} min ${Math.round(t % 60)} s`;
  return `${(t / 3600).toFixed(1)} h`;
}
function updateProgress(s) {
  const parts = [];
  let frac = -1, eta = -1;
  const mean = s.spp ? s.spp.mean : 0;
  if (s.target_spp > 0) {
    frac = Math.max(frac, mean / s.target_spp); parts.push(`${s.target_spp} spp`);
    if (s.seconds > 0 && mean > 0) eta = Math.max(0, (s.target_spp - mean) * s.seconds / mean);
  }
  if (s.target_error > 0) {
    // relMSE falls as 1/time: the fraction of the time to the target is target / estimate
    if (s.relmse_estimate > 0) frac = Math.max(frac, s.target_error / s.relmse_estimate);
    parts.push(`relMSE ${s.target_error.toExponential(1)}`);
  }
  if (s.target_seconds > 0) { frac = Math.max(frac, s.seconds / s.target_seconds); parts.push(`${s.target_seconds} s`); }
  if (s.done) frac = 1;
  frac = frac < 0 ? 0 : Math.min(1, frac);
  const pct = Math.round(frac * 100);
  rayd.progress = parts.length ? pct : null;
  $('progress-fill').style.width = `${parts.length ? pct : 0}%`;
  $('progress').setAttribute('aria-valuenow', String(parts.length ? pct : 0));
  $('progress-text').textContent = parts.length
    ? `${pct} %${s.done ? ' done' : ''} (target ${parts.join(', ')})` : 'no target';
  const p = s.predicted_seconds_to_target;
  if (s.done) $('predicted').textContent = 'reached';
  else if (typeof p === 'number' && p >= 0) $('predicted').textContent = fmtSeconds(p);
  else if (eta >= 0) $('predicted').textContent = `≈ ${fmtSeconds(eta)} (spp rate)`;
  else $('predicted').textContent = parts.length ? 'not yet known' : 'no target';
}
$('target-set').addEventListener('click', () => {
  const v = Number($('target-value').value);
  if (!(v >= 0) || !isFinite(v)) { showError('The target must be a number of at least 0.'); return; }
  const kind = $('target-kind').value;
  sendEdit(kind === 'spp' ? { type: 'target', spp: Math.round(v) } : { type: 'target', error: v });
});
$('target-clear').addEventListener('click', () => sendEdit({ type: 'target', spp: 0, error: 0, seconds: 0 }));
$('target-kind').addEventListener('change', () => {
  $('target-value').value = $('target-kind').value === 'spp' ? '256' : '0.001';
});

// ---------- plots (2D canvas) ----------
function plotSetup(c) {
  const ctx = c.getContext('2d');
  ctx.fillStyle = '#000'; ctx.fillRect(0, 0, c.width, c.height);
  ctx.font = '10px system-ui, sans-serif';
  return ctx;
}
function drawErrorPlot(hist) {
  const c = $('errplot'), ctx = plotSetup(c);
  const pts = [];
  const n = Math.min(hist.seconds.length, hist.relmse.length);
  for (let i = 0; i < n; i++) {
    const t = hist.seconds[i], e = hist.relmse[i];
    if (t > 0 && e > 0 && isFinite(t) && isFinite(e)) pts.push([Math.log10(t), Math.log10(e)]);
  }
  rayd.plotPoints = pts.length;
  const L = 34, R = 6, T = 12, B = 16, W = c.width - L - R, H = c.height - T - B;
  ctx.fillStyle = '#999';
  ctx.fillText('relMSE vs time (log-log)', L, 10);
  if (pts.length < 1) { ctx.fillText('waiting for samples', L + 4, T + H / 2); return; }
  let x0 = Math.min(...pts.map((p) => p[0])), x1 = Math.max(...pts.map((p) => p[0]));
  let y0 = Math.min(...pts.map((p) => p[1])), y1 = Math.max(...pts.map((p) => p[1]));
  x0 = Math.floor(x0); x1 = Math.max(x0 + 1, Math.ceil(x1));
  y0 = Math.floor(y0); y1 = Math.max(y0 + 1, Math.ceil(y1));
  const X = (v) => L + (v - x0) / (x1 - x0) * W, Y = (v) => T + H - (v - y0) / (y1 - y0) * H;
  ctx.strokeStyle = '#333'; ctx.lineWidth = 1; ctx.fillStyle = '#888';
  for (let d = x0; d <= x1; d++) {
    ctx.beginPath(); ctx.moveTo(X(d) + 0.5, T); ctx.lineTo(X(d) + 0.5, T + H); ctx.stroke();
    ctx.fillText(d >= 0 ? `${10 ** d}s` : `1e${d}s`, X(d) - 8, c.height - 4);
  }
  for (let d = y0; d <= y1; d++) {
    ctx.beginPath(); ctx.moveTo(L, Y(d) + 0.5); ctx.lineTo(L + W, Y(d) + 0.5); ctx.stroke();
    ctx.fillText(`1e${d}`, 2, Y(d) + 3);
  }
  ctx.strokeStyle = '#6cf'; ctx.lineWidth = 1.5; ctx.beginPath();
  pts.forEach(([a, b], i) => (i ? ctx.lineTo(X(a), Y(b)) : ctx.moveTo(X(a), Y(b))));
  ctx.stroke();
  if (pts.length === 1) { ctx.fillStyle = '#6cf'; ctx.fillRect(X(pts[0][0]) - 2, Y(pts[0][1]) - 2, 4, 4); }
  const s = rayd.status;
  if (s && s.target_error > 0) {
    const ty = Math.log10(s.target_error);
    if (ty >= y0 && ty <= y1) {
      ctx.strokeStyle = '#c84'; ctx.setLineDash([3, 3]); ctx.beginPath();
      ctx.moveTo(L, Y(ty)); ctx.lineTo(L + W, Y(ty)); ctx.stroke(); ctx.setLineDash([]);
    }
  }
}
function drawHistogram(hg) {
  const c = $('histplot'), ctx = plotSetup(c);
  const counts = hg.counts || [];
  const L = 4, R = 4, T = 12, B = 14, W = c.width - L - R, H = c.height - T - B;
  ctx.fillStyle = '#999';
  ctx.fillText(`luminance (cd/m², half stops); black ${hg.black ?? 0}`, L, 10);
  const max = Math.max(1, ...counts);
  const bw = W / Math.max(1, counts.length);
  ctx.fillStyle = '#ccc';
  counts.forEach((n, i) => {
    if (!n) return;
    const h = Math.log1p(n) / Math.log1p(max) * H; // log counts keep small bins visible
    ctx.fillRect(L + i * bw, T + H - h, Math.max(1, bw - 1), h);
  });
  ctx.fillStyle = '#888';
  const lo = hg.log2_nits_min ?? -12, st = hg.bin_stops || 0.5;
  for (let i = 0; i <= counts.length; i += 8) {
    const stops = lo + i * st;
    const nits = 2 ** stops;
    const lab = nits >= 1 ? String(Math.round(nits)) : nits.toExponential(0);
    ctx.fillText(lab, L + i * bw - (i ? 8 : 0), c.height - 3);
  }
  rayd.histogram = hg;
}
let plotBusy = false;
async function pollPlots() {
  if (plotBusy || !rayd.session || sessionIsLost) return;
  plotBusy = true;
  try {
    const [hist, hg] = await Promise.all([api('GET', `${sessionPath()}/history`),
      api('GET', `${sessionPath()}/histogram`)]);
    rayd.history = hist;
    refreshRecord();
    drawErrorPlot(hist);
    drawHistogram(hg);
  } catch (e) {
    if (e.status) rayd.statusError = e.message;
  } finally { plotBusy = false; }
}

// ---------- pixel probe ----------
function clientToPixel(clientX, clientY) {
  const L = rayd.layout;
  if (!L) return null;
  const r = canvas.getBoundingClientRect();
  const cx = (clientX - r.left) * (canvas.width / r.width); // CSS px -> canvas px (devicePixelRatio)
  const cy = (clientY - r.top) * (canvas.height / r.height);
  const u = (cx - L.ox) / L.vw, v = (cy - L.top) / L.vh; // inside the letterboxed image
  if (u < 0 || u >= 1 || v < 0 || v >= 1) return null;
  return [Math.min(L.width - 1, Math.floor(u * L.width)), Math.min(L.height - 1, Math.floor(v * L.height))];
}
rayd.clientToPixel = clientToPixel;
const fmtN = (v) => (typeof v === 'number' && isFinite(v) ? (Math.abs(v) >= 0.01 && Math.abs(v) < 1e5 ? v.toPrecision(4) : v.toExponential(3)) : '–');
async function probeAt(clientX, clientY) {
  const p = clientToPixel(clientX, clientY);
  if (!p) { $('probe-hint').textContent = 'outside the image'; return; }
  const [x, y] = p;
  $('probe-hint').textContent = 'probing…';
  try {
    const r = await api('GET', `${sessionPath()}/probe?x=${x}&y=${y}`);
    rayd.probe = r;
    $('probe-xy').textContent = `${x}, ${y}`;
    $('probe-rad').textContent = (r.radiance || []).map(fmtN).join(' ') + ' nits';
    $('probe-lum').textContent = `${fmtN(r.luminance_nits)} cd/m²`;
    $('probe-n').textContent = String(r.samples);
    $('probe-se').textContent = (r.standard_error || []).map(fmtN).join(' ');
    $('probe-hint').textContent = 'click the image to read a pixel';
  } catch (e) {
    showError(`The pixel probe failed: ${e.message}`);
    $('probe-hint').textContent = 'probe failed';
  }
}

// ---------- panel collapse ----------
$('panel-toggle').addEventListener('click', () => {
  const c = $('panel').classList.toggle('collapsed');
  $('panel-toggle').textContent = c ? 'show' : 'hide';
  $('panel-toggle').setAttribute('aria-expanded', String(!c));
});

// ---------- display transform and bandwidth (the stream's subscription) ----------
const isHdrName = (d) => /^(hdr10|p3d65-pq|scrgb)/.test(d);
function syncStreamControls() {
  $('display').value = stream.display;
  $('bandwidth').value = stream.encoding;
  // JPEG is for SDR RGBA8 frames only (PROTOCOL.md)
  $('bandwidth').querySelector('option[value=jpeg]').disabled = isHdrName(stream.display);
}
$('display').addEventListener('change', () => {
  stream.display = $('display').value;
  if (isHdrName(stream.display) && stream.encoding === 'jpeg') stream.encoding = 'delta-zstd';
  syncStreamControls();
  sendEdit({ type: 'display', display: stream.display }); // the session's default (PNG, status)
  saveMemory();
  resubscribe();
});
$('bandwidth').addEventListener('change', () => {
  stream.encoding = $('bandwidth').value;
  saveMemory();
  resubscribe();
});

// ---------- exposure: controls.js (EV100 and the offset in stops) ----------

// ---------- bloom, debug view, bounces ----------
$('debugview').addEventListener('change', () => sendEdit({ type: 'debug_view', view: $('debugview').value }));
const bloom = $('bloom');
let bloomTimer = null;
bloom.addEventListener('input', () => {
  $('bloom-out').textContent = bloom.value;
  if (bloomTimer) return;
  bloomTimer = setTimeout(() => { bloomTimer = null; sendEdit({ type: 'bloom', intensity: Number(bloom.value) }); }, 50);
});
$('render-set').addEventListener('click', () => {
  const b = Math.round(Number($('bpt').value)), m = Math.round(Number($('maxb').value));
  if (!(b >= 1 && b <= 64)) { showError('Bounces per tick must be 1 to 64.'); return; }
  if (!(m >= -1 && m <= 1024)) { showError('Max bounces must be -1 (unlimited) to 1024.'); return; }
  sendEdit({ type: 'render', bounces_per_tick: b, max_bounces: m });
});

// ---------- lights, display transform, resolution, HDR10, overlay ----------
const controls = { $, sendEdit, api, sessionPath: () => sessionPath(), showError, rayd };
initControls(controls);
controls.reloadLights = async () => {
  try { const sc = await api('GET', `${sessionPath()}/scene`); rayd.scene = sc; controls.setLights(sc.lights); } catch { /* the status poll reports loss */ }
};

// ---------- start ----------
async function loadScene() {
  const scene = await api('GET', `${sessionPath()}/scene`);
  rayd.scene = scene;
  controls.setLights(scene.lights);
  // the create request (an inline or built-in scene tells its rendering
  // space and EV100, which the listing does not): the service's record,
  // else what this viewer sent
  let create = memory.create;
  try { create = (await api('GET', `${sessionPath()}/record`)).create || create; } catch { /* an older daemon */ }
  controls.setSceneFacts(sceneFacts(create, scene));
  const c0 = scene.cameras && scene.cameras[0];
  if (c0) {
    cam0 = { origin: c0.origin, target: c0.target, up: c0.up || [0, 1, 0], vfov_deg: c0.vfov_deg || 40 };
    if (!cam.origin) Object.assign(cam, cam0);
    else cam.vfov_deg = c0.vfov_deg || cam.vfov_deg;
  }
  return scene;
}
async function start() {
  await initSurface();
  const q = new URLSearchParams(location.search);
  stream.display = q.get('display') || (surface && surface.kind === 'webgpu' ? 'hdr10-1000' : 'sdr-srgb');
  if (q.get('encoding')) stream.encoding = q.get('encoding');
  if (Number(q.get('fps')) > 0) stream.fps = Math.min(240, Number(q.get('fps')));
  try {
    if (q.get('session') && q.get('token')) {
      rayd.session = { id: q.get('session'), token: q.get('token') };
      loadMemory(rayd.session.id);
    } else {
      const [w, h] = wantedSize();
      memory.create = { width: w, height: h };
      if (q.get('scene')) memory.create.scene = q.get('scene');
      const c = await api('POST', '/api/v1/sessions', memory.create);
      rayd.session = { id: c.id, token: c.token };
      rayd.sessionsCreated++;
      const u = new URL(location.href);
      u.searchParams.set('session', c.id); u.searchParams.set('token', c.token);
      history.replaceState(null, '', u);
      if (stream.display !== 'sdr-srgb') memory.edits.display = { type: 'display', display: stream.display };
    }
    syncStreamControls();
    await loadScene();
    saveMemory();
  } catch (e) {
    if (e.status === 404 && rayd.session) {
      syncStreamControls();
      sessionLost();
    } else {
      setConn('no session');
      showError(`Could not start a render session: ${e.message}`);
      return;
    }
  }
  if (!sessionIsLost) {
    if (stream.display !== 'sdr-srgb' && !q.get('session')) sendEdit({ type: 'display', display: stream.display });
    connect();
  }
  pollStatus();
  setInterval(pollStatus, 500);
  pollPlots();
  setInterval(pollPlots, 1000);
}
start();
