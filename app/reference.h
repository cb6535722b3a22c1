// `lightbake render --reference` and `lightbake compare`: checking a bake against the ground
// truth. The flags and the library calls of both, kept apart from main.cpp and commands.cpp.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include <lightbake/lightbake.h>

#include "commands.h"

namespace lightbake::cli {

struct CompareArgs {
  std::string a, b, mask, heatMap;
  CompareOptions options;
  bool json = false;
};

// render's --reference and the flags that go with it (--samples, --bounces, --sky, ...).
void addReferenceOptions(CLI::App* render, ReferenceArgs& a);
// The reference image of `scene` for render's flags: its sky loaded, a line on what it traces.
RenderResult renderReferenceImage(const Scene& scene, const RenderArgs& a);

CLI::App* addCompare(CLI::App& app, CompareArgs& a);
int runCompare(const CompareArgs& a);

}  // namespace lightbake::cli
