# Benchmarks: bench/unwrap_bench.py drives these.
#
# As part of the project: the root CMakeLists.txt adds this folder when LIGHTBAKE_BUILD_BENCH is on.
# On its own (before that, or to keep it out of the main build):
#   cmake -S bench -B build-bench-standalone -G Ninja && cmake --build build-bench-standalone
# which builds the library and the CLI from the parent folder too.
cmake_minimum_required(VERSION 3.22)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(lightbake_bench LANGUAGES CXX)
  set(LIGHTBAKE_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(LIGHTBAKE_BUILD_BENCH OFF CACHE BOOL "" FORCE)  # this folder is added here, not by the root
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. lightbake)
endif()
find_package(glm REQUIRED)  # imported targets are folder-scoped: needed in the standalone build

add_executable(lightbake_bench bench_tool.cpp)
target_compile_features(lightbake_bench PRIVATE cxx_std_17)
target_compile_options(lightbake_bench PRIVATE -Wall -Wextra)
target_link_libraries(lightbake_bench PRIVATE lightbake::lightbake glm::glm)

# The pack stage alone on a scene's charts (time, pages, utilization).
add_executable(pack_bench pack_bench.cpp)
target_compile_features(pack_bench PRIVATE cxx_std_17)
target_compile_options(pack_bench PRIVATE -Wall -Wextra)
target_link_libraries(pack_bench PRIVATE lightbake::lightbake glm::glm)

# Rays per second of the bake against a bare Embree loop.
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
add_executable(bake_rays_bench bake_rays_bench.cpp)
target_compile_features(bake_rays_bench PRIVATE cxx_std_17)
target_compile_options(bake_rays_bench PRIVATE -Wall -Wextra)
# The bake's private benchmark hooks (src/bake/bake_bench.h) are not in the public headers.
target_include_directories(bake_rays_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../src)
target_link_libraries(bake_rays_bench PRIVATE lightbake::lightbake glm::glm embree TBB::tbb)

# Indirect-light RMSE of a low-sample bake, raw and denoised, against a high-sample one.
add_executable(denoise_bench denoise_bench.cpp)
target_compile_features(denoise_bench PRIVATE cxx_std_17)
target_compile_options(denoise_bench PRIVATE -Wall -Wextra)
target_include_directories(denoise_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../src)
target_link_libraries(denoise_bench PRIVATE lightbake::lightbake glm::glm)

# Light-map error at fixed surface points against a converged reference, vs bake time
# (bench/bake_vs_blender.py drives it).
add_executable(bake_error_bench bake_error_bench.cpp)
target_compile_features(bake_error_bench PRIVATE cxx_std_17)
target_compile_options(bake_error_bench PRIVATE -Wall -Wextra)
target_link_libraries(bake_error_bench PRIVATE lightbake::lightbake glm::glm)

# What cleanLightmaps does to a real bake: invalid texels, seam steps, RMSE against a reference.
add_executable(post_bench post_bench.cpp)
target_compile_features(post_bench PRIVATE cxx_std_17)
target_compile_options(post_bench PRIVATE -Wall -Wextra)
target_link_libraries(post_bench PRIVATE lightbake::lightbake glm::glm)

# The 8-bit light-map encodings decoded against the float map (README "Light maps in the .glb").
add_executable(png_encodings_bench png_encodings_bench.cpp)
target_compile_features(png_encodings_bench PRIVATE cxx_std_17)
target_compile_options(png_encodings_bench PRIVATE -Wall -Wextra)
target_link_libraries(png_encodings_bench PRIVATE lightbake::lightbake glm::glm nlohmann_json::nlohmann_json)
