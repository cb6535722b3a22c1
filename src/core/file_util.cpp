#include "core/file_util.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <lightbake/error.h>

namespace lightbake {
namespace fs = std::filesystem;

std::vector<std::uint8_t> readFileBytes(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(fmt::format("{}: file not found", path.string()));
  if (fs::is_directory(path, ec))
    throw Error(fmt::format("{}: is a directory, not a file", path.string()));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno)));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0) throw Error(fmt::format("{}: cannot read", path.string()));
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size))
    throw Error(fmt::format("{}: read failed", path.string()));
  return bytes;
}

namespace {

fs::path temporaryPathFor(const fs::path& path) {
  // Same folder, so the final rename stays on one file system and is atomic.
  fs::path tmp = path;
  tmp += fmt::format(".tmp{}", static_cast<long>(::getpid()));
  return tmp;
}

void writeTemporary(const fs::path& tmp, const fs::path& path, const std::uint8_t* data,
                    std::size_t size) {
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(fmt::format("{}: cannot write: {}", path.string(), std::strerror(errno)));
  const bool ok = (size == 0 || std::fwrite(data, 1, size, f) == size) && std::fflush(f) == 0 &&
                  ::fsync(::fileno(f)) == 0;
  const int savedErrno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error(fmt::format("{}: write failed: {}", path.string(), std::strerror(savedErrno)));
  }
}

}  // namespace

void writeFileAtomic(const fs::path& path, const std::uint8_t* data, std::size_t size) {
  writeFilesAtomic({PendingFile{path, std::vector<std::uint8_t>(data, data + size)}});
}

void writeFileAtomic(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  writeFilesAtomic({PendingFile{path, bytes}});
}

void writeFileAtomic(const fs::path& path, const std::string& text) {
  writeFileAtomic(path, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
}

void writeFilesAtomic(const std::vector<PendingFile>& files,
                      const std::function<void()>& beforeEachWrite) {
  // A rename cannot replace a folder; finding that out after other files of the set were renamed
  // would be too late to fail cleanly.
  for (const PendingFile& file : files) {
    std::error_code ec;
    if (fs::is_directory(file.path, ec))
      throw Error(fmt::format("{}: is a folder; cannot write a file there", file.path.string()));
  }
  std::vector<fs::path> temporaries;
  auto removeTemporaries = [&] {
    std::error_code ec;
    for (const fs::path& t : temporaries) fs::remove(t, ec);
  };
  try {
    for (const PendingFile& file : files) {
      if (beforeEachWrite) beforeEachWrite();
      temporaries.push_back(temporaryPathFor(file.path));
      writeTemporary(temporaries.back(), file.path, file.bytes.data(), file.bytes.size());
    }
    if (beforeEachWrite) beforeEachWrite();
  } catch (...) {
    removeTemporaries();
    throw;
  }
  // A file of a set that this replaces keeps its old contents under a second hard link until
  // the whole set is in place, so that a failed rename can put it back. One file needs none: its
  // rename happens or not.
  struct Renamed {
    std::size_t file;
    bool existed;
    fs::path backup;  // empty: nothing to restore
  };
  std::vector<Renamed> renamed;
  auto undoRenames = [&] {
    std::error_code ec;
    for (auto r = renamed.rbegin(); r != renamed.rend(); ++r) {
      if (!r->backup.empty())
        fs::rename(r->backup, files[r->file].path, ec);
      else if (!r->existed)
        fs::remove(files[r->file].path, ec);
    }
  };
  // Last to first: the first file (a .gltf) appears only once the files it needs are in place.
  for (std::size_t i = files.size(); i-- > 0;) {
    std::error_code ec;
    Renamed r{i, fs::exists(fs::symlink_status(files[i].path, ec)), {}};
    if (r.existed && files.size() > 1) {
      r.backup = files[i].path;
      r.backup += fmt::format(".old{}", static_cast<long>(::getpid()));
      fs::remove(r.backup, ec);
      if (::link(files[i].path.c_str(), r.backup.c_str()) != 0) r.backup.clear();
    }
    fs::rename(temporaries[i], files[i].path, ec);
    if (ec) {
      const std::string problem = ec.message();
      if (!r.backup.empty()) fs::remove(r.backup, ec);
      undoRenames();
      removeTemporaries();
      throw Error(fmt::format("{}: cannot rename into place: {}", files[i].path.string(), problem));
    }
    renamed.push_back(std::move(r));
  }
  for (const Renamed& r : renamed) {
    std::error_code ec;
    if (!r.backup.empty()) fs::remove(r.backup, ec);
  }
}

namespace {

// The PID of a name `<stem>.tmp<digits>` with a non-empty stem; 0 for any other name.
long temporaryOwner(const std::string& name) {
  const std::size_t dot = name.rfind(".tmp");
  if (dot == std::string::npos || dot == 0) return 0;
  const std::string digits = name.substr(dot + 4);
  if (digits.empty() || digits.size() > 9 || digits[0] == '0') return 0;
  for (char c : digits)
    if (c < '0' || c > '9') return 0;
  return std::stol(digits);
}

std::string megabytes(std::uint64_t bytes) {
  return fmt::format("{:.1f} MB", static_cast<double>(bytes) / 1e6);
}

}  // namespace

std::vector<fs::path> removeStaleTemporaries(const fs::path& folder) {
  std::vector<fs::path> removed;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return removed;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const long pid = temporaryOwner(it->path().filename().string());
    if (pid <= 0 || !it->is_regular_file(ec)) continue;
    // EPERM means a process of another user holds the PID: still running, its file kept.
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code removeError;
    if (fs::remove(it->path(), removeError)) removed.push_back(it->path());
  }
  return removed;
}

void checkFolderWritable(const fs::path& folder, std::uint64_t bytesNeeded) {
  std::error_code ec;
  fs::path existing = folder.empty() ? fs::path(".") : folder;
  while (!fs::exists(existing, ec) && existing.has_parent_path() &&
         existing != existing.parent_path())
    existing = existing.parent_path();
  if (!fs::exists(existing, ec)) existing = ".";
  if (!fs::is_directory(existing, ec))
    throw Error(fmt::format("{}: cannot write there: {} is not a folder", folder.string(),
                            existing.string()));
  // The probe has the temporaries' own name, so that one left by a killed run is removed later.
  const fs::path probe =
      existing / fmt::format(".lightbake_probe.tmp{}", static_cast<long>(::getpid()));
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    throw Error(fmt::format("{}: cannot write there: {}", existing.string(), std::strerror(errno)));
  ::close(fd);
  ::unlink(probe.c_str());
  struct statvfs fsInfo;
  if (bytesNeeded == 0 || ::statvfs(existing.c_str(), &fsInfo) != 0) return;
  const std::uint64_t available =
      static_cast<std::uint64_t>(fsInfo.f_bavail) * static_cast<std::uint64_t>(fsInfo.f_frsize);
  if (available < bytesNeeded)
    throw Error(fmt::format("{}: {} free, the output needs about {}", existing.string(),
                            megabytes(available), megabytes(bytesNeeded)));
}

}  // namespace lightbake
