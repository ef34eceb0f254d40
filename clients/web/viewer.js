// rayd browser viewer: session, frame stream, WebGL2 display, orbit camera,
// status panel, exposure, reconnect. Plain ES module, no build step.

const $ = (id) => document.getElementById(id);
const canvas = $('view');
const errorEl = $('error');

const rayd = (window.rayd = {
  frames: 0, lastFrame: null, status: null, session: null,
  errors: [], acks: 0, connects: 0, state: 'starting',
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
async function api(method, path, body) {
  const headers = {};
  if (rayd.session) headers.Authorization = `Bearer ${rayd.session.token}`;
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const r = await fetch(path, { method, headers,
    body: body === undefined ? undefined : JSON.stringify(body) });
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
    max_cll: d.getUint16(124, true), max_fall: d.getUint16(126, true),
    header_bytes: headerBytes,
  };
  if (headerBytes + h.payload_bytes !== buf.byteLength) throw new Error('frame length does not match its header');
  const bpp = FORMAT_BYTES[h.format];
  if (!bpp) throw new Error(`unknown pixel format ${h.format}`);
  if (h.raw_bytes !== h.width * h.height * bpp) throw new Error('raw_bytes does not match the size');
  return h;
}

// ---------- WebGL2 display ----------
const gl = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true });
let tex = null, prog = null, texW = 0, texH = 0;
function initGL() {
  if (!gl) { showError('This browser has no WebGL2; the viewer cannot draw frames.'); return; }
  const vs = `#version 300 es
    out vec2 uv;
    void main() {
      vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
      uv = vec2(p.x, 1.0 - p.y); // frame row 0 is the top of the image
      gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
    }`;
  const fs = `#version 300 es
    precision highp float;
    in vec2 uv; uniform sampler2D img; out vec4 color;
    void main() { color = vec4(texture(img, uv).rgb, 1.0); }`;
  const sh = (type, src) => {
    const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  };
  prog = gl.createProgram();
  gl.attachShader(prog, sh(gl.VERTEX_SHADER, vs));
  gl.attachShader(prog, sh(gl.FRAGMENT_SHADER, fs));
  gl.linkProgram(prog);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
  tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  gl.clearColor(0.07, 0.07, 0.07, 1);
  gl.clear(gl.COLOR_BUFFER_BIT);
}

function fitCanvas() {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  return [w, h];
}

function draw(h, pixels) {
  if (!gl || !prog) return;
  fitCanvas();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  if (h.format !== 1) { showError(`frame format ${h.format} is not shown by this viewer yet (SDR RGBA8 only)`); return; }
  if (texW !== h.width || texH !== h.height) {
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, h.width, h.height, 0, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    texW = h.width; texH = h.height;
  } else {
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, h.width, h.height, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  }
  // letterbox: keep the frame's aspect ratio
  const cw = canvas.width, ch = canvas.height;
  const s = Math.min(cw / h.width, ch / h.height);
  const vw = Math.round(h.width * s), vh = Math.round(h.height * s);
  gl.viewport(0, 0, cw, ch); gl.clear(gl.COLOR_BUFFER_BIT);
  gl.viewport((cw - vw) >> 1, (ch - vh) >> 1, vw, vh);
  gl.useProgram(prog);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
}

// ---------- decode worker (one frame in flight, latest wins) ----------
const worker = new Worker(new URL('./decode-worker.js', import.meta.url), { type: 'module' });
let inFlight = null, pending = null, nextId = 1;
worker.onmessage = (ev) => {
  const job = inFlight; inFlight = null;
  if (ev.data.error) showError(`Could not decode a frame: ${ev.data.error}`);
  else if (job) {
    draw(job.h, new Uint8Array(ev.data.pixels));
    rayd.lastFrame = { sequence: job.h.sequence, spp_mean: job.h.spp_mean, spp_min: job.h.spp_min,
      edit_seq: job.h.edit_seq, width: job.h.width, height: job.h.height, error: job.h.error,
      flags: job.h.flags };
    rayd.frames++;
    $('framecount').textContent = String(rayd.frames);
  }
  pump();
};
worker.onerror = (e) => showError(`The decoder failed to start: ${e.message || e}`);
function pump() {
  if (inFlight || !pending) return;
  inFlight = pending; pending = null;
  const { h, buf } = inFlight;
  const payload = buf.slice(h.header_bytes);
  worker.postMessage({ id: nextId++, payload, rawBytes: h.raw_bytes, encoding: h.encoding }, [payload]);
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

// ---------- stream + reconnect ----------
let ws = null, retries = 0, retryTimer = null, closing = false, editId = 1;
const MAX_RETRIES = 12;
function streamURL() {
  const { id, token } = rayd.session;
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  return `${proto}//${location.host}/api/v1/sessions/${encodeURIComponent(id)}/stream` +
    `?token=${encodeURIComponent(token)}&display=sdr-srgb&fps=30`;
}
function connect() {
  retryTimer = null;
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
    else if (m.type === 'ack') rayd.acks++;
  };
  s.onclose = (ev) => {
    if (ws !== s) return;
    ws = null;
    if (closing) { setConn('closed'); return; }
    scheduleReconnect(ev.code);
  };
}
async function scheduleReconnect(code) {
  if (retries >= MAX_RETRIES) {
    setConn('disconnected');
    showError('The connection to the renderer was lost and could not be re-established. Reload the page to try again.');
    return;
  }
  const delay = Math.min(8000, 250 * 2 ** retries) * (0.75 + Math.random() * 0.5);
  retries++;
  setConn(`connection lost (code ${code}); retrying in ${(delay / 1000).toFixed(1)} s`);
  retryTimer = setTimeout(async () => {
    try { await api('GET', sessionPath()); }
    catch (e) {
      if (e.status === 404) {
        setConn('session lost');
        showError('The renderer no longer has this session (it may have restarted). Reload without ?session= to start a new one.');
        return;
      }
    }
    connect();
  }, delay);
}
function sendEdit(edit) {
  if (!ws || ws.readyState !== WebSocket.OPEN) return false;
  ws.send(JSON.stringify({ ...edit, id: editId++ }));
  return true;
}
rayd.sendEdit = sendEdit;

// ---------- orbit camera ----------
const cam = { origin: null, target: null, up: [0, 1, 0] };
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => scale(a, 1 / (Math.hypot(...a) || 1));
function rotate(v, axis, ang) { // Rodrigues
  const k = norm(axis), c = Math.cos(ang), s = Math.sin(ang);
  return add(add(scale(v, c), scale(cross(k, v), s)), scale(k, dot(k, v) * (1 - c)));
}
function orbit(dx, dy) {
  if (!cam.origin) return;
  const up = norm(cam.up);
  let off = sub(cam.origin, cam.target);
  off = rotate(off, up, -dx * 0.008);
  const right = cross(up, norm(off));
  const rotated = rotate(off, right, dy * 0.008);
  // keep away from the poles
  if (Math.abs(dot(norm(rotated), up)) < 0.98) off = rotated;
  cam.origin = add(cam.target, off);
  queueCamera();
}
function dolly(factor) {
  if (!cam.origin) return;
  const off = sub(cam.origin, cam.target);
  const len = Math.hypot(...off);
  const nl = Math.min(1e4, Math.max(1e-3, len * factor));
  cam.origin = add(cam.target, scale(off, nl / (len || 1)));
  queueCamera();
}
let camTimer = null, camLast = 0, camDirty = false;
const CAM_INTERVAL = 33; // ~30 edits/s
function queueCamera() {
  camDirty = true;
  if (camTimer) return;
  const wait = Math.max(0, camLast + CAM_INTERVAL - performance.now());
  camTimer = setTimeout(flushCamera, wait);
}
function flushCamera() {
  camTimer = null;
  if (!camDirty) return;
  camDirty = false; camLast = performance.now();
  sendEdit({ type: 'camera', origin: cam.origin.map((v) => +v.toFixed(6)) });
}
const pointers = new Map();
canvas.addEventListener('pointerdown', (e) => {
  canvas.setPointerCapture(e.pointerId);
  pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
  canvas.classList.add('dragging');
});
canvas.addEventListener('pointermove', (e) => {
  const p = pointers.get(e.pointerId);
  if (!p) return;
  const dx = e.clientX - p.x, dy = e.clientY - p.y;
  if (pointers.size === 2) { // pinch: dolly by distance change
    const [a, b] = [...pointers.values()];
    const d0 = Math.hypot(a.x - b.x, a.y - b.y);
    p.x = e.clientX; p.y = e.clientY;
    const d1 = Math.hypot(a.x - b.x, a.y - b.y);
    if (d0 > 0 && d1 > 0) dolly(d0 / d1);
    return;
  }
  p.x = e.clientX; p.y = e.clientY;
  if (dx || dy) orbit(dx, dy);
});
const endPointer = (e) => { pointers.delete(e.pointerId); if (!pointers.size) canvas.classList.remove('dragging'); };
canvas.addEventListener('pointerup', endPointer);
canvas.addEventListener('pointercancel', endPointer);
canvas.addEventListener('wheel', (e) => { e.preventDefault(); dolly(Math.exp(e.deltaY * 0.001)); }, { passive: false });

// ---------- exposure ----------
const expo = $('exposure');
let expoTimer = null;
expo.addEventListener('input', () => {
  $('exposure-out').textContent = expo.value;
  if (expoTimer) return;
  expoTimer = setTimeout(() => { expoTimer = null; sendEdit({ type: 'exposure', stops: Number(expo.value) }); }, 50);
});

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
async function pollStatus() {
  try {
    const s = await api('GET', sessionPath());
    rayd.status = s;
    $('spp').textContent = `${fmt(s.spp && s.spp.mean, 1)} (min ${s.spp ? s.spp.min : '–'})`;
    $('rays').textContent = fmtRate(s.rays_per_second);
    $('elapsed').textContent = `${fmt(s.seconds, 1)} s`;
    $('relmse').textContent = s.relmse_estimate >= 0 ? s.relmse_estimate.toExponential(2) : 'not yet';
    $('nan').textContent = String(s.nan_inf_dropped ?? '–');
    $('editseq').textContent = String(s.edit_seq ?? '–');
    if (s.last_edit_error) showError(`An edit could not be applied: ${s.last_edit_error}`);
  } catch (e) {
    if (e.status) rayd.statusError = e.message; // the socket's reconnect logic reports loss
  }
}

// ---------- start ----------
async function start() {
  try { initGL(); } catch (e) { showError(`WebGL setup failed: ${e.message}`); }
  const q = new URLSearchParams(location.search);
  try {
    if (q.get('session') && q.get('token')) {
      rayd.session = { id: q.get('session'), token: q.get('token') };
    } else {
      let [w, h] = fitCanvas();
      const k = Math.min(1, 3840 / w, 2160 / h);
      w = Math.max(1, Math.floor(w * k)); h = Math.max(1, Math.floor(h * k));
      const c = await api('POST', '/api/v1/sessions', { width: w, height: h });
      rayd.session = { id: c.id, token: c.token };
      const u = new URL(location.href);
      u.searchParams.set('session', c.id); u.searchParams.set('token', c.token);
      history.replaceState(null, '', u);
    }
    const scene = await api('GET', `${sessionPath()}/scene`);
    const c0 = scene.cameras && scene.cameras[0];
    if (c0) { cam.origin = c0.origin; cam.target = c0.target; cam.up = c0.up || [0, 1, 0]; }
  } catch (e) {
    setConn('no session');
    showError(`Could not start a render session: ${e.message}`);
    return;
  }
  connect();
  pollStatus();
  setInterval(pollStatus, 500);
}
start();
