// Appends buffer views and accessors to a glTF document whose binary data is one growing buffer.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

namespace lightbake {

// The numbers the glTF 2.0 specification (after OpenGL) gives its enums.
namespace gl {
constexpr int kByte = 5120, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123,
              kUnsignedInt = 5125, kFloat = 5126;                 // accessor.componentType
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;  // bufferView.target
constexpr int kNearest = 9728, kLinear = 9729;                    // sampler filters
constexpr int kClampToEdge = 33071;                               // sampler wrap
constexpr int kTriangles = 4;                                     // primitive.mode
}  // namespace gl

class GltfBufferWriter {
 public:
  GltfBufferWriter(nlohmann::json& doc, std::vector<std::uint8_t>& bin) : doc_(doc), bin_(bin) {}

  // Appends `size` bytes as a new bufferView on buffer 0, 4-byte aligned.
  int addView(const void* data, std::size_t size, int target = 0, std::size_t byteStride = 0) {
    align(4);
    nlohmann::json view = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", size}};
    if (target) view["target"] = target;
    if (byteStride) view["byteStride"] = byteStride;
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin_.insert(bin_.end(), p, p + size);
    return append("bufferViews", std::move(view));
  }

  int addAccessor(int view, int componentType, std::size_t count, const char* type,
                  bool normalized = false) {
    nlohmann::json a = {
        {"bufferView", view}, {"componentType", componentType}, {"count", count}, {"type", type}};
    if (normalized) a["normalized"] = true;
    return append("accessors", std::move(a));
  }

  // Float VECn accessor (n = 2, 3) tightly packed, with min/max when `bounds` is set.
  template <typename Vec>
  int addFloatAccessor(const std::vector<Vec>& values, int target, bool bounds) {
    constexpr int n = Vec::length();
    const int view = addView(values.data(), values.size() * sizeof(Vec), target);
    const int index = addAccessor(view, gl::kFloat, values.size(), n == 2 ? "VEC2" : "VEC3");
    if (bounds && !values.empty()) {
      Vec lo = values[0], hi = values[0];
      for (const Vec& v : values) {
        lo = glm::min(lo, v);
        hi = glm::max(hi, v);
      }
      nlohmann::json& a = doc_["accessors"][static_cast<std::size_t>(index)];
      for (int i = 0; i < n; ++i) {
        a["min"].push_back(lo[i]);
        a["max"].push_back(hi[i]);
      }
    }
    return index;
  }

  // Index accessor, as unsigned short when every index fits, else unsigned int. glTF forbids an
  // index of the type's largest value (primitive restart), so 65535 needs unsigned int.
  int addIndices(const std::vector<std::uint32_t>& indices) {
    std::uint32_t maxIndex = 0;
    for (std::uint32_t i : indices) maxIndex = std::max(maxIndex, i);
    if (maxIndex < 65535) {
      std::vector<std::uint16_t> small(indices.begin(), indices.end());
      const int view = addView(small.data(), small.size() * 2, gl::kElementArrayBuffer);
      return addAccessor(view, gl::kUnsignedShort, small.size(), "SCALAR");
    }
    const int view = addView(indices.data(), indices.size() * 4, gl::kElementArrayBuffer);
    return addAccessor(view, gl::kUnsignedInt, indices.size(), "SCALAR");
  }

  int append(const char* list, nlohmann::json item) {
    nlohmann::json& array = doc_[list];
    if (!array.is_array()) array = nlohmann::json::array();
    array.push_back(std::move(item));
    return static_cast<int>(array.size() - 1);
  }

  void align(std::size_t alignment) {
    while (bin_.size() % alignment != 0) bin_.push_back(0);
  }

  std::vector<std::uint8_t>& bin() { return bin_; }

 private:
  nlohmann::json& doc_;
  std::vector<std::uint8_t>& bin_;
};

// "image/png", "image/jpeg", ... from the first bytes; empty when unknown.
inline const char* imageMimeType(const std::vector<std::uint8_t>& bytes) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG", 4) == 0) return "image/png";
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF)
    return "image/jpeg";
  if (bytes.size() >= 12 && std::memcmp(bytes.data() + 8, "WEBP", 4) == 0) return "image/webp";
  return "";
}

}  // namespace lightbake
