// What only the command line needs: checks of flag values that say in words what a flag takes,
// the parsers behind them, and the translation of the library's option names (struct fields)
// into the flags that set them.
#pragma once

#include <climits>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace lightbake::cli {

// CLI11's own range checks print their bounds with %f (the largest double as 309 digits) and let
// nan and inf through to the library, where an inf light radius would make an inf ray; these say
// in words what each option takes, and every floating-point option refuses non-finite values.
CLI::Validator wholeNumber(long long least, long long most = INT_MAX);

enum class Bound { Positive, NonNegative };
// Finite as a float (1e39 is inf there) and positive or not negative, up to `most` when given.
CLI::Validator finiteNumber(Bound bound, double most = HUGE_VAL);

// --sky values. One that looks like a number (a sign, digits, point, exponent, hex letters, or
// nan / inf) is taken as one and must be plain decimal, finite and non-negative, so that
// "-1" or "nan" is reported as a bad number rather than as a missing file; anything else
// ("4k_sky.hdr", "./1.hdr") names a file.
bool looksLikeSkyNumber(const std::string& text);
// [+-]digits[.digits][e[+-]digits], finite as a float and not negative; false otherwise.
bool parseSkyNumber(const std::string& text, float& out);
// A CLI11 check of one --sky value: a file name, or a number parseSkyNumber takes.
std::string checkSkyValue(const std::string& text);

// "WIDTHxHEIGHT" (each 1..16384); false, leaving width and height, for anything else.
bool parseImageSize(const std::string& text, int& width, int& height);

// Stops of exposure: a finite number from -64 to 64.
bool parseStops(const std::string& text, float& stops);

// A memory size: a number of bytes, or a decimal number with a binary unit K, M, G or T (also
// KiB, MB, ...: each is 1024 of the one below), as in 512M, 1.5G, 16GiB. False for anything
// else, for less than 1 MiB and for more than 2^60 bytes.
bool parseByteSize(const std::string& text, std::uint64_t& bytes);

// The extension of `path`, lower-case, with its dot (".png").
std::string lowerExtension(const std::string& path);

// `message` with each option the library names as its struct field ("PackOptions::padding 4",
// "PackOptions::pow2 false") replaced by the flag that sets it ("--padding 4", "--no-pow2"), so
// that library messages speak the command line's language.
std::string flagNames(std::string message);

// --shard I/N: shard I (from 0) of N, N from 1 to kMaxShardCount; false for anything else.
constexpr int kMaxShardCount = 65536;
bool parseShard(const std::string& text, int& index, int& count);

// `tokens` (a command's arguments) without the flags named: those of `withValue` with their value
// (as "--flag value", "--flag=value", or "-fvalue" for a one-letter flag), those of `bare` alone.
// For the flags a bake farm stores (each process's own ones left out).
std::vector<std::string> withoutFlags(const std::vector<std::string>& tokens,
                                      const std::vector<std::string>& withValue,
                                      const std::vector<std::string>& bare);

}  // namespace lightbake::cli
