// Scene and colour controls of the viewer: exposure as EV100, the light
// editor (intensity in the light's unit, colour in a picker space), the display transform's
// Y_MIN/Y_MAX, blue-fix strength and gamut remap, resolution scale,
// regeneration mode, HDR10 mastering overrides and the SDR overlay.
// Each sends an edit (PROTOCOL.md); the status poll shows what applied.

// Linear Rec.709 -> a picker space (column vectors). acescg and ap0 with
// the Bradford D65->D60 adaptation, rec2020 exact (/work/shared/notes/color.md
// section c: "lin sRGB->AP1 (BFD)", "lin sRGB->AP0 (BFD)", "Rec709->Rec2020");
// p3d65 the inverse of colormath.js's P3D65_TO_REC709.
export const FROM_709 = {
  rec709: [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
  acescg: [[0.6130974024, 0.3395231462, 0.0473794514], [0.0701937225, 0.9163538791, 0.0134523985],
    [0.0206155929, 0.1095697729, 0.8698146342]],
  ap0: [[0.4396329819, 0.3829886982, 0.1773783199], [0.0897764430, 0.8134394287, 0.0967841283],
    [0.0175411704, 0.1115465533, 0.8709122763]],
  rec2020: [[0.6274038959, 0.3292830384, 0.0433130657], [0.0690972894, 0.9195403951, 0.0113623156],
    [0.0163914389, 0.0880133079, 0.8955952532]],
  p3d65: [[0.8224619688, 0.1775380313, 0], [0.0331941988, 0.9668058012, 0], [0.0170826307, 0.0723974407, 0.9105199286]],
};
const apply = (m, v) => m.map((r) => r[0] * v[0] + r[1] * v[1] + r[2] * v[2]);
function inv3(m) {
  const [[a, b, c], [d, e, f], [g, h, i]] = m;
  const A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g, det = a * A + b * B + c * C;
  return [[A / det, -(b * i - c * h) / det, (b * f - c * e) / det],
    [B / det, (a * i - c * g) / det, -(a * f - c * d) / det],
    [C / det, -(a * h - b * g) / det, (a * e - b * d) / det]];
}
export const to709 = (space, v) => apply(inv3(FROM_709[space]), v);

// ---------- what the viewer knows of the scene: rendering space, EV100 ----------
// The luminance rows (Y of the normalised primary matrix) of the three
// rendering spaces (scene-format.md `rendering_space`).
export const LUMA = {
  rec709: [0.2126390059, 0.7151686788, 0.0721923154],
  rec2020: [0.2627002120, 0.6779980715, 0.0593017165],
  acescg: [0.2722287168, 0.6740817658, 0.0536895174],
};
export const SPACE_NAMES = { rec709: 'Rec.709', rec2020: 'Rec.2020', acescg: 'ACEScg' };
// A camera without an exposure has display scale 1: the EV100 of
// 1 / (1.2 * 2^EV100) = 1.
export const EV100_SCALE_ONE = Math.log2(1 / 1.2);
// The built-in scenes (server/scene/builtin.c): Rec.709, no camera exposure.
const BUILTIN = { 'builtin:cornell': true, 'builtin:furnace': true };

// A scene file's camera `exposure` as EV100: {ev100} or {aperture,
// shutter_s, iso} (scene-format.md); undefined without one.
export function ev100OfExposure(x) {
  if (!x || typeof x !== 'object') return undefined;
  if (typeof x.ev100 === 'number') return x.ev100;
  const { aperture: n, shutter_s: t, iso } = x;
  if (n > 0 && t > 0 && iso > 0) return Math.log2((n * n) / t) - Math.log2(iso / 100);
  return undefined;
}

// The rendering space from the scene listing's light colours, which are
// normalised to unit luminance in that space: the space whose luminance
// row gives 1 for every chromatic light. null when no light tells (grey
// lights give 1 in every space, and their numbers are the same in all).
export function inferSpace(lights) {
  let cands = Object.keys(LUMA), told = false;
  for (const l of lights || []) {
    const c = l.color;
    if (!Array.isArray(c) || l.textured || !(Math.max(...c) > 0)) continue;
    const fit = cands.filter((s) => Math.abs(LUMA[s][0] * c[0] + LUMA[s][1] * c[1] + LUMA[s][2] * c[2] - 1) < 1e-4);
    if (fit.length && fit.length < cands.length) told = true;
    if (fit.length) cands = fit;
  }
  return told && cands.length === 1 ? cands[0] : null;
}

// The session's rendering space and its scene's EV100, from (in order)
// the service's scene listing (`rendering_space`, `cameras[0].ev100`), the
// scene in the create request (an inline scene, or a built-in one by name:
// for an older service without them), and for the space the lights'
// colours. space / ev100 are null where unknown.
export function sceneFacts(create, listing) {
  const f = { space: null, spaceFrom: '', ev100: null, evFrom: '' };
  if (listing && LUMA[listing.rendering_space]) { f.space = listing.rendering_space; f.spaceFrom = 'the service'; }
  const c0 = listing && listing.cameras && listing.cameras[0];
  if (c0 && typeof c0.ev100 === 'number') { f.ev100 = c0.ev100; f.evFrom = 'the service'; }
  const sc = create && create.scene;
  if (sc && typeof sc === 'object') {
    if (!f.space && LUMA[sc.rendering_space || 'rec709']) { f.space = sc.rendering_space || 'rec709'; f.spaceFrom = 'the scene'; }
    if (f.ev100 === null) {
      const e = ev100OfExposure(sc.camera && sc.camera.exposure);
      f.ev100 = e === undefined ? EV100_SCALE_ONE : e;
      f.evFrom = e === undefined ? 'no camera exposure: scale 1' : "the scene's camera";
    }
  } else if (typeof sc === 'string' && BUILTIN[sc]) {
    if (!f.space) { f.space = 'rec709'; f.spaceFrom = sc; }
    if (f.ev100 === null) { f.ev100 = EV100_SCALE_ONE; f.evFrom = `${sc}, no camera exposure: scale 1`; }
  }
  if (!f.space && listing) {
    const s = inferSpace(listing.lights);
    if (s) { f.space = s; f.spaceFrom = "the lights' colours"; }
  }
  return f;
}
export const from709 = (space, v) => apply(FROM_709[space], v);
const srgbDecode = (c) => (c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4);
const srgbEncode = (c) => (c <= 0.0031308 ? 12.92 * c : 1.055 * c ** (1 / 2.4) - 0.055);
export function hexToLinear(hex) {
  const n = parseInt(hex.slice(1), 16);
  return [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((v) => srgbDecode(v / 255));
}
export function linearToHex(rgb) {
  const m = Math.max(...rgb, 1e-9);
  const k = m > 1 ? 1 / m : 1; // the swatch shows the hue; the numbers keep the scale
  return '#' + rgb.map((v) => Math.round(255 * srgbEncode(Math.min(1, Math.max(0, v * k))))
    .toString(16).padStart(2, '0')).join('');
}

// Display-primaries presets for the gamut remap (color.md section c)
export const REMAP = {
  none: null,
  p3: { primaries: [[0.680, 0.320], [0.265, 0.690], [0.150, 0.060]], white: [0.3127, 0.3290] },
  adobergb: { primaries: [[0.64, 0.33], [0.21, 0.71], [0.15, 0.06]], white: [0.3127, 0.3290] },
};
export const MASTERING = {
  rec2020: { primaries: [[0.708, 0.292], [0.170, 0.797], [0.131, 0.046]], white: [0.3127, 0.3290] },
  p3d65: { primaries: [[0.680, 0.320], [0.265, 0.690], [0.150, 0.060]], white: [0.3127, 0.3290] },
};

const r4 = (v) => +Number(v).toPrecision(6);

// Wires the controls; ctx: {$, sendEdit, api, sessionPath, showError, rayd}.
// It adds ctx.setLights(listing lights), ctx.setSceneFacts(sceneFacts(...)),
// ctx.fromStatus(status) and ctx.uploadOverlay(blob).
export function initControls(ctx) {
  const { $, sendEdit, showError, rayd } = ctx;
  // fields the user is editing are not overwritten from the status until applied
  const dirty = new Set();
  for (const id of ['y-min', 'y-max', 'mdcv-max', 'mdcv-min', 'overlay-nits', 'bpt', 'maxb'])
    $(id).addEventListener('input', () => dirty.add(id));
  const clean = (...ids) => ids.forEach((id) => dirty.delete(id));
  $('render-set').addEventListener('click', () => clean('bpt', 'maxb'));

  // ---------- the scene: rendering space and EV100 (sceneFacts) ----------
  let facts = { space: null, ev100: null };
  const renderSpace = () => facts.space || 'rec709';
  ctx.setSceneFacts = (f) => {
    facts = f;
    rayd.sceneFacts = f;
    $('light-render-space').textContent = f.space
      ? `listed colours are in the rendering space, ${SPACE_NAMES[f.space]} (from ${f.spaceFrom})`
      : 'the service does not report the rendering space: listed colours are shown as Rec.709';
    showEv();
    showLight();
  };

  // ---------- exposure: EV100 (the scene's, less the offset in stops) ----------
  // The service takes an offset in stops on top of the scene's EV100
  // (PROTOCOL.md `exposure`): EV100 = scene EV100 - stops, and the display
  // scale is 1 / (1.2 * 2^EV100).
  const ev = $('ev100'), expo = $('exposure');
  let stops = 0, expoTimer = null, hold = null;
  // (the box is rewritten unless the user is typing in it: 'input' marks it, 'change' commits)
  function showEv() {
    const known = typeof facts.ev100 === 'number';
    ev.disabled = !known;
    $('ev100-scene').textContent = known
      ? `scene EV100 ${(+facts.ev100.toFixed(2))} (${facts.evFrom})`
      : "the service does not report this scene's EV100: the offset below is on top of it";
    if (known && !dirty.has('ev100')) ev.value = String(+(facts.ev100 - stops).toFixed(2));
    if (!known) ev.value = '';
    const k = known ? 1 / (1.2 * 2 ** (facts.ev100 - stops)) : null;
    $('ev100-scale').textContent = known ? `display scale ${k.toPrecision(3)}` : `scale ×2^${stops} of the scene's`;
    expo.value = String(stops);
    $('exposure-out').textContent = String(+stops.toFixed(2));
  }
  function sendStops(v) {
    stops = v;
    hold = { stops: v, until: performance.now() + 3000 }; // the status may still show the old value
    sendEdit({ type: 'exposure', stops: v });
  }
  ev.addEventListener('input', () => dirty.add('ev100'));
  ev.addEventListener('change', () => {
    const e = Number(ev.value);
    clean('ev100');
    if (typeof facts.ev100 !== 'number') return;
    const st = +(facts.ev100 - e).toFixed(6);
    if (ev.value === '' || !isFinite(e) || !(Math.abs(st) <= 64)) {
      showError(`EV100 must be within 64 stops of the scene's (${+facts.ev100.toFixed(2)}).`); showEv(); return;
    }
    sendStops(st);
    showEv();
  });
  expo.addEventListener('input', () => {
    stops = Number(expo.value);
    $('exposure-out').textContent = expo.value;
    showEv();
    if (expoTimer) return;
    expoTimer = setTimeout(() => { expoTimer = null; sendStops(Number(expo.value)); }, 50);
  });
  // the status's exposure_stops, unless the user is moving the control
  function exposureFromStatus(s) {
    if (typeof s.exposure_stops !== 'number' || expoTimer || document.activeElement === expo) return;
    if (hold && s.exposure_stops !== hold.stops && performance.now() < hold.until) return;
    hold = null;
    if (s.exposure_stops !== stops) { stops = s.exposure_stops; showEv(); }
  }

  // ---------- light editor ----------
  let lights = [];
  let space = 'rec709';
  const lightSel = $('light-index');
  let shown = '';
  // force: a light chosen; otherwise (a reloaded listing) the fields keep
  // what the user typed unless the light itself changed
  function showLight(force = true) {
    const l = lights[Number(lightSel.value)];
    if (!l) return;
    const key = JSON.stringify(l);
    if (!force && key === shown) return;
    shown = key;
    // point and spot lights may swap types; the others' type is the scene's (PROTOCOL.md)
    const pointlike = l.kind === 'point' || l.kind === 'spot';
    $('light-kind').textContent = pointlike ? '' : `${l.kind}${l.textured ? ' (textured)' : ''}`;
    $('light-kind-sel').hidden = !pointlike;
    if (pointlike) $('light-kind-sel').value = l.kind;
    showShape(l, pointlike ? $('light-kind-sel').value : l.kind);
    $('light-unit').textContent = l.unit || '';
    $('light-intensity').value = l.intensity !== undefined ? r4(l.intensity) : '';
    // the listing's colour is in the rendering space, at unit luminance
    const c709 = to709(renderSpace(), l.color ? l.color : [1, 1, 1]);
    const c = from709(space, c709);
    ['r', 'g', 'b'].forEach((k, i) => { $(`light-${k}`).value = r4(c[i]); });
    $('light-swatch').value = linearToHex(c709);
    const editable = l.intensity !== undefined && !l.textured && l.kind !== 'env';
    for (const id of ['light-intensity', 'light-r', 'light-g', 'light-b', 'light-swatch', 'light-apply'])
      $(id).disabled = !editable;
  }
  // the shape fields of a light of this kind: a spot's cone and blend, a
  // sphere's radius, a sun's angular size (a point made a spot starts from
  // the scene format's 45-degree cone, blend 0.15)
  function showShape(l, kind) {
    const spot = kind === 'spot';
    $('light-cone-l').hidden = $('light-blend-l').hidden = !spot;
    $('light-radius-l').hidden = kind !== 'sphere';
    $('light-size-l').hidden = kind !== 'sun';
    if (spot) {
      $('light-cone').value = r4(l.cone_angle_deg !== undefined ? l.cone_angle_deg : 45);
      $('light-blend').value = r4(l.blend !== undefined ? l.blend : 0.15);
    }
    if (l.radius !== undefined) $('light-radius').value = r4(l.radius);
    if (l.angular_diameter_deg !== undefined) $('light-size').value = r4(l.angular_diameter_deg);
  }
  $('light-kind-sel').addEventListener('change', () => {
    const l = lights[Number(lightSel.value)];
    if (l) showShape(l, $('light-kind-sel').value);
  });
  ctx.setLights = (ls) => {
    lights = ls || [];
    const cur = lightSel.value;
    lightSel.replaceChildren(...lights.map((l) => {
      const o = document.createElement('option');
      o.value = String(l.index); o.textContent = `${l.index}: ${l.kind}`;
      return o;
    }));
    if (cur && lights.some((l) => String(l.index) === cur)) lightSel.value = cur;
    $('lights-box').hidden = !lights.length;
    showLight(lightSel.value !== cur);
  };
  lightSel.addEventListener('change', () => showLight(true));
  $('light-space').addEventListener('change', () => {
    // the same colour in the new space's numbers
    const v = ['r', 'g', 'b'].map((k) => Number($(`light-${k}`).value) || 0);
    const c = from709($('light-space').value, to709(space, v));
    space = $('light-space').value;
    ['r', 'g', 'b'].forEach((k, i) => { $(`light-${k}`).value = r4(c[i]); });
  });
  $('light-swatch').addEventListener('input', () => {
    const c = from709(space, hexToLinear($('light-swatch').value));
    ['r', 'g', 'b'].forEach((k, i) => { $(`light-${k}`).value = r4(c[i]); });
  });
  for (const k of ['r', 'g', 'b']) $(`light-${k}`).addEventListener('change', () => {
    const v = ['r', 'g', 'b'].map((q) => Number($(`light-${q}`).value) || 0);
    $('light-swatch').value = linearToHex(to709(space, v));
  });
  $('light-apply').addEventListener('click', async () => {
    const l = lights[Number(lightSel.value)];
    if (!l) return;
    const I = Number($('light-intensity').value);
    const col = ['r', 'g', 'b'].map((k) => Number($(`light-${k}`).value));
    if (!(I > 0)) { showError(`The intensity must be above 0 ${l.unit || ''}.`); return; }
    if (col.some((v) => !(v >= 0)) || !col.some((v) => v > 0)) { showError('The colour needs numbers of at least 0, not all 0.'); return; }
    const e = { type: 'light', index: l.index, intensity: I, color: col, color_space: space };
    const kind = l.kind === 'point' || l.kind === 'spot' ? $('light-kind-sel').value : l.kind;
    if (kind !== l.kind) e.kind = kind;
    if (kind === 'spot') {
      const a = Number($('light-cone').value), b = Number($('light-blend').value);
      if (!(a > 0 && a <= 180) || !(b >= 0 && b <= 1)) { showError('The cone is 0 to 180° (above 0), the blend 0 to 1.'); return; }
      // a point light of the scene file has no direction: the spot points down
      if (l.kind === 'point' && !l.direction) e.direction = [0, -1, 0];
      e.cone_angle_deg = a; e.blend = b;
    } else if (kind === 'sphere') {
      const r = Number($('light-radius').value);
      if (!(r > 0)) { showError('The radius must be above 0 m.'); return; }
      e.radius = r;
    } else if (kind === 'sun') {
      const d = Number($('light-size').value);
      if (!(d > 0 && d < 180)) { showError('The sun\'s size is above 0 and below 180°.'); return; }
      e.angular_diameter_deg = d;
    }
    sendEdit(e);
    setTimeout(() => ctx.reloadLights(), 400);
  });

  // ---------- display transform: Y_MIN/Y_MAX, blue fix, gamut remap ----------
  $('tone-apply').addEventListener('click', () => {
    const y0 = Number($('y-min').value), y1 = Number($('y-max').value);
    if (!(y0 > 0 && y0 <= 0.02)) { showError('Y_MIN must be above 0 and at most 0.02 cd/m².'); return; }
    if (!(y1 >= 48 && y1 <= 10000)) { showError('Y_MAX must be 48 to 10000 cd/m².'); return; }
    clean('y-min', 'y-max');
    sendEdit({ type: 'display', y_min: y0, y_max: y1 });
  });
  const bf = $('blue-fix');
  let bfTimer = null;
  bf.addEventListener('input', () => {
    $('blue-fix-out').textContent = bf.value;
    if (bfTimer) return;
    bfTimer = setTimeout(() => { bfTimer = null; sendEdit({ type: 'display', blue_fix: Number(bf.value) }); }, 80);
  });
  $('remap').addEventListener('change', () => sendEdit({ type: 'display', remap: REMAP[$('remap').value] }));

  // ---------- resolution scale, regeneration ----------
  const rs = $('res-scale');
  let rsTimer = null;
  rs.addEventListener('input', () => {
    $('res-scale-out').textContent = rs.value;
    if (rsTimer) clearTimeout(rsTimer);
    rsTimer = setTimeout(() => { rsTimer = null; sendEdit({ type: 'resolution_scale', scale: Number(rs.value) }); }, 150);
  });
  $('regen').addEventListener('change', () => sendEdit({ type: 'render', regen: $('regen').value }));

  // ---------- HDR10 mastering metadata ----------
  $('mdcv-apply').addEventListener('click', () => {
    const mx = Number($('mdcv-max').value), mn = Number($('mdcv-min').value);
    if (!(mx >= 1 && mx <= 10000)) { showError('The mastering maximum must be 1 to 10000 cd/m².'); return; }
    if (!(mn >= 0 && mn <= 100 && mn < mx)) { showError('The mastering minimum must be 0 to 100 cd/m² and below the maximum.'); return; }
    clean('mdcv-max', 'mdcv-min');
    sendEdit({ type: 'hdr10', max_nits: mx, min_nits: mn, ...MASTERING[$('mdcv-pri').value] });
  });
  $('mdcv-reset').addEventListener('click', () => { clean('mdcv-max', 'mdcv-min'); sendEdit({ type: 'hdr10', reset: true }); });

  // ---------- SDR overlay ----------
  const on = $('overlay-nits');
  on.addEventListener('change', () => {
    const n = Number(on.value);
    if (!(n >= 80 && n <= 300)) { showError('The overlay white must be 80 to 300 cd/m².'); return; }
    clean('overlay-nits');
    sendEdit({ type: 'overlay', nits: n });
  });
  ctx.uploadOverlay = async (blob) => {
    try { await ctx.api('PUT', `${ctx.sessionPath()}/overlay`, blob, 'image/png'); } catch (e) {
      showError(`The overlay was refused: ${e.message}`);
    }
  };
  rayd.uploadOverlay = ctx.uploadOverlay;
  $('overlay-file').addEventListener('change', () => {
    const f = $('overlay-file').files[0];
    if (f) ctx.uploadOverlay(f);
  });
  $('overlay-remove').addEventListener('click', async () => {
    try { await ctx.api('DELETE', `${ctx.sessionPath()}/overlay`); } catch (e) { showError(`Could not remove the overlay: ${e.message}`); }
  });

  // ---------- the status, reflected in the controls not being edited ----------
  ctx.fromStatus = (s) => {
    const idle = (el) => document.activeElement !== el && !dirty.has(el.id);
    exposureFromStatus(s);
    if (typeof s.bounces_per_tick === 'number' && idle($('bpt'))) $('bpt').value = s.bounces_per_tick;
    if (typeof s.max_bounces === 'number' && idle($('maxb'))) $('maxb').value = s.max_bounces;
    if (typeof s.y_min === 'number' && idle($('y-min'))) $('y-min').value = s.y_min;
    if (typeof s.y_max === 'number' && idle($('y-max'))) $('y-max').value = s.y_max;
    if (typeof s.blue_fix === 'number' && idle(bf) && !bfTimer) { bf.value = s.blue_fix; $('blue-fix-out').textContent = String(s.blue_fix); }
    if ('remap' in s && idle($('remap'))) {
      const k = !s.remap ? 'none' : Object.keys(REMAP).find((n) => REMAP[n] &&
        Math.abs(REMAP[n].primaries[1][0] - s.remap.primaries[1][0]) < 1e-3) || 'none';
      $('remap').value = k;
    }
    if (typeof s.resolution_scale === 'number' && idle(rs) && !rsTimer) {
      rs.value = s.resolution_scale; $('res-scale-out').textContent = String(s.resolution_scale);
      $('res-px').textContent = s.render_width ? `${s.render_width}×${s.render_height} rendered` : '';
    }
    if (s.regen && idle($('regen'))) $('regen').value = s.regen;
    if (s.hdr10) {
      const m = s.hdr10;
      $('mdcv-status').textContent = `${m.min_nits} – ${m.max_nits} cd/m², R ${m.primaries[0].join(', ')} ` +
        `G ${m.primaries[1].join(', ')} B ${m.primaries[2].join(', ')}, white ${m.white.join(', ')}`;
      if (idle($('mdcv-max'))) $('mdcv-max').value = m.max_nits;
      if (idle($('mdcv-min'))) $('mdcv-min').value = m.min_nits;
    }
    if ('overlay' in s) $('overlay-state').textContent = s.overlay ? `on, white ${s.overlay_nits} cd/m²` : 'none';
    if (typeof s.overlay_nits === 'number' && idle(on)) on.value = s.overlay_nits;
  };
}
