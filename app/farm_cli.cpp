#include "farm_cli.h"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <fstream>
#include <optional>
#include <thread>
#include <utility>

#include <fmt/format.h>

#include "cli_util.h"
#include "exit_codes.h"

namespace lightbake::cli {
namespace {

namespace fs = std::filesystem;

// Flags each process of a farm sets for itself, left out of what the sums files store.
const std::vector<std::string> kOwnFlags = {"--shard",   "-o",           "--output",
                                            "--threads", "--checkpoint", "--resume"};
const std::vector<std::string> kOwnBareFlags = {"--quiet"};
// Flags that may differ between a checkpoint and the run that resumes it, or between the
// shards and the merge, without changing a texel's sums.
const std::vector<std::string> kFreeFlags = {"--samples", "--time-budget", "--memory-limit"};

// The stored job: a tag, the working folder (relative paths in the flags are of it), the flags.
constexpr char kJobTag[] = "lightbake-bake-flags";

std::string describeJob(const std::vector<std::string>& flags) {
  std::string job = kJobTag;
  job += '\0';
  job += fs::current_path().string();
  for (const std::string& f : withoutFlags(flags, kOwnFlags, kOwnBareFlags)) {
    job += '\0';
    job += f;
  }
  return job;
}

// The job's working folder and flags; throws Error naming `file` for another kind of text.
std::vector<std::string> readJob(const std::string& job, const std::string& file,
                                 std::string& cwd) {
  std::vector<std::string> fields;
  std::size_t from = 0;
  for (std::size_t at = job.find('\0');; at = job.find('\0', from)) {
    fields.push_back(job.substr(from, at == std::string::npos ? std::string::npos : at - from));
    if (at == std::string::npos) break;
    from = at + 1;
  }
  if (fields.size() < 2 || fields[0] != kJobTag)
    throw Error(
        fmt::format("{}: made without `lightbake bake` flags (by the library?): "
                    "`lightbake merge` cannot tell how to finish it",
                    file));
  cwd = fields[1];
  return std::vector<std::string>(fields.begin() + 2, fields.end());
}

fs::path sumsFile(const fs::path& folder, const char* kind, const Shard& shard) {
  return folder / fmt::format("{}-{}-of-{}.lbpart", kind, shard.index, shard.count);
}

// The checkpoint to go on from (--resume), when asked for.
std::optional<BakeSums> resumeSums(const BakeArgs& a) {
  if (a.resume.empty()) return std::nullopt;
  const fs::path file = sumsFile(a.resume, "checkpoint", shardOf(a));
  if (!fs::exists(file))
    throw Error(fmt::format("{}: no checkpoint to resume from (--resume {} of shard {} of {})",
                            file.string(), a.resume, shardOf(a).index, shardOf(a).count));
  return readBakeSums(file);
}

// Writes each pass's sums to the checkpoint file (--checkpoint, or --resume's folder), whole or
// not at all. The bytes are made on the bake's thread; their write (and its fsync, most of its
// time) runs on a thread of its own while the next pass bakes. A checkpoint waits for the one
// before; finish() waits for the last and rethrows a write's error.
class CheckpointWriter {
 public:
  explicit CheckpointWriter(const BakeArgs& a)
      : folder_(!a.checkpoint.empty() ? a.checkpoint : a.resume) {
    if (folder_.empty()) return;
    fs::create_directories(folder_);
    for (const fs::path& stale : removeStaleTemporaries(folder_))
      std::fprintf(stderr, "lightbake: removed %s, left by a run that no longer runs\n",
                   stale.string().c_str());
    file_ = sumsFile(folder_, "checkpoint", shardOf(a));
  }
  ~CheckpointWriter() {
    if (worker_.joinable()) worker_.join();
  }
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;

  CheckpointFunction function() {
    if (folder_.empty()) return {};
    return [this](const BakeSums& sums) { write(sums); };
  }

  void finish() {
    if (worker_.joinable()) worker_.join();
    if (failed_) std::rethrow_exception(std::exchange(failed_, nullptr));
  }

  // What the last checkpoint written holds, for the message when the run is stopped; empty
  // when none was.
  const std::string& last() const { return last_; }

 private:
  void write(const BakeSums& sums) {
    std::vector<std::uint8_t> bytes = encodeBakeSums(sums);
    finish();
    const std::string holds = fmt::format(
        "checkpoint {} holds {} of {} samples per texel; the same command with "
        "--resume {} goes on from it",
        file_.string(), sums.samplesDone, sums.samplesWanted, folder_);
    worker_ = std::thread([this, bytes = std::move(bytes), holds] {
      try {
        writeFileAtomic(file_, bytes);
        last_ = holds;
      } catch (...) {
        failed_ = std::current_exception();
      }
    });
  }

  std::string folder_;
  fs::path file_;
  std::thread worker_;
  std::string last_;
  std::exception_ptr failed_;
};

// Runs `bakeIt` with the checkpoints of `writer`, waiting for the last one to be written; an
// interrupt after a checkpoint says where it is.
template <class F>
auto keepingCheckpoint(CheckpointWriter& writer, F bakeIt) {
  try {
    auto result = bakeIt();
    writer.finish();
    return result;
  } catch (const Interrupted& e) {
    writer.finish();
    if (writer.last().empty()) throw;
    throw Interrupted(e.signal(), "no light maps written; " + writer.last());
  }
}

// The part files of the arguments: files as given, folders' shard-*-of-*.lbpart by name.
std::vector<fs::path> partFiles(const std::vector<std::string>& args) {
  std::vector<fs::path> files;
  for (const std::string& arg : args) {
    if (!fs::is_directory(arg)) {
      files.emplace_back(arg);
      continue;
    }
    std::vector<fs::path> found;
    for (const fs::directory_entry& e : fs::directory_iterator(arg)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && name.rfind("shard-", 0) == 0 && e.path().extension() == ".lbpart")
        found.push_back(e.path());
    }
    if (found.empty()) throw Error(fmt::format("{}: no shard-*-of-*.lbpart part files", arg));
    std::sort(found.begin(), found.end());
    files.insert(files.end(), found.begin(), found.end());
  }
  return files;
}

// A path of the stored flags, relative to the folder the shard ran in.
void resolveFrom(const std::string& cwd, std::string& path) {
  if (path.empty() || fs::path(path).is_absolute() || fs::current_path() == fs::path(cwd)) return;
  path = (fs::path(cwd) / path).string();
}

}  // namespace

bool isFarmBake(const BakeArgs& a) {
  return !a.shard.empty() || !a.checkpoint.empty() || !a.resume.empty();
}

Shard shardOf(const BakeArgs& a) {
  Shard s;
  if (!a.shard.empty() && !parseShard(a.shard, s.index, s.count))
    throw OptionsError("Shard::index", "--shard takes I/N with 0 <= I < N");
  return s;
}

FarmJob farmJob(const BakeArgs& a, const Scene& scene) {
  FarmJob job;
  job.inputHash = kFnvOffsetBasis;
  for (const fs::path& file : sceneInputFiles(scene)) {
    std::ifstream in(file, std::ios::binary);
    std::vector<char> buffer(1 << 20);
    while (in) {
      in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      job.inputHash = fnv1a64(buffer.data(), static_cast<std::size_t>(in.gcount()), job.inputHash);
    }
  }
  std::vector<std::string> key = withoutFlags(a.flags, kOwnFlags, kOwnBareFlags);
  key = withoutFlags(key, kFreeFlags, {});
  job.settingsHash = kFnvOffsetBasis;
  for (const std::string& f : key)
    job.settingsHash = fnv1a64(f.c_str(), f.size() + 1, job.settingsHash);
  job.description = describeJob(a.flags);
  return job;
}

fs::path bakeShardToFile(const BakeArgs& a, const Scene& scene, const Atlas& atlas,
                         const BakeOptions& options) {
  const Shard shard = shardOf(a);
  const std::optional<BakeSums> resume = resumeSums(a);
  CheckpointWriter writer(a);
  const BakeSums sums = keepingCheckpoint(writer, [&] {
    return bakeShard(scene, atlas, options, shard, farmJob(a, scene), resume ? &*resume : nullptr,
                     writer.function());
  });
  throwIfInterrupted();
  fs::create_directories(a.unwrap.outputDir);
  const fs::path file = sumsFile(a.unwrap.outputDir, "shard", shard);
  writeFileAtomic(file, encodeBakeSums(sums));
  return file;
}

BakeResult bakeCheckpointed(const BakeArgs& a, const Scene& scene, const Atlas& atlas,
                            const BakeOptions& options) {
  const std::optional<BakeSums> resume = resumeSums(a);
  if (resume && !a.quiet)
    std::fprintf(stderr, "resuming from %s: %d of %d samples per texel\n", resume->source.c_str(),
                 resume->samplesDone, samplesPerTexel(options));
  CheckpointWriter writer(a);
  return keepingCheckpoint(writer, [&] {
    return bakeWithCheckpoints(scene, atlas, options, farmJob(a, scene),
                               resume ? &*resume : nullptr, writer.function());
  });
}

int runMerge(const MergeArgs& a, const BakeFlagParser& parseBakeFlags) {
  installInterruptHandlers();
  std::vector<BakeSums> parts;
  for (const fs::path& file : partFiles(a.parts)) parts.push_back(readBakeSums(file));
  checkShardSet(parts);
  const BakeSums& first = *std::min_element(
      parts.begin(), parts.end(),
      [](const BakeSums& x, const BakeSums& y) { return x.shard.index < y.shard.index; });
  std::string cwd;
  const std::vector<std::string> flags = readJob(first.job, first.source, cwd);
  std::vector<std::string> withOutput = flags;
  withOutput.insert(withOutput.end(), {"-o", a.outputDir});
  BakeArgs bake = parseBakeFlags(withOutput, first.source);
  bake.flags = flags;
  bake.shard.clear();
  bake.checkpoint.clear();
  bake.resume.clear();
  bake.quiet = a.quiet;
  bake.bake.threads = a.threads;
  resolveFrom(cwd, bake.unwrap.input);
  if (bake.sky.size() == 1 && !looksLikeSkyNumber(bake.sky[0])) resolveFrom(cwd, bake.sky[0]);
  if (!a.quiet)
    std::fprintf(stderr, "merging %zu shards of %s (%d samples per texel)\n", parts.size(),
                 bake.unwrap.input.c_str(), first.samplesDone);
  return runBake(bake, &parts);
}

}  // namespace lightbake::cli
