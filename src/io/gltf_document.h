// The source glTF document as read, kept whole for lossless export, plus the checks that run on
// the raw file before any parser trusts it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace lightbake {

class SourceDocument {
 public:
  std::filesystem::path path;  // the file it was read from
  nlohmann::json json;         // the document exactly as parsed
  // Decoded bytes of every entry of json["buffers"], same order.
  std::vector<std::vector<std::uint8_t>> buffers;
  // Encoded bytes (PNG, JPEG...) of every entry of json["images"]; empty where unavailable.
  std::vector<std::vector<std::uint8_t>> imageBytes;
};

struct GlbParts {
  std::string_view json;
  const std::uint8_t* bin = nullptr;  // null when the file has no BIN chunk
  std::size_t binSize = 0;
};

bool looksLikeGlb(const std::vector<std::uint8_t>& bytes);

// Splits a .glb into its JSON and BIN chunks; throws Error on a bad header, a chunk that runs
// past the end of the file, or a missing JSON chunk.
GlbParts parseGlb(const std::vector<std::uint8_t>& bytes, const std::string& file);

// Parses JSON text, refusing nesting deep enough to exhaust the stack of a recursive parser.
nlohmann::json parseJsonText(std::string_view text, const std::string& file);

// Checks asset.version is 2.x and every buffer and image URI is a data URI or a relative path
// that stays inside the model's folder.
void checkDocumentHeader(const nlohmann::json& doc, const std::string& file);

// Checks every buffer and image URI that names a file: resolved with every symlink followed, it
// must lie inside `folder` (the model's, from canonicalModelFolder).
void checkUrisResolveInside(const nlohmann::json& doc, const std::filesystem::path& folder,
                            const std::string& file);

// Checks the bufferView of every image that has one, before any image decoder sees its bytes:
// the view and its buffer exist, and the view's range lies inside the bytes the buffer really
// holds (its byteLength or its data, whichever is shorter). `glbBinSize`: the .glb's BIN chunk
// size (0 without one), nullopt for a .gltf. Run after checkDocumentHeader.
void checkImageBufferViews(const nlohmann::json& doc, std::optional<std::size_t> glbBinSize,
                           const std::filesystem::path& folder, const std::string& file);

// The bytes the document's buffers really hold (each its byteLength or its data, whichever is
// shorter; a missing file holds none): what tinygltf will read. Run after checkDocumentHeader.
std::uint64_t heldBufferBytes(const nlohmann::json& doc, std::optional<std::size_t> glbBinSize,
                              const std::filesystem::path& folder);

// True when `uri` is a relative reference that, resolved against the model's folder, stays
// inside it (no absolute paths, no schemes, no '..' escaping the folder).
bool isSafeRelativeUri(const std::string& uri);

// Percent-decodes a URI path ("my%20file.png" -> "my file.png").
std::string decodeUriPath(const std::string& uri);

}  // namespace lightbake
