# libFuzzer targets, one per loader (README, "Fuzzing and sanitizers"). Each writes its input
# into a temporary folder beside fixed files (fuzz_util.h) and calls the public loader: a
# lightbake::Error is the expected answer to bad bytes; anything else (a crash, a sanitizer
# report, a leak, another exception, a timeout) is a bug.
set(LIGHTBAKE_FUZZ_TARGETS gltf glb obj hdr image)

# The files beside each input and the seed writer share the tests' glTF builder.
add_library(lightbake_fuzz_support STATIC fuzz_util.cpp image_writers.cpp
                                         ${PROJECT_SOURCE_DIR}/tests/test_scenes.cpp)
# stb_image_write's JPEG encoder shifts negative values (image_writers.h); lightbake never runs it.
set_source_files_properties(image_writers.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=shift-base)
target_compile_definitions(lightbake_fuzz_support PUBLIC LIGHTBAKE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(lightbake_fuzz_support
  PUBLIC ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lightbake_fuzz_support
  PUBLIC lightbake::lightbake nlohmann_json::nlohmann_json glm::glm)
target_include_directories(lightbake_fuzz_support SYSTEM PUBLIC ${STB_INCLUDE_DIRS})

foreach(name ${LIGHTBAKE_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE -Wall -Wextra -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${name} PRIVATE lightbake_fuzz_support)
endforeach()

# Seed corpora, written by code (make_seeds.cpp) into <build>/fuzz/seeds/<target>/.
add_executable(make_seeds make_seeds.cpp)
target_compile_options(make_seeds PRIVATE -Wall -Wextra)
target_link_libraries(make_seeds PRIVATE lightbake_fuzz_support)
set(LIGHTBAKE_SEEDS ${CMAKE_CURRENT_BINARY_DIR}/seeds)
add_custom_command(OUTPUT ${LIGHTBAKE_SEEDS}/stamp
  COMMAND make_seeds ${LIGHTBAKE_SEEDS}
  COMMAND ${CMAKE_COMMAND} -E touch ${LIGHTBAKE_SEEDS}/stamp
  DEPENDS make_seeds
  COMMENT "Writing the fuzz seed corpora")
add_custom_target(fuzz_seeds ALL DEPENDS ${LIGHTBAKE_SEEDS}/stamp)

# Regression replay: every input under regressions/<target>/ (each a crash that was found and
# fixed) and every seed runs once through its target, under the sanitizers.
foreach(name ${LIGHTBAKE_FUZZ_TARGETS})
  add_test(NAME fuzz_replay_${name}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/replay.sh $<TARGET_FILE:fuzz_${name}>
            ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name} ${LIGHTBAKE_SEEDS}/${name})
  set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 300)
endforeach()
