// The CLI's helpers as functions: each kind of failure becomes its exit code and message, the
// library's option names become flag names, and the flag parsers take what the help says.
#include <gtest/gtest.h>

#include <cstdio>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include <lightbake/error.h>

#include "cli_util.h"
#include "core/check.h"
#include "exit_codes.h"

namespace lightbake::cli {
namespace {

// Runs `command` through runReportingErrors; `message` gets what it printed.
int exitCode(const std::function<int()>& command, std::string& message) {
  std::FILE* err = std::tmpfile();
  const int code = runReportingErrors(command, err);
  std::rewind(err);
  message.clear();
  for (int c; (c = std::fgetc(err)) != EOF;) message.push_back(static_cast<char>(c));
  std::fclose(err);
  return code;
}

TEST(CliExit, EachKindOfFailureHasItsCode) {
  std::string message;
  EXPECT_EQ(exitCode([] { return kSuccess; }, message), 0);
  EXPECT_EQ(message, "");

  EXPECT_EQ(
      exitCode([]() -> int { throw Error("scene.gltf: accessors[3]: out of range"); }, message), 1);
  EXPECT_EQ(message, "lightbake: error: scene.gltf: accessors[3]: out of range\n");

  EXPECT_EQ(exitCode(
                []() -> int {
                  throw OptionsError("PackOptions::padding",
                                     "PackOptions::padding 4 does not fit pages of 8 texels: use "
                                     "PackOptions::maxSize 32 or more");
                },
                message),
            2);
  EXPECT_EQ(message,
            "lightbake: error: --padding 4 does not fit pages of 8 texels: use --max-size 32 or "
            "more\n");

  EXPECT_EQ(exitCode(
                []() -> int {
                  LB_CHECK(1 + 1 == 3) << "arithmetic";
                  return kSuccess;
                },
                message),
            3);
  EXPECT_EQ(message.rfind("lightbake: internal error: ", 0), 0u) << message;
  EXPECT_NE(message.find("cli_exit_test.cpp:"), std::string::npos) << "file:line: " << message;
  EXPECT_NE(message.find("arithmetic"), std::string::npos) << message;

  // Not one of lightbake's errors: a bug too, not bad input.
  EXPECT_EQ(exitCode([]() -> int { throw std::out_of_range("vector::at"); }, message), 3);
  EXPECT_EQ(message, "lightbake: internal error: vector::at\n");

  // Memory the system refused, or a size no container can hold: the input's size (or the
  // machine's), so bad input, never an internal error.
  EXPECT_EQ(exitCode([]() -> int { throw std::bad_alloc(); }, message), 1);
  EXPECT_EQ(message.rfind("lightbake: error: out of memory", 0), 0u) << message;
  EXPECT_EQ(exitCode([]() -> int { throw std::length_error("vector::reserve"); }, message), 1);
  EXPECT_EQ(message.rfind("lightbake: error: a size too large to hold (vector::reserve)", 0), 0u)
      << message;
  EXPECT_EQ(flagNames("x.glb: its buffers would take about 2 GiB, past the memory limit of 1 GiB "
                      "(LoadOptions::memoryLimit)"),
            "x.glb: its buffers would take about 2 GiB, past the memory limit of 1 GiB "
            "(--memory-limit)");
}

TEST(CliExit, LibraryOptionNamesBecomeFlags) {
  EXPECT_EQ(flagNames("PackOptions::maxSize 100 is not a power of two: pages are at most 64 "
                      "texels (PackOptions::pow2 false keeps 100)"),
            "--max-size 100 is not a power of two: pages are at most 64 texels (--no-pow2 keeps "
            "100)");
  EXPECT_EQ(flagNames("x.gltf: the charts need more than 1 pages; UnwrapOptions::texelsPerUnit "
                      "1.04e+03 fits (or raise PackOptions::maxPages)"),
            "x.gltf: the charts need more than 1 pages; --texels-per-unit 1.04e+03 fits (or raise "
            "--max-pages)");
  EXPECT_EQ(flagNames("BakeOptions::samplesPerPass 0"), "BakeOptions::samplesPerPass 0")
      << "whole names only";
  EXPECT_EQ(flagNames("BakeOptions::samples 0 and BakeOptions::samples 1"),
            "--samples 0 and --samples 1");
  EXPECT_EQ(flagNames("no option here"), "no option here");
}

TEST(CliFlags, ImageSize) {
  int w = 0, h = 0;
  EXPECT_TRUE(parseImageSize("1024x768", w, h));
  EXPECT_EQ(w, 1024);
  EXPECT_EQ(h, 768);
  for (const char* bad : {"", "x", "10x", "x10", "0x5", "5x0", "-5x5", "5x5x5", "abc", "20000x10",
                          "10 x 10", "1e3x10"})
    EXPECT_FALSE(parseImageSize(bad, w, h)) << bad;
}

TEST(CliFlags, SkyNumbersAndFiles) {
  for (const char* number : {"1", "0.5", ".5", "-1", "nan", "inf", "1e39", "0x10", "+2"})
    EXPECT_TRUE(looksLikeSkyNumber(number)) << number;
  for (const char* file : {"sky.hdr", "4k_sky.hdr", "./1.hdr"})
    EXPECT_FALSE(looksLikeSkyNumber(file)) << file;
  float v = -1.0f;
  EXPECT_TRUE(parseSkyNumber("0.25", v));
  EXPECT_EQ(v, 0.25f);
  EXPECT_TRUE(parseSkyNumber("2e1", v));
  EXPECT_EQ(v, 20.0f);
  for (const char* bad : {"-1", "nan", "inf", "1e39", "0x10", "e5", "1e"})
    EXPECT_FALSE(parseSkyNumber(bad, v)) << bad;
}

TEST(CliFlags, Stops) {
  float stops = 0.0f;
  EXPECT_TRUE(parseStops("-2.5", stops));
  EXPECT_EQ(stops, -2.5f);
  EXPECT_TRUE(parseStops("64", stops));
  for (const char* bad : {"65", "nan", "bright", ""}) EXPECT_FALSE(parseStops(bad, stops)) << bad;
}

TEST(CliFlags, Shards) {
  int i = -1, n = -1;
  EXPECT_TRUE(parseShard("0/1", i, n));
  EXPECT_EQ(i, 0);
  EXPECT_EQ(n, 1);
  EXPECT_TRUE(parseShard("6/7", i, n));
  EXPECT_EQ(i, 6);
  EXPECT_EQ(n, 7);
  for (const char* bad :
       {"", "/", "1/", "/4", "4/4", "-1/4", "1/0", "a/4", "1/4/2", "1 /4", "0/65537", "1.0/4"})
    EXPECT_FALSE(parseShard(bad, i, n)) << bad;
}

// What a farm's part stores of a bake's flags: each process's own ones left out, in each form.
TEST(CliFlags, FlagsLeftOutOfAFarmsParts) {
  const std::vector<std::string> flags = {"scene.glb",  "-o",          "out",        "--shard",
                                          "1/4",        "--samples",   "64",         "--threads=2",
                                          "--quiet",    "-oOUT",       "--seed",     "3",
                                          "--output=x", "--no-stitch", "--shards-x", "5"};
  EXPECT_EQ(withoutFlags(flags, {"-o", "--output", "--shard", "--threads"}, {"--quiet"}),
            (std::vector<std::string>{"scene.glb", "--samples", "64", "--seed", "3", "--no-stitch",
                                      "--shards-x", "5"}));
}

}  // namespace
}  // namespace lightbake::cli
