// Colour math of the viewer's HDR path: PQ decode, Rec.2020 -> Rec.709, the
// simple SDR tonemap for HDR frames on SDR surfaces. One source for the JS
// reference (tests), the GLSL (WebGL2) and the WGSL (WebGPU) versions: the
// shader functions are generated from the constants below.

// SMPTE ST 2084 (= ITU-R BT.2100 table 4) constants, as in
// aces-dev lib/ACESlib.Utilities_Color.ctl and OCIO Displays.cpp
// (/work/shared/notes/color.md section d).
export const PQ = {
  m1: 2610 / 16384,       // 0.1593017578125
  m2: (2523 / 4096) * 128, // 78.84375
  c1: 3424 / 4096,        // 0.8359375 = c3 - c2 + 1
  c2: (2413 / 4096) * 32, // 18.8515625
  c3: (2392 / 4096) * 32, // 18.6875
  peak: 10000,            // cd/m² at signal 1.0
};

// Linear Rec.2020 -> linear Rec.709 (both D65, no adaptation), row-major,
// out = M * in. Computed as inverse(Rec709->XYZ) * Rec2020->XYZ from the
// matrices in color.md section c (derived from the ITU-R BT.709 and BT.2020
// primaries); it matches ITU-R BT.2087-0 section 2 to its 4 printed digits.
export const REC2020_TO_REC709 = [
  [1.6604910020, -0.5876411387, -0.0728498632],
  [-0.1245504746, 1.1328998970, -0.0083494227],
  [-0.0181507633, -0.1005788981, 1.1187296614],
];

// Linear P3-D65 -> linear Rec.709 (frames with primaries 12, the
// p3d65-pq-1000 display): inverse(Rec709->XYZ) * P3D65->XYZ, the latter
// from the P3-D65 primaries and D65 white in color.md section c.
export const P3D65_TO_REC709 = [
  [1.2249401762, -0.2249401763, 0.0],
  [-0.0420569547, 1.0420569547, 0.0],
  [-0.0196375546, -0.0786360456, 1.0982736002],
];
export const IDENTITY3 = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
// the matrix to Rec.709 for a frame's H.273 primaries code (frame.md)
export function toRec709Matrix(primaries) {
  return primaries === 9 ? REC2020_TO_REC709 : primaries === 12 ? P3D65_TO_REC709 : IDENTITY3;
}
// column-major flat (GLSL uniformMatrix3fv / WGSL mat3x3f columns)
export function columnMajor(m) { return [0, 1, 2].flatMap((c) => [m[0][c], m[1][c], m[2][c]]); }

// The SDR white level: 1.0 on the extended-sRGB canvas (and SDR white on
// the WebGL2 canvas) is 203 cd/m², ITU-R BT.2408's HDR reference white
// ("graphics white"), which PQ content is mastered to put diffuse white at;
// the WebGPU HDR explainer suggests the same. 80 cd/m² (scRGB's 1.0) would
// show ACES' HDR output 2.5x brighter than its SDR output. scRGB frames are
// converted to nits (x 80, frame.md) and then share this white level, so an
// hdr10 and an scrgb subscription look the same.
export const SDR_WHITE_NITS = 203;
export const SCRGB_NITS = 80;

// The simple tonemap for HDR frames shown on an SDR surface: linear up to
// KNEE of SDR white, then an exponential shoulder that reaches 1.0 only at
// infinity (slope 1 at the knee), applied to max(r,g,b) so hues keep.
export const KNEE = 0.8;

// ---------- JS reference ----------
export function pqToNits(e) {
  const { m1, m2, c1, c2, c3, peak } = PQ;
  const p = Math.pow(Math.max(e, 0), 1 / m2);
  return peak * Math.pow(Math.max(p - c1, 0) / (c2 - c3 * p), 1 / m1);
}
export function nitsToPq(l) {
  const { m1, m2, c1, c2, c3, peak } = PQ;
  const y = Math.pow(Math.max(l, 0) / peak, m1);
  return Math.pow((c1 + c2 * y) / (1 + c3 * y), m2);
}
export function rec2020ToRec709(rgb) {
  return REC2020_TO_REC709.map((r) => r[0] * rgb[0] + r[1] * rgb[1] + r[2] * rgb[2]);
}
// PQ Rec.2020 signal -> linear extended sRGB (Rec.709), 1.0 = SDR_WHITE_NITS
export function pq2020ToLinear709(sig) {
  return rec2020ToRec709(sig.map(pqToNits)).map((v) => v / SDR_WHITE_NITS);
}
export function scrgbToLinear(rgb) { return rgb.map((v) => (v * SCRGB_NITS) / SDR_WHITE_NITS); }
export function tonemapSDR(rgb) {
  const c = rgb.map((v) => Math.max(v, 0));
  const m = Math.max(c[0], c[1], c[2]);
  if (m <= KNEE) return c;
  const t = KNEE + (1 - KNEE) * (1 - Math.exp(-(m - KNEE) / (1 - KNEE)));
  return c.map((v) => (v * t) / m);
}
// sign-symmetric sRGB encode (IEC 61966-2-1), extended to values > 1
export function srgbEncode(v) {
  const a = Math.abs(v), s = Math.sign(v);
  return s * (a <= 0.0031308 ? 12.92 * a : 1.055 * Math.pow(a, 1 / 2.4) - 0.055);
}

// ---------- shader versions (same constants, same formulas) ----------
const f = (v) => { const s = Number(v).toPrecision(12); return /[.e]/.test(s) ? s : `${s}.0`; };
const M = REC2020_TO_REC709;
// GLSL mat3 is column-major: the constructor takes columns
const glslMat = `mat3(${[0, 1, 2].map((c) => [0, 1, 2].map((r) => f(M[r][c])).join(', ')).join(',  ')})`;
export const GLSL_COLOR = `
const float PQ_M1 = ${f(PQ.m1)}, PQ_M2 = ${f(PQ.m2)}, PQ_C1 = ${f(PQ.c1)}, PQ_C2 = ${f(PQ.c2)}, PQ_C3 = ${f(PQ.c3)};
const float PQ_PEAK = ${f(PQ.peak)}, SDR_WHITE = ${f(SDR_WHITE_NITS)}, SCRGB_NITS = ${f(SCRGB_NITS)}, KNEE = ${f(KNEE)};
const mat3 REC2020_TO_REC709 = ${glslMat};
vec3 pqToNits(vec3 e) {
  vec3 p = pow(max(e, vec3(0.0)), vec3(1.0 / PQ_M2));
  return PQ_PEAK * pow(max(p - PQ_C1, vec3(0.0)) / (PQ_C2 - PQ_C3 * p), vec3(1.0 / PQ_M1));
}
vec3 pq2020ToLinear709(vec3 sig) { return REC2020_TO_REC709 * pqToNits(sig) / SDR_WHITE; }
vec3 scrgbToLinear(vec3 v) { return v * (SCRGB_NITS / SDR_WHITE); }
vec3 tonemapSDR(vec3 rgb) {
  vec3 c = max(rgb, vec3(0.0));
  float m = max(c.r, max(c.g, c.b));
  if (m <= KNEE) return c;
  float t = KNEE + (1.0 - KNEE) * (1.0 - exp(-(m - KNEE) / (1.0 - KNEE)));
  return c * (t / m);
}
vec3 srgbEncode(vec3 v) {
  vec3 a = abs(v);
  vec3 lo = 12.92 * a, hi = 1.055 * pow(a, vec3(1.0 / 2.4)) - 0.055;
  return sign(v) * mix(hi, lo, vec3(lessThanEqual(a, vec3(0.0031308))));
}
`;
// WGSL mat3x3f is column-major too
const wgslMat = `mat3x3f(${[0, 1, 2].map((c) => [0, 1, 2].map((r) => f(M[r][c])).join(', ')).join(',  ')})`;
export const WGSL_COLOR = `
const PQ_M1 = ${f(PQ.m1)}; const PQ_M2 = ${f(PQ.m2)}; const PQ_C1 = ${f(PQ.c1)};
const PQ_C2 = ${f(PQ.c2)}; const PQ_C3 = ${f(PQ.c3)}; const PQ_PEAK = ${f(PQ.peak)};
const SDR_WHITE = ${f(SDR_WHITE_NITS)}; const SCRGB_NITS = ${f(SCRGB_NITS)};
const REC2020_TO_REC709 = ${wgslMat};
fn pqToNits(e: vec3f) -> vec3f {
  let p = pow(max(e, vec3f(0.0)), vec3f(1.0 / PQ_M2));
  return PQ_PEAK * pow(max(p - PQ_C1, vec3f(0.0)) / (PQ_C2 - PQ_C3 * p), vec3f(1.0 / PQ_M1));
}
fn pq2020ToLinear709(sig: vec3f) -> vec3f { return REC2020_TO_REC709 * pqToNits(sig) / SDR_WHITE; }
fn scrgbToLinear(v: vec3f) -> vec3f { return v * (SCRGB_NITS / SDR_WHITE); }
fn srgbEncode(v: vec3f) -> vec3f {
  let a = abs(v);
  let lo = 12.92 * a;
  let hi = 1.055 * pow(a, vec3f(1.0 / 2.4)) - 0.055;
  return sign(v) * select(hi, lo, a <= vec3f(0.0031308));
}
`;
