// Decodes frame payloads (zstd) off the main thread.
// in:  {id, payload: ArrayBuffer, rawBytes, encoding}
// out: {id, pixels: ArrayBuffer} or {id, error}
import { ZSTDDecoder } from './vendor/zstddec.mjs';

const decoder = new ZSTDDecoder();
const ready = decoder.init();

self.onmessage = async (ev) => {
  const { id, payload, rawBytes, encoding } = ev.data;
  try {
    await ready;
    if (encoding !== 1) throw new Error(`unsupported frame encoding ${encoding}`);
    const out = decoder.decode(new Uint8Array(payload), rawBytes);
    if (out.byteLength !== rawBytes)
      throw new Error(`decoded ${out.byteLength} bytes, header says ${rawBytes}`);
    self.postMessage({ id, pixels: out.buffer }, [out.buffer]);
  } catch (e) {
    self.postMessage({ id, error: String(e && e.message || e) });
  }
};
