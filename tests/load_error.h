// The message of the lightbake::Error that loading a file throws: for the tests of hostile input.
#pragma once

#include <exception>
#include <filesystem>
#include <iostream>
#include <string>

#include <gtest/gtest.h>
#include <lightbake/error.h>
#include <lightbake/io.h>

namespace lightbake::test {

// Prints and returns the message of the lightbake::Error that loadScene(path, options) throws;
// fails the test (and returns "") when the file loads or something else is thrown.
inline std::string loadError(const std::filesystem::path& path, const LoadOptions& options = {}) {
  try {
    const Scene scene = loadScene(path, options);
    ADD_FAILURE() << path.filename() << " loaded (" << scene.triangleCount()
                  << " triangles); expected lightbake::Error";
  } catch (const lightbake::Error& e) {
    std::cout << "[  message ] " << e.what() << "\n";
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << path.filename() << " threw a non-lightbake exception: " << e.what();
  }
  return "";
}

}  // namespace lightbake::test
