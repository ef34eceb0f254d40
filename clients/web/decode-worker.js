// Decodes frame payloads off the main thread (protocol/frame.md):
// 1 zstd, 2 delta + byte planes + zstd, 3 JPEG.
// in:  {id, payload: ArrayBuffer, rawBytes, encoding, filter, format, width, height}
// out: {id, pixels: ArrayBuffer} or {id, error}
import { ZSTDDecoder } from './vendor/zstddec.mjs';

const decoder = new ZSTDDecoder();
const ready = decoder.init();
const BPP = { 1: 4, 2: 4, 3: 8 };

// Undoes encoding 2 in place of a copy: byte planes per band back into
// pixel order, then the PNG-style predictor per sample (frame.md).
export function undelta(raw, w, h, format, filter) {
  const bpp = BPP[format];
  if (!bpp) throw new Error(`unknown pixel format ${format}`);
  if (raw.length !== w * h * bpp) throw new Error('delta payload size does not match the frame');
  const px = new Uint8Array(raw.length);
  const B = Math.max(1, Math.floor(131072 / w));
  for (let y0 = 0; y0 < h; y0 += B) {
    const n = (Math.min(h, y0 + B) - y0) * w, base = y0 * w * bpp;
    for (let k = 0; k < bpp; k++) {
      const plane = base + k * n;
      for (let j = 0, o = base + k; j < n; j++, o += bpp) px[o] = raw[plane + j];
    }
  }
  if (filter === 0) return px;
  // samples: 4 per pixel
  let s, mask;
  if (format === 1) { s = px; mask = [255, 255, 255, 255]; }
  else if (format === 3) { s = new Uint16Array(px.buffer); mask = [65535, 65535, 65535, 65535]; }
  else {
    const u = new Uint32Array(px.buffer);
    s = new Uint16Array(w * h * 4); mask = [1023, 1023, 1023, 3];
    for (let i = 0; i < u.length; i++) {
      const v = u[i];
      s[4 * i] = v & 1023; s[4 * i + 1] = (v >>> 10) & 1023; s[4 * i + 2] = (v >>> 20) & 1023; s[4 * i + 3] = v >>> 30;
    }
  }
  const row = 4 * w;
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const i0 = y * row + 4 * x;
      for (let c = 0; c < 4; c++) {
        const i = i0 + c;
        const a = x > 0 ? s[i - 4] : 0, b = y > 0 ? s[i - row] : 0;
        let p;
        if (filter === 1) p = a;
        else if (filter === 2) p = b;
        else if (filter === 3) p = (a + b) >> 1;
        else {
          const d = x > 0 && y > 0 ? s[i - row - 4] : 0;
          const q = a + b - d, pa = Math.abs(q - a), pb = Math.abs(q - b), pc = Math.abs(q - d);
          p = pa <= pb && pa <= pc ? a : pb <= pc ? b : d;
        }
        s[i] = (s[i] + p) & mask[c];
      }
    }
  }
  if (format === 2) {
    const u = new Uint32Array(px.buffer);
    for (let i = 0; i < u.length; i++)
      u[i] = (s[4 * i] | (s[4 * i + 1] << 10) | (s[4 * i + 2] << 20) | (s[4 * i + 3] << 30)) >>> 0;
  }
  return px;
}

async function decodeJPEG(payload, w, h) {
  const bmp = await createImageBitmap(new Blob([payload], { type: 'image/jpeg' }),
    { colorSpaceConversion: 'none', premultiplyAlpha: 'none' });
  if (bmp.width !== w || bmp.height !== h) throw new Error(`JPEG is ${bmp.width}x${bmp.height}, header says ${w}x${h}`);
  const c = new OffscreenCanvas(w, h);
  const ctx = c.getContext('2d', { willReadFrequently: true });
  ctx.drawImage(bmp, 0, 0);
  bmp.close();
  return new Uint8Array(ctx.getImageData(0, 0, w, h).data.buffer);
}

self.onmessage = async (ev) => {
  const { id, payload, rawBytes, encoding, filter, format, width, height } = ev.data;
  try {
    let out;
    if (encoding === 3) {
      if (format !== 1) throw new Error('a JPEG frame must be RGBA8');
      out = await decodeJPEG(payload, width, height);
    } else if (encoding === 1 || encoding === 2) {
      await ready;
      out = decoder.decode(new Uint8Array(payload), rawBytes);
      if (encoding === 2) out = undelta(out, width, height, format, filter);
    } else throw new Error(`unsupported frame encoding ${encoding}`);
    if (out.byteLength !== rawBytes)
      throw new Error(`decoded ${out.byteLength} bytes, header says ${rawBytes}`);
    const buf = out.byteOffset === 0 && out.byteLength === out.buffer.byteLength ? out.buffer : out.slice().buffer;
    self.postMessage({ id, pixels: buf }, [buf]);
  } catch (e) {
    self.postMessage({ id, error: String((e && e.message) || e) });
  }
};
