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
  const ox = (cw - vw) >> 1, oy = (ch - vh) >> 1;
  gl.viewport(ox, oy, vw, vh);
  // where the image lies, in canvas pixels from the top-left (for the probe)
  rayd.layout = { ox, oy, top: ch - oy - vh, vw, vh, cw, ch, width: h.width, height: h.height };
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
    else if (m.type === 'ack') { rayd.acks++; rayd.lastAck = m; }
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
  pointers.set(e.pointerId, { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY, t0: performance.now() });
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
  if (!p.moved && Math.hypot(e.clientX - p.x0, e.clientY - p.y0) < 4) return; // still a click
  p.moved = true;
  p.x = e.clientX; p.y = e.clientY;
  if (dx || dy) orbit(dx, dy);
});
const endPointer = (e) => { pointers.delete(e.pointerId); if (!pointers.size) canvas.classList.remove('dragging'); };
canvas.addEventListener('pointerup', (e) => {
  const p = pointers.get(e.pointerId);
  const single = pointers.size === 1;
  endPointer(e);
  if (p && single && !p.moved && Math.hypot(e.clientX - p.x0, e.clientY - p.y0) < 4 &&
      performance.now() - p.t0 < 800) probeAt(e.clientX, e.clientY);
});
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
    updateProgress(s);
    if (s.last_edit_error) showError(`An edit could not be applied: ${s.last_edit_error}`);
  } catch (e) {
    if (e.status) rayd.statusError = e.message; // the socket's reconnect logic reports loss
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
  if (plotBusy || !rayd.session) return;
  plotBusy = true;
  try {
    const [hist, hg] = await Promise.all([api('GET', `${sessionPath()}/history`),
      api('GET', `${sessionPath()}/histogram`)]);
    rayd.history = hist;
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

// ---------- display, bloom, debug view, bounces ----------
$('display').addEventListener('change', () => sendEdit({ type: 'display', display: $('display').value }));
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
  pollPlots();
  setInterval(pollPlots, 1000);
}
start();
