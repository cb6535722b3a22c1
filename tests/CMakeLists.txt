find_package(GTest REQUIRED)
include(GoogleTest)

set(LIGHTBAKE_TEST_SOURCES test_scenes.cpp bad_input_test.cpp)
foreach(optional io_test.cpp export_test.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${optional})
    list(APPEND LIGHTBAKE_TEST_SOURCES ${optional})
  endif()
endforeach()
# Re-configure when a file is added here, so that the optional sources above get picked up.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(lightbake_tests ${LIGHTBAKE_TEST_SOURCES})
target_compile_options(lightbake_tests PRIVATE -Wall -Wextra)
target_link_libraries(lightbake_tests
  PRIVATE lightbake::lightbake GTest::gtest_main nlohmann_json::nlohmann_json glm::glm)
gtest_discover_tests(lightbake_tests DISCOVERY_TIMEOUT 60)
