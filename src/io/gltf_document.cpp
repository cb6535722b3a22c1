#include "io/gltf_document.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include <lightbake/error.h>

#include "core/paths.h"

namespace lightbake {

namespace {

constexpr std::uint32_t kGlbMagic = 0x46546C67;   // "glTF"
constexpr std::uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
constexpr int kMaxJsonDepth = 512;

std::uint32_t readU32(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;  // glb is little-endian, as is every platform we build for
}

// A data URI must carry base64 (what glTF uses); for a buffer, the decoded size must cover the
// declared byteLength. Checked here so that the message names the element and stays short.
void checkDataUri(const std::string& uri, const nlohmann::json& item, const std::string& file,
                  const std::string& element, bool isBuffer) {
  const std::size_t comma = uri.find(',');
  if (comma == std::string::npos)
    throw Error(fmt::format("{}: {}.uri is a malformed data URI (no comma)", file, element));
  const std::string header = uri.substr(0, comma);
  if (header.size() < 7 || header.compare(header.size() - 7, 7, ";base64") != 0)
    throw Error(fmt::format("{}: {}.uri is a data URI without base64 encoding", file, element));
  std::size_t length = 0, padding = 0;
  for (std::size_t k = comma + 1; k < uri.size(); ++k) {
    const char c = uri[k];
    const bool base64 = std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '/';
    if (c == '=') {
      ++padding;
      continue;
    }
    if (!base64 || padding > 0)
      throw Error(fmt::format("{}: {}.uri has malformed base64 at character {}", file, element,
                              k - comma - 1));
    ++length;
  }
  if (padding > 2 || (length + padding) % 4 == 1)
    throw Error(fmt::format("{}: {}.uri has malformed base64 (bad length)", file, element));
  const std::size_t decoded = length * 3 / 4;
  if (isBuffer) {
    const auto declared = item.value("byteLength", static_cast<std::uint64_t>(0));
    if (decoded < declared)
      throw Error(fmt::format("{}: {} is too short: byteLength {} but its data URI holds {} bytes",
                              file, element, declared, decoded));
  }
}

// The bytes a base64 data URI decodes to (checkDataUri has checked its form).
std::uint64_t dataUriBytes(const std::string& uri) {
  std::uint64_t symbols = 0;
  for (std::size_t k = uri.find(',') + 1; k < uri.size(); ++k)
    if (uri[k] != '=') ++symbols;
  return symbols * 3 / 4;
}

// A JSON value that must be a non-negative integer (glTF's indices, offsets and lengths).
std::optional<std::uint64_t> unsignedOf(const nlohmann::json& value) {
  if (value.is_number_unsigned()) return value.get<std::uint64_t>();
  if (value.is_number_float()) {
    const double d = value.get<double>();
    if (d >= 0 && d < 18446744073709551616.0 && d == std::floor(d))
      return static_cast<std::uint64_t>(d);
  }
  return std::nullopt;
}

// The bytes buffers[index] really holds, as far as can be known before tinygltf loads it: the
// BIN chunk, its data URI, or its file; nullopt for a file that is missing (tinygltf says so).
std::optional<std::uint64_t> bufferBytes(const nlohmann::json& buffer,
                                         std::optional<std::size_t> glbBinSize,
                                         const std::filesystem::path& folder) {
  const std::uint64_t declared =
      unsignedOf(buffer.value("byteLength", nlohmann::json())).value_or(0);
  const auto uri = buffer.find("uri");
  std::uint64_t held = 0;
  if (uri == buffer.end() || !uri->is_string()) {
    held = glbBinSize.value_or(0);
  } else if (uri->get<std::string>().rfind("data:", 0) == 0) {
    held = dataUriBytes(uri->get<std::string>());
  } else {
    std::error_code ec;
    const auto size = std::filesystem::file_size(
        resolveAgainstFolder(folder, decodeUriPath(uri->get<std::string>())), ec);
    if (ec) return std::nullopt;
    held = size;
  }
  return std::min(declared, held);
}

// The bufferViews[view] that images[image] names, checked to lie inside its buffer.
void checkImageView(const nlohmann::json& doc, std::size_t image, std::uint64_t view,
                    std::optional<std::size_t> glbBinSize, const std::filesystem::path& folder,
                    const std::string& file) {
  const auto views = doc.find("bufferViews");
  const std::size_t viewCount = views != doc.end() && views->is_array() ? views->size() : 0;
  if (view >= viewCount)
    throw Error(fmt::format("{}: images[{}].bufferView is {}, but the file has {} bufferViews",
                            file, image, view, viewCount));
  const nlohmann::json& v = (*views)[view];
  const auto field = [&](const char* name, bool required) -> std::uint64_t {
    const auto it = v.is_object() ? v.find(name) : v.end();
    if (!v.is_object() || (it == v.end() && required))
      throw Error(
          fmt::format("{}: bufferViews[{}] (of images[{}]) has no {}", file, view, image, name));
    if (it == v.end()) return 0;
    const auto value = unsignedOf(*it);
    if (!value)
      throw Error(
          fmt::format("{}: bufferViews[{}].{} (of images[{}]) is not a non-negative "
                      "integer",
                      file, view, name, image));
    return *value;
  };
  const std::uint64_t buffer = field("buffer", true);
  const std::uint64_t offset = field("byteOffset", false);
  const std::uint64_t length = field("byteLength", true);
  const auto buffers = doc.find("buffers");
  const std::size_t bufferCount = buffers != doc.end() && buffers->is_array() ? buffers->size() : 0;
  if (buffer >= bufferCount)
    throw Error(
        fmt::format("{}: bufferViews[{}] (of images[{}]) names buffers[{}], but the "
                    "file has {} buffers",
                    file, view, image, buffer, bufferCount));
  const auto held = bufferBytes((*buffers)[buffer], glbBinSize, folder);
  if (held && (offset > *held || length > *held - offset))
    throw Error(
        fmt::format("{}: bufferViews[{}] (of images[{}]): byteOffset {} + byteLength {} "
                    "runs past the end of buffers[{}], which holds {} bytes",
                    file, view, image, offset, length, buffer, *held));
}

}  // namespace

void checkUrisResolveInside(const nlohmann::json& doc, const std::filesystem::path& folder,
                            const std::string& file) {
  for (const char* kind : {"buffers", "images"}) {
    const auto list = doc.find(kind);
    if (list == doc.end() || !list->is_array()) continue;
    for (std::size_t i = 0; i < list->size(); ++i) {
      const auto uri = (*list)[i].find("uri");
      if (uri == (*list)[i].end() || !uri->is_string()) continue;
      const std::string u = uri->get<std::string>();
      if (u.rfind("data:", 0) == 0) continue;
      const std::filesystem::path resolved = resolveAgainstFolder(folder, decodeUriPath(u));
      if (!liesInsideFolder(folder, resolved))
        throw Error(
            fmt::format("{}: {}[{}].uri \"{}\" resolves to '{}', outside the model's "
                        "folder '{}' (symlinks are followed); refused",
                        file, kind, i, u, resolved.string(), folder.string()));
    }
  }
}

void checkImageBufferViews(const nlohmann::json& doc, std::optional<std::size_t> glbBinSize,
                           const std::filesystem::path& folder, const std::string& file) {
  const auto images = doc.find("images");
  if (images == doc.end() || !images->is_array()) return;
  for (std::size_t i = 0; i < images->size(); ++i) {
    const auto view = (*images)[i].find("bufferView");
    if (view == (*images)[i].end()) continue;
    const auto index = unsignedOf(*view);
    if (!index)
      throw Error(fmt::format("{}: images[{}].bufferView is not a non-negative integer", file, i));
    checkImageView(doc, i, *index, glbBinSize, folder, file);
  }
}

std::uint64_t heldBufferBytes(const nlohmann::json& doc, std::optional<std::size_t> glbBinSize,
                              const std::filesystem::path& folder) {
  const auto buffers = doc.find("buffers");
  if (buffers == doc.end() || !buffers->is_array()) return 0;
  std::uint64_t total = 0;
  for (const nlohmann::json& buffer : *buffers) {
    const std::uint64_t held = bufferBytes(buffer, glbBinSize, folder).value_or(0);
    total = held > std::numeric_limits<std::uint64_t>::max() - total
                ? std::numeric_limits<std::uint64_t>::max()
                : total + held;
  }
  return total;
}

bool looksLikeGlb(const std::vector<std::uint8_t>& bytes) {
  return bytes.size() >= 4 && readU32(bytes.data()) == kGlbMagic;
}

GlbParts parseGlb(const std::vector<std::uint8_t>& bytes, const std::string& file) {
  if (bytes.size() < 20)
    throw Error(fmt::format("{}: truncated .glb: {} bytes", file, bytes.size()));
  if (readU32(bytes.data()) != kGlbMagic) throw Error(fmt::format("{}: not a .glb file", file));
  const std::uint32_t version = readU32(bytes.data() + 4);
  if (version != 2)
    throw Error(fmt::format("{}: unsupported .glb container version {} (need 2)", file, version));
  const std::uint32_t length = readU32(bytes.data() + 8);
  if (length > bytes.size())
    throw Error(fmt::format("{}: truncated .glb: header says {} bytes, file has {}", file, length,
                            bytes.size()));
  GlbParts parts;
  bool haveJson = false;
  std::size_t offset = 12;
  for (int chunk = 0; offset < length; ++chunk) {
    if (length - offset < 8)
      throw Error(fmt::format("{}: truncated .glb: chunk {} header cut off", file, chunk));
    const std::uint32_t chunkLength = readU32(bytes.data() + offset);
    const std::uint32_t chunkType = readU32(bytes.data() + offset + 4);
    offset += 8;
    if (chunkLength > length - offset)
      throw Error(fmt::format("{}: .glb chunk {} is {} bytes, longer than the {} left in the file",
                              file, chunk, chunkLength, length - offset));
    if (chunk == 0) {
      if (chunkType != kChunkJson)
        throw Error(fmt::format("{}: .glb's first chunk is not JSON", file));
      parts.json =
          std::string_view(reinterpret_cast<const char*>(bytes.data() + offset), chunkLength);
      haveJson = true;
    } else if (chunk == 1 && chunkType == kChunkBin) {
      parts.bin = bytes.data() + offset;
      parts.binSize = chunkLength;
    }
    offset += chunkLength;
  }
  if (!haveJson) throw Error(fmt::format("{}: .glb has no JSON chunk", file));
  return parts;
}

nlohmann::json parseJsonText(std::string_view text, const std::string& file) {
  // nlohmann's parser recurses once per nesting level; refuse absurd depths up front.
  int depth = 0;
  bool inString = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        inString = false;
    } else if (c == '"') {
      inString = true;
    } else if (c == '{' || c == '[') {
      if (++depth > kMaxJsonDepth)
        throw Error(fmt::format("{}: bad JSON: nested deeper than {} levels at byte {}", file,
                                kMaxJsonDepth, i));
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(fmt::format("{}: bad JSON at byte {}: {}", file, e.byte, e.what()));
  } catch (const nlohmann::json::exception& e) {  // a number past double's range, among others
    throw Error(fmt::format("{}: bad JSON: {}", file, e.what()));
  }
}

std::string decodeUriPath(const std::string& uri) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && hex(uri[i + 1]) >= 0 && hex(uri[i + 2]) >= 0) {
      out += static_cast<char>(hex(uri[i + 1]) * 16 + hex(uri[i + 2]));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

bool isSafeRelativeUri(const std::string& rawUri) {
  const std::string uri = decodeUriPath(rawUri);
  if (uri.empty() || uri.find('\0') != std::string::npos) return false;
  if (uri[0] == '/' || uri[0] == '\\') return false;
  // A scheme ("file:", "http:", "C:") makes it absolute.
  const std::size_t colon = uri.find(':');
  const std::size_t slash = uri.find_first_of("/\\");
  if (colon != std::string::npos && (slash == std::string::npos || colon < slash)) return false;
  int depth = 0;
  std::size_t start = 0;
  while (start <= uri.size()) {
    std::size_t end = uri.find_first_of("/\\", start);
    if (end == std::string::npos) end = uri.size();
    const std::string part = uri.substr(start, end - start);
    if (part == "..") {
      if (--depth < 0) return false;
    } else if (!part.empty() && part != ".") {
      ++depth;
    }
    start = end + 1;
  }
  return true;
}

void checkDocumentHeader(const nlohmann::json& doc, const std::string& file) {
  if (!doc.is_object()) throw Error(fmt::format("{}: bad JSON: top level is not an object", file));
  const auto asset = doc.find("asset");
  if (asset == doc.end() || !asset->is_object())
    throw Error(fmt::format("{}: not a glTF 2.0 file: no \"asset\" object", file));
  const auto version = asset->find("version");
  if (version == asset->end() || !version->is_string())
    throw Error(fmt::format("{}: not a glTF 2.0 file: asset.version missing", file));
  const std::string v = version->get<std::string>();
  if (v.rfind("2.", 0) != 0)
    throw Error(fmt::format("{}: unsupported glTF version \"{}\" (lightbake reads 2.0)", file, v));

  // Compressed geometry is data lightbake cannot decode: say so instead of reading zeros.
  if (const auto required = doc.find("extensionsRequired");
      required != doc.end() && required->is_array())
    for (const auto& name : *required)
      if (name == "KHR_draco_mesh_compression" || name == "EXT_meshopt_compression")
        throw Error(
            fmt::format("{}: requires {}, which lightbake cannot decode; export the model "
                        "without mesh compression",
                        file, name.get<std::string>()));

  for (const char* kind : {"buffers", "images"}) {
    const auto list = doc.find(kind);
    if (list == doc.end()) continue;
    if (!list->is_array()) throw Error(fmt::format("{}: \"{}\" is not an array", file, kind));
    for (std::size_t i = 0; i < list->size(); ++i) {
      const nlohmann::json& item = (*list)[i];
      if (!item.is_object()) throw Error(fmt::format("{}: {}[{}] is not an object", file, kind, i));
      const auto uri = item.find("uri");
      if (uri == item.end()) continue;
      if (!uri->is_string())
        throw Error(fmt::format("{}: {}[{}].uri is not a string", file, kind, i));
      const std::string u = uri->get<std::string>();
      if (u.rfind("data:", 0) == 0) {
        checkDataUri(u, item, file, fmt::format("{}[{}]", kind, i), std::string(kind) == "buffers");
        continue;
      }
      if (!isSafeRelativeUri(u))
        throw Error(
            fmt::format("{}: {}[{}].uri \"{}\" is absolute or points outside the model's "
                        "folder; refused",
                        file, kind, i, u));
    }
  }
}

}  // namespace lightbake
