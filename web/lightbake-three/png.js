// A small PNG decoder for 8-bit, non-interlaced PNGs (grey, grey + alpha, RGB, RGBA): the
// light maps lightbake writes. It returns the stored bytes exactly, which the browser's own
// decoders do not promise for an RGBA image (a 2D canvas keeps premultiplied alpha, and RGBM's
// small alpha values would lose most of their colour bits there).
//
// Needs DecompressionStream('deflate') (Chromium 80, Firefox 113, Safari 16.4, Node 18).

const SIGNATURE = [137, 80, 78, 71, 13, 10, 26, 10];
const CHANNELS = { 0: 1, 2: 3, 4: 2, 6: 4 };

async function inflate(bytes) {
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

function paeth(a, b, c) {
  const p = a + b - c;
  const pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

/**
 * Decodes a PNG.
 * @param {ArrayBuffer|Uint8Array} data the file's bytes
 * @param {string} [name] for error messages
 * @returns {Promise<{width: number, height: number, channels: number, rgba: Uint8Array}>}
 *   rgba: width x height x 4 bytes, rows top to bottom (grey expands to RGB, missing alpha is 255)
 */
export async function decodePng(data, name = 'PNG') {
  const bytes = data instanceof Uint8Array ? data : new Uint8Array(data);
  if (bytes.length < 8 || SIGNATURE.some((v, i) => bytes[i] !== v))
    throw new Error(`${name}: not a PNG file`);
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let width = 0, height = 0, colourType = -1;
  const idat = [];
  for (let at = 8; at + 12 <= bytes.length; ) {
    const length = view.getUint32(at);
    const type = String.fromCharCode(...bytes.subarray(at + 4, at + 8));
    const body = bytes.subarray(at + 8, at + 8 + length);
    if (body.length !== length) throw new Error(`${name}: truncated ${type} chunk`);
    if (type === 'IHDR') {
      width = view.getUint32(at + 8);
      height = view.getUint32(at + 12);
      const depth = bytes[at + 16];
      colourType = bytes[at + 17];
      const interlace = bytes[at + 20];
      if (depth !== 8 || !(colourType in CHANNELS) || interlace !== 0)
        throw new Error(
          `${name}: only 8-bit non-interlaced grey/RGB(A) PNGs are decoded here ` +
            `(bit depth ${depth}, colour type ${colourType}, interlace ${interlace})`);
    } else if (type === 'IDAT') {
      idat.push(body);
    } else if (type === 'IEND') {
      break;
    }
    at += 12 + length;
  }
  if (!(width > 0 && height > 0) || idat.length === 0)
    throw new Error(`${name}: no IHDR or no image data`);
  const packed = new Uint8Array(idat.reduce((n, c) => n + c.length, 0));
  idat.reduce((offset, c) => (packed.set(c, offset), offset + c.length), 0);
  const raw = await inflate(packed);
  const channels = CHANNELS[colourType];
  const stride = width * channels;
  if (raw.length < height * (stride + 1)) throw new Error(`${name}: image data is short`);
  const pixels = new Uint8Array(height * stride);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const out = pixels.subarray(y * stride, (y + 1) * stride);
    const up = y > 0 ? pixels.subarray((y - 1) * stride, y * stride) : null;
    for (let i = 0; i < stride; ++i) {
      const a = i >= channels ? out[i - channels] : 0;
      const b = up ? up[i] : 0;
      const c = up && i >= channels ? up[i - channels] : 0;
      let v = line[i];
      if (filter === 1) v += a;
      else if (filter === 2) v += b;
      else if (filter === 3) v += (a + b) >> 1;
      else if (filter === 4) v += paeth(a, b, c);
      else if (filter !== 0) throw new Error(`${name}: unknown filter ${filter} on row ${y}`);
      out[i] = v & 255;
    }
  }
  const rgba = new Uint8Array(width * height * 4);
  for (let i = 0, n = width * height; i < n; ++i) {
    const p = pixels.subarray(i * channels, (i + 1) * channels);
    const grey = channels <= 2;
    rgba[4 * i] = p[0];
    rgba[4 * i + 1] = grey ? p[0] : p[1];
    rgba[4 * i + 2] = grey ? p[0] : p[2];
    rgba[4 * i + 3] = channels === 2 ? p[1] : channels === 4 ? p[3] : 255;
  }
  return { width, height, channels, rgba };
}
