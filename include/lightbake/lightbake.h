// lightbake: bakes static lighting into light maps. Include this for the whole public API.
#pragma once

#include <lightbake/bake.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/io.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>
#include <lightbake/raster.h>
#include <lightbake/render.h>
#include <lightbake/report.h>
#include <lightbake/scene.h>
#include <lightbake/unwrap.h>
