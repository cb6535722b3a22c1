// Pruning unreferenced glTF objects (gltf_prune.h): a mark pass from the objects that glTF
// references by index (meshes, skins, animations, materials, nodes' instancing) down the chain
// texture -> image / sampler -> buffer view and accessor -> buffer view, then a sweep that
// erases what is unmarked and renumbers what stays.
#include "io/gltf_prune.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <string>

namespace lightbake {
using nlohmann::json;

namespace {

// Extensions whose references to accessors, buffer views, images, samplers and textures this
// file follows (or which hold none). Any other extension could hold one: no pruning then.
const char* const kPruneKnownExtensions[] = {
    "MOZ_lightmap",
    "KHR_lights_punctual",
    "KHR_materials_anisotropy",
    "KHR_materials_clearcoat",
    "KHR_materials_dispersion",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_iridescence",
    "KHR_materials_pbrSpecularGlossiness",
    "KHR_materials_sheen",
    "KHR_materials_specular",
    "KHR_materials_transmission",
    "KHR_materials_unlit",
    "KHR_materials_variants",
    "KHR_materials_volume",
    "KHR_mesh_quantization",
    "KHR_texture_basisu",
    "KHR_texture_transform",
    "EXT_mesh_gpu_instancing",
    "EXT_texture_avif",
    "EXT_texture_webp",
};

// Byte ranges of buffer 0 keep their offset modulo this (the largest alignment glTF asks of an
// accessor is 4; 16 keeps what mergeBuffers gave the source buffers).
constexpr std::size_t kAlignment = 16;

bool allExtensionsKnown(const json& doc) {
  const auto used = doc.find("extensionsUsed");
  if (used == doc.end() || !used->is_array()) return true;
  for (const json& name : *used) {
    if (!name.is_string()) return false;
    const std::string n = name.get<std::string>();
    if (std::none_of(std::begin(kPruneKnownExtensions), std::end(kPruneKnownExtensions),
                     [&](const char* known) { return n == known; }))
      return false;
  }
  return true;
}

// One top-level array: which of its entries are referenced, and their new numbers.
class Marks {
 public:
  Marks(const json& doc, const char* name) : name_(name) {
    const auto it = doc.find(name);
    if (it != doc.end() && it->is_array()) used_.assign(it->size(), false);
  }
  // Marks the index `ref` holds; false when it is no index into the array.
  bool mark(const json& ref) {
    const std::size_t i = index(ref);
    if (i >= used_.size() || used_[i]) return false;
    used_[i] = true;
    return true;
  }
  bool used(std::size_t i) const { return i < used_.size() && used_[i]; }
  std::size_t size() const { return used_.size(); }
  // Erases the unmarked entries; returns how many went.
  std::size_t sweep(json& doc) {
    newIndex_.assign(used_.size(), -1);
    if (used_.empty()) return 0;
    json& array = doc[name_];
    json kept = json::array();
    for (std::size_t i = 0; i < used_.size(); ++i)
      if (used_[i]) {
        newIndex_[i] = static_cast<std::int64_t>(kept.size());
        kept.push_back(std::move(array[i]));
      }
    const std::size_t removed = used_.size() - kept.size();
    if (kept.empty())
      doc.erase(name_);  // glTF arrays hold at least one element
    else
      array = std::move(kept);
    return removed;
  }
  // Renumbers a reference to a kept entry (one that is not an index stays as it is).
  void renumber(json& ref) const {
    const std::size_t i = index(ref);
    if (i < newIndex_.size() && newIndex_[i] >= 0) ref = newIndex_[i];
  }

 private:
  static std::size_t index(const json& ref) {
    if (!ref.is_number_integer() || ref.get<std::int64_t>() < 0) return SIZE_MAX;
    return static_cast<std::size_t>(ref.get<std::int64_t>());
  }
  const char* name_;
  std::vector<bool> used_;
  std::vector<std::int64_t> newIndex_;
};

// Calls `f` on each element of doc[key] when it is an array of objects.
template <typename F>
void forEach(json& doc, const char* key, F&& f) {
  const auto it = doc.find(key);
  if (it == doc.end() || !it->is_array()) return;
  for (json& element : *it)
    if (element.is_object()) f(element);
}

// Calls `f` on each value of `object[key]` when that is an object.
template <typename F>
void forEachValue(json& object, const char* key, F&& f) {
  const auto it = object.find(key);
  if (it == object.end() || !it->is_object()) return;
  for (auto& [name, value] : it->items()) f(value);
}

// Every accessor reference: primitives' attributes, indices and morph targets, skins' inverse
// bind matrices, animation samplers' input and output, EXT_mesh_gpu_instancing's attributes.
template <typename F>
void forEachAccessorRef(json& doc, F&& f) {
  forEach(doc, "meshes", [&](json& mesh) {
    forEach(mesh, "primitives", [&](json& prim) {
      forEachValue(prim, "attributes", f);
      if (prim.contains("indices")) f(prim["indices"]);
      forEach(prim, "targets", [&](json& target) {
        for (auto& [name, value] : target.items()) f(value);
      });
    });
  });
  forEach(doc, "skins", [&](json& skin) {
    if (skin.contains("inverseBindMatrices")) f(skin["inverseBindMatrices"]);
  });
  forEach(doc, "animations", [&](json& animation) {
    forEach(animation, "samplers", [&](json& sampler) {
      for (const char* key : {"input", "output"})
        if (sampler.contains(key)) f(sampler[key]);
    });
  });
  forEach(doc, "nodes", [&](json& node) {
    const auto ext = node.find("extensions");
    if (ext == node.end() || !ext->is_object() || !ext->contains("EXT_mesh_gpu_instancing")) return;
    json& instancing = (*ext)["EXT_mesh_gpu_instancing"];
    if (instancing.is_object()) forEachValue(instancing, "attributes", f);
  });
}

// Texture references in materials: texture infos ("...Texture" and MOZ_lightmap: {"index": t})
// and extras.lightbake.validityTexture (t itself), as gltf_export.cpp's renumberTextureRefs.
template <typename F>
void forEachTextureRef(json& node, F&& f) {
  if (node.is_array()) {
    for (json& element : node) forEachTextureRef(element, f);
    return;
  }
  if (!node.is_object()) return;
  for (auto& [key, value] : node.items()) {
    const bool named =
        key == "MOZ_lightmap" || (key.size() > 7 && key.compare(key.size() - 7, 7, "Texture") == 0);
    if (named && value.is_object() && value.contains("index"))
      f(value["index"]);
    else if (key == "validityTexture" && value.is_number_integer())
      f(value);
    else
      forEachTextureRef(value, f);
  }
}

// A texture's image references: its source and its extensions' (EXT_texture_webp...).
template <typename F>
void forEachImageRef(json& texture, F&& f) {
  if (texture.contains("source")) f(texture["source"]);
  forEachValue(texture, "extensions", [&](json& extension) {
    if (extension.is_object() && extension.contains("source")) f(extension["source"]);
  });
}

// A view reference of an accessor: its own and its sparse storage's.
template <typename F>
void forEachViewRefOfAccessor(json& accessor, F&& f) {
  if (accessor.contains("bufferView")) f(accessor["bufferView"]);
  const auto sparse = accessor.find("sparse");
  if (sparse == accessor.end() || !sparse->is_object()) return;
  for (const char* key : {"indices", "values"}) {
    const auto part = sparse->find(key);
    if (part != sparse->end() && part->is_object() && part->contains("bufferView"))
      f((*part)["bufferView"]);
  }
}

// Rebuilds `bin` from the byte ranges of the views in `doc` (every one on buffer 0), overlapping
// ranges merged, each range at an offset equal to its old one modulo kAlignment.
void compactBuffer(json& doc, std::vector<std::uint8_t>& bin) {
  const auto views = doc.find("bufferViews");
  if (views == doc.end() || !views->is_array()) {
    bin.clear();
    return;
  }
  std::map<std::size_t, std::size_t> ranges;  // begin -> end, merged
  for (const json& view : *views) {
    const std::size_t begin = view.value("byteOffset", std::size_t{0});
    const std::size_t end = std::min(bin.size(), begin + view.value("byteLength", std::size_t{0}));
    if (begin >= end) continue;
    std::size_t& e = ranges[begin];
    e = std::max(e, end);
  }
  std::vector<std::pair<std::size_t, std::size_t>> merged;
  for (const auto& [begin, end] : ranges)
    if (!merged.empty() && begin <= merged.back().second)
      merged.back().second = std::max(merged.back().second, end);
    else
      merged.emplace_back(begin, end);
  std::vector<std::uint8_t> out;
  std::vector<std::int64_t> shift;  // new offset - old offset, per merged range
  for (const auto& [begin, end] : merged) {
    std::size_t at = out.size();
    at += (begin % kAlignment + kAlignment - at % kAlignment) % kAlignment;
    out.resize(at, 0);
    out.insert(out.end(), bin.begin() + static_cast<std::ptrdiff_t>(begin),
               bin.begin() + static_cast<std::ptrdiff_t>(end));
    shift.push_back(static_cast<std::int64_t>(at) - static_cast<std::int64_t>(begin));
  }
  for (json& view : *views) {
    const std::size_t begin = view.value("byteOffset", std::size_t{0});
    auto it = std::upper_bound(merged.begin(), merged.end(), begin,
                               [](std::size_t b, const auto& r) { return b < r.first; });
    if (it == merged.begin()) continue;  // an empty view before every range: left as it is
    const std::size_t k = static_cast<std::size_t>(std::distance(merged.begin(), it)) - 1;
    view["byteOffset"] = static_cast<std::int64_t>(begin) + shift[k];
  }
  bin = std::move(out);
}

// Every reference renumbered after the sweep.
void renumberAll(json& doc, const Marks& accessors, const Marks& bufferViews, const Marks& images,
                 const Marks& textures, const Marks& samplers) {
  forEachAccessorRef(doc, [&](json& ref) { accessors.renumber(ref); });
  if (doc.contains("materials"))
    forEachTextureRef(doc["materials"], [&](json& ref) { textures.renumber(ref); });
  forEach(doc, "textures", [&](json& texture) {
    forEachImageRef(texture, [&](json& ref) { images.renumber(ref); });
    if (texture.contains("sampler")) samplers.renumber(texture["sampler"]);
  });
  forEach(doc, "accessors", [&](json& accessor) {
    forEachViewRefOfAccessor(accessor, [&](json& ref) { bufferViews.renumber(ref); });
  });
  forEach(doc, "images", [&](json& image) {
    if (image.contains("bufferView")) bufferViews.renumber(image["bufferView"]);
  });
}

}  // namespace

std::size_t pruneUnreferenced(json& doc, std::vector<std::uint8_t>& bin) {
  if (!allExtensionsKnown(doc)) return 0;
  // Every view must be on buffer 0 (the export's one buffer) for the compaction.
  const auto views = doc.find("bufferViews");
  if (views != doc.end() && views->is_array())
    for (const json& view : *views)
      if (!view.is_object() || view.value("buffer", 0ull) != 0) return 0;

  Marks accessors(doc, "accessors"), bufferViews(doc, "bufferViews"), images(doc, "images"),
      textures(doc, "textures"), samplers(doc, "samplers");
  forEachAccessorRef(doc, [&](json& ref) { accessors.mark(ref); });
  if (doc.contains("materials"))
    forEachTextureRef(doc["materials"], [&](json& ref) { textures.mark(ref); });
  for (std::size_t t = 0; t < textures.size(); ++t) {
    if (!textures.used(t)) continue;
    json& texture = doc["textures"][t];
    if (!texture.is_object()) continue;
    forEachImageRef(texture, [&](json& ref) { images.mark(ref); });
    if (texture.contains("sampler")) samplers.mark(texture["sampler"]);
  }
  for (std::size_t a = 0; a < accessors.size(); ++a)
    if (accessors.used(a) && doc["accessors"][a].is_object())
      forEachViewRefOfAccessor(doc["accessors"][a], [&](json& ref) { bufferViews.mark(ref); });
  for (std::size_t i = 0; i < images.size(); ++i)
    if (images.used(i) && doc["images"][i].is_object() && doc["images"][i].contains("bufferView"))
      bufferViews.mark(doc["images"][i]["bufferView"]);

  const std::size_t removed = accessors.sweep(doc) + bufferViews.sweep(doc) + images.sweep(doc) +
                              textures.sweep(doc) + samplers.sweep(doc);
  if (removed > 0) renumberAll(doc, accessors, bufferViews, images, textures, samplers);
  compactBuffer(doc, bin);
  return removed;
}

}  // namespace lightbake
