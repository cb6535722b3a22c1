find_package(GTest REQUIRED)
include(GoogleTest)

# One *_test.cpp per stage, plus the shared test scenes and the bad-input suite.
file(GLOB LIGHTBAKE_STAGE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# The CLI's helpers (flag parsing, option-name translation, exit codes) are tested as functions.
set(LIGHTBAKE_TEST_SOURCES test_scenes.cpp ${LIGHTBAKE_STAGE_TESTS} ${LIGHTBAKE_CLI_HELPERS})

add_executable(lightbake_tests ${LIGHTBAKE_TEST_SOURCES})
target_compile_options(lightbake_tests PRIVATE -Wall -Wextra)
target_compile_definitions(lightbake_tests PRIVATE LIGHTBAKE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(lightbake_tests
  PRIVATE lightbake::lightbake GTest::gtest_main nlohmann_json::nlohmann_json glm::glm
          OpenEXR::OpenEXR PkgConfig::STB TBB::tbb CLI11::CLI11 fmt::fmt)
# Tests of a stage's internal steps (src/*/..._internal.h) include them from src, and the CLI's
# helpers from app.
target_include_directories(lightbake_tests PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/app)
gtest_discover_tests(lightbake_tests DISCOVERY_TIMEOUT 60)

# The command line's exit codes and messages.
add_test(NAME cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:lightbake_cli>
                          ${PROJECT_SOURCE_DIR})
# SIGINT / SIGTERM mid-bake, stale temporaries and unwritable folders leave nothing behind.
add_test(NAME interrupts COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/interrupt_test.sh
                                 $<TARGET_FILE:lightbake_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(interrupts PROPERTIES TIMEOUT 120)
# Bake farms: shards merged, bad parts refused, checkpoints resumed after kill -9 and SIGINT.
add_test(NAME farm COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/farm_test.sh $<TARGET_FILE:lightbake_cli>
                           ${PROJECT_SOURCE_DIR})
set_tests_properties(farm PROPERTIES TIMEOUT 300)
# scripts/slurm/lightbake-farm on a one-node Slurm cluster (munged, slurmctld, slurmd started and
# stopped by the test; slurm-wlm and munge installed with apt-get when missing): the same bytes as
# a local bake. Skipped (77) with the reason when not root or the packages cannot be had.
add_test(NAME slurm COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:lightbake_cli>
                            ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Writes exported samples (UVs, pages, MOZ_lightmap, instancing, strips...) for the validator.
add_executable(export_samples export_samples.cpp test_scenes.cpp)
target_compile_options(export_samples PRIVATE -Wall -Wextra)
target_compile_definitions(export_samples PRIVATE LIGHTBAKE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(export_samples
  PRIVATE lightbake::lightbake nlohmann_json::nlohmann_json glm::glm)

# Khronos glTF-Validator on what the exporter writes: 0 errors. Installs the npm package into
# the build folder on first use; skipped (exit 77) only when node is absent.
set(LIGHTBAKE_SAMPLE_WRITERS $<TARGET_FILE:lightbake_cli>)
if(TARGET export_samples)
  list(APPEND LIGHTBAKE_SAMPLE_WRITERS $<TARGET_FILE:export_samples>)
endif()
add_test(NAME gltf_validator
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/validate_exports.sh ${PROJECT_BINARY_DIR}
          ${PROJECT_SOURCE_DIR} ${LIGHTBAKE_SAMPLE_WRITERS})
set_tests_properties(gltf_validator PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# The installed CMake package works from another project.
add_test(NAME cmake_package
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(cmake_package PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# The layout rules of docs/ARCHITECTURE.md: includes follow the flow, no overlong function.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME layout COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_layout.py)

# tools/blender/lightbake_gltf.py in Blender: the wiring of each material, and a Cycles render of
# the baked Cornell box against `lightbake render` (each 8-bit encoding). Skipped without blender.
add_test(NAME blender_import
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/blender_import_test.sh $<TARGET_FILE:lightbake_cli>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(blender_import PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)

# `lightbake view` without a browser: what it serves and refuses, its errors, a clean stop.
add_test(NAME view COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/view_test.sh $<TARGET_FILE:lightbake_cli>
                           ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(view PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# Headless Chromium (Debian's chromium, software GL) with playwright-core shows baked files
# through web/lightbake-three as `lightbake view` serves them, against `lightbake render` of the
# same camera and tone curve (tests/browser_test.sh). Installs what it needs into the build
# folder; skipped (77) with the reason when it cannot.
add_executable(browser_scenes browser_scenes.cpp test_scenes.cpp)
target_compile_options(browser_scenes PRIVATE -Wall -Wextra)
target_compile_definitions(browser_scenes PRIVATE LIGHTBAKE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(browser_scenes PRIVATE lightbake::lightbake nlohmann_json::nlohmann_json glm::glm)
add_test(NAME browser
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
          $<TARGET_FILE:lightbake_cli> $<TARGET_FILE:browser_scenes>)
set_tests_properties(browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
