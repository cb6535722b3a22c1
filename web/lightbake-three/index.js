// lightbake-three: a GLTFLoader plugin that shows lightbake's light maps in three.js.
//
//   import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
//   import { LightbakeLightmapExtension } from 'lightbake-three';
//   const loader = new GLTFLoader();
//   loader.register((parser) => new LightbakeLightmapExtension(parser, { keepLights: false }));
//   const gltf = await loader.loadAsync('scene.glb');
//   scene.add(gltf.scene);  // gltf.userData.lightbake says what was applied
//
// For each material with MOZ_lightmap {index, texCoord, intensity}: material.lightMap is the
// texture, read through texCoord (texture.channel: 1 is the geometry's uv1, glTF's
// TEXCOORD_1), and material.lightMapIntensity = intensity. How the texels decode is in the
// material's extras.lightbake (lightbake's include/lightbake/lightmap_encoding.h):
//   linear: the PNG as is (LinearSRGBColorSpace)
//   srgb:   the PNG with the sRGB curve (SRGBColorSpace: the GPU decodes it before filtering)
//   rgbm:   decoded here, on the CPU, to RGB x A x rgbmRange in a half-float texture; see
//           README "Why rgbm is decoded on the CPU".
// The texel t then gives t x intensity = E (irradiance), which three.js adds to the material's
// indirect diffuse irradiance and multiplies by albedo / pi (README "three.js conventions").
//
// Directional light maps (`lightbake bake --directional sh`): a material whose extras.lightbake
// has directionalTexture ({index, texCoord: 1}, directional "sh-l1-luminance") gets its light
// map scaled per fragment by g(n) / g(N) (lightbake's include/lightbake/directional.h): r =
// 2 c - 1 from the texture (world space), N the normal before the normal map, n after it, g the
// Geomerics L1 reconstruction with |r| clamped to 1 (never negative). Without a normal map n = N
// and the light map shows as it is.
//
// KHR_lights_punctual lights are baked into the light maps: when the file has light maps they
// are turned off (light.visible = false), unless keepLights is set, so that their direct light
// is not counted twice.
//
// Shadowmask (`lightbake bake --shadowmask`): a light whose extras.lightbake (on the light or
// its node) has shadowMaskChannel c (0..3) is mixed: its direct light is not in the light maps,
// so it stays on, and on every material whose extras.lightbake has shadowMaskTexture ({index,
// texCoord: 1}; RGBA, linear) its direct light is multiplied by channel c of that texture
// (onBeforeCompile: after three.js's get*LightInfo for that light). Which shader light is which
// follows three.js's own order (visible lights in scene order, shadow-casting and textured
// lights first), worked out again before each draw, so lights added to the scene later are
// fine.

import {
  ClampToEdgeWrapping,
  Vector4,
  DataTexture,
  DataUtils,
  HalfFloatType,
  LinearFilter,
  LinearSRGBColorSpace,
  LoaderUtils,
  MeshLambertMaterial,
  RGBAFormat,
  SRGBColorSpace,
  ShaderChunk,
} from 'three';

import { decodePng } from './png.js';

export { decodePng } from './png.js';

export const EXTENSION_NAME = 'MOZ_lightmap';

// GLSL of directional.h's directionalShape and directionalScale.
export const DIRECTIONAL_GLSL = `
uniform sampler2D lightbakeDirectionalMap;
float lightbakeShape(vec3 r, vec3 n) {
  float len = length(r);
  if (len <= 1e-6) return 1.0;
  float rho = min(len, 1.0);
  float q = clamp(0.5 * (1.0 + dot(n, r) / len), 0.0, 1.0);
  float p = 1.0 + 2.0 * rho;
  float a = (1.0 - rho) / (1.0 + rho);
  return a + (1.0 - a) * (p + 1.0) * pow(q, p);
}
float lightbakeDirectionalScale(vec3 r, vec3 surface, vec3 n) {
  return lightbakeShape(r, n) / max(lightbakeShape(r, surface), 1e-4);
}
`;

// Adds a shader patch to `material`, after any it has (the directional one and the shadow
// mask's go together), under a program cache key of them all.
function addPatch(material, key, patch) {
  const patches = material.userData.lightbakePatches || [];
  if (patches.some((p) => p.key === key)) return;
  patches.push({ key, patch });
  material.userData.lightbakePatches = patches;
  material.onBeforeCompile = (shader) => { for (const p of patches) p.patch(shader); };
  const cacheKey = patches.map((p) => p.key).join('+');
  material.customProgramCacheKey = () => cacheKey;
  material.needsUpdate = true;
}

/**
 * Makes `material` (with a light map) shade its light map through the directional light map
 * `texture` (RGB: r = 2 c - 1, world space) and its normal map.
 */
export function applyDirectional(material, texture) {
  const maps = ShaderChunk.lights_fragment_maps.replace(
    'irradiance += lightMapIrradiance;',
    'vec3 lightbakeR = (viewMatrix * vec4(texture2D(lightbakeDirectionalMap, vLightMapUv).rgb' +
    ' * 2.0 - 1.0, 0.0)).xyz;\n' +
    'irradiance += lightMapIrradiance * lightbakeDirectionalScale(lightbakeR, ' +
    'nonPerturbedNormal, normal);');
  addPatch(material, 'lightbake-directional', (shader) => {
    shader.uniforms.lightbakeDirectionalMap = { value: texture };
    shader.fragmentShader = shader.fragmentShader
      .replace('#include <common>', `#include <common>\n${DIRECTIONAL_GLSL}`)
      .replace('#include <lights_fragment_maps>', maps);
  });
}

// Shader lights per kind: three.js's uniform array, the call that fills directLight for it.
const MASKED_KINDS = [
  { kind: 'Point', count: 'NUM_POINT_LIGHTS', array: 'lightbakePointMask',
    call: 'getPointLightInfo( pointLight, geometryPosition, directLight );', is: 'isPointLight' },
  { kind: 'Spot', count: 'NUM_SPOT_LIGHTS', array: 'lightbakeSpotMask',
    call: 'getSpotLightInfo( spotLight, geometryPosition, directLight );', is: 'isSpotLight' },
  { kind: 'Directional', count: 'NUM_DIR_LIGHTS', array: 'lightbakeDirectionalMask',
    call: 'getDirectionalLightInfo( directionalLight, directLight );', is: 'isDirectionalLight' },
];
const MAX_MASKED_LIGHTS = 32;  // per kind: the uniform arrays' JS length

/**
 * The shadow-mask channel (0..3) of three.js light `object`, from extras.lightbake.
 * shadowMaskChannel of its light or node (userData, as GLTFLoader puts extras there); undefined
 * for a light without one.
 */
export function shadowMaskChannelOf(object) {
  for (let o = object; o; o = o.parent) {
    const ours = o.userData && o.userData.lightbake;
    if (ours && Number.isInteger(ours.shadowMaskChannel)) return ours.shadowMaskChannel;
    if (o !== object) break;  // the light itself or the node it was made for
  }
  return undefined;
}

// Per kind, one selector per shader light in three.js's order (WebGLLights: visible lights of
// the camera's layers in scene order, then sorted shadow-casting and textured first): the
// one-hot channel of a mixed light, 0 for the others.
function maskSelectors(scene, camera, arrays) {
  const lights = [];
  (function walk(object) {
    if (!object.visible) return;
    if (object.isLight && (!camera || object.layers.test(camera.layers))) lights.push(object);
    for (const child of object.children) walk(child);
  })(scene);
  lights.sort((a, b) => (b.castShadow ? 2 : 0) - (a.castShadow ? 2 : 0) +
                        (b.map ? 1 : 0) - (a.map ? 1 : 0));
  for (const k of MASKED_KINDS) {
    const out = arrays[k.array];
    let i = 0;
    for (const light of lights) {
      if (!light[k.is] || i >= out.length) continue;
      const c = shadowMaskChannelOf(light);
      out[i++].set(c === 0 ? 1 : 0, c === 1 ? 1 : 0, c === 2 ? 1 : 0, c === 3 ? 1 : 0);
    }
    for (; i < out.length; ++i) out[i].set(0, 0, 0, 0);
  }
}

/**
 * Makes `material` (with a light map) multiply the direct light of each mixed light (a
 * shadowMaskChannel, shadowMaskChannelOf) by that channel of `texture` (RGBA, linear, at the
 * light map's UVs).
 */
export function applyShadowMask(material, texture) {
  const arrays = {};
  for (const k of MASKED_KINDS)
    arrays[k.array] = Array.from({ length: MAX_MASKED_LIGHTS }, () => new Vector4());
  let begin = ShaderChunk.lights_fragment_begin;
  for (const k of MASKED_KINDS)
    begin = begin.replace(k.call,
      `${k.call}\ndirectLight.color *= lightbakeMaskFactor( ${k.array}[ i ], lightbakeMask );`);
  begin = 'vec4 lightbakeMask = texture2D( lightbakeShadowMap, vLightMapUv );\n' + begin;
  const declarations = ['uniform sampler2D lightbakeShadowMap;',
    'float lightbakeMaskFactor( vec4 s, vec4 m ) {',
    '  return s.x + s.y + s.z + s.w > 0.5 ? dot( m, s ) : 1.0;', '}',
    ...MASKED_KINDS.map((k) =>
      `#if ${k.count} > 0\nuniform vec4 ${k.array}[ ${k.count} ];\n#endif`)].join('\n');
  addPatch(material, 'lightbake-shadowmask', (shader) => {
    shader.uniforms.lightbakeShadowMap = { value: texture };
    for (const k of MASKED_KINDS) shader.uniforms[k.array] = { value: arrays[k.array] };
    shader.fragmentShader = shader.fragmentShader
      .replace('#include <common>', `#include <common>\n${declarations}`)
      .replace('#include <lights_fragment_begin>', begin);
  });
  const previous = material.onBeforeRender;
  material.onBeforeRender = function (renderer, scene, camera, ...rest) {
    maskSelectors(scene, camera, arrays);
    this.uniformsNeedUpdate = true;  // the selectors are uniforms changed in place
    if (previous) previous.call(this, renderer, scene, camera, ...rest);
  };
}
export const ENCODINGS = ['linear', 'srgb', 'rgbm'];
const DEFAULT_RGBM_RANGE = 16;

function lightbakeExtras(def) {
  const extras = def && def.extras;
  const ours = extras && typeof extras === 'object' ? extras.lightbake : undefined;
  return ours && typeof ours === 'object' ? ours : {};
}

function finiteOr(value, fallback) {
  return typeof value === 'number' && Number.isFinite(value) ? value : fallback;
}

/**
 * How material `index`'s light map decodes, from its MOZ_lightmap and extras.lightbake. A file
 * without extras.lightbake (another tool, an older lightbake) is linear with
 * scale = intensity / pi, as lightbake's importer reads it.
 */
export function lightmapEncodingOf(materialDef, warnings = [], where = 'material') {
  const ext = materialDef.extensions[EXTENSION_NAME];
  const intensity = finiteOr(ext.intensity, 1);
  const ours = lightbakeExtras(materialDef);
  let encoding = ours.lightmapEncoding === undefined ? 'linear' : ours.lightmapEncoding;
  if (!ENCODINGS.includes(encoding)) {
    warnings.push(`${where}: extras.lightbake.lightmapEncoding "${encoding}" is not ` +
                  `${ENCODINGS.join(', ')}; read as linear`);
    encoding = 'linear';
  }
  return {
    encoding,
    intensity,
    texCoord: Number.isInteger(ext.texCoord) ? ext.texCoord : 0,
    scale: finiteOr(ours.lightmapScale, intensity / Math.PI),
    rgbmRange: finiteOr(ours.lightmapRgbmRange, DEFAULT_RGBM_RANGE),
  };
}

/**
 * An RGBM PNG (RGB x A/255 x range, linear) as a half-float RGBA texture of the decoded values,
 * laid out as GLTFLoader lays out glTF textures (flipY false: the first row at v = 0), bilinear
 * without mips and clamped, as lightbake's light-map sampler asks.
 */
export function rgbmTexture(png, range = DEFAULT_RGBM_RANGE) {
  const { width, height, rgba } = png;
  const data = new Uint16Array(width * height * 4);
  const one = DataUtils.toHalfFloat(1);
  for (let i = 0, n = width * height; i < n; ++i) {
    const m = (rgba[4 * i + 3] / 255) * range;
    for (let c = 0; c < 3; ++c) data[4 * i + c] = DataUtils.toHalfFloat((rgba[4 * i + c] / 255) * m);
    data[4 * i + 3] = one;
  }
  const texture = new DataTexture(data, width, height, RGBAFormat, HalfFloatType);
  texture.flipY = false;
  texture.magFilter = LinearFilter;
  texture.minFilter = LinearFilter;
  texture.generateMipmaps = false;
  texture.wrapS = texture.wrapT = ClampToEdgeWrapping;
  texture.colorSpace = LinearSRGBColorSpace;
  texture.needsUpdate = true;
  return texture;
}

/**
 * A MeshLambertMaterial with what `material` (a MeshStandardMaterial from GLTFLoader) shows
 * under a light map: colour, map, light map, emission, alpha and sidedness. Lambert's diffuse
 * is albedo / pi with no Fresnel term, which is the surface lightbake bakes and renders.
 */
export function toLambert(material) {
  const lambert = new MeshLambertMaterial();
  for (const key of ['name', 'color', 'map', 'lightMap', 'lightMapIntensity', 'emissive',
                     'emissiveMap', 'emissiveIntensity', 'aoMap', 'aoMapIntensity', 'alphaMap',
                     'alphaTest', 'transparent', 'opacity', 'side', 'vertexColors', 'normalMap',
                     'normalScale', 'depthWrite', 'alphaToCoverage', 'userData']) {
    const value = material[key];
    if (value === undefined) continue;
    if (value && typeof value.clone === 'function' && !value.isTexture) lambert[key] = value.clone();
    else lambert[key] = value;
  }
  // Its own shader patches, not the standard material's.
  lambert.userData = { ...lambert.userData };
  delete lambert.userData.lightbakePatches;
  const info = material.userData && material.userData.lightbakeLightmap;
  if (info && info.directionalMap) applyDirectional(lambert, info.directionalMap);
  if (info && info.shadowMaskMap) applyShadowMask(lambert, info.shadowMaskMap);
  return lambert;
}

export class LightbakeLightmapExtension {
  /**
   * @param {GLTFParser} parser
   * @param {{keepLights?: boolean, lambert?: boolean}} [options]
   *   keepLights: leave the file's KHR_lights_punctual lights on (they are baked in the light
   *   maps: their direct light then counts twice); lambert: MeshLambertMaterial instead of
   *   GLTFLoader's MeshStandardMaterial for light-mapped materials (the surface lightbake bakes).
   */
  constructor(parser, options = {}) {
    this.parser = parser;
    this.name = EXTENSION_NAME;
    this.options = { keepLights: false, lambert: false, ...options };
    this.materials = new Map();  // glTF material index -> what was applied
    this.warnings = [];
    this.rgbmPages = new Map();  // texture index + range -> Promise<DataTexture>
  }

  extendMaterialParams(materialIndex, params) {
    const def = this.parser.json.materials[materialIndex];
    if (!def.extensions || !def.extensions[EXTENSION_NAME]) return Promise.resolve();
    const where = `materials[${materialIndex}]`;
    const ext = def.extensions[EXTENSION_NAME];
    if (!Number.isInteger(ext.index)) {
      this.warnings.push(`${where}: MOZ_lightmap has no texture index; no light map`);
      return Promise.resolve();
    }
    const info = { material: materialIndex, texture: ext.index,
                   ...lightmapEncodingOf(def, this.warnings, where) };
    this.materials.set(materialIndex, info);
    params.lightMapIntensity = info.intensity;
    const pending = [];
    const directional = lightbakeExtras(def).directionalTexture;
    if (directional && Number.isInteger(directional.index))
      pending.push(this.parser.getDependency('texture', directional.index).then((t) => {
        const texture = t.clone();
        texture.colorSpace = LinearSRGBColorSpace;
        texture.channel = 1;
        texture.needsUpdate = true;
        info.directionalMap = texture;
      }));
    const shadowMask = lightbakeExtras(def).shadowMaskTexture;
    if (shadowMask && Number.isInteger(shadowMask.index))
      pending.push(this.parser.getDependency('texture', shadowMask.index).then((t) => {
        const texture = t.clone();
        texture.colorSpace = LinearSRGBColorSpace;
        texture.channel = 1;
        texture.needsUpdate = true;
        info.shadowMaskMap = texture;
      }));
    const validity = lightbakeExtras(def).validityTexture;
    if (Number.isInteger(validity))
      pending.push(this.parser.getDependency('texture', validity).then((t) => {
        info.validityMap = t;
      }));
    if (info.encoding === 'rgbm') {
      pending.push(this.loadRgbm(ext.index, info.rgbmRange, where).then((page) => {
        const texture = info.texCoord === 0 ? page : page.clone();
        texture.channel = info.texCoord;
        params.lightMap = info.lightMap = texture;
      }));
    } else {
      const colorSpace = info.encoding === 'srgb' ? SRGBColorSpace : LinearSRGBColorSpace;
      pending.push(this.parser
        .assignTexture(params, 'lightMap', { index: ext.index, texCoord: info.texCoord }, colorSpace)
        .then((texture) => { info.lightMap = texture; }));
    }
    return Promise.all(pending);
  }

  // The bytes of texture `index`'s image, decoded exactly (png.js), made an RGBM texture.
  loadRgbm(index, range, where) {
    const key = `${index}:${range}`;
    if (!this.rgbmPages.has(key)) {
      const json = this.parser.json;
      const textureDef = json.textures[index];
      const imageDef = textureDef && json.images && json.images[textureDef.source];
      if (!imageDef) throw new Error(`${where}: MOZ_lightmap texture ${index} has no image`);
      const name = `${where} light map (image ${textureDef.source})`;
      let bytes;
      if (imageDef.bufferView !== undefined) {
        bytes = this.parser.getDependency('bufferView', imageDef.bufferView);
      } else {
        const url = LoaderUtils.resolveURL(imageDef.uri, this.parser.options.path || '');
        bytes = fetch(url).then((r) => {
          if (!r.ok) throw new Error(`${name}: ${url}: HTTP ${r.status}`);
          return r.arrayBuffer();
        });
      }
      this.rgbmPages.set(key, Promise.resolve(bytes)
        .then((b) => decodePng(b, name))
        .then((png) => {
          const texture = rgbmTexture(png, range);
          texture.name = imageDef.name || '';
          return texture;
        }));
    }
    return this.rgbmPages.get(key);
  }

  afterRoot(gltf) {
    const parser = this.parser;
    const json = parser.json;
    const lightmapped = this.materials.size > 0;
    const summary = {
      lightmapped,
      // Per glTF material index with a light map: encoding, scale, rgbmRange, intensity,
      // texCoord, texture (glTF index), lightMap and validityMap (three textures).
      materials: [...this.materials.values()],
      // The light-map pages: the distinct MOZ_lightmap textures, with their sizes.
      pages: [],
      bakedLights: [],  // the KHR_lights_punctual lights turned off (or kept: keepLights)
      mixedLights: [],  // those with a shadow-mask channel: kept on, times the mask
      lightsKept: Boolean(this.options.keepLights),
      materialsWithoutLightmap: 0,
      warnings: this.warnings,
    };
    const pages = new Map();
    for (const info of this.materials.values()) {
      if (!info.lightMap || pages.has(info.texture)) continue;
      const image = info.lightMap.image || {};
      pages.set(info.texture, { texture: info.texture, width: image.width, height: image.height,
                                encoding: info.encoding, validity: Boolean(info.validityMap) });
    }
    summary.pages = [...pages.values()];
    summary.validity = summary.materials.some((m) => m.validityMap);
    summary.directional = summary.materials.some((m) => m.directionalMap);
    summary.shadowMask = summary.materials.some((m) => m.shadowMaskMap);

    const seen = new Set();
    const withoutLightmap = new Set();
    gltf.scene.traverse((object) => {
      if (object.isLight && lightmapped) {
        if (shadowMaskChannelOf(object) !== undefined) {
          summary.mixedLights.push(object);  // real-time direct light, its shadows from the mask
        } else {
          summary.bakedLights.push(object);
          if (!this.options.keepLights) object.visible = false;
        }
      }
      if (!object.isMesh) return;
      const materials = Array.isArray(object.material) ? object.material : [object.material];
      materials.forEach((material, slot) => {
        const ref = parser.associations.get(material);
        const index = ref ? ref.materials : undefined;
        const info = index !== undefined ? this.materials.get(index) : undefined;
        if (!info) {
          if (!withoutLightmap.has(material)) withoutLightmap.add(material);
          return;
        }
        material.userData.lightbakeLightmap = info;
        if (info.directionalMap) applyDirectional(material, info.directionalMap);
        if (info.shadowMaskMap) applyShadowMask(material, info.shadowMaskMap);
        if (this.options.lambert && material.isMeshStandardMaterial) {
          const lambert = toLambert(material);  // directional too
          lambert.userData.lightbakeLightmap = info;
          if (Array.isArray(object.material)) object.material[slot] = lambert;
          else object.material = lambert;
        }
        seen.add(material);
      });
    });
    summary.materialsWithoutLightmap = withoutLightmap.size;
    if (!lightmapped)
      this.warnings.push('the file has no light maps (MOZ_lightmap): nothing baked to show; ' +
                         'bake it with `lightbake bake`');
    else if (withoutLightmap.size > 0)
      this.warnings.push(`${withoutLightmap.size} material(s) have no light map: ` +
                         'three.js lights them only with the scene\'s lights');
    const metallic = [...seen].filter((m) => m.metalness > 0).length;
    if (metallic > 0 && !this.options.lambert)
      this.warnings.push(`${metallic} light-mapped material(s) are metallic (metalness > 0): ` +
                         'a light map lights only the diffuse part, so they show dark');
    // What the file itself says (asset, root extras.lightbake), for the curious.
    summary.extras = lightbakeExtras(json);
    gltf.userData = gltf.userData || {};
    gltf.userData.lightbake = summary;
    return Promise.resolve();
  }
}

export default LightbakeLightmapExtension;
