#include "core/jpeg_check.h"

namespace lightbake {
namespace {

// The bytes as stb_image's stbi__get8 reads them: 0 past the end.
struct JpegBytes {
  const std::uint8_t* data;
  std::size_t size;
  int at(std::size_t i) const { return i < size ? data[i] : 0; }
  int be16(std::size_t i) const { return at(i) << 8 | at(i + 1); }
};

bool symbolCountsFit(const JpegBytes& bytes, std::string& why) {
  constexpr int kMaxSymbols = 256;  // stbi__huffman::values
  for (std::size_t marker = 0; marker + 1 < bytes.size; ++marker) {
    if (bytes.data[marker] != 0xFF || bytes.data[marker + 1] != 0xC4) continue;
    // As stb_image's DHT case: a 2-byte length, then tables of a class/slot byte, 16 counts and
    // as many symbols as the counts add up to, while the length lasts.
    std::size_t at = marker + 2;
    long remaining = bytes.be16(at) - 2;
    at += 2;
    while (remaining > 0 && at < bytes.size) {
      int symbols = 0;
      for (int i = 0; i < 16; ++i) symbols += bytes.at(at + 1 + static_cast<std::size_t>(i));
      if (symbols > kMaxSymbols) {
        why = "a JPEG Huffman table of " + std::to_string(symbols) + " symbols (at most " +
              std::to_string(kMaxSymbols) + ")";
        return false;
      }
      at += 17 + static_cast<std::size_t>(symbols);
      remaining -= 17 + symbols;
    }
  }
  return true;
}

// Walks the segments the way stb_image's stbi__decode_jpeg_header and stbi__decode_jpeg_image
// do, recording which DC and AC tables each DHT defines and checking each scan's. Returning true
// where the walk cannot go on is safe: stb_image stops with an error at the same place.
class SegmentWalk {
 public:
  explicit SegmentWalk(const JpegBytes& bytes) : bytes_(bytes) {}

  bool scansUseDefinedTables(std::string& why) {
    if (marker() != 0xD8) return true;  // stb_image: "no SOI"
    // Before the frame header stb_image skips stray bytes between segments.
    int m = marker();
    while (!isFrame(m)) {
      if (!skipSegment(m)) return true;
      do {
        if (pos_ >= bytes_.size) return true;  // "no SOF"
        m = marker();
      } while (m == kNone);
    }
    progressive_ = m == 0xC2;
    if (!skipSegment(m)) return true;
    // After it, a byte that is not a marker is an error.
    for (m = marker(); m != 0xD9 && pos_ < bytes_.size; m = marker()) {
      if (m == 0xDA) {
        if (!scanUsesDefinedTables(why)) return false;
        skipEntropyCodedData();
      } else if (!skipSegment(m)) {
        return true;
      }
    }
    return true;
  }

 private:
  static constexpr int kNone = 0xFF;  // STBI__MARKER_none
  static bool isFrame(int m) { return m == 0xC0 || m == 0xC1 || m == 0xC2; }

  // stbi__get_marker: a 0xFF, fill bytes of 0xFF, then the marker.
  int marker() {
    if (pending_ != kNone) {
      const int m = pending_;
      pending_ = kNone;
      return m;
    }
    int x = bytes_.at(pos_++);
    if (x != 0xFF) return kNone;
    while (x == 0xFF && pos_ <= bytes_.size) x = bytes_.at(pos_++);
    return x;
  }

  // Past a segment that is not a scan; false where stb_image stops with an error. A DHT's tables
  // are recorded as stb_image builds them.
  bool skipSegment(int m) {
    if (m == kNone) return false;
    if (m == 0xDD || m == 0xDC) {  // DRI, DNL: fixed length
      pos_ += 4;
      return true;
    }
    const bool known =
        m == 0xC4 || m == 0xDB || isFrame(m) || (m >= 0xE0 && m <= 0xEF) || m == 0xFE;
    if (!known) return false;  // "unknown marker"
    const int length = bytes_.be16(pos_);
    if (length < 2) return false;
    if (m == 0xC4) recordTables(pos_ + 2, length - 2);
    pos_ += static_cast<std::size_t>(length);
    return pos_ <= bytes_.size;
  }

  void recordTables(std::size_t at, long remaining) {
    while (remaining > 0 && at < bytes_.size) {
      const int slotByte = bytes_.at(at);
      const int tableClass = slotByte >> 4, slot = slotByte & 15;
      if (tableClass > 1 || slot > 3) return;  // "bad DHT header": stb_image stops
      int symbols = 0;
      for (int i = 0; i < 16; ++i) symbols += bytes_.at(at + 1 + static_cast<std::size_t>(i));
      defined_[tableClass] |= 1u << slot;
      at += 17 + static_cast<std::size_t>(symbols);
      remaining -= 17 + symbols;
    }
  }

  // stbi__process_scan_header's fields, and which tables its decoder then reads: a baseline scan
  // both; a progressive one the DC table for a first DC pass (Ss = 0, Ah = 0), the AC table for
  // AC passes (Ss > 0).
  bool scanUsesDefinedTables(std::string& why) {
    const std::size_t header = pos_;
    const int components = bytes_.at(header + 2);
    const std::size_t tail = header + 3 + 2 * static_cast<std::size_t>(components);
    const int spectralStart = bytes_.at(tail);
    const int successiveHigh = bytes_.at(tail + 2) >> 4;
    const bool usesDc = !progressive_ || (spectralStart == 0 && successiveHigh == 0);
    const bool usesAc = !progressive_ || spectralStart != 0;
    for (int c = 0; c < components && c < 4; ++c) {
      const int tables = bytes_.at(header + 4 + 2 * static_cast<std::size_t>(c));
      const int dc = tables >> 4, ac = tables & 15;
      const bool dcMissing = usesDc && dc <= 3 && !(defined_[0] & 1u << dc);
      const bool acMissing = usesAc && ac <= 3 && !(defined_[1] & 1u << ac);
      if (dcMissing || acMissing) {
        why = "a JPEG scan that uses a Huffman table no DHT segment defined (" +
              (dcMissing ? "DC " + std::to_string(dc) : "AC " + std::to_string(ac)) + ")";
        return false;
      }
    }
    pos_ += static_cast<std::size_t>(bytes_.be16(header));
    return true;
  }

  // To the first marker that ends the entropy-coded data: 0xFF, fill bytes, then a byte that is
  // neither a stuffed 0 nor a restart marker (D0-D7), which stb_image's decoder passes over.
  void skipEntropyCodedData() {
    while (pos_ < bytes_.size) {
      if (bytes_.data[pos_++] != 0xFF) continue;
      int next = bytes_.at(pos_);
      while (next == 0xFF && pos_ < bytes_.size) next = bytes_.at(++pos_);
      if (pos_ >= bytes_.size) return;
      ++pos_;
      if (next != 0 && !(next >= 0xD0 && next <= 0xD7)) {
        pending_ = next;
        return;
      }
    }
  }

  const JpegBytes& bytes_;
  std::size_t pos_ = 0;
  int pending_ = kNone;
  bool progressive_ = false;
  unsigned defined_[2] = {0, 0};  // bit per slot, for the DC and the AC class
};

}  // namespace

bool jpegHuffmanTablesFit(const std::uint8_t* data, std::size_t size, std::string& why) {
  if (size == 0 || data[0] != 0xFF) return true;  // not a JPEG to stb_image
  const JpegBytes bytes{data, size};
  if (!symbolCountsFit(bytes, why)) return false;
  return SegmentWalk(bytes).scansUseDefinedTables(why);
}

}  // namespace lightbake
