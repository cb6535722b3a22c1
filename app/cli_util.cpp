#include "cli_util.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <utility>

#include <fmt/format.h>

namespace lightbake::cli {

namespace {

// The largest image side a render draws (render.cpp refuses more).
constexpr int kMaxImageSide = 16384;
// An image side has at most this many digits: 16384 has 5.
constexpr std::size_t kMaxImageSideDigits = 5;
// Exposure beyond 2^64 either way is no picture a screen can show.
constexpr float kMaxStops = 64.0f;

}  // namespace

CLI::Validator wholeNumber(long long least, long long most) {
  const std::string range = most == INT_MAX ? fmt::format("of at least {}", least)
                                            : fmt::format("from {} to {}", least, most);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (end == text.c_str() || *end != '\0' || errno == ERANGE || v < least || v > most)
          return fmt::format("must be a whole number {}, not \"{}\"", range, text);
        return {};
      },
      most == INT_MAX ? fmt::format("INT >= {}", least)
                      : fmt::format("INT in {}..{}", least, most));
}

CLI::Validator finiteNumber(Bound bound, double most) {
  const std::string what = most < HUGE_VAL ? fmt::format("a finite number from 0 to {}", most)
                           : bound == Bound::Positive ? "a positive finite number"
                                                      : "a finite number, 0 or more";
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        char* end = nullptr;
        const float v = std::strtof(text.c_str(), &end);
        const bool ok = end != text.c_str() && *end == '\0' && std::isfinite(v) &&
                        (bound == Bound::Positive ? v > 0 : v >= 0) && v <= most;
        return ok ? std::string() : fmt::format("must be {}, not \"{}\"", what, text);
      },
      most < HUGE_VAL            ? fmt::format("NUMBER in [0, {}]", most)
      : bound == Bound::Positive ? "NUMBER > 0"
                                 : "NUMBER >= 0");
}

bool looksLikeSkyNumber(const std::string& text) {
  std::size_t i = text.size() > 0 && (text[0] == '+' || text[0] == '-') ? 1 : 0;
  std::string rest = text.substr(i);
  std::transform(rest.begin(), rest.end(), rest.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (rest.rfind("nan", 0) == 0 || rest.rfind("inf", 0) == 0) return true;
  if (rest.size() > 1 && rest[0] == '.') rest = rest.substr(1);
  return !rest.empty() && std::isdigit(static_cast<unsigned char>(rest[0])) &&
         rest.find_first_not_of("0123456789abcdefpx.+-") == std::string::npos;
}

bool parseSkyNumber(const std::string& text, float& out) {
  std::size_t i = text.size() > 0 && (text[0] == '+' || text[0] == '-') ? 1 : 0;
  auto digits = [&] {
    const std::size_t from = i;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    return i - from;
  };
  std::size_t mantissa = digits();
  if (i < text.size() && text[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (digits() == 0) return false;
  }
  if (i != text.size()) return false;
  const double value = std::strtod(text.c_str(), nullptr);
  if (!(value >= 0.0 && value <= std::numeric_limits<float>::max())) return false;
  out = static_cast<float>(value);
  return true;
}

std::string checkSkyValue(const std::string& text) {
  float value = 0.0f;
  return !looksLikeSkyNumber(text) || parseSkyNumber(text, value)
             ? std::string()
             : "\"" + text + "\" is not a finite non-negative decimal number";
}

bool parseImageSize(const std::string& text, int& width, int& height) {
  const std::size_t x = text.find_first_of("xX");
  if (x == std::string::npos || x == 0 || x + 1 >= text.size()) return false;
  auto number = [](const std::string& digits, int& out) {
    if (digits.empty() || digits.size() > kMaxImageSideDigits ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return false;
    out = std::atoi(digits.c_str());
    return out >= 1 && out <= kMaxImageSide;
  };
  int w = 0, h = 0;
  if (!number(text.substr(0, x), w) || !number(text.substr(x + 1), h)) return false;
  width = w;
  height = h;
  return true;
}

bool parseStops(const std::string& text, float& stops) {
  char* end = nullptr;
  stops = std::strtof(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && std::isfinite(stops) &&
         std::abs(stops) <= kMaxStops;
}

bool parseByteSize(const std::string& text, std::uint64_t& bytes) {
  char* end = nullptr;
  const double number = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !std::isfinite(number) || number < 0) return false;
  std::string unit(end);
  for (char& c : unit) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  static const std::pair<const char*, int> kUnits[] = {
      {"", 0},    {"B", 0}, {"K", 1},  {"KB", 1},  {"KIB", 1}, {"M", 2},  {"MB", 2},
      {"MIB", 2}, {"G", 3}, {"GB", 3}, {"GIB", 3}, {"T", 4},   {"TB", 4}, {"TIB", 4}};
  for (const auto& [name, power] : kUnits) {
    if (unit != name) continue;
    const double value = number * std::pow(1024.0, power);
    if (value < 1024.0 * 1024.0 || value > std::pow(2.0, 60)) return false;
    bytes = static_cast<std::uint64_t>(value);
    return true;
  }
  return false;
}

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::string flagNames(std::string message) {
  // A field with a value that a flag stands for as a whole comes before the bare field.
  static const std::pair<const char*, const char*> kFlags[] = {
      {"PackOptions::pow2 false", "--no-pow2"},
      {"PackOptions::pow2 true", "--pow2"},
      {"PackOptions::maxSize", "--max-size"},
      {"PackOptions::padding", "--padding"},
      {"PackOptions::maxAspect", "--max-aspect"},
      {"PackOptions::maxPages", "--max-pages"},
      {"UnwrapOptions::texelsPerUnit", "--texels-per-unit"},
      {"UnwrapOptions::mode", "--unwrap"},
      {"atlasFromLightmapUVs", "--keep-uv"},
      {"LoadOptions::memoryLimit", "--memory-limit"},
      {"BakeOptions::memoryLimit", "--memory-limit"},
      {"LoadOptions::maxTextureSize", "--max-texture-size"},
      {"BakeOptions::samples", "--samples"},
      {"BakeOptions::supersample", "--supersample"},
      {"BakeOptions::bounces", "--bounces"},
      {"BakeOptions::skyRadiance", "--sky"},
      {"BakeOptions::skyMap", "--sky"},
      {"BakeOptions::aoDistance", "--ao"},
      {"ProbeOptions::placement", "--probes"},
      {"ProbeOptions::spacing", "--probes grid"},
      {"ProbeOptions::points", "--probes FILE"},
      {"ProbeOptions::samples", "--probe-samples"},
      {"BakeOptions::shadowmask", "--shadowmask"},
      {"BakeOptions::lightRadiusOverride", "--light-radius"},
      {"BakeOptions::sunAngleOverrideDegrees", "--sun-angle"},
      {"BakeOptions::timeBudgetSeconds", "--time-budget"},
      {"BakeOptions::unocclude false", "--no-unocclude"},
      {"BakeOptions::doubleSided", "--double-sided"},
      {"BakeOptions::seed", "--seed"},
      {"BakeOptions::threads", "--threads"},
      {"PostOptions::backfaceTolerance", "--backface-tolerance"},
      {"RenderOptions::width x height", "--size"},
      {"RenderOptions::supersample", "--supersample"},
      {"RenderOptions::exposure", "--exposure"},
      {"PostOptions::denoise", "--denoise"},
      {"PostOptions::stitchSeams false", "--no-stitch"},
      {"RenderOptions::camera", "--camera"},
      {"RenderOptions::exposure", "--exposure"},
      {"RenderOptions::supersample", "--supersample"},
      {"RenderOptions::width", "--size"},
      {"RenderOptions::height", "--size"},
      {"RenderOptions::threads", "--threads"},
      {"RenderOptions::view", "--show"},
      {"ReferenceOptions::samples", "--samples"},
      {"CompareOptions::heatRange", "--heat-range"},
      {"CompareOptions::heatMap", "-o"},
      {"Shard::count", "--shard"},
      {"Shard::index", "--shard"},
  };
  auto partOfName = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
  };
  for (const auto& [field, flag] : kFlags) {
    const std::string from(field), to(flag);
    for (std::size_t at = message.find(from); at != std::string::npos;
         at = message.find(from, at)) {
      const std::size_t end = at + from.size();
      // Whole names only: BakeOptions::samplesPerPass is not BakeOptions::samples.
      if (end < message.size() && partOfName(message[end])) {
        at = end;
        continue;
      }
      message.replace(at, from.size(), to);
      at += to.size();
    }
  }
  return message;
}

bool parseShard(const std::string& text, int& index, int& count) {
  const std::size_t slash = text.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 == text.size()) return false;
  auto number = [](const std::string& digits, int& out) {
    if (digits.empty() || digits.size() > 6) return false;
    for (char c : digits)
      if (c < '0' || c > '9') return false;
    out = std::stoi(digits);
    return true;
  };
  int i = 0, n = 0;
  if (!number(text.substr(0, slash), i) || !number(text.substr(slash + 1), n)) return false;
  if (n < 1 || n > kMaxShardCount || i >= n) return false;
  index = i;
  count = n;
  return true;
}

std::vector<std::string> withoutFlags(const std::vector<std::string>& tokens,
                                      const std::vector<std::string>& withValue,
                                      const std::vector<std::string>& bare) {
  std::vector<std::string> out;
  auto named = [](const std::vector<std::string>& names, const std::string& t) {
    return std::find(names.begin(), names.end(), t) != names.end();
  };
  for (std::size_t k = 0; k < tokens.size(); ++k) {
    const std::string& t = tokens[k];
    if (named(bare, t)) continue;
    if (named(withValue, t)) {
      ++k;  // and its value
      continue;
    }
    const std::size_t equals = t.find('=');
    if (t.rfind("--", 0) == 0 && equals != std::string::npos &&
        named(withValue, t.substr(0, equals)))
      continue;
    // A short flag with its value joined (-oDIR)
    if (t.size() > 2 && t[0] == '-' && t[1] != '-' && named(withValue, t.substr(0, 2))) continue;
    out.push_back(t);
  }
  return out;
}

}  // namespace lightbake::cli
