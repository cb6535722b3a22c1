// Where the files an input names really lie: resolved with every symlink followed, so that a
// link cannot carry a read out of the model's folder that a name check lets through.
#pragma once

#include <filesystem>

namespace lightbake {

// The folder holding `modelFile`, absolute and with every symlink followed (a missing tail is
// kept as written).
std::filesystem::path canonicalModelFolder(const std::filesystem::path& modelFile);

// `relative` resolved against `folder` (from canonicalModelFolder) with every symlink followed;
// a missing file resolves as far as it exists. Pass the result to liesInsideFolder.
std::filesystem::path resolveAgainstFolder(const std::filesystem::path& folder,
                                           const std::filesystem::path& relative);

// True when `resolved` (canonical) is `folder` or lies below it.
bool liesInsideFolder(const std::filesystem::path& folder, const std::filesystem::path& resolved);

}  // namespace lightbake
