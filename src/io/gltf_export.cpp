// glTF export: the source document's JSON is edited in place, never re-serialized from a model,
// so everything lightbake does not understand (animations, skins, unknown extensions, extras)
// passes through untouched. All binary data is gathered into one buffer.
#include <algorithm>
#include <cstring>
#include <map>
#include <set>

#include <fmt/format.h>

#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/version.h>

#include "core/check.h"
#include "core/file_util.h"
#include "io/gltf_builder.h"
#include "io/gltf_document.h"
#include "io/gltf_prune.h"

namespace lightbake {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::size_t componentBytes(int componentType) {
  switch (componentType) {
    case gl::kByte:
    case gl::kUnsignedByte:
      return 1;
    case gl::kShort:
    case gl::kUnsignedShort:
      return 2;
    case gl::kUnsignedInt:
    case gl::kFloat:
      return 4;
    default:
      return 0;
  }
}

int componentsOf(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  return 0;  // matrices are never vertex attributes
}

// Reads the raw bytes of each element of a source accessor (honouring byteStride and sparse
// storage) from the source document, checking every range.
class RawAccessor {
 public:
  RawAccessor(const SourceDocument& src, int index) : src_(src), index_(index) {
    const json& accessors = src.json.at("accessors");
    if (index < 0 || static_cast<std::size_t>(index) >= accessors.size()) fail("does not exist");
    const json& a = accessors[static_cast<std::size_t>(index)];
    componentType_ = a.value("componentType", 0);
    components_ = componentsOf(a.value("type", std::string()));
    count_ = a.value("count", static_cast<std::size_t>(0));
    elementSize_ = componentBytes(componentType_) * static_cast<std::size_t>(components_);
    if (elementSize_ == 0) fail("has a type or componentType that cannot be a vertex attribute");
    dense_.assign(elementSize_ * count_, 0);  // count was bounded by the importer's checks
    if (a.contains("bufferView")) {
      std::size_t stride = elementSize_;
      const std::uint8_t* base = view(a["bufferView"].get<int>(), a.value("byteOffset", 0ull),
                                      count_, elementSize_, &stride);
      for (std::size_t i = 0; i < count_; ++i)
        std::memcpy(&dense_[i * elementSize_], base + i * stride, elementSize_);
    }
    if (a.contains("sparse")) {
      const json& sparse = a["sparse"];
      const std::size_t n = sparse.value("count", 0ull);
      const json& idx = sparse.at("indices");
      const int indexType = idx.value("componentType", 0);
      const std::size_t indexSize = componentBytes(indexType);
      if (indexSize == 0 || indexType == gl::kFloat) fail("has bad sparse indices");
      const std::uint8_t* indices = view(idx.at("bufferView").get<int>(),
                                         idx.value("byteOffset", 0ull), n, indexSize, nullptr);
      const json& values = sparse.at("values");
      const std::uint8_t* data = view(values.at("bufferView").get<int>(),
                                      values.value("byteOffset", 0ull), n, elementSize_, nullptr);
      for (std::size_t k = 0; k < n; ++k) {
        std::uint32_t target = 0;
        std::memcpy(&target, indices + k * indexSize, indexSize);  // little-endian
        if (target >= count_) fail("has a sparse index out of range");
        std::memcpy(&dense_[target * elementSize_], data + k * elementSize_, elementSize_);
      }
    }
  }

  std::size_t count() const { return count_; }
  std::size_t elementSize() const { return elementSize_; }
  int componentType() const { return componentType_; }
  int components() const { return components_; }
  const std::uint8_t* element(std::size_t i) const { return &dense_[i * elementSize_]; }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(fmt::format("{}: accessors[{}] {}", src_.path.string(), index_, what));
  }

  const std::uint8_t* view(int viewIndex, std::size_t offset, std::size_t count,
                           std::size_t elementSize, std::size_t* stride) const {
    const json& views = src_.json.at("bufferViews");
    if (viewIndex < 0 || static_cast<std::size_t>(viewIndex) >= views.size())
      fail("refers to a bufferView that does not exist");
    const json& v = views[static_cast<std::size_t>(viewIndex)];
    const std::size_t buffer = v.value("buffer", 0ull);
    if (buffer >= src_.buffers.size()) fail("refers to a buffer that does not exist");
    const std::size_t viewOffset = v.value("byteOffset", 0ull);
    const std::size_t viewLength = v.value("byteLength", 0ull);
    const std::size_t s =
        stride && v.value("byteStride", 0ull) ? v.value("byteStride", 0ull) : elementSize;
    if (stride) *stride = s;
    const auto& data = src_.buffers[buffer];
    if (viewOffset > data.size() || viewLength > data.size() - viewOffset)
      fail("has a bufferView past the end of its buffer");
    if (count > 0 && (offset > viewLength || elementSize > viewLength - offset ||
                      (count - 1) > (viewLength - offset - elementSize) / s))
      fail("reads past the end of its bufferView");
    return data.data() + viewOffset + offset;
  }

  const SourceDocument& src_;
  int index_;
  int componentType_ = 0;
  int components_ = 0;
  std::size_t count_ = 0;
  std::size_t elementSize_ = 0;
  std::vector<std::uint8_t> dense_;
};

// One component of an element as a number (normalized integers as their [0, 1] or [-1, 1]
// value) and back, rounding to the nearest and clamping to the type's range.
double readComponent(const std::uint8_t* p, int type, bool normalized) {
  auto get = [&](auto v) {
    std::memcpy(&v, p, sizeof v);
    return v;
  };
  switch (type) {
    case gl::kFloat:
      return get(float());
    case gl::kUnsignedByte:
      return get(std::uint8_t()) / (normalized ? 255.0 : 1.0);
    case gl::kByte:
      return normalized ? std::max(get(std::int8_t()) / 127.0, -1.0) : get(std::int8_t());
    case gl::kUnsignedShort:
      return get(std::uint16_t()) / (normalized ? 65535.0 : 1.0);
    case gl::kShort:
      return normalized ? std::max(get(std::int16_t()) / 32767.0, -1.0) : get(std::int16_t());
    default:
      return get(std::uint32_t());
  }
}

void writeComponent(std::uint8_t* p, int type, bool normalized, double value) {
  auto put = [&](auto v) { std::memcpy(p, &v, sizeof v); };
  auto integer = [&](double scale, double lo, double hi) {
    return std::clamp(std::round(value * (normalized ? scale : 1.0)), lo, hi);
  };
  switch (type) {
    case gl::kFloat:
      return put(static_cast<float>(value));
    case gl::kUnsignedByte:
      return put(static_cast<std::uint8_t>(integer(255.0, 0.0, 255.0)));
    case gl::kByte:
      return put(static_cast<std::int8_t>(integer(127.0, -127.0, 127.0)));
    case gl::kUnsignedShort:
      return put(static_cast<std::uint16_t>(integer(65535.0, 0.0, 65535.0)));
    case gl::kShort:
      return put(static_cast<std::int16_t>(integer(32767.0, -32767.0, 32767.0)));
    default:
      return put(static_cast<std::uint32_t>(integer(1.0, 0.0, 4294967295.0)));
  }
}

// The element of a vertex that cutAtContacts made inside a source triangle: the weighted sum of
// its sources' elements, each component kept within theirs (so that an accessor's min and max
// stay true); `unitLength` renormalizes the xyz of a NORMAL or TANGENT. Integers that are not
// normalized (JOINTS_n, ids) cannot be blended: they are the heaviest source's.
void blendElement(const RawAccessor& raw, bool normalized, bool unitLength,
                  const Scene::VertexBlend& blend, std::uint8_t* out) {
  const int type = raw.componentType();
  const std::size_t size = componentBytes(type);
  if (type != gl::kFloat && !normalized) {
    std::memcpy(out, raw.element(blend.source[0]), raw.elementSize());
    return;
  }
  double value[4] = {0, 0, 0, 0};
  for (int c = 0; c < raw.components(); ++c) {
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < 3; ++k) {
      const double x = readComponent(raw.element(blend.source[k]) + c * size, type, normalized);
      if (blend.weight[k] == 0.0f) continue;
      value[c] += blend.weight[k] * x;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    value[c] = std::clamp(value[c], lo, hi);
  }
  if (unitLength && raw.components() >= 3) {
    const double len = std::sqrt(value[0] * value[0] + value[1] * value[1] + value[2] * value[2]);
    if (len > 0)
      for (int c = 0; c < 3; ++c) value[c] /= len;
    if (raw.components() == 4)  // a tangent's handedness is its heaviest source's
      value[3] = readComponent(raw.element(blend.source[0]) + 3 * size, type, normalized);
  }
  for (int c = 0; c < raw.components(); ++c)
    writeComponent(out + c * size, type, normalized, value[c]);
}

// Negates components [first, first + count) of an element in place (a back side's normals).
void negateComponents(std::uint8_t* element, const RawAccessor& raw, bool normalized, int first,
                      int count) {
  const int type = raw.componentType();
  const std::size_t size = componentBytes(type);
  for (int c = first; c < first + count && c < raw.components(); ++c)
    writeComponent(element + c * size, type, normalized,
                   -readComponent(element + c * size, type, normalized));
}

std::string lowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

void setLightmapPage(json& primitive, int page, const std::vector<glm::ivec2>& pageSizes) {
  json& extras = primitive["extras"];
  if (extras.is_null()) extras = json::object();
  if (!extras.is_object()) return;  // someone else's extras; leave them be
  json& ours = extras["lightbake"];
  if (!ours.is_null() && !ours.is_object()) return;
  ours["lightmapPage"] = page;
  if (static_cast<std::size_t>(page) < pageSizes.size()) {
    const glm::ivec2 size = pageSizes[static_cast<std::size_t>(page)];
    ours["lightmapPageSize"] = {size.x, size.y};
  }
}

// Edits extras.lightbake of `holder` (made when missing) with `edit`, then drops it, and
// extras, when left empty. Someone else's extras, or a lightbake entry that is not an object,
// are left alone: what lightbake writes there is optional.
template <typename Edit>
void editOurExtras(json& holder, Edit edit) {
  json& extras = holder["extras"];
  if (extras.is_null()) extras = json::object();
  if (!extras.is_object()) return;
  json& ours = extras["lightbake"];
  if (ours.is_null()) ours = json::object();
  if (ours.is_object()) edit(ours);
  if (ours.is_object() && ours.empty()) extras.erase("lightbake");
  if (extras.empty()) holder.erase("extras");
}

// Tells a reader of the light map how its texels decode (encode.h); MOZ_lightmap itself has no
// field for it.
void setLightmapEncoding(json& material, const LightmapEncoding& encoding) {
  editOurExtras(material, [&](json& ours) {
    ours["lightmapEncoding"] = pngEncodingName(encoding.encoding);
    ours["lightmapScale"] = encoding.scale;
    if (encoding.encoding == PngEncoding::Rgbm)
      ours["lightmapRgbmRange"] = encoding.rgbmRange;
    else
      ours.erase("lightmapRgbmRange");  // from an earlier bake of the source
  });
}

// extras.lightbake.validityTexture on a material; -1 removes one left from an earlier bake, so
// that a re-baked file never points at the old mask.
void setValidityTexture(json& material, int texture) {
  editOurExtras(material, [&](json& ours) {
    if (texture >= 0)
      ours["validityTexture"] = texture;
    else
      ours.erase("validityTexture");
  });
}

// extras.lightbake.directionalTexture (a texture info at TEXCOORD_1) and .directional (its
// kind) on a material; -1 removes both, left from an earlier directional bake.
void setDirectionalTexture(json& material, int texture) {
  editOurExtras(material, [&](json& ours) {
    if (texture >= 0) {
      ours["directionalTexture"] = {{"index", texture}, {"texCoord", 1}};
      ours["directional"] = "sh-l1-luminance";
    } else {
      ours.erase("directionalTexture");
      ours.erase("directional");
    }
  });
}

// extras.lightbake.shadowMaskTexture (a texture info at TEXCOORD_1) on a material; -1 removes
// it, left from an earlier shadowmask bake.
void setShadowMaskTexture(json& material, int texture) {
  editOurExtras(material, [&](json& ours) {
    if (texture >= 0)
      ours["shadowMaskTexture"] = {{"index", texture}, {"texCoord", 1}};
    else
      ours.erase("shadowMaskTexture");
  });
}

// extras.lightbake.shadowMaskChannel on a node or light: set to `channel`, or removed (-1)
// where an earlier bake left one; nothing else changes.
void setShadowMaskChannel(json& object, int channel) {
  const auto extras = object.find("extras");
  const bool has = extras != object.end() && extras->is_object() && extras->contains("lightbake") &&
                   (*extras)["lightbake"].is_object() &&
                   (*extras)["lightbake"].contains("shadowMaskChannel");
  if (channel < 0 && !has) return;  // nothing to remove: the object stays as it came
  editOurExtras(object, [&](json& ours) {
    if (channel >= 0)
      ours["shadowMaskChannel"] = channel;
    else
      ours.erase("shadowMaskChannel");
  });
}

// Percent-encodes a file name for use as a relative URI.
std::string uriEscape(const std::string& name) {
  std::string out;
  for (unsigned char c : name) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += fmt::format("%{:02X}", c);
    }
  }
  return out;
}

// Light-map UVs go to TEXCOORD_1; glTF wants TEXCOORD_n sets contiguous from 0, so a primitive
// without TEXCOORD_0 gets an all-zero one (an accessor without a bufferView: no data).
void addLightmapAttribute(json& attributes, int accessor, std::size_t count,
                          GltfBufferWriter& writer) {
  attributes["TEXCOORD_1"] = accessor;
  if (!attributes.contains("TEXCOORD_0"))
    attributes["TEXCOORD_0"] = writer.append(
        "accessors", {{"componentType", gl::kFloat}, {"count", count}, {"type", "VEC2"}});
}

struct PagedPrimitive {
  int mesh;
  json primitive;
  int page;
};

class Exporter {
 public:
  Exporter(const Scene& scene, const ExportOptions& options)
      : scene_(scene),
        src_(*scene.source),
        options_(options),
        doc_(src_.json),
        writer_(doc_, bin_) {}

  std::vector<PendingFile> run(const fs::path& path, bool binary) {
    mergeBuffers();
    embedImages();
    if (options_.uvs) addLightmapUVs();
    if (!options_.pagePngs.empty()) addLightmaps();
    markShadowMaskLights();
    // The source's vertex and index data that rebuilt primitives replaced, unused images.
    pruneUnreferenced(doc_, bin_);
    setGenerator();
    setProbes();
    return serialize(path, binary);
  }

 private:
  // scenes[*].extras.lightbake.probes = {"uri": probesUri} (GLTFLoader hands a scene's extras to
  // three.js as gltf.scene.userData); without probes, one left from an earlier bake is removed.
  void setProbes() {
    if (!doc_.contains("scenes") || !doc_["scenes"].is_array()) return;
    for (json& scene : doc_["scenes"]) {
      if (!scene.is_object()) continue;
      if (options_.probesUri.empty()) {
        // Only a stale reference is touched: the document stays as it was otherwise.
        const auto extras = scene.find("extras");
        if (extras == scene.end() || !extras->is_object()) continue;
        const auto ours = extras->find("lightbake");
        if (ours == extras->end() || !ours->is_object() || !ours->contains("probes")) continue;
        ours->erase("probes");
        if (ours->empty()) extras->erase("lightbake");
        if (extras->empty()) scene.erase("extras");
        continue;
      }
      json& extras = scene["extras"];
      if (extras.is_null()) extras = json::object();
      if (!extras.is_object()) continue;  // someone else's extras; leave them be
      json& ours = extras["lightbake"];
      if (ours.is_null()) ours = json::object();
      if (ours.is_object()) ours["probes"] = {{"uri", options_.probesUri}};
    }
  }

  // asset.generator names lightbake and its version; the source's generator moves to
  // asset.extras.lightbake.sourceGenerator. A source lightbake wrote ("lightbake 0.1.0") keeps
  // the sourceGenerator it has, so that a re-bake still names the tool that made the scene.
  void setGenerator() {
    json& asset = doc_["asset"];
    const std::string ours = std::string("lightbake ") + kVersion;
    const auto generator = asset.find("generator");
    if (generator != asset.end() && generator->is_string()) {
      const std::string theirs = generator->get<std::string>();
      json& extras = asset["extras"];
      if (extras.is_null()) extras = json::object();
      const bool lightbakes = theirs == "lightbake" ||  // OBJ import's document (scene_document)
                              (theirs.rfind("lightbake ", 0) == 0 && theirs.size() > 10 &&
                               std::isdigit(static_cast<unsigned char>(theirs[10])));
      if (!lightbakes && extras.is_object()) {
        json& lb = extras["lightbake"];
        if (lb.is_null()) lb = json::object();
        if (lb.is_object()) lb["sourceGenerator"] = theirs;
      }
      if (extras.empty()) asset.erase("extras");
    }
    asset["generator"] = ours;
  }

  // Every source buffer is copied into the one output buffer, 16-byte aligned so that every
  // accessor keeps its alignment.
  void mergeBuffers() {
    std::vector<std::size_t> base;
    for (std::size_t i = 0; i < src_.buffers.size(); ++i) {
      writer_.align(16);
      base.push_back(bin_.size());
      const std::size_t declared = src_.json["buffers"][i].value("byteLength", 0ull);
      const auto& data = src_.buffers[i];
      bin_.insert(bin_.end(), data.begin(), data.begin() + std::min(declared, data.size()));
    }
    if (doc_.contains("bufferViews"))
      for (json& view : doc_["bufferViews"]) {
        const std::size_t b = view.value("buffer", 0ull);
        if (b < base.size()) {
          view["byteOffset"] = view.value("byteOffset", 0ull) + base[b];
          view["buffer"] = 0;
        }
      }
  }

  // External and data-URI images move into the buffer, so the output stands alone. An image the
  // import could not use (missing, empty, undecodable, not PNG or JPEG: no bytes kept) is left
  // out, with its textures and the materials' references to them: the bake used the factors
  // there, and a reader of the output would fail on the image as the import did.
  void embedImages() {
    if (!doc_.contains("images")) return;
    json& images = doc_["images"];
    std::vector<int> imageIndex(images.size(), -1);
    json kept = json::array();
    for (std::size_t i = 0; i < images.size(); ++i) {
      if (i >= src_.imageBytes.size() || src_.imageBytes[i].empty()) continue;
      json& image = images[i];
      const char* mime = imageMimeType(src_.imageBytes[i]);
      if (image.contains("uri") && *mime) {
        image["bufferView"] = writer_.addView(src_.imageBytes[i].data(), src_.imageBytes[i].size());
        image["mimeType"] = mime;
        image.erase("uri");
      }
      imageIndex[i] = static_cast<int>(kept.size());
      kept.push_back(std::move(image));
    }
    if (kept.size() == images.size()) {
      images = std::move(kept);
      return;
    }
    if (kept.empty())
      doc_.erase("images");  // glTF arrays hold at least one element
    else
      images = std::move(kept);
    dropTexturesOf(imageIndex);
  }

  // Renumbers the textures' sources by `imageIndex` (-1: image left out); a texture left with no
  // image goes, and every material's texture reference ("...Texture": {"index": t}) follows.
  void dropTexturesOf(const std::vector<int>& imageIndex) {
    if (!doc_.contains("textures")) return;
    auto remap = [&](json& holder) {  // false when it named an image that was left out
      if (!holder.contains("source") || !holder["source"].is_number_integer()) return true;
      const auto source = holder["source"].get<std::int64_t>();
      if (source < 0 || static_cast<std::size_t>(source) >= imageIndex.size() ||
          imageIndex[static_cast<std::size_t>(source)] < 0) {
        holder.erase("source");
        return false;
      }
      holder["source"] = imageIndex[static_cast<std::size_t>(source)];
      return true;
    };
    json& textures = doc_["textures"];
    std::vector<int> textureIndex(textures.size(), -1);
    json kept = json::array();
    for (std::size_t t = 0; t < textures.size(); ++t) {
      json& texture = textures[t];
      // An extension's image (EXT_texture_webp...) can stand in for the core one.
      bool hasImage = remap(texture) && texture.contains("source");
      if (texture.contains("extensions") && texture["extensions"].is_object())
        for (auto& [name, extension] : texture["extensions"].items())
          if (extension.is_object() && remap(extension) && extension.contains("source"))
            hasImage = true;
      if (!hasImage) continue;
      textureIndex[t] = static_cast<int>(kept.size());
      kept.push_back(std::move(texture));
    }
    if (kept.empty())
      doc_.erase("textures");
    else
      textures = std::move(kept);
    if (!doc_.contains("materials")) return;
    for (json& material : doc_["materials"]) renumberTextureRefs(material, textureIndex);
  }

  // Texture references are texture infos ("...Texture" and MOZ_lightmap: {"index": t}) and
  // lightbake's extras.lightbake.validityTexture (t itself).
  static void renumberTextureRefs(json& node, const std::vector<int>& textureIndex) {
    if (node.is_array()) {
      for (json& element : node) renumberTextureRefs(element, textureIndex);
      return;
    }
    if (!node.is_object()) return;
    auto renumbered = [&](const json& index) {
      const auto t = index.get<std::int64_t>();
      return t >= 0 && static_cast<std::size_t>(t) < textureIndex.size()
                 ? textureIndex[static_cast<std::size_t>(t)]
                 : -1;
    };
    std::vector<std::string> dropped;
    for (auto& [key, value] : node.items()) {
      const bool named = key == "MOZ_lightmap" ||
                         (key.size() > 7 && key.compare(key.size() - 7, 7, "Texture") == 0);
      json* index = nullptr;
      if (named && value.is_object() && value.contains("index") &&
          value["index"].is_number_integer())
        index = &value["index"];
      else if (key == "validityTexture" && value.is_number_integer())
        index = &value;
      if (!index) {
        renumberTextureRefs(value, textureIndex);
        continue;
      }
      const int t = renumbered(*index);
      if (t < 0)
        dropped.push_back(key);
      else
        *index = t;
    }
    for (const std::string& key : dropped) node.erase(key);
  }

  int targetMesh(const PrimitiveInstance& inst) {
    if (auto it = meshOfNode_.find(inst.node); it != meshOfNode_.end()) return it->second;
    int mesh = inst.mesh;
    if (claimedMeshes_.count(mesh)) {
      // A second placement of the mesh: light maps are per placement, so it gets its own copy.
      mesh = writer_.append("meshes", src_.json["meshes"][static_cast<std::size_t>(inst.mesh)]);
      doc_["nodes"][static_cast<std::size_t>(inst.node)]["mesh"] = mesh;
    }
    claimedMeshes_.insert(mesh);
    meshOfNode_[inst.node] = mesh;
    return mesh;
  }

  void addLightmapUVs() {
    const LightmapUVs& uvs = *options_.uvs;
    std::map<std::pair<int, int>, std::vector<PagedJson>> replaced;  // (mesh, primitive) -> new
    for (std::uint32_t i = 0; i < scene_.instances.size(); ++i) {
      const PrimitiveInstance& inst = scene_.instances[i];
      const int mesh = targetMesh(inst);    // claimed even without a light map: its own mesh
      if (!inst.receiveLightmap) continue;  // no TEXCOORD_1, no light map
      const json& original = src_.json["meshes"][static_cast<std::size_t>(inst.mesh)]["primitives"]
                                      [static_cast<std::size_t>(inst.primitive)];
      std::vector<PagedJson> made = primitivesFor(inst, original, uvs);
      // A back side (splitDoubleSided) follows its front, which comes earlier in the scene.
      std::vector<PagedJson>& list = replaced[{mesh, inst.primitive}];
      if (inst.backOf < 0) list.clear();
      for (PagedJson& p : made) list.push_back(std::move(p));
    }
    for (auto& [key, primitives] : replaced)
      pendingSplits_[key.first][key.second] = std::move(primitives);
    for (auto& [mesh, byPrimitive] : pendingSplits_) {
      json& list = doc_["meshes"][static_cast<std::size_t>(mesh)]["primitives"];
      json flat = json::array();
      for (std::size_t p = 0; p < list.size(); ++p) {
        auto it = byPrimitive.find(static_cast<int>(p));
        if (it == byPrimitive.end()) {
          flat.push_back(list[p]);
          continue;
        }
        for (PagedJson& prim : it->second) {
          litPrimitives_.push_back({mesh, static_cast<int>(flat.size()), prim.page, prim.oneSided});
          flat.push_back(std::move(prim.primitive));
        }
      }
      list = std::move(flat);
    }
  }

  // The primitive(s) that replace `original` for one instance: the original plus TEXCOORD_1
  // when every source vertex has one light-map UV and all triangles share a page; otherwise a
  // rebuilt, indexed triangle list per page with vertices duplicated along chart borders.
  struct PagedJson {
    json primitive;
    int page;
    bool oneSided = false;  // a side of a double-sided surface split in two: single-sided
  };

  std::vector<PagedJson> primitivesFor(const PrimitiveInstance& inst, const json& original,
                                       const LightmapUVs& uvs) {
    // Vertices that cutAtContacts made are numbered past the source's n, in `blends_`.
    blends_.clear();
    sourceCountOf_ = inst.sourceVertexCount;
    backSide_ = inst.backOf >= 0;
    const bool oneSided = inst.backOf >= 0 || inst.back >= 0;
    std::map<std::uint32_t, std::uint32_t> madeVertex;  // scene vertex -> id past n
    for (std::uint32_t v = inst.firstVertex;
         !scene_.vertexBlend.empty() && v < inst.firstVertex + inst.vertexCount; ++v)
      if (scene_.vertexBlend[v].weight[0] != 1.0f) {
        madeVertex[v] = inst.sourceVertexCount + static_cast<std::uint32_t>(blends_.size());
        blends_.push_back(scene_.vertexBlend[v]);
      }
    auto sourceId = [&](std::uint32_t v) {
      auto it = madeVertex.find(v);
      return it != madeVertex.end() ? it->second : scene_.sourceVertex[v];
    };
    const std::uint32_t n = inst.sourceVertexCount + static_cast<std::uint32_t>(blends_.size());
    std::vector<glm::vec2> firstUV(n, glm::vec2(0.0f));
    std::vector<bool> hasUV(n, false);
    std::vector<std::pair<std::uint32_t, glm::vec2>> duplicates;
    std::map<std::tuple<std::uint32_t, float, float>, std::uint32_t> duplicateIndex;
    struct Corner3 {
      std::uint32_t v[3];
      int page;
    };
    std::vector<Corner3> triangles;
    triangles.reserve(inst.triangleCount);

    auto pageOf = [&](std::uint32_t t) {
      return uvs.trianglePage.empty() ? 0 : uvs.trianglePage[t];
    };
    // Degenerate and hidden triangles go last, so they reuse the UVs their vertices got from
    // real ones, and onto a page the primitive already has. A hidden one (Scene::triangleHidden:
    // no chart) has its corners collapsed onto its first corner's UV, so that it covers no texel.
    std::set<int> pages;
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1 && pages.empty()) pages.insert(0);
      for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
        const bool degenerate = scene_.triangleDegenerate[t] != 0;
        const bool hidden = t < scene_.triangleHidden.size() && scene_.triangleHidden[t];
        if ((degenerate || hidden) != (pass == 1)) continue;
        static constexpr int kSame[3] = {0, 1, 2}, kFlipped[3] = {0, 2, 1};
        const int* order = inst.flipsWinding ? kFlipped : kSame;
        Corner3 out{{0, 0, 0}, pageOf(t)};
        if ((degenerate || hidden) && !pages.count(out.page)) out.page = *pages.begin();
        if (!degenerate && !hidden) pages.insert(out.page);
        for (int k = 0; k < 3; ++k) {
          const int c = order[k];
          const std::uint32_t sv = sourceId(scene_.triangles[t][c]);
          const glm::vec2 uv = uvs.cornerUVs[3 * std::size_t(t) + (hidden ? order[0] : c)];
          if (!hasUV[sv]) {
            hasUV[sv] = true;
            firstUV[sv] = uv;
          }
          if (degenerate || firstUV[sv] == uv) {
            out.v[k] = sv;
            continue;
          }
          auto [it, inserted] = duplicateIndex.emplace(
              std::make_tuple(sv, uv.x, uv.y), n + static_cast<std::uint32_t>(duplicates.size()));
          if (inserted) duplicates.emplace_back(sv, uv);
          out.v[k] = it->second;
        }
        triangles.push_back(out);
      }
    }

    std::vector<glm::vec2> uv1(firstUV);
    for (const auto& d : duplicates) uv1.push_back(d.second);
    const int uvAccessor = writer_.addFloatAccessor(uv1, gl::kArrayBuffer, /*bounds=*/false);

    if (duplicates.empty() && pages.size() == 1 && blends_.empty() && !backSide_) {
      json prim = original;
      addLightmapAttribute(prim["attributes"], uvAccessor, uv1.size(), writer_);
      setLightmapPage(prim, *pages.begin(), options_.pageSizes);
      return {{prim, *pages.begin(), oneSided}};
    }

    // Rebuild: every attribute (and morph target) gathered through the new vertex order.
    std::vector<std::uint32_t> sourceOf(n);
    for (std::uint32_t v = 0; v < n; ++v) sourceOf[v] = v;
    for (const auto& d : duplicates) sourceOf.push_back(d.first);
    gathered_.clear();
    json base = original;
    base["mode"] = gl::kTriangles;
    base.erase("indices");
    for (auto& [name, accessor] : base["attributes"].items())
      if (name != "TEXCOORD_1") accessor = gather(accessor.get<int>(), sourceOf, name, false);
    addLightmapAttribute(base["attributes"], uvAccessor, uv1.size(), writer_);
    if (base.contains("targets"))
      for (json& target : base["targets"])
        for (auto& [name, accessor] : target.items())
          accessor = gather(accessor.get<int>(), sourceOf, name, true);

    std::vector<PagedJson> out;
    for (int page : pages) {
      std::vector<std::uint32_t> indices;
      for (const Corner3& t : triangles)
        if (t.page == page) indices.insert(indices.end(), {t.v[0], t.v[1], t.v[2]});
      json prim = base;
      prim["indices"] = writer_.addIndices(indices);
      setLightmapPage(prim, page, options_.pageSizes);
      out.push_back({std::move(prim), page, oneSided});
    }
    return out;
  }

  // The accessor of attribute `name` (of a morph target: `inTarget`, a delta) with its elements
  // in the order `sourceOf` gives: ids past the source's vertices are blends_, interpolated; on
  // a back side, normals point the other way and tangents change handedness.
  int gather(int accessorIndex, const std::vector<std::uint32_t>& sourceOf, const std::string& name,
             bool inTarget) {
    const bool unitLength = !inTarget && (name == "NORMAL" || name == "TANGENT");
    // Attributes that share an accessor keep sharing it.
    if (auto cached = gathered_.find(accessorIndex); cached != gathered_.end())
      return cached->second;
    const RawAccessor raw(src_, accessorIndex);
    const json& a = src_.json["accessors"][static_cast<std::size_t>(accessorIndex)];
    // Vertex attribute elements must start on 4-byte boundaries.
    const std::size_t stride = (raw.elementSize() + 3) / 4 * 4;
    std::vector<std::uint8_t> data(stride * sourceOf.size(), 0);
    auto fewer = [&] {
      return Error(fmt::format("{}: accessors[{}] has fewer elements than POSITION",
                               src_.path.string(), accessorIndex));
    };
    const bool normalized = a.value("normalized", false);
    for (std::size_t i = 0; i < sourceOf.size(); ++i) {
      const std::uint32_t v = sourceOf[i];
      if (v >= sourceCountOf_ && v - sourceCountOf_ < blends_.size()) {
        const Scene::VertexBlend& blend = blends_[v - sourceCountOf_];
        for (std::uint32_t from : blend.source)
          if (from >= raw.count()) throw fewer();
        blendElement(raw, normalized, unitLength, blend, &data[i * stride]);
      } else {
        if (v >= raw.count()) throw fewer();
        std::memcpy(&data[i * stride], raw.element(v), raw.elementSize());
      }
      if (backSide_ && name == "NORMAL") negateComponents(&data[i * stride], raw, normalized, 0, 3);
      if (backSide_ && name == "TANGENT" && !inTarget)
        negateComponents(&data[i * stride], raw, normalized, 3, 1);
    }
    const int view = writer_.addView(data.data(), data.size(), gl::kArrayBuffer,
                                     stride != raw.elementSize() ? stride : 0);
    json out = {{"bufferView", view},
                {"componentType", a["componentType"]},
                {"count", sourceOf.size()},
                {"type", a["type"]}};
    for (const char* key : {"normalized", "min", "max", "name"})
      if (a.contains(key)) out[key] = a[key];  // the same values, so the same bounds
    const int index = writer_.append("accessors", std::move(out));
    gathered_[accessorIndex] = index;
    return index;
  }

  // One texture per page of `pngs` (none or one per light map), images named <name>_<page>;
  // their indices.
  std::vector<int> addPageTextures(const std::vector<std::vector<std::uint8_t>>& pngs,
                                   const char* name, int sampler) {
    std::vector<int> textures;
    if (pngs.empty()) return textures;
    LB_CHECK(pngs.size() == options_.pagePngs.size()) << fmt::format(
        "writeGltf: {} {} pages for {} light maps", pngs.size(), name, options_.pagePngs.size());
    for (std::size_t page = 0; page < pngs.size(); ++page) {
      const int view = writer_.addView(pngs[page].data(), pngs[page].size());
      const int image = writer_.append("images", {{"bufferView", view},
                                                  {"mimeType", "image/png"},
                                                  {"name", fmt::format("{}_{}", name, page)}});
      textures.push_back(writer_.append("textures", {{"source", image}, {"sampler", sampler}}));
    }
    return textures;
  }

  void addLightmaps() {
    LB_CHECK(options_.uvs) << "writeGltf: light-map images need light-map UVs";
    const int pageCount = static_cast<int>(options_.pagePngs.size());
    const int sampler = writer_.append("samplers", {{"magFilter", gl::kLinear},
                                                    {"minFilter", gl::kLinear},
                                                    {"wrapS", gl::kClampToEdge},
                                                    {"wrapT", gl::kClampToEdge}});
    std::vector<int> textureOfPage;
    for (int page = 0; page < pageCount; ++page) {
      const auto& png = options_.pagePngs[static_cast<std::size_t>(page)];
      const int view = writer_.addView(png.data(), png.size());
      const int image = writer_.append("images", {{"bufferView", view},
                                                  {"mimeType", "image/png"},
                                                  {"name", fmt::format("lightmap_{}", page)}});
      textureOfPage.push_back(
          writer_.append("textures", {{"source", image}, {"sampler", sampler}}));
    }
    // Validity masks are looked up texel by texel, so they get a nearest-texel sampler.
    std::vector<int> validityOfPage;
    if (!options_.pageValidityPngs.empty()) {
      LB_CHECK(options_.pageValidityPngs.size() == options_.pagePngs.size())
          << fmt::format("writeGltf: {} validity masks for {} light maps",
                         options_.pageValidityPngs.size(), pageCount);
      const int nearest = writer_.append("samplers", {{"magFilter", gl::kNearest},
                                                      {"minFilter", gl::kNearest},
                                                      {"wrapS", gl::kClampToEdge},
                                                      {"wrapT", gl::kClampToEdge}});
      for (int page = 0; page < pageCount; ++page) {
        const auto& png = options_.pageValidityPngs[static_cast<std::size_t>(page)];
        const int view = writer_.addView(png.data(), png.size());
        const int image = writer_.append("images", {{"bufferView", view},
                                                    {"mimeType", "image/png"},
                                                    {"name", fmt::format("validity_{}", page)}});
        validityOfPage.push_back(
            writer_.append("textures", {{"source", image}, {"sampler", nearest}}));
      }
    }
    // Directional light maps and shadow masks are filtered as the light map is (same sampler).
    const std::vector<int> directionalOfPage =
        addPageTextures(options_.pageDirectionalPngs, "directional", sampler);
    const std::vector<int> shadowMaskOfPage =
        addPageTextures(options_.pageShadowMaskPngs, "shadowmask", sampler);
    // A material used by primitives that get no light map stays as it was.
    std::set<int> reserved;
    std::set<std::pair<int, int>> lit;
    for (const LitPrimitive& l : litPrimitives_) lit.insert({l.mesh, l.primitive});
    if (doc_.contains("meshes"))
      for (std::size_t m = 0; m < doc_["meshes"].size(); ++m) {
        const json& prims = doc_["meshes"][m]["primitives"];
        for (std::size_t p = 0; p < prims.size(); ++p)
          if (!lit.count({static_cast<int>(m), static_cast<int>(p)}) &&
              prims[p].contains("material"))
            reserved.insert(prims[p]["material"].get<int>());
      }
    // (source material, page, single-sided side of a split double-sided one) -> material
    std::map<std::tuple<int, int, bool>, int> materialFor;
    std::set<int> claimed;
    for (const LitPrimitive& l : litPrimitives_) {
      json& prim = doc_["meshes"][static_cast<std::size_t>(l.mesh)]["primitives"]
                       [static_cast<std::size_t>(l.primitive)];
      const int page = l.page;
      LB_CHECK(page >= 0 && page < pageCount) << fmt::format(
          "writeGltf: a triangle is on page {}, but {} light maps were given", page, pageCount);
      const int source = prim.contains("material") ? prim["material"].get<int>() : -1;
      const auto key = std::make_tuple(source, page, l.oneSided);
      auto it = materialFor.find(key);
      if (it == materialFor.end()) {
        int material;
        if (source >= 0 && !claimed.count(source) && !reserved.count(source) && !l.oneSided) {
          material = source;
        } else {
          json copy = source >= 0 ? src_.json["materials"][static_cast<std::size_t>(source)]
                                  : json{{"name", "lightbake_default"},
                                         {"pbrMetallicRoughness",
                                          {{"baseColorFactor",
                                            {kDefaultAlbedo, kDefaultAlbedo, kDefaultAlbedo, 1.0}},
                                           {"metallicFactor", 0.0}}}};
          if (copy.contains("name"))
            copy["name"] = fmt::format("{} (lightmap {}{})", copy["name"].get<std::string>(), page,
                                       l.oneSided ? ", one side" : "");
          // Each side of a split surface is drawn from its own face with its own light.
          if (l.oneSided) copy.erase("doubleSided");
          material = writer_.append("materials", std::move(copy));
        }
        claimed.insert(material);
        doc_["materials"][static_cast<std::size_t>(material)]["extensions"]["MOZ_lightmap"] = {
            {"index", textureOfPage[static_cast<std::size_t>(page)]},
            {"texCoord", 1},
            {"intensity", options_.lightmapIntensity}};
        setLightmapEncoding(doc_["materials"][static_cast<std::size_t>(material)],
                            options_.lightmapEncoding);
        setValidityTexture(
            doc_["materials"][static_cast<std::size_t>(material)],
            validityOfPage.empty() ? -1 : validityOfPage[static_cast<std::size_t>(page)]);
        setDirectionalTexture(
            doc_["materials"][static_cast<std::size_t>(material)],
            directionalOfPage.empty() ? -1 : directionalOfPage[static_cast<std::size_t>(page)]);
        setShadowMaskTexture(
            doc_["materials"][static_cast<std::size_t>(material)],
            shadowMaskOfPage.empty() ? -1 : shadowMaskOfPage[static_cast<std::size_t>(page)]);
        it = materialFor.emplace(key, material).first;
      }
      prim["material"] = it->second;
    }
    json& used = doc_["extensionsUsed"];
    if (!used.is_array()) used = json::array();
    if (std::find(used.begin(), used.end(), "MOZ_lightmap") == used.end())
      used.push_back("MOZ_lightmap");
  }

  // extras.lightbake.shadowMaskChannel on the nodes and KHR_lights_punctual lights of
  // options_.shadowMaskLights, and off every other (left from an earlier bake).
  void markShadowMaskLights() {
    std::map<int, int> nodeChannel, lightChannel;  // -2: placed with different channels
    for (const ExportOptions::ShadowMaskLight& l : options_.shadowMaskLights) {
      if (l.node >= 0) nodeChannel[l.node] = l.channel;
      if (l.light < 0) continue;
      auto [it, fresh] = lightChannel.emplace(l.light, l.channel);
      if (!fresh && it->second != l.channel) it->second = -2;
    }
    // A light placed both with a channel and without one takes none on the light itself.
    for (const Light& light : scene_.lights)
      if (light.sourceLight >= 0 && !nodeChannel.count(light.sourceNode))
        if (auto it = lightChannel.find(light.sourceLight); it != lightChannel.end())
          it->second = -2;
    if (doc_.contains("nodes") && doc_["nodes"].is_array())
      for (std::size_t n = 0; n < doc_["nodes"].size(); ++n) {
        const auto it = nodeChannel.find(static_cast<int>(n));
        setShadowMaskChannel(doc_["nodes"][n], it == nodeChannel.end() ? -1 : it->second);
      }
    if (!doc_.contains("extensions") || !doc_["extensions"].contains("KHR_lights_punctual")) return;
    json& lights = doc_["extensions"]["KHR_lights_punctual"]["lights"];
    if (!lights.is_array()) return;
    for (std::size_t k = 0; k < lights.size(); ++k) {
      const auto it = lightChannel.find(static_cast<int>(k));
      setShadowMaskChannel(lights[k], it == lightChannel.end() || it->second < 0 ? -1 : it->second);
    }
  }

  std::vector<PendingFile> serialize(const fs::path& path, bool binary) {
    writer_.align(4);
    std::vector<PendingFile> files;
    if (bin_.empty()) {
      doc_.erase("buffers");
    } else {
      json buffer = {{"byteLength", bin_.size()}};
      if (!binary) {
        fs::path binPath = path;
        binPath.replace_extension(".bin");
        buffer["uri"] = uriEscape(binPath.filename().string());
        files.push_back({binPath, bin_});
      }
      doc_["buffers"] = json::array({buffer});
    }
    std::string text = doc_.dump(binary ? -1 : 1);
    if (!binary) {
      const auto* p = reinterpret_cast<const std::uint8_t*>(text.data());
      files.insert(files.begin(), PendingFile{path, std::vector<std::uint8_t>(p, p + text.size())});
      return files;
    }
    // The GLB container (glTF 2.0, "Binary glTF Layout"): a 12-byte header (magic "glTF",
    // version 2, total length), then chunks of (length, type, data), the JSON one padded with
    // spaces to 4 bytes, all little-endian and 32-bit.
    constexpr std::uint32_t kMagic = 0x46546C67, kVersion = 2;      // "glTF"
    constexpr std::uint32_t kJson = 0x4E4F534A, kBin = 0x004E4942;  // "JSON", "BIN\0"
    constexpr std::size_t kHeaderBytes = 12, kChunkHeaderBytes = 8;
    while (text.size() % 4 != 0) text.push_back(' ');
    std::vector<std::uint8_t> glb;
    auto u32 = [&glb](std::uint32_t v) {
      for (int i = 0; i < 4; ++i) glb.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    };
    const std::size_t total = kHeaderBytes + kChunkHeaderBytes + text.size() +
                              (bin_.empty() ? 0 : kChunkHeaderBytes + bin_.size());
    if (total > 0xFFFFFFFFull)
      throw Error(fmt::format("{}: too large for a .glb (4 GiB)", path.string()));
    u32(kMagic);
    u32(kVersion);
    u32(static_cast<std::uint32_t>(total));
    u32(static_cast<std::uint32_t>(text.size()));
    u32(kJson);
    glb.insert(glb.end(), text.begin(), text.end());
    if (!bin_.empty()) {
      u32(static_cast<std::uint32_t>(bin_.size()));
      u32(kBin);
      glb.insert(glb.end(), bin_.begin(), bin_.end());
    }
    files.push_back({path, std::move(glb)});
    return files;
  }

  const Scene& scene_;
  const SourceDocument& src_;
  const ExportOptions& options_;
  json doc_;
  std::vector<std::uint8_t> bin_;
  GltfBufferWriter writer_;
  std::map<int, int> meshOfNode_;
  std::set<int> claimedMeshes_;
  std::map<int, std::map<int, std::vector<PagedJson>>> pendingSplits_;
  struct LitPrimitive {
    int mesh, primitive, page;  // in the output
    bool oneSided;              // PagedJson::oneSided
  };
  std::vector<LitPrimitive> litPrimitives_;
  std::map<int, int> gathered_;  // source accessor -> gathered copy, for the current rebuild
  // The current instance's made vertices (cutAtContacts), ids from its sourceVertexCount on.
  std::vector<Scene::VertexBlend> blends_;
  std::uint32_t sourceCountOf_ = 0;
  bool backSide_ = false;  // the current instance is a back side (splitDoubleSided)
};

}  // namespace

std::vector<PendingFile> encodeGltf(const Scene& scene, const fs::path& path,
                                    const ExportOptions& options) {
  const std::string ext = lowerExtension(path);
  if (ext != ".glb" && ext != ".gltf")
    throw Error(fmt::format("{}: output must end in .glb or .gltf", path.string()));
  LB_CHECK(scene.source) << fmt::format("{}: the scene has no source document to write",
                                        path.string());
  if (options.uvs) {
    LB_CHECK(options.uvs->cornerUVs.size() == 3 * scene.triangles.size())
        << fmt::format("writeGltf: {} light-map UVs for {} triangle corners",
                       options.uvs->cornerUVs.size(), 3 * scene.triangles.size());
    LB_CHECK(options.uvs->trianglePage.empty() ||
             options.uvs->trianglePage.size() == scene.triangles.size())
        << "writeGltf: trianglePage must have one entry per triangle";
  }
  Exporter exporter(scene, options);
  return exporter.run(path, ext == ".glb");
}

void writeGltf(const Scene& scene, const fs::path& path, const ExportOptions& options) {
  // The output's names are known before encoding: refuse to replace an input without the work.
  std::vector<fs::path> outputs{path};
  if (lowerExtension(path) == ".gltf") outputs.push_back(fs::path(path).replace_extension(".bin"));
  checkNotOverwritingInputs(scene, outputs);
  std::error_code ec;
  if (!path.parent_path().empty() && !fs::is_directory(path.parent_path(), ec))
    throw Error(
        fmt::format("{}: folder {} does not exist", path.string(), path.parent_path().string()));
  writeFilesAtomic(encodeGltf(scene, path, options));
}

std::vector<fs::path> sceneInputFiles(const Scene& scene) {
  std::vector<fs::path> inputs;
  if (!scene.sourcePath.empty()) inputs.emplace_back(scene.sourcePath);
  if (!scene.source) return inputs;
  const SourceDocument& src = *scene.source;
  if (!src.path.empty()) inputs.push_back(src.path);
  for (const char* kind : {"buffers", "images"}) {
    if (!src.json.contains(kind) || !src.json[kind].is_array()) continue;
    for (const json& entry : src.json[kind]) {
      if (!entry.is_object() || !entry.contains("uri") || !entry["uri"].is_string()) continue;
      const std::string uri = entry["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;
      inputs.push_back(src.path.parent_path() / decodeUriPath(uri));
    }
  }
  return inputs;
}

void checkNotOverwritingInputs(const Scene& scene, const std::vector<fs::path>& outputs) {
  const std::vector<fs::path> inputs = sceneInputFiles(scene);
  for (const fs::path& output : outputs) {
    std::error_code ec;
    // A file that does not exist yet cannot be one that was read.
    if (!fs::exists(output, ec)) continue;
    for (const fs::path& input : inputs)
      if (fs::equivalent(output, input, ec))
        throw Error(fmt::format("{}: would overwrite the input file {}; write elsewhere",
                                output.string(), input.string()));
  }
}

}  // namespace lightbake
