// The third-party parsers' definitions, compiled from their single headers when
// LIGHTBAKE_PARSERS_FROM_HEADERS is on (the fuzz and sanitizer builds), so that they carry the
// library's instrumentation; otherwise Debian's libtinygltf, libtinyobjloader and libstb are
// linked instead. The configuration is Debian's: tinygltf with its own nlohmann/json, stb_image
// and stb_image_write; tinyobjloader with float reals (tinyobjloader::tinyobjloader).
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>

#define TINYOBJLOADER_IMPLEMENTATION
#include <tiny_obj_loader.h>
