// File helpers shared by the readers and writers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <lightbake/io.h>  // PendingFile, writeFilesAtomic

namespace lightbake {

// Reads a whole file; throws Error naming the file when it is missing or unreadable.
std::vector<std::uint8_t> readFileBytes(const std::filesystem::path& path);

// Writes `bytes` to a temporary file beside `path`, then renames it over `path`, so readers
// never see a partial file. Throws Error on failure and leaves no temporary behind.
void writeFileAtomic(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size);
void writeFileAtomic(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);
void writeFileAtomic(const std::filesystem::path& path, const std::string& text);

}  // namespace lightbake
