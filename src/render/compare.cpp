// Image comparison (compare.h): reading EXR (OpenEXR), HDR and 8-bit images (stb_image), the
// measures, the heat map and its JSON.
#include <lightbake/compare.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfRgbaFile.h>
#include <stb_image.h>

#include <lightbake/error.h>
#include <lightbake/io.h>

#include "core/file_util.h"
#include "core/image.h"
#include "core/math.h"
#include "core/texture.h"

namespace lightbake {
namespace {

// Larger images are refused before any pixel is allocated (12 bytes a pixel here, 8 in
// OpenEXR's buffer): 2^28 pixels, as the texture decoder's cap.
constexpr std::int64_t kMaxPixels = std::int64_t(1) << 28;
// pixelRelativeRmse's floor on B's luminance: this share of B's mean luminance.
constexpr double kRelativeFloor = 0.01;
// The mask counts a pixel where its luminance is at least this.
constexpr float kMaskThreshold = 0.5f;
// The heat map's colour for pixels left out, and the colour bar's height.
constexpr std::uint8_t kLeftOutGrey = 96;
constexpr int kMinBarRows = 8, kBarRowsPerImageRow = 16;

bool hasExtension(const std::filesystem::path& path, const char* ext) {
  std::string e = path.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ext;
}

// OpenEXR reads from the bytes already in memory.
class MemoryStream : public Imf::IStream {
 public:
  MemoryStream(const std::vector<std::uint8_t>& bytes, const std::string& name)
      : Imf::IStream(name.c_str()), bytes_(bytes) {}
  bool read(char c[], int n) override {
    if (n < 0 || static_cast<std::uint64_t>(n) > bytes_.size() - at_)
      throw std::runtime_error("the file ends early");
    std::memcpy(c, bytes_.data() + at_, static_cast<std::size_t>(n));
    at_ += static_cast<std::uint64_t>(n);
    return at_ < bytes_.size();
  }
  std::uint64_t tellg() override { return at_; }
  void seekg(std::uint64_t pos) override { at_ = std::min<std::uint64_t>(pos, bytes_.size()); }

 private:
  const std::vector<std::uint8_t>& bytes_;
  std::uint64_t at_ = 0;
};

void readExr(const std::vector<std::uint8_t>& bytes, ComparedImage& image) {
  try {
    MemoryStream stream(bytes, image.path);
    Imf::RgbaInputFile file(stream);
    const Imath::Box2i window = file.dataWindow();
    const std::int64_t w = std::int64_t(window.max.x) - window.min.x + 1;
    const std::int64_t h = std::int64_t(window.max.y) - window.min.y + 1;
    if (w < 1 || h < 1 || w * h > kMaxPixels)
      throw Error(fmt::format("{}: an OpenEXR data window of {} x {} pixels", image.path, w, h));
    const Imf::RgbaChannels channels = file.channels();
    const bool grey = (channels & Imf::WRITE_Y) != 0;
    image.channels = (grey ? 1 : 0) + ((channels & Imf::WRITE_R) ? 1 : 0) +
                     ((channels & Imf::WRITE_G) ? 1 : 0) + ((channels & Imf::WRITE_B) ? 1 : 0) +
                     ((channels & Imf::WRITE_A) ? 1 : 0);
    image.width = static_cast<int>(w);
    image.height = static_cast<int>(h);
    std::vector<Imf::Rgba> pixels(static_cast<std::size_t>(w * h));
    file.setFrameBuffer(pixels.data() - window.min.x - std::int64_t(window.min.y) * w, 1,
                        static_cast<std::size_t>(w));
    file.readPixels(window.min.y, window.max.y);
    image.rgb.resize(pixels.size());
    for (std::size_t i = 0; i < pixels.size(); ++i)
      image.rgb[i] = glm::vec3(pixels[i].r, pixels[i].g, pixels[i].b);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: not a readable OpenEXR image: {}", image.path, e.what()));
  }
}

void read8Bit(const std::vector<std::uint8_t>& bytes, ComparedImage& image) {
  Image decoded;
  std::string why;
  if (!decodeImage(bytes.data(), bytes.size(), decoded, why))
    throw Error(fmt::format("{}: not a readable image: {}", image.path, why));
  int w = 0, h = 0, channels = 0;
  // decodeImage has checked what stb_image's header reader needs.
  stbi_info_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &channels);
  image.width = decoded.width;
  image.height = decoded.height;
  image.channels = channels;
  image.rgb.resize(static_cast<std::size_t>(decoded.width) * decoded.height);
  for (std::size_t i = 0; i < image.rgb.size(); ++i)
    for (int c = 0; c < 3; ++c)
      image.rgb[i][c] = srgbToLinear(static_cast<float>(decoded.rgba[4 * i + c]) / 255.0f);
}

std::string describe(const ComparedImage& image) {
  return fmt::format("{} ({}x{}, {} channel{})", image.path, image.width, image.height,
                     image.channels, image.channels == 1 ? "" : "s");
}

// Whether pixel i counts: the mask allows it and both values are finite.
struct Counting {
  const CompareOptions& options;
  bool masked(std::size_t i) const {
    return options.mask && luminance(options.mask->rgb[i]) < kMaskThreshold;
  }
};

bool finite(const glm::vec3& v) {
  return std::isfinite(v.r) && std::isfinite(v.g) && std::isfinite(v.b);
}

void checkComparable(const ComparedImage& a, const ComparedImage& b,
                     const CompareOptions& options) {
  if (a.width != b.width || a.height != b.height)
    throw Error(fmt::format("{} and {} differ in size", describe(a), describe(b)));
  if (a.channels != b.channels)
    throw Error(fmt::format("{} and {} differ in channel count", describe(a), describe(b)));
  if (options.mask && (options.mask->width != a.width || options.mask->height != a.height))
    throw Error(fmt::format("mask {} is not the size of {} and {}", describe(*options.mask), a.path,
                            b.path));
}

// Mean luminance of B over the counted pixels, times kRelativeFloor: the floor of the relative
// error's divisor.
double relativeFloor(const ComparedImage& a, const ComparedImage& b, const Counting& counting) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i)
    if (!counting.masked(i) && finite(a.rgb[i]) && finite(b.rgb[i])) {
      sum += luminance(glm::dvec3(b.rgb[i]));
      ++n;
    }
  const double floor = n > 0 ? kRelativeFloor * sum / static_cast<double>(n) : 0.0;
  return floor > 0.0 ? floor : std::numeric_limits<double>::min();
}

double relativeError(const glm::vec3& a, const glm::vec3& b, double floor) {
  const double ya = luminance(glm::dvec3(a)), yb = luminance(glm::dvec3(b));
  return (ya - yb) / std::max(yb, floor);
}

// The heat map's colour of relative error e at scale `range`: black at 0, red then yellow
// above, blue then cyan below.
glm::vec3 heatColour(double e, double range) {
  const double t = std::clamp(e / range, -1.0, 1.0);
  const auto ramp = [](double s) {
    return glm::vec2(static_cast<float>(std::min(1.0, 2.0 * s)),
                     static_cast<float>(std::max(0.0, 2.0 * s - 1.0)));
  };
  if (t >= 0) {
    const glm::vec2 r = ramp(t);
    return {r.x, r.y, 0.0f};
  }
  const glm::vec2 r = ramp(-t);
  return {0.0f, r.y, r.x};
}

}  // namespace

ComparedImage readComparedImage(const std::filesystem::path& path) {
  ComparedImage image;
  image.path = path.string();
  if (hasExtension(path, ".hdr")) {
    const EnvironmentMap map = loadEnvironmentMap(path);
    image.width = map.width;
    image.height = map.height;
    image.channels = 3;
    image.rgb = map.radiance;
    return image;
  }
  const std::vector<std::uint8_t> bytes = readFileBytes(path);
  static constexpr std::uint8_t kExrMagic[] = {0x76, 0x2f, 0x31, 0x01};
  if (bytes.size() >= sizeof kExrMagic && std::memcmp(bytes.data(), kExrMagic, 4) == 0)
    readExr(bytes, image);
  else if (hasExtension(path, ".exr"))
    throw Error(fmt::format("{}: not an OpenEXR image (no OpenEXR signature)", image.path));
  else
    read8Bit(bytes, image);
  return image;
}

CompareResult compareImages(const ComparedImage& a, const ComparedImage& b,
                            const CompareOptions& options) {
  checkComparable(a, b, options);
  const Counting counting{options};
  CompareResult r;
  r.pixels = a.rgb.size();
  r.epsilon = relativeFloor(a, b, counting);
  double squaredError = 0.0, squaredB = 0.0, squaredRelative = 0.0, sumA = 0.0, sumB = 0.0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    if (counting.masked(i)) {
      ++r.masked;
      continue;
    }
    if (!finite(a.rgb[i]) || !finite(b.rgb[i])) {
      ++r.nonFinite;
      continue;
    }
    ++r.counted;
    const glm::dvec3 va(a.rgb[i]), vb(b.rgb[i]), d = va - vb;
    squaredError += glm::dot(d, d);
    squaredB += glm::dot(vb, vb);
    const double e = relativeError(a.rgb[i], b.rgb[i], r.epsilon);
    squaredRelative += e * e;
    sumA += luminance(va);
    sumB += luminance(vb);
    r.peak = std::max({r.peak, vb.r, vb.g, vb.b});
  }
  if (r.counted == 0)
    throw Error(fmt::format("{} and {}: no pixel to compare ({} masked, {} not finite)", a.path,
                            b.path, r.masked, r.nonFinite));
  const auto n = static_cast<double>(r.counted);
  const double mse = squaredError / (3.0 * n);
  r.rmse = std::sqrt(mse);
  r.relativeRmse = squaredB > 0
                       ? std::sqrt(squaredError / squaredB)
                       : (squaredError > 0 ? std::numeric_limits<double>::infinity() : 0.0);
  r.pixelRelativeRmse = std::sqrt(squaredRelative / n);
  r.meanA = sumA / n;
  r.meanB = sumB / n;
  r.meanRatio = r.meanB > 0 ? r.meanA / r.meanB
                            : (r.meanA > 0 ? std::numeric_limits<double>::infinity() : 1.0);
  r.psnr =
      mse > 0 ? 10.0 * std::log10(r.peak * r.peak / mse) : std::numeric_limits<double>::infinity();
  return r;
}

std::vector<std::uint8_t> encodeHeatMapPng(const ComparedImage& a, const ComparedImage& b,
                                           const CompareOptions& options) {
  checkComparable(a, b, options);
  if (!(options.heatRange > 0.0f) || !std::isfinite(options.heatRange))
    throw OptionsError("CompareOptions::heatRange",
                       "CompareOptions::heatRange must be a positive number");
  const Counting counting{options};
  const double floor = relativeFloor(a, b, counting);
  const int w = a.width, h = a.height;
  const int bar = std::max(kMinBarRows, h / kBarRowsPerImageRow);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(w) * (h + bar) * 3);
  auto put = [&](std::size_t pixel, const glm::vec3& c) {
    for (int k = 0; k < 3; ++k)
      bytes[3 * pixel + k] =
          static_cast<std::uint8_t>(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f));
  };
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    if (counting.masked(i) || !finite(a.rgb[i]) || !finite(b.rgb[i]))
      put(i, glm::vec3(kLeftOutGrey / 255.0f));
    else
      put(i, heatColour(relativeError(a.rgb[i], b.rgb[i], floor), options.heatRange));
  }
  // The colour bar: -heatRange at the left edge to +heatRange at the right.
  for (int x = 0; x < w; ++x) {
    const double e = ((x + 0.5) / w * 2.0 - 1.0) * options.heatRange;
    for (int y = h; y < h + bar; ++y)
      put(static_cast<std::size_t>(y) * w + x, heatColour(e, options.heatRange));
  }
  return encodePng(w, h + bar, 3, bytes.data());
}

std::string compareJson(const CompareResult& r, const ComparedImage& a, const ComparedImage& b) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  const nlohmann::json j = {
      {"a", a.path},
      {"b", b.path},
      {"width", a.width},
      {"height", a.height},
      {"pixels", r.pixels},
      {"counted", r.counted},
      {"masked", r.masked},
      {"non_finite", r.nonFinite},
      {"relative_rmse", number(r.relativeRmse)},
      {"pixel_relative_rmse", number(r.pixelRelativeRmse)},
      {"pixel_relative_floor", r.epsilon},
      {"mean_ratio", number(r.meanRatio)},
      {"psnr_db", number(r.psnr)},
      {"rmse", r.rmse},
      {"mean_luminance_a", r.meanA},
      {"mean_luminance_b", r.meanB},
      {"peak_b", r.peak},
  };
  return j.dump(2) + "\n";
}

}  // namespace lightbake
