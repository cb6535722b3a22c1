cmake_minimum_required(VERSION 3.22)
# The version is the one in include/lightbake/version.h.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/include/lightbake/version.h LIGHTBAKE_VERSION_LINE
     REGEX "kVersion = \"[0-9.]+\"")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" LIGHTBAKE_VERSION "${LIGHTBAKE_VERSION_LINE}")
project(lightbake VERSION ${LIGHTBAKE_VERSION} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LIGHTBAKE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LIGHTBAKE_BUILD_BENCH "Build the benchmarks" OFF)
set(LIGHTBAKE_SANITIZE "" CACHE STRING "Sanitizers to enable, e.g. address,undefined")
# tinygltf, tinyobjloader and stb_image compiled into the library from their headers, with the
# library's flags (sanitizers, fuzzing coverage), instead of linking Debian's shared libraries.
option(LIGHTBAKE_PARSERS_FROM_HEADERS "Compile the third-party parsers into the library" OFF)
# The libFuzzer targets of fuzz/ (clang only). Turns on the parsers from headers and, unless
# LIGHTBAKE_SANITIZE says otherwise, AddressSanitizer + UndefinedBehaviorSanitizer.
option(LIGHTBAKE_FUZZ "Build the libFuzzer targets (clang)" OFF)

if(LIGHTBAKE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LIGHTBAKE_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  set(LIGHTBAKE_PARSERS_FROM_HEADERS ON)
  if(NOT LIGHTBAKE_SANITIZE)
    set(LIGHTBAKE_SANITIZE address,undefined)
  endif()
endif()

if(LIGHTBAKE_SANITIZE)
  # Every report is fatal (libFuzzer and ctest see it as a failure, not a line in a log).
  add_compile_options(-fsanitize=${LIGHTBAKE_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${LIGHTBAKE_SANITIZE} -fno-sanitize-recover=all)
endif()

find_package(glm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TBB REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

include(GNUInstallDirs)

# One folder per stage under src/ (docs/ARCHITECTURE.md); every .cpp there is part of the library.
file(GLOB LIGHTBAKE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
set(LIGHTBAKE_PARSERS_TU ${CMAKE_CURRENT_SOURCE_DIR}/src/io/parsers_from_headers.cpp)
list(REMOVE_ITEM LIGHTBAKE_SOURCES ${LIGHTBAKE_PARSERS_TU})
if(LIGHTBAKE_PARSERS_FROM_HEADERS)
  list(APPEND LIGHTBAKE_SOURCES ${LIGHTBAKE_PARSERS_TU})
  # Third-party code: its warnings are not ours to fix. Nor its shifts out of range nor its
  # signed arithmetic that wraps: stb_image 2.27's JPEG bit reader shifts by 32 on corrupt data,
  # and its DC prediction adds up corrupt differences past int (dc * dequant, stb_image.h:2197,
  # found by fuzz_image), garbage pixels either way, which would stop every fuzz run that finds
  # them. AddressSanitizer still checks every memory access the parsers make, and our own code
  # keeps the whole of UBSan.
  set_source_files_properties(${LIGHTBAKE_PARSERS_TU} PROPERTIES COMPILE_OPTIONS
                              "-w;-fno-sanitize=shift,signed-integer-overflow")
endif()
add_library(lightbake STATIC ${LIGHTBAKE_SOURCES})
add_library(lightbake::lightbake ALIAS lightbake)
target_include_directories(lightbake
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(lightbake PRIVATE -Wall -Wextra)
# Nothing reads errno after maths calls; without it, std::sqrt needs no error branch, so the
# bake's column loops become SIMD code.
target_compile_options(lightbake PRIVATE -fno-math-errno)
target_link_libraries(lightbake
  PUBLIC glm::glm
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt TBB::tbb Eigen3::Eigen embree OpenEXR::OpenEXR)
if(LIGHTBAKE_PARSERS_FROM_HEADERS)
  # The headers only: the definitions come from parsers_from_headers.cpp.
  target_include_directories(lightbake SYSTEM PRIVATE
    $<TARGET_PROPERTY:TinyGLTF::TinyGLTF,INTERFACE_INCLUDE_DIRECTORIES>
    $<TARGET_PROPERTY:tinyobjloader::tinyobjloader,INTERFACE_INCLUDE_DIRECTORIES>
    ${STB_INCLUDE_DIRS})
else()
  target_link_libraries(lightbake
    PRIVATE TinyGLTF::TinyGLTF tinyobjloader::tinyobjloader PkgConfig::STB)
endif()
if(LIGHTBAKE_FUZZ)
  # Coverage for libFuzzer where untrusted bytes go: the loaders, core's images and files, and
  # the parsers. The rest of the library (the bake's hot loops) stays uninstrumented so that
  # the sanitized test suite, which shares this build, keeps its speed.
  file(GLOB LIGHTBAKE_FUZZED_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/io/*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cpp)
  set_property(SOURCE ${LIGHTBAKE_FUZZED_SOURCES} APPEND PROPERTY COMPILE_OPTIONS
               -fsanitize=fuzzer-no-link)
endif()
set_target_properties(lightbake PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(LIGHTBAKE_SANITIZE)
  # A sanitized library needs its runtime wherever it is linked: the installed package says so
  # to the projects that use it (which must use the same compiler).
  target_link_options(lightbake INTERFACE -fsanitize=${LIGHTBAKE_SANITIZE})
endif()

# The CLI: main.cpp (flags), commands.cpp (library calls), and the CLI-only helpers that the
# tests link too (LIGHTBAKE_CLI_HELPERS).
set(LIGHTBAKE_CLI_HELPERS ${CMAKE_CURRENT_SOURCE_DIR}/app/cli_util.cpp
                          ${CMAKE_CURRENT_SOURCE_DIR}/app/progress.cpp
                          ${CMAKE_CURRENT_SOURCE_DIR}/app/exit_codes.cpp
                          ${CMAKE_CURRENT_SOURCE_DIR}/app/view.cpp)
add_executable(lightbake_cli app/main.cpp app/commands.cpp app/farm_cli.cpp app/reference.cpp
                            ${LIGHTBAKE_CLI_HELPERS})
set_target_properties(lightbake_cli PROPERTIES OUTPUT_NAME lightbake)
target_compile_options(lightbake_cli PRIVATE -Wall -Wextra)
target_link_libraries(lightbake_cli PRIVATE lightbake CLI11::CLI11 fmt::fmt)

# What `lightbake view` serves (app/view.h): web/viewer and web/lightbake-three copied to
# <build>/web beside the binary, and three.js installed there by npm ci, pinned by
# web/package-lock.json (once per change of the lock file; cmake/npm_ci.cmake). Installed to
# <prefix>/share/lightbake/web. No network at run time.
option(LIGHTBAKE_WEB "Set up the viewer's web files (three.js from npm at build time)" ON)
set(LIGHTBAKE_WEB_DIR ${CMAKE_CURRENT_BINARY_DIR}/web)
if(LIGHTBAKE_WEB)
  find_program(LIGHTBAKE_NPM npm)
  file(GLOB LIGHTBAKE_WEB_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/viewer/*
       ${CMAKE_CURRENT_SOURCE_DIR}/web/lightbake-three/*)
  set(LIGHTBAKE_WEB_OUTPUTS)
  foreach(source ${LIGHTBAKE_WEB_FILES})
    file(RELATIVE_PATH relative ${CMAKE_CURRENT_SOURCE_DIR}/web ${source})
    add_custom_command(OUTPUT ${LIGHTBAKE_WEB_DIR}/${relative}
      COMMAND ${CMAKE_COMMAND} -E copy ${source} ${LIGHTBAKE_WEB_DIR}/${relative}
      DEPENDS ${source} VERBATIM)
    list(APPEND LIGHTBAKE_WEB_OUTPUTS ${LIGHTBAKE_WEB_DIR}/${relative})
  endforeach()
  if(LIGHTBAKE_NPM)
    add_custom_command(OUTPUT ${LIGHTBAKE_WEB_DIR}/npm-ci.stamp
      COMMAND ${CMAKE_COMMAND} -DNPM=${LIGHTBAKE_NPM} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/web
              -DWEB=${LIGHTBAKE_WEB_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/npm_ci.cmake
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/package.json
              ${CMAKE_CURRENT_SOURCE_DIR}/web/package-lock.json
      COMMENT "npm ci: three.js for lightbake view" VERBATIM)
    list(APPEND LIGHTBAKE_WEB_OUTPUTS ${LIGHTBAKE_WEB_DIR}/npm-ci.stamp)
  else()
    message(WARNING "npm not found: `lightbake view` will lack three.js (scripts/install-deps)")
  endif()
  add_custom_target(web ALL DEPENDS ${LIGHTBAKE_WEB_OUTPUTS})
  install(DIRECTORY ${LIGHTBAKE_WEB_DIR}/viewer ${LIGHTBAKE_WEB_DIR}/lightbake-three
    DESTINATION ${CMAKE_INSTALL_DATADIR}/lightbake/web)
  install(DIRECTORY ${LIGHTBAKE_WEB_DIR}/node_modules/three/build
                    ${LIGHTBAKE_WEB_DIR}/node_modules/three/examples
    DESTINATION ${CMAKE_INSTALL_DATADIR}/lightbake/web/node_modules/three OPTIONAL
    PATTERN "*.cjs" EXCLUDE)
  install(FILES ${LIGHTBAKE_WEB_DIR}/node_modules/three/LICENSE
                ${LIGHTBAKE_WEB_DIR}/node_modules/three/package.json
    DESTINATION ${CMAKE_INSTALL_DATADIR}/lightbake/web/node_modules/three OPTIONAL)
endif()

# Installed package: find_package(lightbake) then link lightbake::lightbake.
install(TARGETS lightbake lightbake_cli EXPORT lightbakeTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/lightbake DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT lightbakeTargets NAMESPACE lightbake::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lightbake)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/lightbakeConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/lightbakeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lightbake)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lightbakeConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lightbakeConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/lightbakeConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lightbake)

if(LIGHTBAKE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(LIGHTBAKE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(LIGHTBAKE_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()
