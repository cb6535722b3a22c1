// The page `lightbake view FILE.glb` serves: the file through lightbake-three, with the views
// of `lightbake render --show` (lit, light map only, albedo, charts, validity), the same
// exposure (stops: x 2^exposure before the curve) and tone curves (three.js's ACES filmic and
// neutral, which `lightbake render --tone` computes the same way).
//
// URL parameters (each also a control on the page): camera (a glTF camera's name or its number
// in the file's order, or "auto"), view, exposure, tone (aces | neutral), material (standard |
// lambert), lights (1: leave the baked glTF lights on). size=WIDTHxHEIGHT draws at that size
// with the panel hidden, and window.lightbakeViewer.capture() reads the pixels back (the tests'
// screenshots).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import {
  LightbakeLightmapExtension, applyDirectional, applyShadowMask, shadowMaskChannelOf, toLambert,
} from 'lightbake-three';

const params = new URLSearchParams(location.search);
const state = {
  camera: params.get('camera') ?? '0',
  view: params.get('view') || 'lit',
  exposure: Number(params.get('exposure') || 0),
  tone: params.get('tone') || 'aces',
  material: params.get('material') || 'standard',
  lights: params.get('lights') === '1',
};
const badExposure = !Number.isFinite(state.exposure);
if (badExposure) state.exposure = 0;
const fixedSize = /^(\d+)x(\d+)$/.exec(params.get('size') || '');
if (fixedSize) document.body.classList.add('capture');

const canvas = document.getElementById('canvas');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
renderer.setClearColor(0x000000, 1);
renderer.outputColorSpace = THREE.SRGBColorSpace;
const scene = new THREE.Scene();
const perspective = new THREE.PerspectiveCamera(45, 1, 0.01, 1000);
const orthographic = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.01, 1000);
let camera = perspective;
const controls = new OrbitControls(perspective, canvas);
controls.addEventListener('change', () => requestRender());

const messages = [];
function say(text, kind = 'warning') {
  messages.push({ text, kind });
  const div = document.createElement('div');
  div.className = kind;
  div.textContent = text;
  document.getElementById('messages').appendChild(div);
}

// ---- tone curves, the same GLSL as three.js's (for the validity view's grey shading) ----
const TONE_GLSL = /* glsl */ `
vec3 lbAces(vec3 color) {
  const mat3 inputMat = mat3(vec3(0.59719, 0.07600, 0.02840), vec3(0.35458, 0.90834, 0.13383),
                             vec3(0.04823, 0.01566, 0.83777));
  const mat3 outputMat = mat3(vec3(1.60475, -0.10208, -0.00327), vec3(-0.53108, 1.10813, -0.07276),
                              vec3(-0.07367, -0.00605, 1.07602));
  color = inputMat * (color / 0.6);
  vec3 a = color * (color + 0.0245786) - 0.000090537;
  vec3 b = color * (0.983729 * color + 0.4329510) + 0.238081;
  return clamp(outputMat * (a / b), 0.0, 1.0);
}
vec3 lbNeutral(vec3 color) {
  const float start = 0.8 - 0.04, desaturation = 0.15;
  float x = min(color.r, min(color.g, color.b));
  color -= x < 0.08 ? x - 6.25 * x * x : 0.04;
  float peak = max(color.r, max(color.g, color.b));
  if (peak < start) return clamp(color, 0.0, 1.0);
  float d = 1.0 - start;
  float newPeak = 1.0 - d * d / (peak + d - start);
  color *= newPeak / peak;
  float g = 1.0 - 1.0 / (desaturation * (peak - newPeak) + 1.0);
  return clamp(mix(color, vec3(newPeak), g), 0.0, 1.0);
}
vec3 lbSrgb(vec3 c) {
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}`;

const VERTEX = /* glsl */ `
in vec3 position;
in vec2 uv1;
in vec3 lbChartColour;
uniform mat4 modelViewMatrix, projectionMatrix;
// centroid: with multisampling, a pixel on a triangle's edge reads the light map's masks inside
// the triangle, not at the pixel centre beyond it (outside the chart).
centroid out vec2 vUv1;
out vec3 vChartColour;
void main() {
  vUv1 = uv1;
  vChartColour = lbChartColour;
  gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
}`;

// Charts: each chart in its own colour, over a checker of the light map's texels (render's
// chartColour).
const CHARTS_FRAGMENT = /* glsl */ `
precision highp float;
${TONE_GLSL}
uniform vec2 pageSize;
centroid in vec2 vUv1;
in vec3 vChartColour;
out vec4 colour;
void main() {
  vec2 cell = floor(vUv1 * pageSize);
  bool odd = mod(cell.x + cell.y, 2.0) != 0.0;
  colour = vec4(lbSrgb(clamp(vChartColour * (odd ? 0.75 : 1.0), 0.0, 1.0)), 1.0);
}`;

// Validity: valid texels grey by their light (violet-grey where baked for a double-sided
// surface's back), covered-but-invalid red, uncovered blue (render's validityColour).
const VALIDITY_FRAGMENT = /* glsl */ `
precision highp float;
${TONE_GLSL}
uniform sampler2D validityMap, lightMap;
uniform bool hasValidity, hasLightMap;
uniform float overPi, exposureScale;
uniform int tone;
centroid in vec2 vUv1;
out vec4 colour;
void main() {
  vec3 c = vec3(0.1);
  if (hasValidity) {
    float level = texture(validityMap, vUv1).r * 255.0;
    if (level >= 192.0) {
      vec3 light = hasLightMap ? texture(lightMap, vUv1).rgb * overPi * exposureScale : vec3(0.0);
      vec3 shown = tone == 1 ? lbNeutral(light) : lbAces(light);
      float grey = hasLightMap ? 0.25 + 0.5 * dot(shown, vec3(0.2126, 0.7152, 0.0722)) : 0.5;
      // 224: baked for the back of a double-sided surface (violet-grey), as render shows it.
      c = level >= 240.0 ? vec3(grey) : grey * vec3(1.0, 0.7, 1.0);
    } else {
      c = level >= 64.0 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 0.3, 1.0);
    }
  }
  colour = vec4(lbSrgb(c), 1.0);
}`;

// Chart k's colour: render's colourOfChart.
function colourOfChart(k) {
  const hue = ((k * 0.6180339887) % 1) * 6;
  const saturation = k % 2 === 0 ? 0.55 : 0.8;
  const value = k % 3 === 0 ? 0.8 : 0.95;
  return [0, 4, 2].map((offset) => {
    const rgb = Math.min(1, Math.max(0, Math.abs(((hue + offset) % 6) - 3) - 1));
    return value * (1 + (rgb - 1) * saturation);
  });
}

// Per vertex, its chart's colour: triangles sharing a corner (position and TEXCOORD_1) share a
// chart, as in render (lightbake's export splits vertices at chart borders and only there).
function addChartColours(geometry, firstChart) {
  const position = geometry.attributes.position, uv1 = geometry.attributes.uv1;
  const count = position.count;
  const parent = new Int32Array(count).map((_, i) => i);
  const find = (i) => {
    while (parent[i] !== i) i = parent[i] = parent[parent[i]];
    return i;
  };
  const union = (a, b) => { parent[find(a)] = find(b); };
  const byKey = new Map();
  for (let i = 0; i < count; ++i) {
    const key = `${position.getX(i)},${position.getY(i)},${position.getZ(i)},${uv1.getX(i)},${uv1.getY(i)}`;
    if (byKey.has(key)) union(i, byKey.get(key));
    else byKey.set(key, i);
  }
  const index = geometry.index;
  const corners = index ? index.count : count;
  for (let c = 0; c + 2 < corners; c += 3) {
    const v = [0, 1, 2].map((k) => (index ? index.getX(c + k) : c + k));
    union(v[0], v[1]);
    union(v[1], v[2]);
  }
  const chartOf = new Map();
  const colours = new Float32Array(count * 3);
  for (let i = 0; i < count; ++i) {
    const root = find(i);
    if (!chartOf.has(root)) chartOf.set(root, firstChart + chartOf.size);
    colours.set(colourOfChart(chartOf.get(root)), 3 * i);
  }
  geometry.setAttribute('lbChartColour', new THREE.BufferAttribute(colours, 3));
  return chartOf.size;
}

// ---- the file ----
let gltf = null, info = {}, bounds = new THREE.Box3();
const cameras = [];  // {name, object}, in the file's node order (render's)
const meshes = [];   // {mesh, original: material or [materials]}
const lights = [];   // the file's KHR_lights_punctual lights (baked: off unless state.lights; mixed: on)
const variants = new Map();  // original material -> Map(variant key -> material)
const white = new THREE.DataTexture(new Uint8Array([255, 255, 255, 255]), 1, 1);
white.needsUpdate = true;

function lightmapOf(material) {
  return material.userData.lightbakeLightmap;
}

// What `original` shows as in the current view and material choice (cached).
function variantOf(original) {
  const key = `${state.view}:${state.material}`;
  if (!variants.has(original)) variants.set(original, new Map());
  const cache = variants.get(original);
  if (cache.has(key)) return cache.get(key);
  const lm = lightmapOf(original);
  let m;
  if (state.view === 'lit') {
    if (!lm) {
      // No light map: albedo + emission, unlit, as render shows it (a white light map of
      // irradiance pi gives albedo x pi / pi).
      m = toLambert(original);
      m.lightMap = white;
      m.lightMapIntensity = Math.PI;
    } else {
      m = state.material === 'lambert' && original.isMeshStandardMaterial ? toLambert(original)
                                                                          : original;
    }
  } else if (state.view === 'lightmap') {
    m = new THREE.MeshLambertMaterial({ color: 0xffffff, side: original.side });
    if (lm) {
      m.lightMap = original.lightMap;
      m.lightMapIntensity = original.lightMapIntensity;
      // A directional light map shows through the normal map, as `lightbake render` shows it.
      if (lm.directionalMap) {
        m.normalMap = original.normalMap || null;
        if (original.normalScale) m.normalScale = original.normalScale.clone();
        applyDirectional(m, lm.directionalMap);
      }
      // Mixed lights stay on: their direct light times the shadow mask, as `render` shows it.
      if (lm.shadowMaskMap) applyShadowMask(m, lm.shadowMaskMap);
    }
  } else if (state.view === 'albedo') {
    m = new THREE.MeshBasicMaterial({ color: original.color, map: original.map, side: original.side,
                                      alphaTest: original.alphaTest, toneMapped: false });
  } else {
    const charts = state.view === 'charts';
    const lightMap = lm ? lm.lightMap : null;
    m = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: VERTEX,
      fragmentShader: charts ? CHARTS_FRAGMENT : VALIDITY_FRAGMENT,
      side: original.side,
      uniforms: {
        pageSize: { value: new THREE.Vector2(lightMap && lightMap.image ? lightMap.image.width : 64,
                                             lightMap && lightMap.image ? lightMap.image.height : 64) },
        validityMap: { value: lm && lm.validityMap ? lm.validityMap : white },
        hasValidity: { value: Boolean(lm && lm.validityMap) },
        lightMap: { value: lightMap || white },
        hasLightMap: { value: Boolean(lightMap) },
        overPi: { value: lm ? lm.intensity / Math.PI : 0 },
        exposureScale: { value: 1 },
        tone: { value: 0 },
      },
    });
  }
  cache.set(key, m);
  return m;
}

function applyView() {
  const missingUv1 = meshes.some(({ mesh }) => !mesh.geometry.attributes.uv1);
  for (const { mesh, original } of meshes) {
    const raw = state.view === 'charts' || state.view === 'validity';
    if (raw && !mesh.geometry.attributes.uv1) {
      mesh.material = new THREE.MeshBasicMaterial({ color: 0x1a1a1a });
      continue;
    }
    mesh.material = Array.isArray(original) ? original.map(variantOf) : variantOf(original);
    for (const m of Array.isArray(mesh.material) ? mesh.material : [mesh.material])
      if (m.isRawShaderMaterial) {
        m.uniforms.exposureScale.value = 2 ** state.exposure;
        m.uniforms.tone.value = state.tone === 'neutral' ? 1 : 0;
      }
  }
  if ((state.view === 'charts' || state.view === 'validity') && missingUv1)
    say('some meshes have no TEXCOORD_1 (light-map UVs): they show dark grey');
  // Mixed lights (a shadow-mask channel) are real-time: always on, times the mask.
  for (const light of lights)
    light.visible = state.lights || shadowMaskChannelOf(light) !== undefined;
  renderer.toneMapping = state.tone === 'neutral' ? THREE.NeutralToneMapping
                                                  : THREE.ACESFilmicToneMapping;
  renderer.toneMappingExposure = 2 ** state.exposure;
  requestRender();
}

// The automatic camera of render (frameSceneCamera): from the front right above, 0.8 rad.
function autoCamera(aspect) {
  const centre = bounds.getCenter(new THREE.Vector3());
  const towardsEye = new THREE.Vector3(0.6, 0.5, 1).normalize();
  const right = new THREE.Vector3(0, 1, 0).cross(towardsEye).normalize();
  const up = towardsEye.clone().cross(right);
  const fov = 0.8;
  const tanY = 0.95 * Math.tan(fov / 2), tanX = tanY * aspect;
  let distance = 0;
  for (let k = 0; k < 8; ++k) {
    const c = new THREE.Vector3(k & 1 ? bounds.max.x : bounds.min.x, k & 2 ? bounds.max.y : bounds.min.y,
                                k & 4 ? bounds.max.z : bounds.min.z).sub(centre);
    const x = c.dot(right), y = c.dot(up), z = c.dot(towardsEye);
    distance = Math.max(distance, z + Math.abs(x) / tanX, z + Math.abs(y) / tanY);
  }
  if (!(distance > 0) || !Number.isFinite(distance)) distance = 1;
  const radius = 0.5 * bounds.getSize(new THREE.Vector3()).length();
  perspective.fov = THREE.MathUtils.radToDeg(fov);
  perspective.near = Math.max(distance - radius, 1e-4 * distance);
  perspective.far = distance + radius * 4;
  perspective.position.copy(centre).addScaledVector(towardsEye, distance);
  perspective.up.set(0, 1, 0);
  perspective.lookAt(centre);
  camera = perspective;
  controls.object = perspective;
  controls.enabled = true;
  controls.target.copy(centre);
}

function useCamera(which) {
  const aspect = canvas.width / canvas.height;
  const entry = which === 'auto' ? null
    : cameras.find((c) => c.name === which) || cameras[Number.isInteger(Number(which)) ? Number(which) : -1];
  if (!entry) {
    if (which !== 'auto' && cameras.length > 0) say(`no camera "${which}"; the automatic one`);
    autoCamera(aspect);
    return;
  }
  const source = entry.object;
  source.updateWorldMatrix(true, false);
  const position = new THREE.Vector3(), rotation = new THREE.Quaternion(), scale = new THREE.Vector3();
  source.matrixWorld.decompose(position, rotation, scale);  // glTF cameras do not scale
  let target;
  if (source.isPerspectiveCamera) {
    target = perspective;
    perspective.fov = source.fov;
    perspective.near = source.near;
    perspective.far = source.far;
  } else {
    target = orthographic;
    orthographic.top = source.top;
    orthographic.bottom = source.bottom;
    orthographic.near = source.near;
    orthographic.far = source.far;
  }
  target.position.copy(position);
  target.quaternion.copy(rotation);
  camera = target;
  controls.object = target;
  controls.enabled = !fixedSize;
  // Orbit about the point in front of the camera at the depth of the scene's centre.
  const forward = new THREE.Vector3(0, 0, -1).applyQuaternion(rotation);
  const radius = 0.5 * bounds.getSize(new THREE.Vector3()).length();
  const depth = bounds.getCenter(new THREE.Vector3()).sub(position).dot(forward);
  controls.target.copy(position).addScaledVector(forward, depth > 1e-3 * radius ? depth : radius || 1);
}

function resize() {
  const [w, h] = fixedSize ? [Number(fixedSize[1]), Number(fixedSize[2])]
                           : [window.innerWidth, window.innerHeight];
  renderer.setPixelRatio(fixedSize ? 1 : window.devicePixelRatio);
  renderer.setSize(w, h, !fixedSize);
  if (fixedSize) { canvas.style.width = `${w}px`; canvas.style.height = `${h}px`; }
  const aspect = canvas.width / canvas.height;
  perspective.aspect = aspect;
  perspective.updateProjectionMatrix();
  orthographic.left = orthographic.bottom * aspect;
  orthographic.right = orthographic.top * aspect;
  orthographic.updateProjectionMatrix();
  requestRender();
}

let pending = false;
function draw() {
  perspective.updateProjectionMatrix();
  orthographic.left = orthographic.bottom * (canvas.width / canvas.height);
  orthographic.right = orthographic.top * (canvas.width / canvas.height);
  orthographic.updateProjectionMatrix();
  renderer.render(scene, camera);
}
function requestRender() {
  if (pending || !gltf) return;
  pending = true;
  requestAnimationFrame(() => { pending = false; draw(); });
}

// ---- controls ----
function bindControls() {
  const cameraSelect = document.getElementById('camera');
  for (const [i, c] of cameras.entries()) cameraSelect.add(new Option(c.name, String(i)));
  cameraSelect.add(new Option('automatic (framing the scene)', 'auto'));
  const selected = cameras.findIndex((c) => c.name === state.camera);
  cameraSelect.value = selected >= 0 ? String(selected) : state.camera;
  cameraSelect.onchange = () => { useCamera(cameraSelect.value); requestRender(); };
  const bind = (id, key, parse = (v) => v) => {
    const el = document.getElementById(id);
    if (el.type === 'checkbox') el.checked = state[key]; else el.value = String(state[key]);
    el.oninput = el.onchange = () => {
      state[key] = parse(el.type === 'checkbox' ? el.checked : el.value);
      showExposure();
      applyView();
    };
  };
  const showExposure = () => {
    document.getElementById('exposureValue').textContent =
      `${state.exposure >= 0 ? '+' : ''}${state.exposure.toFixed(1)} EV`;
  };
  bind('view', 'view');
  bind('exposure', 'exposure', Number);
  bind('tone', 'tone');
  bind('material', 'material');
  bind('lights', 'lights');
  showExposure();
}

async function load() {
  try {
    info = await (await fetch('/info.json')).json();
  } catch (e) {
    info = {};
  }
  document.getElementById('title').textContent = info.file || 'scene.glb';
  document.title = `${info.file || 'scene.glb'} · lightbake view`;
  const loader = new GLTFLoader();
  loader.register((parser) => new LightbakeLightmapExtension(parser, { keepLights: true }));
  gltf = await loader.loadAsync('/scene.glb');
  const summary = gltf.userData.lightbake;
  scene.add(gltf.scene);
  gltf.scene.updateMatrixWorld(true);
  bounds = new THREE.Box3().setFromObject(gltf.scene, true);
  let charts = 0;
  gltf.scene.traverse((object) => {
    if (object.isCamera) {
      const ref = gltf.parser.associations.get(object);
      const nodeDef = ref && ref.nodes !== undefined ? gltf.parser.json.nodes[ref.nodes] : null;
      const camDef = nodeDef && nodeDef.camera !== undefined ? gltf.parser.json.cameras[nodeDef.camera] : null;
      cameras.push({ name: (camDef && camDef.name) || (nodeDef && nodeDef.name) || object.name, object });
    }
    if (object.isLight) lights.push(object);
    if (object.isMesh) {
      meshes.push({ mesh: object, original: object.material });
      if (object.geometry.attributes.uv1 && !object.geometry.attributes.lbChartColour)
        charts += addChartColours(object.geometry, charts);
    }
  });
  if (badExposure) say(`exposure "${params.get('exposure')}" is not a number of stops; 0 used`);
  for (const w of summary.warnings) say(w);
  if (!summary.lightmapped)
    say('This file has no light maps, so it looks unlit: the lit view shows the base colours ' +
        '(as `lightbake render` does). Bake it first: lightbake bake FILE -o FOLDER.');
  bindControls();
  resize();
  useCamera(state.camera);
  applyView();
  draw();
  return { file: info.file, cameras: cameras.map((c) => c.name), lightmapped: summary.lightmapped,
           encodings: [...new Set(summary.materials.map((m) => m.encoding))],
           bakedLights: summary.bakedLights.length, messages: messages.map((m) => m.text) };
}

function toBase64(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000)
    s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

const ready = load().catch((e) => {
  say(`could not show the file: ${e.message || e}`, 'error');
  throw e;
});

window.lightbakeViewer = {
  ready,
  state,
  // Draws with `changes` applied (any of state's keys) and returns the pixels: width, height
  // and RGBA bytes (base64), rows top to bottom, as the screen shows them (sRGB).
  async capture(changes = {}) {
    await ready;
    Object.assign(state, changes);
    if ('camera' in changes) useCamera(state.camera);
    applyView();
    draw();
    const gl = renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const flipped = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, flipped);
    const rows = new Uint8Array(w * h * 4);
    for (let y = 0; y < h; ++y) rows.set(flipped.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * w * 4);
    return { width: w, height: h, rgba: toBase64(rows) };
  },
};
window.addEventListener('resize', resize);
