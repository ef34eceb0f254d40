// The HDR display surface: a WebGPU canvas, format rgba16float with extended
// tone mapping, so values above 1.0 (SDR white) use the display's headroom.
// PQ frames are decoded to linear Rec.709 in WGSL (colormath.js) and written
// sRGB-encoded (sign-symmetric): the canvas holds values in its colour space
// ('srgb') including its transfer function, over an extended range
// (/work/shared/notes/browser.md section 1.2).
import { WGSL_COLOR, toRec709Matrix, columnMajor } from './colormath.js';
import { frameMode } from './display-gl.js';

const WGSL = `
${WGSL_COLOR}
struct U { toRec709: mat3x3f, mode: u32, outLinear: u32 };
@group(0) @binding(0) var img: texture_2d<f32>;
@group(0) @binding(1) var smp: sampler;
@group(0) @binding(2) var<uniform> u: U;
struct VOut { @builtin(position) pos: vec4f, @location(0) uv: vec2f };
@vertex fn vs(@builtin(vertex_index) i: u32) -> VOut {
  let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
  var o: VOut;
  o.pos = vec4f(p * 2.0 - 1.0, 0.0, 1.0);
  o.uv = vec2f(p.x, 1.0 - p.y); // texture row 0 (v = 0) at the top (clip y = +1)
  return o;
}
@fragment fn fs(v: VOut) -> @location(0) vec4f {
  let s = textureSample(img, smp, v.uv).rgb;
  if (u.mode == 0u) { return vec4f(s, 1.0); }
  var lin: vec3f;
  if (u.mode == 1u) { lin = u.toRec709 * pqToNits(s) / SDR_WHITE; }
  else { lin = u.toRec709 * scrgbToLinear(s); }
  if (u.outLinear == 1u) { return vec4f(lin, 1.0); }
  return vec4f(srgbEncode(lin), 1.0);
}`;
export const DISPLAY_WGSL = WGSL;

const TEX_FORMAT = { 1: ['rgba8unorm', 4], 2: ['rgb10a2unorm', 4], 3: ['rgba16float', 8] };

export class GPUDisplay {
  // resolves to a display, or throws (the caller falls back to WebGL2)
  static async create(canvas) {
    if (!navigator.gpu) throw new Error('no WebGPU');
    const adapter = await navigator.gpu.requestAdapter();
    if (!adapter) throw new Error('no WebGPU adapter');
    const device = await adapter.requestDevice();
    const d = new GPUDisplay(canvas, device);
    await d.check();
    return d;
  }

  constructor(canvas, device) {
    this.kind = 'webgpu';
    this.canvas = canvas; this.device = device;
    this.ctx = canvas ? canvas.getContext('webgpu') : null;
    if (this.ctx) {
      this.ctx.configure({ device, format: 'rgba16float', toneMapping: { mode: 'extended' },
        alphaMode: 'opaque', colorSpace: 'srgb' });
    }
    device.pushErrorScope('validation');
    const module = device.createShaderModule({ code: WGSL });
    this.module = module;
    this.pipelines = {};
    this.sampler = device.createSampler({ magFilter: 'linear', minFilter: 'linear' });
    this.ubuf = device.createBuffer({ size: 64, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
    this.tex = null; this.texKey = '';
    this.lost = false;
    device.lost.then(() => { this.lost = true; });
  }

  async check() {
    const info = await this.module.getCompilationInfo();
    const errs = info.messages.filter((m) => m.type === 'error');
    const e = await this.device.popErrorScope();
    if (errs.length) throw new Error(`WGSL: ${errs.map((m) => `${m.lineNum}:${m.linePos} ${m.message}`).join('; ')}`);
    if (e) throw new Error(`WebGPU: ${e.message}`);
  }

  pipeline(format) {
    if (this.pipelines[format]) return this.pipelines[format];
    const p = this.device.createRenderPipeline({
      layout: 'auto',
      vertex: { module: this.module, entryPoint: 'vs' },
      fragment: { module: this.module, entryPoint: 'fs', targets: [{ format }] },
      primitive: { topology: 'triangle-list' },
    });
    this.pipelines[format] = p;
    return p;
  }

  upload(h, pixels) {
    const [fmt, bpp] = TEX_FORMAT[h.format] || [];
    if (!fmt) throw new Error(`frame format ${h.format} is not known to this viewer`);
    const key = `${h.width}x${h.height}/${h.format}`;
    if (this.texKey !== key) {
      if (this.tex) this.tex.destroy();
      this.tex = this.device.createTexture({ size: [h.width, h.height], format: fmt,
        usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST });
      this.texKey = key;
    }
    this.device.queue.writeTexture({ texture: this.tex }, pixels,
      { bytesPerRow: h.width * bpp, rowsPerImage: h.height }, [h.width, h.height]);
    const ub = new ArrayBuffer(64), f = new Float32Array(ub), u = new Uint32Array(ub);
    const m = columnMajor(toRec709Matrix(h.primaries));
    for (let c = 0; c < 3; c++) for (let r = 0; r < 3; r++) f[c * 4 + r] = m[c * 3 + r]; // vec4 columns
    u[12] = frameMode(h);
    u[13] = this.outLinear ? 1 : 0;
    this.device.queue.writeBuffer(this.ubuf, 0, ub);
  }

  encodePass(enc, view, format, viewport) {
    const pl = this.pipeline(format);
    const bg = this.device.createBindGroup({ layout: pl.getBindGroupLayout(0), entries: [
      { binding: 0, resource: this.tex.createView() },
      { binding: 1, resource: this.sampler },
      { binding: 2, resource: { buffer: this.ubuf } }] });
    const pass = enc.beginRenderPass({ colorAttachments: [{ view, loadOp: 'clear', storeOp: 'store',
      clearValue: { r: 0.07, g: 0.07, b: 0.07, a: 1 } }] });
    if (viewport) pass.setViewport(...viewport, 0, 1);
    pass.setPipeline(pl); pass.setBindGroup(0, bg); pass.draw(3); pass.end();
  }

  draw(h, pixels, cw, ch) {
    this.outLinear = false;
    this.upload(h, pixels);
    const s = Math.min(cw / h.width, ch / h.height);
    const vw = Math.round(h.width * s), vh = Math.round(h.height * s);
    const ox = (cw - vw) >> 1, oy = (ch - vh) >> 1;
    const enc = this.device.createCommandEncoder();
    this.encodePass(enc, this.ctx.getCurrentTexture().createView(), 'rgba16float', [ox, oy, vw, vh]);
    this.device.queue.submit([enc.finish()]);
    return { ox, oy: ch - oy - vh, top: oy, vw, vh, cw, ch, width: h.width, height: h.height };
  }

  // The shader on a frame into an rgba32float texture, read back (RGBA
  // floats, row 0 on top). WebGPU canvases do not show in headless
  // screenshots, so tests check this instead.
  async renderToFloat(h, pixels, outLinear) {
    this.outLinear = !!outLinear;
    this.upload(h, pixels);
    const dev = this.device;
    const rt = dev.createTexture({ size: [h.width, h.height], format: 'rgba32float',
      usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC });
    const bpr = Math.ceil((h.width * 16) / 256) * 256;
    const buf = dev.createBuffer({ size: bpr * h.height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
    const enc = dev.createCommandEncoder();
    this.encodePass(enc, rt.createView(), 'rgba32float', null);
    enc.copyTextureToBuffer({ texture: rt }, { buffer: buf, bytesPerRow: bpr }, [h.width, h.height]);
    dev.queue.submit([enc.finish()]);
    await buf.mapAsync(GPUMapMode.READ);
    const src = new Float32Array(buf.getMappedRange()), out = new Float32Array(h.width * h.height * 4);
    for (let y = 0; y < h.height; y++) out.set(src.subarray((y * bpr) / 4, (y * bpr) / 4 + h.width * 4), y * h.width * 4);
    buf.unmap(); buf.destroy(); rt.destroy();
    this.outLinear = false;
    return out;
  }
}
