// Files as bytes with their paths, written so that a reader never sees a partial one.
//
// Contract: paths are used as given (relative to the working folder); folders are not created.
// Every write throws lightbake::Error naming the file and the problem, and leaves neither a
// temporary nor a half-written file behind.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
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
// `beforeEachWrite`, when given, is called before each temporary is written and once more before
// the first rename: an exception it throws (a caller's cancel) removes the temporaries and
// propagates, nothing renamed. The renames themselves are never interrupted by it.
void writeFilesAtomic(const std::vector<PendingFile>& files,
                      const std::function<void()>& beforeEachWrite = {});

// The temporary names of these writes are `<path>.tmp<PID>` (and `<path>.old<PID>` for a
// replaced file kept until its set is in place). A process killed mid-write (SIGKILL cannot be
// caught) leaves them; this removes every `<name>.tmp<digits>` file directly in `folder` whose
// PID is no running process (kill(pid, 0) fails with ESRCH), and returns what it removed. A
// missing folder holds none.
std::vector<std::filesystem::path> removeStaleTemporaries(const std::filesystem::path& folder);

// Throws Error naming the folder when no file can be created in `folder` (or, when it does not
// exist yet, in its nearest existing parent, which must be a folder), found by creating and
// removing a probe file; or when that file system has less than `bytesNeeded` free for this
// user, naming both sizes. For refusing a run before it spends its time.
void checkFolderWritable(const std::filesystem::path& folder, std::uint64_t bytesNeeded = 0);

}  // namespace lightbake
