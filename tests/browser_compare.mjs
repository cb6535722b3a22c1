// node tests/browser_compare.mjs <playwright-prefix> <chromium> <urls.txt> <WxH> <source-dir> <results.json>
//
// For each `lightbake view` URL in urls.txt ("name encoding folder url" a line), loads the page
// in headless Chromium (SwiftShader: software GL, no GPU) and reads the canvas back through
// window.lightbakeViewer.capture() from the file's first camera, at WxH, exposure 0, and compares
// it with `lightbake render`'s PNGs in the folder (render-aces.png, render-neutral.png,
// render-albedo.png, made by tests/browser_test.sh with the same camera and size).
//
// Measured on luminance Y of the display values (the 8-bit sRGB pixels decoded to linear):
//   ratio    mean Y (browser) / mean Y (render)
//   relRmse  sqrt(mean((Y_browser - Y_render)^2)) / mean Y (render)   (per pixel), and the same
//            over the pixels off edges (edges(): where anti-aliasing differs)
// Asserted: with MeshLambertMaterial (the surface lightbake bakes and renders), ACES and
// neutral, the lit view's ratio within 2% of 1; the albedo and light-map-only views too; each
// encoding's lit view within 2% of the rgbm one (in the browser and in render); the charts and
// validity views draw without a page error; MeshStandardMaterial (GLTFLoader's
// default) darker than Lambert (its diffuse loses what its F0 = 0.04 specular lobe reflects,
// which a light map does not add back) by less than 15%; a file without light maps shown as
// render shows it (albedo) with the page saying why it looks unlit.
import { createRequire } from 'node:module';
import { readFileSync, writeFileSync } from 'node:fs';
import { crc32, deflateSync } from 'node:zlib';
import { pathToFileURL } from 'node:url';

const [prefix, chromiumPath, urlsFile, size, sourceDir, resultsFile] = process.argv.slice(2);
const require = createRequire(`${prefix}/`);
const { chromium } = require('playwright-core');
const { decodePng } = await import(pathToFileURL(`${sourceDir}/web/lightbake-three/png.js`).href);

const [width, height] = size.split('x').map(Number);
const srgbToLinear = (c) => (c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4);
const LUT = Float64Array.from({ length: 256 }, (_, i) => srgbToLinear(i / 255));

function luminance(rgba) {
  const y = new Float64Array(rgba.length / 4);
  for (let i = 0; i < y.length; ++i)
    y[i] = 0.2126 * LUT[rgba[4 * i]] + 0.7152 * LUT[rgba[4 * i + 1]] + 0.0722 * LUT[rgba[4 * i + 2]];
  return y;
}

// Pixels of `y` (width x height) on an edge: their 3 x 3 neighbourhood spans more than 10% of
// its brightest value. Anti-aliasing differs there: render averages display values (after the
// tone curve) in linear light; the GPU resolves its multisamples after the sRGB encoding.
function edges(y) {
  const edge = new Uint8Array(y.length);
  for (let py = 0; py < height; ++py)
    for (let px = 0; px < width; ++px) {
      let lo = Infinity, hi = 0;
      for (let dy = -1; dy <= 1; ++dy)
        for (let dx = -1; dx <= 1; ++dx) {
          const v = y[Math.min(height - 1, Math.max(0, py + dy)) * width + Math.min(width - 1, Math.max(0, px + dx))];
          lo = Math.min(lo, v);
          hi = Math.max(hi, v);
        }
      edge[py * width + px] = hi - lo > 0.1 * hi ? 1 : 0;
    }
  return edge;
}

function compare(a, b) {
  const ya = luminance(a), yb = luminance(b);
  const edge = edges(yb);
  let sa = 0, sb = 0, se = 0, seInner = 0, inner = 0;
  for (let i = 0; i < ya.length; ++i) {
    sa += ya[i];
    sb += yb[i];
    se += (ya[i] - yb[i]) ** 2;
    if (!edge[i]) {
      seInner += (ya[i] - yb[i]) ** 2;
      ++inner;
    }
  }
  const mean = sb / yb.length;
  return { ratio: sa / sb, relRmse: Math.sqrt(se / yb.length) / mean,
           relRmseOffEdges: Math.sqrt(seInner / Math.max(1, inner)) / mean,
           edgeShare: 1 - inner / ya.length, meanY: mean };
}

// An RGBA PNG of the capture, beside render's, for a person to look at.
function writePng(file, rgba) {
  const chunk = (type, body) => {
    const out = Buffer.alloc(12 + body.length);
    out.writeUInt32BE(body.length, 0);
    out.write(type, 4, 'latin1');
    body.copy(out, 8);
    out.writeUInt32BE(crc32(out.subarray(4, 8 + body.length)), 8 + body.length);
    return out;
  };
  const header = Buffer.alloc(13);
  header.writeUInt32BE(width, 0);
  header.writeUInt32BE(height, 4);
  header.set([8, 6, 0, 0, 0], 8);
  const raw = Buffer.alloc(height * (4 * width + 1));
  for (let y = 0; y < height; ++y)
    Buffer.from(rgba.subarray(4 * width * y, 4 * width * (y + 1))).copy(raw, y * (4 * width + 1) + 1);
  writeFileSync(file, Buffer.concat([Buffer.from([137, 80, 78, 71, 13, 10, 26, 10]),
                                     chunk('IHDR', header), chunk('IDAT', deflateSync(raw)),
                                     chunk('IEND', Buffer.alloc(0))]));
}

async function renderPng(file) {
  const png = await decodePng(readFileSync(file), file);
  if (png.width !== width || png.height !== height)
    throw new Error(`${file} is ${png.width}x${png.height}, not ${size}`);
  return png.rgba;
}

const lines = readFileSync(urlsFile, 'utf8').trim().split('\n').map((l) => l.split(' '));
const results = [];
const failures = [];
const check = (ok, what) => {
  if (!ok) failures.push(what);
};
const pct = (x) => `${((x - 1) * 100).toFixed(2).padStart(6)}%`;
const started = Date.now();

const browser = await chromium.launch({
  executablePath: chromiumPath,
  headless: true,
  args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
         '--no-sandbox', '--disable-dev-shm-usage'],
});
try {
  const context = await browser.newContext({ viewport: { width: width + 40, height: height + 40 },
                                             deviceScaleFactor: 1 });
  const litByName = {};
  for (const [name, encoding, folder, url] of lines) {
    const page = await context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    await page.goto(`${url}?size=${size}&camera=0&exposure=0`);
    let info;
    try {
      info = await page.evaluate(() => window.lightbakeViewer.ready);
    } catch (e) {
      throw new Error(`${name} ${encoding}: the page did not load: ${e.message} ${errors.join('; ')}`);
    }
    const shot = async (changes) => {
      const s = await page.evaluate((c) => window.lightbakeViewer.capture(c), changes);
      if (s.width !== width || s.height !== height)
        throw new Error(`${name}: the canvas is ${s.width}x${s.height}, not ${size}`);
      return new Uint8Array(Buffer.from(s.rgba, 'base64'));
    };
    const row = { name, encoding, encodings: info.encodings, messages: info.messages };
    const aces = await renderPng(`${folder}/render-aces.png`);
    if (encoding === 'none') {
      // No light maps: the page says why, and shows what render shows (albedo + emission).
      row.lambert = compare(await shot({ material: 'lambert', tone: 'aces' }), aces);
      check(info.lightmapped === false, `${name}: the page thinks it is light-mapped`);
      check(info.messages.some((m) => /no light maps/.test(m)),
            `${name}: the page does not say why it looks unlit: ${info.messages.join(' | ')}`);
      check(Math.abs(row.lambert.ratio - 1) <= 0.02, `${name} unlit: ratio ${row.lambert.ratio}`);
    } else {
      check(info.encodings.length === 1 && info.encodings[0] === encoding,
            `${name}: the plugin read ${info.encodings} for a ${encoding} bake`);
      const lambert = await shot({ material: 'lambert', tone: 'aces', view: 'lit' });
      row.lambert = compare(lambert, aces);
      writePng(`${folder}/browser-lambert.png`, lambert);
      const standard = await shot({ material: 'standard', tone: 'aces' });
      row.standard = compare(standard, aces);
      writePng(`${folder}/browser-standard.png`, standard);
      row.neutral = compare(await shot({ material: 'lambert', tone: 'neutral' }),
                            await renderPng(`${folder}/render-neutral.png`));
      row.albedo = compare(await shot({ view: 'albedo' }), await renderPng(`${folder}/render-albedo.png`));
      row.lightmap = compare(await shot({ view: 'lightmap', tone: 'aces' }),
                             await renderPng(`${folder}/render-lightmap.png`));
      row.renderY = row.lambert.meanY;
      for (const key of ['lambert', 'neutral', 'albedo', 'lightmap'])
        check(Math.abs(row[key].ratio - 1) <= 0.02, `${name} ${encoding} ${key}: ratio ${row[key].ratio}`);
      // Shadowmask: the mixed lamp's shadows where render draws them. Without the mask the lamp
      // lights the box's shadow and this room's relative RMSE is 2.8 % (1.9 % light-map view);
      // with it 0.8 % (0.6 %), as the same room fully baked.
      if (name === 'mixed')
        for (const key of ['lambert', 'lightmap'])
          check(row[key].relRmse <= 0.015, `${name} ${encoding} ${key}: relRMSE ${row[key].relRmse}`);
      const standardOverLambert = row.standard.ratio / row.lambert.ratio;
      row.standardOverLambert = standardOverLambert;
      check(standardOverLambert < 1 && standardOverLambert > 0.85,
            `${name} ${encoding}: standard / lambert ${standardOverLambert}`);
      (litByName[name] ||= {})[encoding] = { browser: lambert, render: aces };
    }
    for (const view of ['charts', 'validity']) {
      // Each view draws without a page error (no comparison: render numbers charts its own way).
      if (encoding !== 'none') await shot({ view, material: 'lambert' });
    }
    await page.evaluate(() => window.lightbakeViewer.capture({ view: 'lit' }));
    check(errors.length === 0, `${name} ${encoding}: page errors: ${errors.join('; ')}`);
    await page.close();
    results.push(row);
    const f = (m) => (m ? `ratio ${pct(m.ratio)} relRMSE ${(m.relRmse * 100).toFixed(2).padStart(5)}% ` +
                          `(off edges ${(m.relRmseOffEdges * 100).toFixed(2)}%)` : '');
    console.log(`${name.padEnd(8)} ${encoding.padEnd(6)} lambert ${f(row.lambert)}` +
                (row.standard ? ` | standard ${f(row.standard)}` : '') +
                (row.neutral ? ` | neutral ${f(row.neutral)} | albedo ${f(row.albedo)} | ` +
                               `light map ${f(row.lightmap)}` : ''));
  }
  // Every encoding gives the same picture: each against rgbm, in the browser and in render.
  for (const [name, byEncoding] of Object.entries(litByName)) {
    for (const encoding of ['linear', 'srgb']) {
      const b = compare(byEncoding[encoding].browser, byEncoding.rgbm.browser);
      const r = compare(byEncoding[encoding].render, byEncoding.rgbm.render);
      console.log(`${name.padEnd(8)} ${encoding} vs rgbm: browser ratio ${pct(b.ratio)} relRMSE ` +
                  `${(b.relRmse * 100).toFixed(2)}%; render ratio ${pct(r.ratio)} relRMSE ${(r.relRmse * 100).toFixed(2)}%`);
      results.push({ name, encodings: `${encoding}/rgbm`, browser: b, render: r });
      check(Math.abs(b.ratio - 1) <= 0.02, `${name}: browser ${encoding} vs rgbm ratio ${b.ratio}`);
      check(Math.abs(r.ratio - 1) <= 0.02, `${name}: render ${encoding} vs rgbm ratio ${r.ratio}`);
    }
  }
} finally {
  await browser.close();
}
writeFileSync(resultsFile, JSON.stringify(results, null, 1));
console.log(`compared ${lines.length} files in ${((Date.now() - started) / 1000).toFixed(1)} s; ` +
            `results in ${resultsFile}`);
if (failures.length) {
  for (const f of failures) console.log(`FAIL: ${f}`);
  process.exit(1);
}
