// glTF 2.0 import: tinygltf parses the document and loads its buffers and images; this file
// checks everything it then reads (tinygltf trusts indices and ranges) and flattens the default
// scene's node hierarchy into world-space triangles.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <tiny_gltf.h>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <lightbake/error.h>

#include "core/file_util.h"
#include "core/huge_pages.h"
#include "core/image.h"
#include "core/math.h"
#include "core/paths.h"
#include "io/import_internal.h"

namespace lightbake {
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------------------------
// Sandboxed file access for tinygltf: every external resource must lie inside the model's
// folder. checkDocumentHeader and checkUrisResolveInside already refused bad URIs; this is the
// second line of defence.
struct Sandbox {
  fs::path root;  // canonical model folder
};

bool insideSandbox(const std::string& file, const Sandbox& sandbox) {
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(fs::path(file), ec);
  return !ec && liesInsideFolder(sandbox.root, resolved);
}

bool sandboxFileExists(const std::string& file, void* user) {
  std::error_code ec;
  return insideSandbox(file, *static_cast<Sandbox*>(user)) && fs::is_regular_file(file, ec);
}

std::string sandboxExpandPath(const std::string& file, void*) {
  return file;
}

bool sandboxReadFile(std::vector<unsigned char>* out, std::string* err, const std::string& file,
                     void* user) {
  if (!insideSandbox(file, *static_cast<Sandbox*>(user))) {
    if (err) *err += fmt::format("'{}' lies outside the model's folder; refused\n", file);
    return false;
  }
  try {
    *out = readFileBytes(file);
    return true;
  } catch (const Error& e) {
    if (err) *err += std::string(e.what()) + "\n";
    return false;
  }
}

bool refuseWrite(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is not allowed while importing\n";
  return false;
}

// Images are decoded by us, not by tinygltf, so that a bad or missing image is a warning and so
// that the encoded bytes are kept for export.
struct ImageSink {
  std::vector<std::vector<std::uint8_t>>* encoded;  // kept only for images that decode
  std::vector<Image>* decoded;
  std::map<std::size_t, std::string>* failures;  // by image index
  const LoadOptions* options;
  MemoryBudget* budget;
  std::vector<std::string>* warnings;  // downscaled textures
  std::string file;
  std::string refusal;  // an image past the budget: thrown once tinygltf returns
};

// What becomes of an image the import cannot use (gltf_export.cpp leaves it out).
constexpr const char* kDroppedImage =
    "materials using it fall back to their factors, and exported files leave it out";

bool keepImage(tinygltf::Image* image, const int index, std::string*, std::string*, int, int,
               const unsigned char* bytes, int size, void* user) {
  auto* sink = static_cast<ImageSink*>(user);
  if (index < 0) return true;
  const auto i = static_cast<std::size_t>(index);
  if (sink->encoded->size() <= i) sink->encoded->resize(i + 1);
  if (sink->decoded->size() <= i) sink->decoded->resize(i + 1);
  const auto length = static_cast<std::size_t>(std::max(size, 0));
  std::string why;
  bool decoded = false;
  const std::string what = fmt::format("images[{}] ('{}')", index,
                                       !image->uri.empty()    ? image->uri.substr(0, 80)
                                       : !image->name.empty() ? image->name
                                                              : "embedded");
  // glTF 2.0 images are PNG or JPEG; nothing else reaches stb_image, whose other decoders
  // (Radiance HDR loops forever on a truncated file) are not meant for untrusted textures.
  if (length > 0 && !isPngOrJpeg(bytes, length)) {
    why = "not a PNG or JPEG file (glTF 2.0 allows no other)";
  } else {
    try {
      decoded = decodeTexture(bytes, length, what, *sink->options, *sink->budget,
                              (*sink->decoded)[i], why, *sink->warnings);
      // The encoded bytes are kept for export.
      if (decoded) sink->budget->charge(length, what + ", encoded");
    } catch (const Error& e) {
      // Thrown once tinygltf has returned: an exception is not part of its callback contract.
      sink->refusal = fmt::format("{}: {}", sink->file, e.what());
      return false;
    }
  }
  if (decoded)
    (*sink->encoded)[i].assign(bytes, bytes + length);
  else
    (*sink->failures)[i] = fmt::format("{} cannot be decoded: {}", what, why);
  image->width = (*sink->decoded)[i].width;
  image->height = (*sink->decoded)[i].height;
  return true;  // never fail the load over an image
}

// ---------------------------------------------------------------------------------------------
// Checked accessor reading.
class Reader {
 public:
  Reader(const tinygltf::Model& model, std::string file) : model_(model), file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(fmt::format("{}: {}", file_, what));
  }

  const tinygltf::Accessor& accessor(int index, const std::string& where) const {
    if (index < 0 || static_cast<std::size_t>(index) >= model_.accessors.size())
      fail(fmt::format("{} refers to accessors[{}], which does not exist ({} accessors)", where,
                       index, model_.accessors.size()));
    return model_.accessors[static_cast<std::size_t>(index)];
  }

  // Reads an accessor's elements as floats (normalized integers mapped to [0,1] / [-1,1]).
  // `components` must match the accessor's type.
  std::vector<float> floats(int index, int components, const std::string& where) const {
    const tinygltf::Accessor& a = accessor(index, where);
    const std::string name = fmt::format("accessors[{}] ({})", index, where);
    if (tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type)) != components)
      fail(fmt::format("{} has the wrong type (need {} components)", name, components));
    switch (a.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT:
        break;
      case TINYGLTF_COMPONENT_TYPE_BYTE:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      case TINYGLTF_COMPONENT_TYPE_SHORT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        break;  // quantized (KHR_mesh_quantization) or normalized
      default:
        fail(fmt::format("{} has componentType {}, not valid for a vertex attribute", name,
                         a.componentType));
    }
    std::vector<float> out;
    forEachElement(a, components, name, out, [&](const std::uint8_t* p, float* dst) {
      for (int c = 0; c < components; ++c) dst[c] = component(p, a, c);
    });
    return out;
  }

  std::vector<std::uint32_t> indices(int index, const std::string& where) const {
    const tinygltf::Accessor& a = accessor(index, where);
    const std::string name = fmt::format("accessors[{}] ({})", index, where);
    if (a.type != TINYGLTF_TYPE_SCALAR) fail(fmt::format("{} is not SCALAR", name));
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail(fmt::format("{} has componentType {}; indices must be unsigned byte, short or int", name,
                       a.componentType));
    std::vector<std::uint32_t> out;
    // Reserved at the first element: forEachRaw has checked the count against the data by then.
    forEachRaw(a, name, [&](const std::uint8_t* p) {
      if (out.empty()) out.reserve(a.count);
      out.push_back(unsignedAt(p, a));
    });
    return out;
  }

 private:
  static std::size_t componentSize(int componentType) {
    switch (componentType) {
      case TINYGLTF_COMPONENT_TYPE_BYTE:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return 1;
      case TINYGLTF_COMPONENT_TYPE_SHORT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return 2;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return 4;
      default:
        return 0;
    }
  }

  static std::uint32_t unsignedAt(const std::uint8_t* p, const tinygltf::Accessor& a) {
    switch (a.componentType) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return *p;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      default: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
    }
  }

  static float component(const std::uint8_t* element, const tinygltf::Accessor& a, int c) {
    const std::uint8_t* p = element + componentSize(a.componentType) * static_cast<std::size_t>(c);
    switch (a.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        const auto v = static_cast<std::int8_t>(*p);
        return a.normalized ? std::max(v / 127.0f, -1.0f) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return a.normalized ? *p / 255.0f : *p;
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        return a.normalized ? std::max(v / 32767.0f, -1.0f) : v;
      }
      default: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return a.normalized ? v / 65535.0f : v;
      }
    }
  }

  // Resolves a bufferView range, checking every index and length on the way.
  const std::uint8_t* viewRange(int viewIndex, std::size_t byteOffset, std::size_t stride,
                                std::size_t count, std::size_t elementSize,
                                const std::string& name) const {
    if (viewIndex < 0 || static_cast<std::size_t>(viewIndex) >= model_.bufferViews.size())
      fail(fmt::format("{} refers to bufferViews[{}], which does not exist", name, viewIndex));
    const tinygltf::BufferView& view = model_.bufferViews[static_cast<std::size_t>(viewIndex)];
    if (view.buffer < 0 || static_cast<std::size_t>(view.buffer) >= model_.buffers.size())
      fail(fmt::format("bufferViews[{}] refers to buffers[{}], which does not exist", viewIndex,
                       view.buffer));
    const auto& data = model_.buffers[static_cast<std::size_t>(view.buffer)].data;
    if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
      fail(
          fmt::format("bufferViews[{}] (offset {}, length {}) runs past the end of buffers[{}] "
                      "({} bytes)",
                      viewIndex, view.byteOffset, view.byteLength, view.buffer, data.size()));
    if (count == 0) return data.data() + view.byteOffset;
    // Everything in size_t; the divisions keep the products from overflowing.
    const std::size_t available = view.byteLength;
    if (byteOffset > available || elementSize > available - byteOffset ||
        (count - 1) > (available - byteOffset - elementSize) / stride)
      fail(
          fmt::format("{} ({} elements from offset {}) reads past the end of bufferViews[{}] ({} "
                      "bytes)",
                      name, count, byteOffset, viewIndex, available));
    return data.data() + view.byteOffset + byteOffset;
  }

  // Visits every element's bytes, honouring byteStride and sparse storage.
  template <typename Visit>
  void forEachRaw(const tinygltf::Accessor& a, const std::string& name, Visit visit) const {
    const std::size_t size = componentSize(a.componentType);
    const int components = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type));
    if (size == 0) fail(fmt::format("{} has bad componentType {}", name, a.componentType));
    if (components <= 0) fail(fmt::format("{} has a bad type", name));
    const std::size_t elementSize = size * static_cast<std::size_t>(components);

    std::vector<std::uint8_t> zeros;
    const std::uint8_t* base = nullptr;
    std::size_t stride = elementSize;
    if (a.bufferView >= 0) {
      const auto& views = model_.bufferViews;
      if (static_cast<std::size_t>(a.bufferView) < views.size()) {
        const std::size_t declared = views[static_cast<std::size_t>(a.bufferView)].byteStride;
        if (declared != 0) {
          if (declared < elementSize || declared > 252 || declared % 4 != 0)
            fail(
                fmt::format("{}: bufferViews[{}] has byteStride {}, invalid for {}-byte elements "
                            "(must be a multiple of 4 from the element size up to 252)",
                            name, a.bufferView, declared, elementSize));
          stride = declared;
        }
      }
      base = viewRange(a.bufferView, a.byteOffset, stride, a.count, elementSize, name);
    }
    if (!base) {
      // No bufferView: zeros (glTF allows it, sparse or not). The count is untrusted and backed
      // by no data, so it is capped.
      if (a.sparse.count < 0 || a.count > static_cast<std::size_t>(1) << 26)
        fail(fmt::format("{} has count {}, too large for an accessor without a bufferView", name,
                         a.count));
      zeros.assign(elementSize * a.count, 0);
      base = zeros.data();
    }

    if (!a.sparse.isSparse) {
      for (std::size_t i = 0; i < a.count; ++i) visit(base + i * stride);
      return;
    }
    // Sparse: substitute the listed elements.
    const auto sparseCount = static_cast<std::size_t>(std::max(a.sparse.count, 0));
    if (sparseCount > a.count) fail(fmt::format("{}: sparse.count exceeds count", name));
    tinygltf::Accessor indexAccessor;
    indexAccessor.componentType = a.sparse.indices.componentType;
    indexAccessor.type = TINYGLTF_TYPE_SCALAR;
    const std::size_t indexSize = componentSize(indexAccessor.componentType);
    if (indexAccessor.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        indexAccessor.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        indexAccessor.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail(fmt::format("{}: sparse.indices has a bad componentType", name));
    const std::uint8_t* sparseIndices =
        viewRange(a.sparse.indices.bufferView,
                  static_cast<std::size_t>(std::max(a.sparse.indices.byteOffset, 0)), indexSize,
                  sparseCount, indexSize, name + " sparse.indices");
    const std::uint8_t* sparseValues =
        viewRange(a.sparse.values.bufferView,
                  static_cast<std::size_t>(std::max(a.sparse.values.byteOffset, 0)), elementSize,
                  sparseCount, elementSize, name + " sparse.values");
    std::vector<std::uint8_t> dense(elementSize * a.count);
    for (std::size_t i = 0; i < a.count; ++i)
      std::memcpy(dense.data() + i * elementSize, base + i * stride, elementSize);
    for (std::size_t k = 0; k < sparseCount; ++k) {
      const std::uint32_t target = unsignedAt(sparseIndices + k * indexSize, indexAccessor);
      if (target >= a.count)
        fail(fmt::format("{}: sparse index {} is out of range (count {})", name, target, a.count));
      std::memcpy(dense.data() + target * elementSize, sparseValues + k * elementSize, elementSize);
    }
    for (std::size_t i = 0; i < a.count; ++i) visit(dense.data() + i * elementSize);
  }

  template <typename Convert>
  void forEachElement(const tinygltf::Accessor& a, int components, const std::string& name,
                      std::vector<float>& out, Convert convert) const {
    out.clear();
    std::size_t i = 0;
    // forEachRaw has checked the byte range before the first visit, so this size is backed by
    // real data (or bounded for sparse-only accessors).
    bool sized = false;
    forEachRaw(a, name, [&](const std::uint8_t* p) {
      if (!sized) {
        out.resize(a.count * static_cast<std::size_t>(components));
        sized = true;
      }
      convert(p, out.data() + i * static_cast<std::size_t>(components));
      ++i;
    });
  }

  const tinygltf::Model& model_;
  std::string file_;
};

// ---------------------------------------------------------------------------------------------

bool finite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

glm::mat4 localTransform(const tinygltf::Node& node, const Reader& reader, int index) {
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16)
      reader.fail(fmt::format("nodes[{}].matrix needs 16 numbers", index));
    glm::mat4 m;
    for (int i = 0; i < 16; ++i) glm::value_ptr(m)[i] = static_cast<float>(node.matrix[i]);
    return m;
  }
  glm::mat4 m(1.0f);
  if (!node.translation.empty()) {
    if (node.translation.size() != 3)
      reader.fail(fmt::format("nodes[{}].translation needs 3 numbers", index));
    m = glm::translate(m, glm::vec3(node.translation[0], node.translation[1], node.translation[2]));
  }
  if (!node.rotation.empty()) {
    if (node.rotation.size() != 4)
      reader.fail(fmt::format("nodes[{}].rotation needs 4 numbers", index));
    const glm::quat q(static_cast<float>(node.rotation[3]), static_cast<float>(node.rotation[0]),
                      static_cast<float>(node.rotation[1]), static_cast<float>(node.rotation[2]));
    // glTF asks for a unit quaternion; a slightly off one is normalized, one of (near) zero
    // length has no rotation to give (normalized, it was NaN: a light along it gave nothing).
    if (!(glm::length(q) > 1e-6f))
      reader.fail(fmt::format("nodes[{}].rotation has length {}, not a unit quaternion", index,
                              glm::length(q)));
    m = m * glm::mat4_cast(glm::normalize(q));
  }
  if (!node.scale.empty()) {
    if (node.scale.size() != 3) reader.fail(fmt::format("nodes[{}].scale needs 3 numbers", index));
    m = glm::scale(m, glm::vec3(node.scale[0], node.scale[1], node.scale[2]));
  }
  return m;
}

double numberOr(const tinygltf::Value& object, const char* key, double fallback) {
  if (!object.IsObject() || !object.Has(key)) return fallback;
  const tinygltf::Value& v = object.Get(key);
  return v.IsNumber() ? v.GetNumberAsDouble() : fallback;
}

// Pi as extras.lightbake.angularDiameter (degrees) is turned into radians with: to 15 digits,
// one double step off kPi, which would move some angles by a float step and so change bakes.
constexpr double kPiToFifteenDigits = 3.14159265358979;

// A shadow-mask page's channels (R, G, B, A): kShadowMaskChannels of bake.h, which io may not
// include.
constexpr int kShadowMaskChannelCount = 4;

// extras.lightbake.<key> as a number, or `fallback` when it is absent. A value that is not a
// number is NaN, which every caller's range check refuses by name: our own extension's typos
// ("radius": "x") are errors, not silently the default.
double lightbakeExtra(const tinygltf::Value& extras, const char* key, double fallback) {
  if (!extras.IsObject() || !extras.Has("lightbake")) return fallback;
  const tinygltf::Value& ours = extras.Get("lightbake");
  if (ours.IsObject() && ours.Has(key) && !ours.Get(key).IsNumber())
    return std::numeric_limits<double>::quiet_NaN();
  return numberOr(ours, key, fallback);
}

// extras.lightbake.mode ("baked" or "mixed") into `mode`, which stays as it is when absent;
// false for any other value.
bool readLightMode(const tinygltf::Value& extras, LightMode& mode) {
  if (!extras.IsObject() || !extras.Has("lightbake")) return true;
  const tinygltf::Value& ours = extras.Get("lightbake");
  if (!ours.IsObject() || !ours.Has("mode")) return true;
  const tinygltf::Value& value = ours.Get("mode");
  if (!value.IsString()) return false;
  const std::string& name = value.Get<std::string>();
  if (name == "baked")
    mode = LightMode::Baked;
  else if (name == "mixed")
    mode = LightMode::Mixed;
  else
    return false;
  return true;
}

// extras.lightbake.lightmapPage and lightmapPageSize, as lightbake's export writes them, so that
// `bake --keep-uv` finds the pages the UVs were packed for.
// Returns what is wrong with them, or an empty string.
std::string readLightmapPage(const tinygltf::Value& extras, PrimitiveInstance& inst) {
  const double page = lightbakeExtra(extras, "lightmapPage", 0.0);
  if (!(page >= 0 && page < 65536) || page != std::floor(page))
    return "extras.lightbake.lightmapPage must be a page number";
  inst.lightmapPage = static_cast<int>(page);
  if (!extras.IsObject() || !extras.Has("lightbake")) return {};
  const tinygltf::Value& ours = extras.Get("lightbake");
  if (!ours.IsObject() || !ours.Has("lightmapPageSize")) return {};
  const tinygltf::Value& size = ours.Get("lightmapPageSize");
  for (int k = 0; k < 2; ++k) {
    const double v = size.IsArray() && size.ArrayLen() == 2 && size.Get(k).IsNumber()
                         ? size.Get(k).GetNumberAsDouble()
                         : -1.0;
    if (!(v >= 1 && v <= 65536) || v != std::floor(v))
      return "extras.lightbake.lightmapPageSize must be [width, height] in texels";
    inst.lightmapPageSize[k] = static_cast<int>(v);
  }
  return {};
}

WrapMode wrapMode(int gl) {
  switch (gl) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
      return WrapMode::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
      return WrapMode::MirroredRepeat;
    default:
      return WrapMode::Repeat;
  }
}

class GltfConverter {
 public:
  GltfConverter(const tinygltf::Model& model, const std::string& file, Scene& scene,
                MemoryBudget& budget, const std::vector<std::string>& exclude)
      : model_(model),
        reader_(model, file),
        scene_(scene),
        budget_(budget),
        file_(file),
        exclude_(exclude) {}

  void run() {
    convertMaterials();
    convertLights();
    const std::vector<int> roots = sceneRoots();
    checkHierarchy(roots);
    chargePlacements(roots);
    placeNodes(roots);
    for (const std::string& name : exclude_)
      if (!excludeMatched_.count(name))
        reader_.fail(fmt::format("--exclude {}: no node of the scene is called that", name));
    if (!everyPrimitiveHasUV1_) scene_.texcoords1.clear();
  }

 private:
  // `lightmapUVs`: the texture is a light map or its mask, sampled at TEXCOORD_1 (which the
  // Scene keeps); any other texture is sampled at TEXCOORD_0.
  TextureRef texture(int index, int texCoord, const std::string& where, bool lightmapUVs = false) {
    TextureRef ref;
    if (index < 0) return ref;
    if (static_cast<std::size_t>(index) >= model_.textures.size())
      reader_.fail(fmt::format("{} refers to textures[{}], which does not exist", where, index));
    const tinygltf::Texture& t = model_.textures[static_cast<std::size_t>(index)];
    if (t.source >= 0 && static_cast<std::size_t>(t.source) >= model_.images.size())
      reader_.fail(fmt::format("textures[{}].source refers to images[{}], which does not exist",
                               index, t.source));
    if (t.sampler >= 0) {
      if (static_cast<std::size_t>(t.sampler) >= model_.samplers.size())
        reader_.fail(fmt::format(
            "textures[{}].sampler refers to samplers[{}], which does not exist", index, t.sampler));
      const tinygltf::Sampler& s = model_.samplers[static_cast<std::size_t>(t.sampler)];
      ref.wrapS = wrapMode(s.wrapS);
      ref.wrapT = wrapMode(s.wrapT);
    }
    ref.texCoord = texCoord;
    if (lightmapUVs) {
      if (texCoord != 1)
        scene_.warnings.push_back(fmt::format(
            "{} uses TEXCOORD_{}; light maps are sampled with TEXCOORD_1", where, texCoord));
      ref.texCoord = 1;
    } else if (texCoord != 0)
      scene_.warnings.push_back(fmt::format(
          "{} uses TEXCOORD_{}; only TEXCOORD_0 is imported, so it is sampled with TEXCOORD_0",
          where, texCoord));
    // A texture whose image is missing or undecodable falls back to the material's factor.
    if (t.source >= 0 && scene_.images[static_cast<std::size_t>(t.source)].width > 0)
      ref.image = t.source;
    return ref;
  }

  // How a material's light-map texels decode, as lightbake's export records it in
  // extras.lightbake; a file without it (another tool, an older lightbake) is linear with
  // scale = intensity / pi.
  LightmapEncoding lightmapEncodingOf(const tinygltf::Value& extras, float intensity,
                                      const std::string& where) {
    LightmapEncoding encoding;
    encoding.scale = intensity / kPiF;
    if (!extras.IsObject() || !extras.Has("lightbake")) return encoding;
    const tinygltf::Value& ours = extras.Get("lightbake");
    if (!ours.IsObject() || !ours.Has("lightmapEncoding")) return encoding;
    const tinygltf::Value& name = ours.Get("lightmapEncoding");
    if (!name.IsString() || !parsePngEncoding(name.Get<std::string>(), encoding.encoding)) {
      scene_.warnings.push_back(fmt::format(
          "{}.extras.lightbake.lightmapEncoding is not linear, srgb or rgbm; read as linear",
          where));
      encoding.encoding = PngEncoding::Linear;
      return encoding;
    }
    encoding.scale = static_cast<float>(numberOr(ours, "lightmapScale", encoding.scale));
    encoding.rgbmRange = static_cast<float>(numberOr(ours, "lightmapRgbmRange", kRgbmRange));
    if (!(encoding.scale >= 0) || !std::isfinite(encoding.scale) || !(encoding.rgbmRange > 0) ||
        !std::isfinite(encoding.rgbmRange))
      reader_.fail(
          fmt::format("{}.extras.lightbake has a bad lightmapScale or lightmapRgbmRange", where));
    return encoding;
  }

  void convertMaterials() {
    for (std::size_t i = 0; i < model_.materials.size(); ++i) {
      const tinygltf::Material& m = model_.materials[i];
      const std::string where = fmt::format("materials[{}]", i);
      Material out;
      out.name = m.name;
      out.sourceMaterial = static_cast<int>(i);
      const auto& pbr = m.pbrMetallicRoughness;
      if (pbr.baseColorFactor.size() == 4)
        out.baseColorFactor = glm::vec4(pbr.baseColorFactor[0], pbr.baseColorFactor[1],
                                        pbr.baseColorFactor[2], pbr.baseColorFactor[3]);
      out.baseColorTexture = texture(pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord,
                                     where + ".baseColorTexture");
      if (m.emissiveFactor.size() == 3)
        out.emissiveFactor =
            glm::vec3(m.emissiveFactor[0], m.emissiveFactor[1], m.emissiveFactor[2]);
      out.emissiveTexture =
          texture(m.emissiveTexture.index, m.emissiveTexture.texCoord, where + ".emissiveTexture");
      const auto strength = m.extensions.find("KHR_materials_emissive_strength");
      if (strength != m.extensions.end())
        out.emissiveStrength =
            static_cast<float>(numberOr(strength->second, "emissiveStrength", 1.0));
      if (const auto lightmap = m.extensions.find("MOZ_lightmap"); lightmap != m.extensions.end()) {
        const double index = numberOr(lightmap->second, "index", -1.0);
        if (index < 0 || index != std::floor(index))
          reader_.fail(fmt::format("{}.extensions.MOZ_lightmap has no valid texture index", where));
        out.lightmapTexture = texture(static_cast<int>(index),
                                      static_cast<int>(numberOr(lightmap->second, "texCoord", 1.0)),
                                      where + ".extensions.MOZ_lightmap", /*lightmapUVs=*/true);
        out.lightmapIntensity = static_cast<float>(numberOr(lightmap->second, "intensity", 1.0));
        out.lightmapEncoding = lightmapEncodingOf(m.extras, out.lightmapIntensity, where);
      }
      const double validity = lightbakeExtra(m.extras, "validityTexture", -1.0);
      if (std::isnan(validity))
        reader_.fail(where + ".extras.lightbake.validityTexture must be a texture index");
      if (validity >= 0 && validity == std::floor(validity))
        out.validityTexture = texture(static_cast<int>(validity), 1,
                                      where + ".extras.lightbake.validityTexture", true);
      out.normalTexture =
          texture(m.normalTexture.index, m.normalTexture.texCoord, where + ".normalTexture");
      out.normalScale = static_cast<float>(m.normalTexture.scale);
      if (out.lightmapTexture.image >= 0 && m.extras.IsObject() && m.extras.Has("lightbake")) {
        const tinygltf::Value& ours = m.extras.Get("lightbake");
        if (ours.IsObject() && ours.Has("directionalTexture")) {
          const std::string at = where + ".extras.lightbake.directionalTexture";
          const double index = numberOr(ours.Get("directionalTexture"), "index", -1.0);
          if (!(index >= 0) || index != std::floor(index))
            reader_.fail(at + " has no valid texture index");
          out.directionalTexture = texture(static_cast<int>(index), 1, at, true);
        }
        if (ours.IsObject() && ours.Has("shadowMaskTexture")) {
          const std::string at = where + ".extras.lightbake.shadowMaskTexture";
          const double index = numberOr(ours.Get("shadowMaskTexture"), "index", -1.0);
          if (!(index >= 0) || index != std::floor(index))
            reader_.fail(at + " has no valid texture index");
          out.shadowMaskTexture = texture(static_cast<int>(index), 1, at, true);
        }
      }
      if (m.alphaMode == "MASK")
        out.alphaMode = AlphaMode::Mask;
      else if (m.alphaMode == "BLEND")
        out.alphaMode = AlphaMode::Blend;
      out.alphaCutoff = static_cast<float>(m.alphaCutoff);
      out.doubleSided = m.doubleSided;
      const glm::vec4 c = out.baseColorFactor;
      const glm::vec3 e = out.emission();
      if (!std::isfinite(c.x + c.y + c.z + c.w) || !std::isfinite(e.x + e.y + e.z) ||
          !std::isfinite(out.alphaCutoff) || !std::isfinite(out.lightmapIntensity) ||
          out.lightmapIntensity < 0)
        reader_.fail(fmt::format("{} has a non-finite factor", where));
      scene_.materials.push_back(out);
    }
  }

  std::uint32_t materialIndex(int gltfMaterial, const std::string& where) {
    // tinygltf's -1 is "absent"; anything lower was written in the file, and no index is < 0.
    if (gltfMaterial < -1)
      reader_.fail(fmt::format("{} is {}, not a material index", where, gltfMaterial));
    if (gltfMaterial >= 0) {
      if (static_cast<std::size_t>(gltfMaterial) >= model_.materials.size())
        reader_.fail(
            fmt::format("{} refers to materials[{}], which does not exist", where, gltfMaterial));
      return static_cast<std::uint32_t>(gltfMaterial);
    }
    if (defaultMaterial_ < 0) {
      Material m;
      m.name = "default";
      m.baseColorFactor = glm::vec4(glm::vec3(kDefaultAlbedo), 1.0f);
      defaultMaterial_ = static_cast<int>(scene_.materials.size());
      scene_.materials.push_back(m);
    }
    return static_cast<std::uint32_t>(defaultMaterial_);
  }

  // extras.lightbake.shadowMaskChannel (0..3), or `fallback` when absent.
  int readShadowMaskChannel(const tinygltf::Value& extras, int fallback, const std::string& where) {
    const double c = lightbakeExtra(extras, "shadowMaskChannel", fallback);
    if (!(c >= -1 && c < kShadowMaskChannelCount && c == std::floor(c)))
      reader_.fail(where + ": extras.lightbake.shadowMaskChannel must be 0, 1, 2 or 3");
    return static_cast<int>(c);
  }

  void convertLights() {
    for (const tinygltf::Light& l : model_.lights) {
      Light out;
      out.name = l.name;
      if (l.type == "point")
        out.type = LightType::Point;
      else if (l.type == "spot")
        out.type = LightType::Spot;
      else if (l.type == "directional")
        out.type = LightType::Directional;
      else
        reader_.fail(fmt::format("light \"{}\" has unknown type \"{}\"", l.name, l.type));
      if (l.color.size() == 3) out.color = glm::vec3(l.color[0], l.color[1], l.color[2]);
      out.intensity = static_cast<float>(l.intensity);
      out.rangeMetres = static_cast<float>(l.range);
      out.innerConeAngle = static_cast<float>(l.spot.innerConeAngle);
      out.outerConeAngle = static_cast<float>(l.spot.outerConeAngle);
      out.radiusMetres = static_cast<float>(lightbakeExtra(l.extras, "radius", 0.0));
      out.angularDiameterRadians = static_cast<float>(
          lightbakeExtra(l.extras, "angularDiameter", 0.0) * kPiToFifteenDigits / 180.0);
      auto bad = [&](const char* what, double value, const char* rule) {
        reader_.fail(fmt::format("light \"{}\": {} {} {}", l.name, what, value, rule));
      };
      if (!(std::isfinite(out.intensity) && out.intensity >= 0))
        bad("intensity", l.intensity, "is not a non-negative number");
      if (!(std::isfinite(out.rangeMetres) && out.rangeMetres >= 0))
        bad("range", l.range, "is not a positive number");
      if (!(std::isfinite(out.radiusMetres) && out.radiusMetres >= 0))
        bad("extras.lightbake.radius", out.radiusMetres, "is not a non-negative number");
      // As --sun-angle: up to 90 degrees.
      if (!(out.angularDiameterRadians >= 0 && out.angularDiameterRadians <= kHalfPiF))
        bad("extras.lightbake.angularDiameter", lightbakeExtra(l.extras, "angularDiameter", 0.0),
            "is not an angle from 0 to 90 degrees");
      // KHR_lights_punctual: 0 <= innerConeAngle < outerConeAngle <= pi / 2.
      if (out.type == LightType::Spot &&
          !(out.innerConeAngle >= 0 && out.innerConeAngle < out.outerConeAngle &&
            out.outerConeAngle <= kHalfPiF))
        reader_.fail(fmt::format(
            "light \"{}\": spot cone angles inner {} and outer {} do not satisfy 0 <= inner < "
            "outer <= pi/2 (KHR_lights_punctual)",
            l.name, l.spot.innerConeAngle, l.spot.outerConeAngle));
      out.sourceLight = static_cast<int>(lightTemplates_.size());
      out.shadowMaskChannel = readShadowMaskChannel(l.extras, -1, "light \"" + l.name + "\"");
      if (!readLightMode(l.extras, out.mode))
        reader_.fail(fmt::format(
            "light \"{}\": extras.lightbake.mode must be \"baked\" or \"mixed\"", l.name));
      lightTemplates_.push_back(out);
    }
  }

  std::vector<int> sceneRoots() {
    if (model_.scenes.empty()) {
      // No scene: glTF leaves it to the application; take every node without a parent.
      std::vector<bool> isChild(model_.nodes.size(), false);
      for (const auto& n : model_.nodes)
        for (int c : n.children)
          if (c >= 0 && static_cast<std::size_t>(c) < isChild.size()) isChild[c] = true;
      std::vector<int> roots;
      for (std::size_t i = 0; i < model_.nodes.size(); ++i)
        if (!isChild[i]) roots.push_back(static_cast<int>(i));
      return roots;
    }
    int index = model_.defaultScene;
    if (index < 0) index = 0;
    if (static_cast<std::size_t>(index) >= model_.scenes.size())
      reader_.fail(fmt::format("\"scene\" refers to scenes[{}], which does not exist", index));
    return model_.scenes[static_cast<std::size_t>(index)].nodes;
  }

  // Every node must have at most one parent and no node may be its own ancestor.
  void checkHierarchy(const std::vector<int>& roots) {
    const std::size_t n = model_.nodes.size();
    std::vector<int> parent(n, -1);
    for (std::size_t i = 0; i < n; ++i) {
      for (int c : model_.nodes[i].children) {
        if (c < 0 || static_cast<std::size_t>(c) >= n)
          reader_.fail(
              fmt::format("nodes[{}].children refers to nodes[{}], which does not exist", i, c));
        if (static_cast<std::size_t>(c) == i)
          reader_.fail(fmt::format("nodes[{}] is its own child: a cycle in the node hierarchy", i));
        if (parent[c] >= 0)
          reader_.fail(
              fmt::format("nodes[{}] has two parents (nodes[{}] and nodes[{}]); the "
                          "hierarchy must be a tree",
                          c, parent[c], i));
        parent[c] = static_cast<int>(i);
      }
    }
    // With one parent each, a cycle shows as a walk up the parents that never ends.
    std::vector<std::uint8_t> state(n, 0);  // 0 unseen, 1 on the current walk, 2 known acyclic
    for (std::size_t start = 0; start < n; ++start) {
      std::vector<int> walk;
      int at = static_cast<int>(start);
      while (at >= 0 && state[at] == 0) {
        state[at] = 1;
        walk.push_back(at);
        at = parent[at];
      }
      if (at >= 0 && state[at] == 1)
        reader_.fail(fmt::format("a cycle in the node hierarchy passes through nodes[{}]", at));
      for (int w : walk) state[w] = 2;
    }
    std::vector<bool> seen(n, false);
    for (int r : roots) {
      if (r < 0 || static_cast<std::size_t>(r) >= n)
        reader_.fail(fmt::format("the scene refers to nodes[{}], which does not exist", r));
      if (parent[r] >= 0 || seen[r])
        reader_.fail(fmt::format("the scene lists nodes[{}] as a root, but it is {}", r,
                                 seen[r] ? "listed twice" : "a child of another node"));
      seen[r] = true;
    }
  }

  // What one placement of a primitive adds to the scene, from its accessors' declared counts.
  struct PlacedSize {
    std::uint64_t sourceVertices = 0, indices = 0, vertices = 0, triangles = 0;
  };
  // POSITION without a bufferView or sparse values: every vertex is (0, 0, 0) (glTF's zeros),
  // so every triangle has zero area and nothing of the primitive can be lit.
  bool positionsAllZero(const tinygltf::Primitive& prim) const {
    const auto pos = prim.attributes.find("POSITION");
    if (pos == prim.attributes.end() || pos->second < 0 ||
        static_cast<std::size_t>(pos->second) >= model_.accessors.size())
      return false;
    const tinygltf::Accessor& a = model_.accessors[static_cast<std::size_t>(pos->second)];
    return a.bufferView < 0 && !a.sparse.isSparse;
  }

  PlacedSize placedSize(const tinygltf::Primitive& prim) const {
    PlacedSize size;
    if (positionsAllZero(prim)) return size;
    const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
    if (mode < TINYGLTF_MODE_TRIANGLES || mode > TINYGLTF_MODE_TRIANGLE_FAN) return size;
    auto count = [&](int accessor) -> std::uint64_t {
      return accessor >= 0 && static_cast<std::size_t>(accessor) < model_.accessors.size()
                 ? model_.accessors[static_cast<std::size_t>(accessor)].count
                 : 0;
    };
    const auto pos = prim.attributes.find("POSITION");
    size.sourceVertices = pos == prim.attributes.end() ? 0 : count(pos->second);
    size.indices = prim.indices >= 0 ? count(prim.indices) : size.sourceVertices;
    size.triangles = mode == TINYGLTF_MODE_TRIANGLES ? size.indices / 3
                     : size.indices >= 2             ? size.indices - 2
                                                     : 0;
    // Without normals every corner is a vertex of its own (addGeometry).
    size.vertices = prim.attributes.count("NORMAL") ? size.sourceVertices
                                                    : saturatingMultiply(3, size.triangles);
    return size;
  }

  // The whole scene's size, from the counts its nodes and accessors declare, charged before any
  // primitive is read: a mesh placed by thousands of nodes is refused here, at once.
  void chargePlacements(const std::vector<int>& roots) {
    std::vector<std::uint64_t> placements(model_.meshes.size(), 0);
    std::vector<int> stack(roots.rbegin(), roots.rend());
    while (!stack.empty()) {  // checkHierarchy has made sure this is a tree
      const tinygltf::Node& node = model_.nodes[static_cast<std::size_t>(stack.back())];
      stack.pop_back();
      if (node.mesh >= 0 && static_cast<std::size_t>(node.mesh) < placements.size())
        ++placements[static_cast<std::size_t>(node.mesh)];
      stack.insert(stack.end(), node.children.rbegin(), node.children.rend());
    }
    std::uint64_t vertices = 0, triangles = 0, largestRead = 0;
    for (std::size_t m = 0; m < placements.size(); ++m) {
      if (placements[m] == 0) continue;
      for (const tinygltf::Primitive& prim : model_.meshes[m].primitives) {
        const PlacedSize size = placedSize(prim);
        vertices = saturatingAdd(vertices, saturatingMultiply(placements[m], size.vertices));
        triangles = saturatingAdd(triangles, saturatingMultiply(placements[m], size.triangles));
        // Reading one primitive: its attributes as floats (up to 10 a vertex), its indices and
        // its triangle list, freed once it is placed.
        const std::uint64_t read =
            saturatingAdd(saturatingMultiply(40, size.sourceVertices),
                          saturatingAdd(saturatingMultiply(4, size.indices),
                                        saturatingMultiply(12, size.triangles)));
        largestRead = std::max(largestRead, read);
      }
    }
    const std::string scene = fmt::format(
        "{}: the scene its nodes place ({} vertices, {} triangles)", file_, vertices, triangles);
    if (vertices > std::numeric_limits<std::uint32_t>::max() ||
        triangles > std::numeric_limits<std::uint32_t>::max())
      reader_.fail(
          fmt::format("the scene its nodes place has {} vertices and {} triangles; "
                      "lightbake holds at most {} of each",
                      vertices, triangles, std::numeric_limits<std::uint32_t>::max()));
    budget_.charge(saturatingAdd(saturatingMultiply(kSceneBytesPerVertex, vertices),
                                 saturatingMultiply(kSceneBytesPerTriangle, triangles)),
                   scene);
    budget_.checkTransient(largestRead, file_ + ": reading its largest primitive");
    reserve(scene_.positions, vertices);
    reserve(scene_.normals, vertices);
    reserve(scene_.texcoords0, vertices);
    reserve(scene_.texcoords1, vertices);
    reserve(scene_.sourceVertex, vertices);
    reserve(scene_.triangles, triangles);
    reserve(scene_.triangleDegenerate, triangles);
    reserve(scene_.triangleMaterial, triangles);
    reserve(scene_.triangleInstance, triangles);
  }

  // Room for what the nodes place, so that the arrays never grow by copying (a scene of 10^7
  // triangles would copy and fault in each array twice), in huge pages where the system has them.
  template <typename T>
  static void reserve(std::vector<T>& v, std::uint64_t n) {
    v.reserve(static_cast<std::size_t>(n));
    adviseHugePages(v.data(), static_cast<std::size_t>(n) * sizeof(T));
  }

  // PrimitiveInstance's per-object flags, as a node passes them to its children.
  struct ObjectFlags {
    bool castShadows = true, receiveLightmap = true, contributeGI = true, excluded = false;
  };

  // extras.lightbake's castShadows, receiveLightmap and contributeGI of a node or mesh (`where`)
  // and-ed into `flags`; anything but a boolean there is an error.
  void readFlags(const tinygltf::Value& extras, const std::string& where, ObjectFlags& flags) {
    if (!extras.IsObject() || !extras.Has("lightbake")) return;
    const tinygltf::Value& ours = extras.Get("lightbake");
    if (!ours.IsObject()) return;
    auto flag = [&](const char* key, bool& into) {
      if (!ours.Has(key)) return;
      const tinygltf::Value& v = ours.Get(key);
      if (!v.IsBool())
        reader_.fail(fmt::format("{}.extras.lightbake.{} must be true or false", where, key));
      into = into && v.Get<bool>();
    };
    flag("castShadows", flags.castShadows);
    flag("receiveLightmap", flags.receiveLightmap);
    flag("contributeGI", flags.contributeGI);
  }

  // extras.lightbake.texelScale, or its alias lightmapScale (not both), of a node or mesh.
  float scaleOf(const tinygltf::Value& extras, const std::string& where) {
    auto has = [&](const char* key) {
      return extras.IsObject() && extras.Has("lightbake") && extras.Get("lightbake").IsObject() &&
             extras.Get("lightbake").Has(key);
    };
    const bool alias = has("lightmapScale");
    if (alias && has("texelScale"))
      reader_.fail(
          fmt::format("{} extras.lightbake has texelScale and lightmapScale (its alias): "
                      "give one",
                      where));
    const char* key = alias ? "lightmapScale" : "texelScale";
    const double scale = lightbakeExtra(extras, key, 1.0);
    if (!(scale > 0) || !std::isfinite(scale))
      reader_.fail(fmt::format("{} extras.lightbake.{} must be positive", where, key));
    return static_cast<float>(scale);
  }

  void placeNodes(const std::vector<int>& roots) {
    struct Pending {
      int node;
      glm::mat4 parentFromWorld;  // world from parent
      float texelScale;
      ObjectFlags flags;
    };
    std::vector<Pending> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it)
      stack.push_back({*it, glm::mat4(1.0f), 1.0f, ObjectFlags{}});
    while (!stack.empty()) {
      const Pending p = stack.back();
      stack.pop_back();
      const tinygltf::Node& node = model_.nodes[static_cast<std::size_t>(p.node)];
      const glm::mat4 world = p.parentFromWorld * localTransform(node, reader_, p.node);
      if (!finite(world)) reader_.fail(fmt::format("nodes[{}] has a non-finite transform", p.node));
      const float texelScale =
          p.texelScale * scaleOf(node.extras, fmt::format("nodes[{}]", p.node));
      if (!(texelScale > 0) || !std::isfinite(texelScale))  // the product of the chain's
        reader_.fail(fmt::format("nodes[{}] extras.lightbake.texelScale must be positive", p.node));
      ObjectFlags flags = p.flags;
      readFlags(node.extras, fmt::format("nodes[{}]", p.node), flags);
      if (!node.name.empty() &&
          std::find(exclude_.begin(), exclude_.end(), node.name) != exclude_.end()) {
        excludeMatched_.insert(node.name);
        flags = ObjectFlags{false, false, false, true};
      }
      placeLight(node, p.node, world);
      placeCamera(node, p.node, world);
      if (node.mesh >= 0)
        placeMesh(node, p.node, world, texelScale, flags);
      else if (node.mesh != -1)
        reader_.fail(fmt::format("nodes[{}].mesh refers to meshes[{}], which does not exist",
                                 p.node, node.mesh));
      for (auto it = node.children.rbegin(); it != node.children.rend(); ++it)
        stack.push_back({*it, world, texelScale, flags});
    }
  }

  void placeLight(const tinygltf::Node& node, int index, const glm::mat4& world) {
    const auto ext = node.extensions.find("KHR_lights_punctual");
    if (ext == node.extensions.end()) return;
    const double light = numberOr(ext->second, "light", -1.0);
    if (light < 0 || light >= static_cast<double>(lightTemplates_.size()))
      reader_.fail(
          fmt::format("nodes[{}] refers to KHR_lights_punctual light {}, which does not "
                      "exist",
                      index, light));
    Light l = lightTemplates_[static_cast<std::size_t>(light)];
    l.position = glm::vec3(world[3]);
    const glm::vec3 dir = glm::mat3(world) * glm::vec3(0, 0, -1);
    l.direction = glm::length(dir) > 0 ? glm::normalize(dir) : glm::vec3(0, 0, -1);
    l.sourceNode = index;
    l.shadowMaskChannel =
        readShadowMaskChannel(node.extras, l.shadowMaskChannel, fmt::format("nodes[{}]", index));
    // The node's extras.lightbake.mode, where it has one, overrides the light's.
    if (!readLightMode(node.extras, l.mode))
      reader_.fail(
          fmt::format("nodes[{}]: extras.lightbake.mode must be \"baked\" or \"mixed\"", index));
    scene_.lights.push_back(l);
  }

  void placeCamera(const tinygltf::Node& node, int index, const glm::mat4& world) {
    if (node.camera < 0) return;
    if (static_cast<std::size_t>(node.camera) >= model_.cameras.size())
      reader_.fail(fmt::format("nodes[{}].camera refers to cameras[{}], which does not exist",
                               index, node.camera));
    const tinygltf::Camera& c = model_.cameras[static_cast<std::size_t>(node.camera)];
    Camera out;
    out.name = c.name.empty() ? node.name : c.name;
    out.perspective = c.type != "orthographic";
    if (out.perspective) {
      out.yfovRadians = static_cast<float>(c.perspective.yfov);
      out.aspectRatio = static_cast<float>(c.perspective.aspectRatio);
      out.znear = static_cast<float>(c.perspective.znear);
      out.zfar = static_cast<float>(c.perspective.zfar);
    } else {
      out.xmag = static_cast<float>(c.orthographic.xmag);
      out.ymag = static_cast<float>(c.orthographic.ymag);
      out.znear = static_cast<float>(c.orthographic.znear);
      out.zfar = static_cast<float>(c.orthographic.zfar);
    }
    // glTF's camera ranges. A camera serves only the preview renders, so a bad one is left
    // out with a warning rather than failing the bake.
    const bool valid = out.perspective
                           ? out.yfovRadians > 0 && out.yfovRadians < kPiF && out.znear > 0 &&
                                 out.aspectRatio >= 0 && std::isfinite(out.aspectRatio) &&
                                 (out.zfar == 0 || out.zfar > out.znear) && std::isfinite(out.zfar)
                           : out.xmag != 0 && out.ymag != 0 && std::isfinite(out.xmag) &&
                                 std::isfinite(out.ymag) && out.znear >= 0 &&
                                 out.zfar > out.znear && std::isfinite(out.zfar);
    if (!valid) {
      scene_.warnings.push_back(fmt::format(
          "cameras[{}] (on nodes[{}]) has values outside glTF's ranges (yfov in (0, pi), znear "
          "> 0, aspectRatio > 0, zfar > znear, xmag and ymag not 0); left out",
          node.camera, index));
      return;
    }
    out.worldFromCamera = world;
    out.sourceNode = index;
    scene_.cameras.push_back(out);
  }

  void placeMesh(const tinygltf::Node& node, int nodeIndex, const glm::mat4& world,
                 float texelScale, ObjectFlags flags) {
    if (static_cast<std::size_t>(node.mesh) >= model_.meshes.size())
      reader_.fail(fmt::format("nodes[{}].mesh refers to meshes[{}], which does not exist",
                               nodeIndex, node.mesh));
    const tinygltf::Mesh& mesh = model_.meshes[static_cast<std::size_t>(node.mesh)];
    const float meshScale = scaleOf(mesh.extras, fmt::format("meshes[{}]", node.mesh));
    readFlags(mesh.extras, fmt::format("meshes[{}]", node.mesh), flags);
    if (node.skin >= 0)
      scene_.warnings.push_back(fmt::format(
          "nodes[{}] is skinned; its mesh is baked in its bind pose under the node's transform",
          nodeIndex));
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
      placePrimitive(mesh.primitives[p], nodeIndex, node.mesh, static_cast<int>(p), world,
                     texelScale * meshScale, flags);
  }

  // A primitive's vertex attributes as floats: POSITION (3 per vertex, finite), NORMAL (3, or
  // none), TEXCOORD_0 and TEXCOORD_1 (2, or none).
  struct Attributes {
    std::vector<float> pos, nor, uv, uv1;
    std::size_t vertexCount() const { return pos.size() / 3; }
  };

  Attributes readAttributes(const tinygltf::Primitive& prim, const std::string& where) {
    Attributes a;
    const auto posIt = prim.attributes.find("POSITION");
    if (posIt == prim.attributes.end()) reader_.fail(fmt::format("{} has no POSITION", where));
    a.pos = reader_.floats(posIt->second, 3, where + ".attributes.POSITION");
    const std::size_t n = a.vertexCount();
    for (std::size_t i = 0; i < a.pos.size(); ++i)
      if (!std::isfinite(a.pos[i]))
        reader_.fail(
            fmt::format("{}: accessors[{}] (POSITION) has a NaN or infinite value at vertex "
                        "{}",
                        where, posIt->second, i / 3));
    if (auto it = prim.attributes.find("NORMAL"); it != prim.attributes.end()) {
      a.nor = reader_.floats(it->second, 3, where + ".attributes.NORMAL");
      if (a.nor.size() != a.pos.size())
        reader_.fail(
            fmt::format("{}: NORMAL has {} elements, POSITION {}", where, a.nor.size() / 3, n));
    }
    if (auto it = prim.attributes.find("TEXCOORD_0"); it != prim.attributes.end()) {
      a.uv = reader_.floats(it->second, 2, where + ".attributes.TEXCOORD_0");
      if (a.uv.size() / 2 != n)
        reader_.fail(
            fmt::format("{}: TEXCOORD_0 has {} elements, POSITION {}", where, a.uv.size() / 2, n));
    }
    if (auto it = prim.attributes.find("TEXCOORD_1"); it != prim.attributes.end()) {
      a.uv1 = reader_.floats(it->second, 2, where + ".attributes.TEXCOORD_1");
      if (a.uv1.size() / 2 != n)
        reader_.fail(
            fmt::format("{}: TEXCOORD_1 has {} elements, POSITION {}", where, a.uv1.size() / 2, n));
    } else {
      everyPrimitiveHasUV1_ = false;
    }
    // Validate everything that refers elsewhere even if we do not read it, so a dangling index
    // is caught here rather than by whoever reads the exported file.
    for (const auto& [name, accessor] : prim.attributes)
      reader_.accessor(accessor, where + "." + name);
    for (const auto& target : prim.targets)
      for (const auto& [name, accessor] : target)
        reader_.accessor(accessor, where + ".targets." + name);
    return a;
  }

  // The primitive's vertex indices, each below `n`; 0, 1, ... n-1 when it has none.
  std::vector<std::uint32_t> vertexIndices(const tinygltf::Primitive& prim, std::size_t n,
                                           const std::string& where) {
    std::vector<std::uint32_t> idx;
    if (prim.indices >= 0) {
      idx = reader_.indices(prim.indices, where + ".indices");
      for (std::size_t i = 0; i < idx.size(); ++i)
        if (idx[i] >= n)
          reader_.fail(
              fmt::format("{}: index {} (at position {} of accessors[{}]) is out of range: "
                          "POSITION has {} vertices",
                          where, idx[i], i, prim.indices, n));
    } else if (prim.indices != -1) {
      reader_.accessor(prim.indices, where + ".indices");
    } else {
      idx.resize(n);
      for (std::size_t i = 0; i < n; ++i) idx[i] = static_cast<std::uint32_t>(i);
    }
    return idx;
  }

  // The triangle list of a triangles, strip or fan primitive, in source winding.
  std::vector<glm::uvec3> triangleList(int mode, const std::vector<std::uint32_t>& idx,
                                       const std::string& where) {
    std::vector<glm::uvec3> tris;
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      for (std::size_t i = 0; i + 2 < idx.size(); i += 3)
        tris.emplace_back(idx[i], idx[i + 1], idx[i + 2]);
      if (idx.size() % 3 != 0)
        scene_.warnings.push_back(fmt::format(
            "{}: {} indices is not a multiple of 3; the rest is ignored", where, idx.size()));
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (std::size_t i = 0; i + 2 < idx.size(); ++i)
        tris.push_back(i % 2 == 0 ? glm::uvec3(idx[i], idx[i + 1], idx[i + 2])
                                  : glm::uvec3(idx[i + 1], idx[i], idx[i + 2]));
    } else {  // fan
      for (std::size_t i = 1; i + 1 < idx.size(); ++i)
        tris.emplace_back(idx[0], idx[i], idx[i + 1]);
    }
    return tris;
  }

  void placePrimitive(const tinygltf::Primitive& prim, int nodeIndex, int meshIndex, int primIndex,
                      const glm::mat4& world, float texelScale, const ObjectFlags& flags) {
    const std::string where = fmt::format("meshes[{}].primitives[{}]", meshIndex, primIndex);
    const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
    if (mode < 0 || mode > TINYGLTF_MODE_TRIANGLE_FAN)
      reader_.fail(fmt::format("{} has unknown mode {}", where, mode));
    if (mode < TINYGLTF_MODE_TRIANGLES) {
      ++scene_.stats.ignoredPrimitives;
      scene_.warnings.push_back(
          fmt::format("{} draws points or lines (mode {}); ignored", where, mode));
      return;
    }
    if (positionsAllZero(prim)) {
      scene_.warnings.push_back(
          fmt::format("{}: POSITION has no data (no bufferView: every vertex at the origin), so "
                      "all its triangles are degenerate; ignored",
                      where));
      return;
    }
    const Attributes attributes = readAttributes(prim, where);
    const std::size_t n = attributes.vertexCount();
    const std::vector<std::uint32_t> idx = vertexIndices(prim, n, where);
    const std::uint32_t material = materialIndex(prim.material, where + ".material");
    const std::vector<glm::uvec3> tris = triangleList(mode, idx, where);
    if (tris.empty()) return;

    PrimitiveInstance inst;
    inst.node = nodeIndex;
    inst.name = model_.nodes[static_cast<std::size_t>(nodeIndex)].name;
    inst.mesh = meshIndex;
    inst.primitive = primIndex;
    inst.worldFromLocal = world;
    inst.flipsWinding = glm::determinant(glm::mat3(world)) < 0;
    inst.texelScale = texelScale;
    inst.castShadows = flags.castShadows;
    inst.receiveLightmap = flags.receiveLightmap;
    inst.contributeGI = flags.contributeGI;
    inst.excluded = flags.excluded;
    if (const std::string problem = readLightmapPage(prim.extras, inst); !problem.empty())
      reader_.fail(fmt::format("{}: {}", where, problem));
    inst.sourceVertexCount = static_cast<std::uint32_t>(n);
    inst.firstVertex = static_cast<std::uint32_t>(scene_.positions.size());
    inst.firstTriangle = static_cast<std::uint32_t>(scene_.triangles.size());
    addGeometry(attributes, tris, material, inst);
    inst.vertexCount = static_cast<std::uint32_t>(scene_.positions.size()) - inst.firstVertex;
    inst.triangleCount = static_cast<std::uint32_t>(scene_.triangles.size()) - inst.firstTriangle;
    scene_.instances.push_back(inst);
  }

  // The primitive's vertices in world space and its triangles, in world winding, as the scene's
  // next instance `inst` (whose first vertex and transform are set).
  void addGeometry(const Attributes& a, const std::vector<glm::uvec3>& tris, std::uint32_t material,
                   const PrimitiveInstance& inst) {
    const auto instanceIndex = static_cast<std::uint32_t>(scene_.instances.size());
    const glm::mat4& world = inst.worldFromLocal;
    const glm::mat3 normalFromLocal = glm::transpose(glm::inverse(glm::mat3(world)));
    auto addVertex = [&](std::uint32_t s, const glm::vec3& normal) {
      const glm::vec3 p(a.pos[3 * s], a.pos[3 * s + 1], a.pos[3 * s + 2]);
      scene_.positions.push_back(glm::vec3(world * glm::vec4(p, 1.0f)));
      scene_.normals.push_back(normal);
      glm::vec2 t(0.0f);
      if (!a.uv.empty()) {
        t = glm::vec2(a.uv[2 * s], a.uv[2 * s + 1]);
        if (!std::isfinite(t.x) || !std::isfinite(t.y)) {
          t = glm::vec2(0.0f);
          ++scene_.stats.repairedTexcoords;
        }
      }
      scene_.texcoords0.push_back(t);
      scene_.texcoords1.push_back(a.uv1.empty() ? glm::vec2(0.0f)
                                                : glm::vec2(a.uv1[2 * s], a.uv1[2 * s + 1]));
      scene_.sourceVertex.push_back(s);
    };
    const glm::vec3 kNoNormal(0.0f);
    // Zero area in the file's own coordinates.
    auto flatInFile = [&](const glm::uvec3& t) {
      const glm::dvec3 p0(a.pos[3 * t.x], a.pos[3 * t.x + 1], a.pos[3 * t.x + 2]);
      const glm::dvec3 p1(a.pos[3 * t.y], a.pos[3 * t.y + 1], a.pos[3 * t.y + 2]);
      const glm::dvec3 p2(a.pos[3 * t.z], a.pos[3 * t.z + 1], a.pos[3 * t.z + 2]);
      return glm::cross(p1 - p0, p2 - p0) == glm::dvec3(0.0);
    };
    if (!a.nor.empty()) {
      // Shared vertices: one Scene vertex per source vertex.
      for (std::size_t s = 0; s < a.vertexCount(); ++s) {
        glm::vec3 v = normalFromLocal * glm::vec3(a.nor[3 * s], a.nor[3 * s + 1], a.nor[3 * s + 2]);
        const float len = glm::length(v);
        const bool usable = std::isfinite(len) && len > 0;
        if (!usable) ++scene_.stats.repairedNormals;
        addVertex(static_cast<std::uint32_t>(s), usable ? v / len : kNoNormal);
      }
      for (const glm::uvec3& t : tris) {
        const glm::uvec3 v = t + glm::uvec3(inst.firstVertex);
        pushTriangle(inst.flipsWinding ? glm::uvec3(v.x, v.z, v.y) : v, material, instanceIndex,
                     flatInFile(t));
      }
    } else {
      // No normals: glTF asks for flat shading, so every corner gets its own vertex.
      for (const glm::uvec3& t : tris) {
        const auto base = static_cast<std::uint32_t>(scene_.positions.size());
        for (int c = 0; c < 3; ++c) addVertex(t[c], kNoNormal);
        pushTriangle(inst.flipsWinding ? glm::uvec3(base, base + 2, base + 1)
                                       : glm::uvec3(base, base + 1, base + 2),
                     material, instanceIndex, flatInFile(t));
      }
    }
  }

  void pushTriangle(const glm::uvec3& t, std::uint32_t material, std::uint32_t instance,
                    bool degenerate) {
    scene_.triangles.push_back(t);
    scene_.triangleDegenerate.push_back(degenerate ? 1 : 0);
    scene_.triangleMaterial.push_back(material);
    scene_.triangleInstance.push_back(instance);
  }

  const tinygltf::Model& model_;
  Reader reader_;
  Scene& scene_;
  MemoryBudget& budget_;
  std::string file_;
  std::vector<Light> lightTemplates_;
  int defaultMaterial_ = -1;
  const std::vector<std::string>& exclude_;
  std::set<std::string> excludeMatched_;  // names of exclude_ some node has
  bool everyPrimitiveHasUV1_ = true;
};

}  // namespace

Scene importGltf(const fs::path& path, const std::vector<std::uint8_t>& bytes,
                 const LoadOptions& options, MemoryBudget& budget) {
  const std::string file = path.string();
  const bool binary = looksLikeGlb(bytes);
  GlbParts glb;
  std::string_view jsonText;
  if (binary) {
    glb = parseGlb(bytes, file);
    jsonText = glb.json;
  } else {
    jsonText = std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }
  auto document = std::make_shared<SourceDocument>();
  document->path = path;
  document->json = parseJsonText(jsonText, file);
  checkDocumentHeader(document->json, file);
  const fs::path folder = canonicalModelFolder(path);
  checkUrisResolveInside(document->json, folder, file);
  // tinygltf decodes images during its load and hands the decoder a view's bytes unchecked.
  checkImageBufferViews(document->json,
                        binary ? std::optional<std::size_t>(glb.binSize) : std::nullopt, folder,
                        file);
  // tinygltf reads every buffer (copies a .glb's BIN chunk), and the scene keeps them for export.
  budget.charge(
      heldBufferBytes(document->json,
                      binary ? std::optional<std::size_t>(glb.binSize) : std::nullopt, folder),
      file + ": its buffers");

  Scene scene;
  scene.sourcePath = file;
  std::map<std::size_t, std::string> imageFailures;
  ImageSink sink{&document->imageBytes,
                 &scene.images,
                 &imageFailures,
                 &options,
                 &budget,
                 &scene.warnings,
                 file,
                 {}};

  Sandbox sandbox{folder};
  tinygltf::TinyGLTF loader;
  tinygltf::FsCallbacks callbacks{&sandboxFileExists, &sandboxExpandPath, &sandboxReadFile,
                                  &refuseWrite, &sandbox};
  loader.SetFsCallbacks(callbacks);
  loader.SetImageLoader(&keepImage, &sink);
  tinygltf::Model model;
  std::string err, warn;
  const std::string baseDir = path.parent_path().string();
  bool ok;
  if (binary) {
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                     static_cast<unsigned int>(bytes.size()), baseDir);
  } else {
    ok = loader.LoadASCIIFromString(&model, &err, &warn, jsonText.data(),
                                    static_cast<unsigned int>(jsonText.size()), baseDir);
  }
  if (!sink.refusal.empty()) throw Error(sink.refusal);
  if (!ok) {
    // tinygltf's messages can quote whole data URIs; keep each line short.
    std::string message, line;
    std::istringstream lines(err);
    while (std::getline(lines, line)) {
      if (line.empty()) continue;
      if (line.size() > 200) line = line.substr(0, 200) + "...";
      message += (message.empty() ? "" : "; ") + line;
    }
    throw Error(fmt::format("{}: {}", file, message.empty() ? "cannot be read as glTF" : message));
  }
  // tinygltf takes a buffer's data URI or file as given; the declared byteLength is the contract.
  for (std::size_t i = 0; i < model.buffers.size(); ++i) {
    const auto& declared = document->json["buffers"][i];
    const auto length = declared.value("byteLength", static_cast<std::uint64_t>(0));
    if (model.buffers[i].data.size() < length)
      throw Error(
          fmt::format("{}: buffers[{}] is too short: byteLength {} but only {} bytes of data", file,
                      i, length, model.buffers[i].data.size()));
  }
  scene.images.resize(model.images.size());
  document->imageBytes.resize(model.images.size());
  for (std::size_t i = 0; i < model.images.size(); ++i) {
    Image& image = scene.images[i];
    image.name =
        model.images[i].uri.rfind("data:", 0) == 0 || model.images[i].uri.empty()
            ? (model.images[i].name.empty() ? fmt::format("images[{}]", i) : model.images[i].name)
            : model.images[i].uri;
    if (image.width <= 0 && document->imageBytes[i].empty() && !imageFailures.count(i)) {
      // tinygltf reports an empty external file like a missing one; say which it is.
      const std::string& uri = model.images[i].uri;
      const fs::path imageFile = path.parent_path() / decodeUriPath(uri);
      std::error_code fileError;
      const bool empty = !uri.empty() && uri.rfind("data:", 0) != 0 &&
                         fs::is_regular_file(imageFile, fileError) &&
                         fs::file_size(imageFile, fileError) == 0;
      scene.warnings.push_back(fmt::format(
          "images[{}] ('{}') {}; {}", i, image.name,
          empty ? "is an empty file, not a PNG or JPEG image" : "is missing", kDroppedImage));
    }
  }
  for (const auto& [index, failure] : imageFailures)
    scene.warnings.push_back(failure + "; " + kDroppedImage);

  for (const std::string& name : model.extensionsRequired)
    if (name != "KHR_lights_punctual" && name != "KHR_materials_emissive_strength" &&
        name != "KHR_mesh_quantization" && name != "MOZ_lightmap")
      scene.warnings.push_back(fmt::format(
          "the file requires extension {}, which lightbake ignores; lighting may differ", name));
  GltfConverter(model, file, scene, budget, options.exclude).run();
  for (auto& buffer : model.buffers) document->buffers.push_back(std::move(buffer.data));
  scene.source = std::move(document);
  return scene;
}

}  // namespace lightbake
