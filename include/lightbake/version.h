// lightbake's version: the one constant of the project. CMakeLists.txt reads it for
// project(VERSION) (and so the installed package's lightbakeConfigVersion.cmake); the exported
// glTF's asset.generator, report.json and `lightbake --version` say it.
#pragma once

namespace lightbake {

inline constexpr const char* kVersion = "0.1.0";

}  // namespace lightbake
