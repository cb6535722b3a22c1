// A check of JPEG bytes before stb_image decodes them, for a memory-safety bug of the
// stb_image that Debian ships (v2.27): a Huffman table (DHT segment) whose 16 code-length
// counts add up to more than 256 symbols makes stbi__build_huffman and the symbol loop write
// past the table's arrays into the decoder's other tables (stb_image 2.28 refuses such a
// table). Debian's libstb and the headers have the bug alike, so lightbake refuses those files.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace lightbake {

// False (and `why`) when `data`, which stb_image would take for a JPEG (its first byte is 0xFF),
// holds a Huffman table of more than 256 symbols. Conservative: every FF C4 byte pair is read as
// a DHT marker wherever it lies, as stb_image may reach any of them (JPEG entropy-coded data
// never holds one); bytes past the end read as 0, as stb_image reads them.
bool jpegHuffmanTablesFit(const std::uint8_t* data, std::size_t size, std::string& why);

}  // namespace lightbake
