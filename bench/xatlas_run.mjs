// The xatlas peer for bench/unwrap_bench.py: runs the xatlasjs package's Node build of xatlas
// (an emscripten build, dist/node/xatlas.js + xatlas.wasm) on triangles dumped by
// `lightbake_bench dump`, and writes the UVs it made for `lightbake_bench measure`.
//
//   node xatlas_run.mjs XATLASJS_DIR DUMP.bin UVS_OUT.bin TEXELS_PER_UNIT PADDING RESOLUTION [BRUTE_FORCE]
//
// XATLASJS_DIR is the installed package (…/node_modules/xatlasjs). Prints one JSON object.
//
// What is timed: xatlas's ComputeCharts and PackCharts calls (performance.now() around each),
// nothing else. AddMesh (xatlas copies the mesh and finds colocal vertices there) is timed
// separately and reported as addMeshSeconds.
//
// The package's binding exposes Atlas {width, height, atlasCount, meshCount, texelsPerUnit} but
// not the chart count, the per-atlas utilization, nor each output vertex's atlas and chart. Those
// are read from xatlas's own output structs in the wasm heap (xatlas.h: Atlas, Mesh, Vertex),
// located by matching the fields the binding does return and checked against the input (every
// output triangle's vertices must map back, through Vertex::xref, to the input triangle).
// The binding's getMeshData is not used: it truncates indices to 16 bits and reorders triangles
// when there are several atlases.
import { createRequire } from "node:module";
import { readFileSync, writeFileSync } from "node:fs";
import path from "node:path";
import { performance } from "node:perf_hooks";

const [pkgDirArg, dumpPath, outPath, tpuArg, paddingArg, resolutionArg, bruteForceArg = "1"] = process.argv.slice(2);
if (!resolutionArg) {
  console.error("usage: node xatlas_run.mjs XATLASJS_DIR DUMP.bin UVS_OUT.bin TEXELS_PER_UNIT PADDING RESOLUTION [BRUTE_FORCE=1]");
  process.exit(2);
}
const pkgDir = path.resolve(pkgDirArg);
const texelsPerUnit = Number(tpuArg), padding = Number(paddingArg), resolution = Number(resolutionArg);
const bruteForce = bruteForceArg !== "0";

// ---- read the dump ------------------------------------------------------------------------
const buf = readFileSync(dumpPath);
if (buf.toString("latin1", 0, 8) !== "LBDUMP01") throw new Error(`${dumpPath}: not a lightbake_bench dump`);
let off = 8;
const u32 = () => { const v = buf.readUInt32LE(off); off += 4; return v; };
const f32array = (n) => { const a = new Float32Array(n); for (let i = 0; i < n; i++) a[i] = buf.readFloatLE(off + 4 * i); off += 4 * n; return a; };
const u32array = (n) => { const a = new Uint32Array(n); for (let i = 0; i < n; i++) a[i] = buf.readUInt32LE(off + 4 * i); off += 4 * n; return a; };
const instanceCount = u32(), sceneTriangles = u32();
const instances = [];
for (let i = 0; i < instanceCount; i++) {
  const vc = u32(), tc = u32();
  instances.push({ positions: f32array(3 * vc), normals: f32array(3 * vc), indices: u32array(3 * tc), sceneTriangle: u32array(tc) });
}

// ---- split into meshes of at most 65536 vertices (the binding's indices are 16-bit) --------
const kMaxVertices = 65536;
const meshes = [];
for (const inst of instances) {
  const tc = inst.sceneTriangle.length;
  let t = 0;
  while (t < tc) {
    const map = new Map();
    const pos = [], nrm = [], idx = [], tri = [];
    for (; t < tc; t++) {
      let fresh = 0;
      for (let k = 0; k < 3; k++) if (!map.has(inst.indices[3 * t + k])) fresh++;
      if (map.size + fresh > kMaxVertices) break;
      for (let k = 0; k < 3; k++) {
        const g = inst.indices[3 * t + k];
        let r = map.get(g);
        if (r === undefined) {
          r = map.size;
          map.set(g, r);
          for (let c = 0; c < 3; c++) { pos.push(inst.positions[3 * g + c]); nrm.push(inst.normals[3 * g + c]); }
        }
        idx.push(r);
      }
      tri.push(inst.sceneTriangle[t]);
    }
    if (tri.length) meshes.push({ positions: new Float32Array(pos), normals: new Float32Array(nrm), indices: new Uint16Array(idx), sceneTriangle: tri });
  }
}

// ---- run xatlas -------------------------------------------------------------------------------
const require = createRequire(import.meta.url);
const createXAtlasModule = require(path.join(pkgDir, "dist/node/xatlas.js"));
const mod = await createXAtlasModule({
  locateFile: (p, dir) => (p === "xatlas.wasm" ? path.join(pkgDir, "dist/node/xatlas.wasm") : dir + p),
  onAtlasProgress: () => {},
});

mod.createAtlas();
let addMeshMs = 0;
for (const m of meshes) {
  const desc = mod.createMesh(m.positions.length / 3, m.indices.length, true, false);
  mod.HEAPU16.set(m.indices, desc.indexOffset >>> 1);
  mod.HEAPF32.set(m.positions, desc.positionOffset >>> 2);
  mod.HEAPF32.set(m.normals, desc.normalOffset >>> 2);
  const t0 = performance.now();
  const err = mod.addMesh();
  addMeshMs += performance.now() - t0;
  if (err !== 0) throw new Error(`xatlas AddMesh failed with error ${err}`);
}
const chartOptions = { ...mod.defaultChartOptions() };
const packOptions = { ...mod.defaultPackOptions(), texelsPerUnit, padding, resolution, bruteForce, bilinear: true, createImage: false };
const t0 = performance.now();
mod.computeCharts(chartOptions);
const t1 = performance.now();
mod.packCharts(packOptions);
const t2 = performance.now();
const info = mod.getAtlas();

// ---- find xatlas::Atlas in the heap --------------------------------------------------------
// struct Atlas { uint32_t *image; Mesh *meshes; float *utilization; uint32_t width, height,
//                atlasCount, chartCount, meshCount; float texelsPerUnit; };
// struct Mesh { Chart *chartArray; uint32_t *indexArray; Vertex *vertexArray;
//               uint32_t chartCount, indexCount, vertexCount; };
// struct Vertex { int32_t atlasIndex, chartIndex; float uv[2]; uint32_t xref; };
const H32 = mod.HEAPU32, HI32 = mod.HEAP32, HF32 = mod.HEAPF32;
const tpuF32 = Math.fround(info.texelsPerUnit);
let atlasWord = -1;
for (let i = 0; i + 9 <= H32.length; i++) {
  if (H32[i + 3] !== info.width || H32[i + 4] !== info.height || H32[i + 5] !== info.atlasCount) continue;
  if (H32[i + 7] !== info.meshCount || HF32[i + 8] !== tpuF32) continue;
  const meshesPtr = H32[i + 1];
  if (meshesPtr === 0 || meshesPtr % 4 || meshesPtr + 24 * info.meshCount > mod.HEAPU8.length) continue;
  let ok = info.meshCount === meshes.length;
  for (let m = 0; ok && m < meshes.length; m++) ok = H32[(meshesPtr >>> 2) + 6 * m + 4] === meshes[m].indices.length;
  if (ok) { atlasWord = i; break; }
}
if (atlasWord < 0) throw new Error("could not find xatlas::Atlas in the wasm heap");
const chartCount = H32[atlasWord + 6];
const utilPtr = H32[atlasWord + 2] >>> 2;
const utilization = [];
for (let a = 0; a < info.atlasCount; a++) utilization.push(HF32[utilPtr + a]);

// ---- per scene triangle: chart, atlas, UVs --------------------------------------------------
const rec = 8; // words per triangle: chart, page, uv[6]
const out = Buffer.alloc(8 + 5 * 4 + sceneTriangles * rec * 4);
out.write("LBXUVS01", 0, "latin1");
const body = new DataView(out.buffer, out.byteOffset + 28);
for (let t = 0; t < sceneTriangles; t++) body.setInt32(t * rec * 4, -1, true);
const meshesPtr = H32[atlasWord + 1] >>> 2;
let chartBase = 0, dropped = 0, charted = 0, mismatched = 0, chartsSeen = new Set();
for (let m = 0; m < meshes.length; m++) {
  const w = meshesPtr + 6 * m;
  const indexPtr = H32[w + 1] >>> 2, vertexPtr = H32[w + 2] >>> 2, meshCharts = H32[w + 3];
  const mesh = meshes[m];
  for (let f = 0; f < mesh.sceneTriangle.length; f++) {
    let atlas = -2, chart = -2, valid = true;
    const uv = [];
    for (let k = 0; k < 3; k++) {
      const v = vertexPtr + 5 * H32[indexPtr + 3 * f + k];
      if (H32[v + 4] !== mesh.indices[3 * f + k]) mismatched++;
      const ai = HI32[v], ci = HI32[v + 1];
      if (ai < 0 || ci < 0) valid = false;
      if (atlas === -2) { atlas = ai; chart = ci; } else if (ai !== atlas || ci !== chart) valid = false;
      uv.push(HF32[v + 2] / info.width, HF32[v + 3] / info.height);
    }
    if (!valid) { dropped++; continue; }
    // Vertex::chartIndex counts over the whole atlas (not per mesh) in this build.
    if (chart >= chartCount) throw new Error(`chart index ${chart} >= atlas chart count ${chartCount}`);
    const g = chart;
    chartsSeen.add(g);
    charted++;
    const o = mesh.sceneTriangle[f] * rec * 4;
    body.setInt32(o, g, true);
    body.setInt32(o + 4, atlas, true);
    for (let k = 0; k < 6; k++) body.setFloat32(o + 8 + 4 * k, uv[k], true);
  }
  chartBase += meshCharts;
}
if (mismatched) throw new Error(`${mismatched} output corners do not map back to their input vertex`);
if (chartBase !== chartCount) throw new Error(`mesh chart counts add to ${chartBase}, atlas says ${chartCount}`);
[sceneTriangles, info.atlasCount, info.width, info.height, chartCount].forEach((v, i) => out.writeUInt32LE(v, 8 + 4 * i));
writeFileSync(outPath, out);
mod.destroyAtlas();

console.log(JSON.stringify({
  meshes: meshes.length,
  inputTriangles: meshes.reduce((s, m) => s + m.sceneTriangle.length, 0),
  chartedTriangles: charted,
  droppedTriangles: dropped,
  chartCount,
  chartsWithTriangles: chartsSeen.size,
  atlasCount: info.atlasCount,
  width: info.width,
  height: info.height,
  texelsPerUnit: info.texelsPerUnit,
  bruteForce,
  utilization,
  addMeshSeconds: addMeshMs / 1000,
  computeChartsSeconds: (t1 - t0) / 1000,
  packChartsSeconds: (t2 - t1) / 1000,
  wasmHeapBytes: mod.HEAPU8.length,
}));
