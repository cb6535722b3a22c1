// Files as bytes with their paths, written so that a reader never sees a partial one.
//
// Contract: paths are used as given (relative to the working folder); folders are not created.
// Every write throws lightbake::Error naming the file and the problem, and leaves neither a
// temporary nor a half-written file behind.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace lightbake {

// A file encoded but not yet written, so that it can be written in one set with others.
struct PendingFile {
  std::filesystem::path path;
  std::vector<std::uint8_t> bytes;
};

// Writes a file through a temporary beside it and a rename, so it appears whole or not at all.
void writeFileAtomic(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);
void writeFileAtomic(const std::filesystem::path& path, const std::string& text);

// Writes files that belong together (a bake's pages, scene and report) as one set: each to a
// temporary beside it, then, only when every write succeeded, each temporary renamed over its
// path, the first file last. When anything fails, the temporaries are removed and the files
// already renamed are put back as they were (or removed, when they did not exist), so the set
// appears whole or not at all. A path that is a folder is refused before anything is written.
void writeFilesAtomic(const std::vector<PendingFile>& files);

}  // namespace lightbake
