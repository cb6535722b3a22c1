// A check of JPEG bytes before stb_image decodes them, for two memory-safety bugs of the
// stb_image that Debian ships (v2.27); Debian's libstb and the headers have them alike, so
// lightbake refuses those files:
// - a Huffman table (DHT segment) whose 16 code-length counts add up to more than 256 symbols
//   makes stbi__build_huffman and the symbol loop write past the table's arrays into the
//   decoder's other tables (stb_image 2.28 refuses such a table);
// - a scan (SOS) that names a Huffman table no DHT before it defined makes the entropy decoder
//   read the table from uninitialised memory and index with what it finds there (found by
//   fuzz_image: ASan's malloc fill made stbi__jpeg_huff_decode's assertion fail).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace lightbake {

// False (and `why`) when `data`, which stb_image would take for a JPEG (its first byte is 0xFF),
// holds a Huffman table of more than 256 symbols, or a scan that uses a Huffman table not yet
// defined. The table sizes are checked conservatively: every FF C4 byte pair is read as a DHT
// marker wherever it lies, as stb_image may reach any of them (JPEG entropy-coded data never
// holds one). The scans are found by walking the segments as stb_image's decoder does (where
// the walk and stb_image part, stb_image stops with an error); bytes past the end read as 0, as
// stb_image reads them.
bool jpegHuffmanTablesFit(const std::uint8_t* data, std::size_t size, std::string& why);

}  // namespace lightbake
