// The SDR display surface: decoded frames in a WebGL2 canvas. RGBA8 frames
// are display signal and shown as they are; HDR frames (RGB10A2 PQ, RGBA16F
// scRGB) are decoded to linear Rec.709 in the shader (colormath.js) and
// tonemapped simply, so they are still seen on an SDR screen.
import { GLSL_COLOR, toRec709Matrix, columnMajor } from './colormath.js';

// shader modes
export const MODE_SIGNAL = 0, MODE_PQ = 1, MODE_LINEAR = 2;
export function frameMode(h) {
  if (h.format === 2 || h.transfer === 16) return MODE_PQ;
  if (h.format === 3 || h.transfer === 8) return MODE_LINEAR;
  return MODE_SIGNAL;
}

const VS = `#version 300 es
out vec2 uv;
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  uv = vec2(p.x, 1.0 - p.y); // frame row 0 is the top of the image
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}`;
const FS = `#version 300 es
precision highp float;
in vec2 uv;
uniform sampler2D img;
uniform int mode;       // 0 signal, 1 PQ, 2 linear scRGB
uniform int outLinear;  // 1: write linear Rec.709 (tests, float targets)
uniform mat3 toRec709;  // the frame's primaries to Rec.709
out vec4 color;
${GLSL_COLOR}
void main() {
  vec3 s = texture(img, uv).rgb;
  if (mode == 0) { color = vec4(s, 1.0); return; }
  vec3 lin = mode == 1 ? toRec709 * pqToNits(s) / SDR_WHITE : toRec709 * scrgbToLinear(s);
  if (outLinear == 1) { color = vec4(lin, 1.0); return; }
  color = vec4(srgbEncode(tonemapSDR(lin)), 1.0);
}`;

const FORMATS = { // frame format -> texture upload
  1: (gl) => [gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, (b) => new Uint8Array(b)],
  2: (gl) => [gl.RGB10_A2, gl.RGBA, gl.UNSIGNED_INT_2_10_10_10_REV, (b) => new Uint32Array(b)],
  3: (gl) => [gl.RGBA16F, gl.RGBA, gl.HALF_FLOAT, (b) => new Uint16Array(b)],
};

export class GLDisplay {
  constructor(canvas) {
    this.canvas = canvas;
    this.kind = 'webgl2';
    const gl = (this.gl = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true }));
    if (!gl) throw new Error('This browser has no WebGL2; the viewer cannot draw frames.');
    const sh = (type, src) => {
      const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const prog = (this.prog = gl.createProgram());
    gl.attachShader(prog, sh(gl.VERTEX_SHADER, VS));
    gl.attachShader(prog, sh(gl.FRAGMENT_SHADER, FS));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
    this.u = Object.fromEntries(['img', 'mode', 'outLinear', 'toRec709']
      .map((n) => [n, gl.getUniformLocation(prog, n)]));
    this.tex = gl.createTexture();
    this.texKey = '';
    gl.bindTexture(gl.TEXTURE_2D, this.tex);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.clearColor(0.07, 0.07, 0.07, 1);
    gl.clear(gl.COLOR_BUFFER_BIT);
  }

  upload(h, pixels) {
    const gl = this.gl, f = FORMATS[h.format];
    if (!f) throw new Error(`frame format ${h.format} is not known to this viewer`);
    const [ifmt, fmt, type, view] = f(gl);
    gl.bindTexture(gl.TEXTURE_2D, this.tex);
    const key = `${h.width}x${h.height}/${h.format}`;
    const data = view(pixels.buffer ? pixels.buffer.slice(pixels.byteOffset, pixels.byteOffset + pixels.byteLength) : pixels);
    if (this.texKey !== key) {
      gl.texImage2D(gl.TEXTURE_2D, 0, ifmt, h.width, h.height, 0, fmt, type, data);
      this.texKey = key;
    } else gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, h.width, h.height, fmt, type, data);
  }

  setUniforms(h, outLinear) {
    const gl = this.gl;
    gl.useProgram(this.prog);
    gl.uniform1i(this.u.img, 0);
    gl.uniform1i(this.u.mode, frameMode(h));
    gl.uniform1i(this.u.outLinear, outLinear ? 1 : 0);
    gl.uniformMatrix3fv(this.u.toRec709, false, columnMajor(toRec709Matrix(h.primaries)));
  }

  // Draws a decoded frame letterboxed into the canvas; returns the layout.
  draw(h, pixels, cw, ch) {
    const gl = this.gl;
    this.upload(h, pixels);
    const s = Math.min(cw / h.width, ch / h.height);
    const vw = Math.round(h.width * s), vh = Math.round(h.height * s);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, cw, ch); gl.clear(gl.COLOR_BUFFER_BIT);
    const ox = (cw - vw) >> 1, oy = (ch - vh) >> 1;
    gl.viewport(ox, oy, vw, vh);
    this.setUniforms(h, false);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.tex);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    return { ox, oy, top: ch - oy - vh, vw, vh, cw, ch, width: h.width, height: h.height };
  }

  // Runs this display's shader on a frame (header fields format, transfer,
  // primaries, width, height) into a float target and reads it back: RGBA
  // floats, row 0 at the top. outLinear: linear Rec.709 (1.0 = SDR white)
  // instead of the tonemapped sRGB signal. For tests of the HDR math.
  renderToFloat(h, pixels, outLinear) {
    const gl = this.gl;
    if (!gl.getExtension('EXT_color_buffer_float')) throw new Error('no EXT_color_buffer_float');
    this.upload(h, pixels);
    const rt = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, rt);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, h.width, h.height, 0, gl.RGBA, gl.FLOAT, null);
    const fb = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, rt, 0);
    gl.viewport(0, 0, h.width, h.height);
    this.setUniforms(h, outLinear);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.tex);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    const out = new Float32Array(h.width * h.height * 4);
    gl.readPixels(0, 0, h.width, h.height, gl.RGBA, gl.FLOAT, out);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.deleteFramebuffer(fb); gl.deleteTexture(rt);
    this.texKey = ''; // the next frame re-specifies the texture
    // readPixels rows start at the bottom: flip
    const flipped = new Float32Array(out.length), row = h.width * 4;
    for (let y = 0; y < h.height; y++) flipped.set(out.subarray((h.height - 1 - y) * row, (h.height - y) * row), y * row);
    return flipped;
  }
}
