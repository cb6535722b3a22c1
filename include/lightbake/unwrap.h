// Light-map UVs: cutting every primitive instance into charts (UV islands) measured in texels,
// with one texel density over the whole scene and no seam where neighbouring polygons of a
// chart share an edge.
//
// Contract: unwrap reads a Scene as the loaders finish it (positions in metres) and returns its
// charts, UVs in texels at UnwrapOptions::texelsPerUnit texels per metre times each instance's
// texelScale, not yet placed on a page (pack does that). Every triangle that is neither degenerate
// nor hidden (Scene::triangleHidden) lies in exactly one chart. The result depends only on the
// scene and the options, never on the thread count.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/scene.h>

namespace lightbake {

enum class UnwrapMode {
  // The classic world-space planar mapping: each polygon is projected onto the world plane that
  // its normal's largest absolute component picks (|z| -> XY, |y| -> ZX, |x| -> YZ); slanted
  // faces lose density in one direction by design.
  Axis,
  // Planar groups projected onto their own best-fit plane, curved regions parameterized by LSCM
  // (Levy et al. 2002): the axis mode's properties without its stretch.
  Charts,
};

struct UnwrapOptions {
  UnwrapMode mode = UnwrapMode::Charts;
  float texelsPerUnit = 16.0f;  // texels per metre, times each instance's texelScale
  // Charts mode: faces within this angle of a planar group's normal join it.
  float planarConeDegrees = 3.0f;
  // Charts mode: curved charts grow while normals stay within half this angle of the seed's.
  float curvedConeDegrees = 120.0f;
  // Charts mode: a curved chart is split when its area-weighted stretch (sigma_max / sigma_min)
  // exceeds maxStretch, or its density departs from the target by more than
  // maxDensityDeviation (area-weighted RMS; three times that on any one triangle). Neighbouring
  // charts joined afterwards may take up to twice these bounds (stretch: twice its excess over
  // 1) while the scene's charts together stay within an RMS density deviation of 0.015 and a
  // mean stretch of 1.04 (src/unwrap/chart_merge.cpp).
  float maxStretch = 1.05f;
  float maxDensityDeviation = 0.02f;
};

// One UV island, in texel units (chart-local: its lower corner is near the origin).
struct Chart {
  std::uint32_t instance = 0;            // PrimitiveInstance it belongs to
  std::vector<std::uint32_t> triangles;  // Scene triangle indices
  std::vector<glm::vec2> uvs;            // 3 per entry of `triangles`, in texels
  bool planar = true;                    // planar projection (false: LSCM)
};

struct Charts {
  std::vector<Chart> charts;
  std::vector<std::int32_t> chartOfTriangle;  // per Scene triangle; -1 for degenerate ones
  UnwrapMode mode = UnwrapMode::Charts;
  float texelsPerUnit = 0.0f;
};

// Throws Error for impossible options (a non-positive density).
Charts unwrap(const Scene& scene, const UnwrapOptions& options = {});

struct ContactCuts {
  std::uint32_t trianglesCut = 0;    // triangles split along a contact line
  std::uint32_t trianglesAdded = 0;  // triangles the scene gained (cut pieces, T-junctions mended)
  std::uint32_t verticesAdded = 0;
  std::uint32_t contactEdges = 0;  // triangle edges marked as contacts (both sides count)
  // Pieces that the cuts closed off inside solid geometry, and flat faces lying inside it (a
  // leg's top against a table's underside): Scene::triangleHidden, their triangles and area
  // (square metres): no chart, no texels.
  std::uint32_t hiddenPieces = 0;
  std::uint32_t hiddenTriangles = 0;
  double hiddenArea = 0.0;
};

// Cuts the scene's triangles along the lines where other geometry meets or passes through them
// (a wall standing on a floor, a pillar through a slab, a box on a table) for at least a texel
// (at options.texelsPerUnit x the instance's texelScale), and marks those edges
// in Scene::triangleContactEdges, so that the charts unwrap makes end there: light on one side of
// a wall is never mixed into texels, filters or bilinear lookups on the other, at any density.
// Contact is within 0.1 mm (or 1e-6 of the scene's size) of the surface, on its front side (either
// side when its material is double-sided); surfaces sharing an edge (a fold of one mesh) are not
// contacts. New vertices blend the attributes of the source triangle's corners
// (Scene::vertexBlend); a neighbour across a cut edge gets the same vertices, so the mesh stays
// free of T-junctions. Run it before unwrap (and not on a scene whose TEXCOORD_1 is kept).
// A piece that contact edges border, or a flat face, that lies inside a solid (every ray from
// all over it, along and around its normal, first meets the back of an opaque surface that is
// single-sided or closes round a volume: the floor under a closed box, not the floor inside an
// open tube) is marked Scene::triangleHidden.
// Deterministic; a second run changes nothing.
ContactCuts cutAtContacts(Scene& scene, const UnwrapOptions& options);

// For `--double-sided both`: every instance whose material is double-sided gets a second
// instance for its back side (PrimitiveInstance::backOf): the same vertices with normals
// negated, triangles reversed (contact edges kept), and a single-sided copy of the material
// named "... (back)", appended after the scene's instances. Each side then gets its own charts
// and light map; the bake traces only the original (double-sided) and bakes both for their
// front (BakeOptions::doubleSided = Both), and export writes the back as a second, back-facing
// primitive, both with single-sided materials. Returns the number of back instances made.
std::uint32_t splitDoubleSided(Scene& scene);

}  // namespace lightbake
