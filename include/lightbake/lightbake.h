// lightbake: bakes static lighting into light maps. Include this for the whole public API.
//
// The stages, in the order data flows through them (each header states its own contract):
//   io.h (loadScene) -> unwrap.h -> pack.h -> raster.h -> bake.h -> post.h -> output.h
//   (encodeBakeOutputs / encodeUnwrapOutputs, writeOutputs), with render.h drawing a baked scene.
// scene.h is the data model they share, error.h what they throw, files.h the atomic writes,
// encode.h and lightmap_encoding.h the light-map encodings.
#pragma once

#include <lightbake/bake.h>
#include <lightbake/compare.h>
#include <lightbake/directional.h>
#include <lightbake/encode.h>
#include <lightbake/error.h>
#include <lightbake/farm.h>
#include <lightbake/files.h>
#include <lightbake/io.h>
#include <lightbake/lightmap_encoding.h>
#include <lightbake/memory.h>
#include <lightbake/output.h>
#include <lightbake/pack.h>
#include <lightbake/post.h>
#include <lightbake/probes.h>
#include <lightbake/raster.h>
#include <lightbake/render.h>
#include <lightbake/scene.h>
#include <lightbake/unwrap.h>
#include <lightbake/version.h>
