// File helpers shared by the readers and writers: whole-file reads, and the atomic writes of
// <lightbake/files.h> from a raw buffer.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <lightbake/files.h>

namespace lightbake {

// Reads a whole file; throws Error naming the file when it is missing or unreadable.
std::vector<std::uint8_t> readFileBytes(const std::filesystem::path& path);

// writeFileAtomic (files.h) from `size` bytes at `data`.
void writeFileAtomic(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size);

}  // namespace lightbake
