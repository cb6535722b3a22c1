// Contact cuts (cutAtContacts) against known geometry: a box on a floor cuts the floor around its
// footprint and nowhere else, with the floor's area, outline and attributes kept and no
// T-junction; a pillar through a slab cuts both; folds of one mesh are no contacts; a second run
// and the thread count change nothing. What the cuts close off inside a solid (the box's
// footprint) is hidden: no chart; the floor inside an open tube is not.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include <tbb/global_control.h>

#include <lightbake/io.h>
#include <lightbake/unwrap.h>

#include "geometry/adjacency.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

std::uint32_t instanceNamed(const Scene& scene, const std::string& name) {
  for (std::uint32_t i = 0; i < scene.instances.size(); ++i)
    if (scene.instances[i].name == name) return i;
  ADD_FAILURE() << "no instance " << name;
  return 0;
}

// A 4 m floor (node "floor") with `other` standing on it or through it (node "other").
Scene floorWith(const MeshData& other, const std::string& name) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f)})}, {"name", "floor"}});
  b.addNode({{"mesh", b.addMesh({other})}, {"name", "other"}});
  return loadBuilt(b, name);
}

double instanceArea(const Scene& s, std::uint32_t instance) {
  double sum = 0.0;
  const PrimitiveInstance& inst = s.instances[instance];
  for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t)
    if (!s.triangleDegenerate[t]) sum += area3(s, t);
  return sum;
}

// Length of the instance's edges that have no neighbour and are no contact: its outline, plus
// any T-junction (an edge whose neighbour was split is left without one).
double openEdgeLength(const Scene& s, std::uint32_t instance) {
  const Adjacency adjacency = buildAdjacency(s);
  double length = 0.0;
  const PrimitiveInstance& inst = s.instances[instance];
  for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
    if (s.triangleDegenerate[t]) continue;
    for (int e = 0; e < 3; ++e) {
      const bool contact = !s.triangleContactEdges.empty() && (s.triangleContactEdges[t] >> e) & 1;
      if (adjacency.neighbour[t][e] < 0 && !contact)
        length += glm::length(corner(s, t, (e + 1) % 3) - corner(s, t, e));
    }
  }
  return length;
}

// Areas of the instance's charts, largest first.
std::vector<double> chartAreas(const Scene& s, std::uint32_t instance, UnwrapMode mode) {
  UnwrapOptions o;
  o.mode = mode;
  const Charts charts = unwrap(s, o);
  std::vector<double> areas;
  for (const Chart& c : charts.charts) {
    if (c.instance != instance) continue;
    double a = 0.0;
    for (std::uint32_t t : c.triangles) a += area3(s, t);
    areas.push_back(a);
  }
  std::sort(areas.rbegin(), areas.rend());
  return areas;
}

TEST(ContactCuts, ABoxOnAFloorCutsOutItsFootprint) {
  Scene scene = floorWith(makeCube(0.5f, {0.3f, 0.5f, -0.2f}), "contact_box");
  const std::uint32_t floor = instanceNamed(scene, "floor");
  for (UnwrapMode mode : {UnwrapMode::Charts, UnwrapMode::Axis})
    EXPECT_EQ(chartAreas(scene, floor, mode).size(), 1u) << "uncut, the floor is one chart";
  const double areaBefore = instanceArea(scene, floor);
  const ContactCuts cuts = cutAtContacts(scene, UnwrapOptions{});
  EXPECT_EQ(cuts.trianglesCut, 2u) << "both floor triangles lie under the box";
  EXPECT_GT(cuts.contactEdges, 0u);
  EXPECT_NEAR(instanceArea(scene, floor), areaBefore, 1e-9 * areaBefore);
  EXPECT_NEAR(openEdgeLength(scene, floor), 16.0, 1e-5) << "the outline, and no T-junction";
  // The footprint lies inside the closed box, and the box's bottom against the floor: both
  // hidden, no chart (HiddenPieces below).
  EXPECT_EQ(cuts.hiddenPieces, 2u);
  EXPECT_NEAR(cuts.hiddenArea, 2.0, 1e-5);
  for (UnwrapMode mode : {UnwrapMode::Charts, UnwrapMode::Axis}) {
    const std::vector<double> areas = chartAreas(scene, floor, mode);
    ASSERT_EQ(areas.size(), 1u) << modeName(mode) << ": the floor around the box";
    EXPECT_NEAR(areas[0], 15.0, 1e-5);
  }
  // The box only touches the floor along its bottom edges, which are the box's own outline.
  const std::uint32_t box = instanceNamed(scene, "other");
  EXPECT_EQ(scene.instances[box].triangleCount, 12u);

  // New vertices carry their source's attributes: the quad's TEXCOORD_0 is (x + 2, z + 2) / 4.
  const PrimitiveInstance& inst = scene.instances[floor];
  for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v) {
    const glm::vec3 p = scene.positions[v];
    EXPECT_NEAR(scene.texcoords0[v].x, (p.x + 2.0f) / 4.0f, 1e-6f);
    EXPECT_NEAR(scene.texcoords0[v].y, (p.z + 2.0f) / 4.0f, 1e-6f);
    EXPECT_NEAR(scene.normals[v].y, 1.0f, 1e-6f);
  }

  // A second run finds the contacts on edges it already marked and changes nothing.
  const Scene once = scene;
  const ContactCuts again = cutAtContacts(scene, UnwrapOptions{});
  EXPECT_EQ(again.trianglesCut, 0u);
  EXPECT_EQ(again.trianglesAdded, 0u);
  EXPECT_EQ(scene.positions, once.positions);
  EXPECT_EQ(scene.triangles, once.triangles);
  EXPECT_EQ(scene.triangleContactEdges, once.triangleContactEdges);
}

TEST(ContactCuts, APillarThroughASlabCutsBoth) {
  MeshData pillar = makeCube(0.5f);
  for (glm::vec3& p : pillar.positions) p = glm::vec3(p.x * 0.4f, p.y * 3.0f + 0.5f, p.z * 0.4f);
  Scene scene = floorWith(pillar, "contact_pillar");
  cutAtContacts(scene, UnwrapOptions{});
  const std::uint32_t slab = instanceNamed(scene, "floor"), post = instanceNamed(scene, "other");
  const std::vector<double> areas = chartAreas(scene, slab, UnwrapMode::Charts);
  ASSERT_EQ(areas.size(), 1u) << "the pillar's cross-section lies inside it: hidden";
  EXPECT_NEAR(areas[0], 16.0 - 0.16, 1e-5);
  // No triangle of the pillar's sides straddles the slab, and each side has a chart above it
  // and one below.
  const PrimitiveInstance& inst = scene.instances[post];
  for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < 3; ++k)
      lo = std::min(lo, corner(scene, t, k).y), hi = std::max(hi, corner(scene, t, k).y);
    EXPECT_TRUE(lo >= -1e-6 || hi <= 1e-6) << "triangle " << t << " spans y " << lo << ".." << hi;
  }
  EXPECT_EQ(chartAreas(scene, post, UnwrapMode::Charts).size(), 10u) << "4 sides x 2 + 2 caps";
}

TEST(ContactCuts, FoldsOfOneMeshAreNoContacts) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({cylinder(0.5, 1.0, 24)})}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.3f, {2, 0, 0})})}});
  b.addNode({{"mesh", b.addMesh({uvSphere(0.4, 16, 8)})}, {"translation", {0, 0, 2}}});
  Scene scene = loadBuilt(b, "contact_folds");
  const Scene before = scene;
  const ContactCuts cuts = cutAtContacts(scene, UnwrapOptions{});
  EXPECT_EQ(cuts.trianglesCut, 0u);
  EXPECT_EQ(cuts.contactEdges, 0u);
  EXPECT_EQ(scene.triangles, before.triangles);
  EXPECT_TRUE(scene.triangleContactEdges.empty());
}

TEST(ContactCuts, ShorterThanATexelIsLeftUncut) {
  // A 5 cm post on the floor: cut at 100 texels/m, left alone at 10.
  MeshData post = makeCube(0.025f, {0.0f, 0.5f, 0.0f});
  for (glm::vec3& p : post.positions) p.y = p.y > 0.5f ? 1.0f : -0.2f;
  Scene coarse = floorWith(post, "contact_post");
  Scene fine = coarse;
  UnwrapOptions o;
  o.texelsPerUnit = 10.0f;
  EXPECT_EQ(cutAtContacts(coarse, o).trianglesCut, 0u);
  o.texelsPerUnit = 100.0f;
  EXPECT_GT(cutAtContacts(fine, o).trianglesCut, 0u);
}

TEST(ContactCuts, TheThreadCountChangesNothing) {
  auto cut = [](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    GltfBuilder b;
    b.addNode({{"mesh", b.addMesh({gridPlane(12, 12, 0.25f)})}});
    for (int k = 0; k < 6; ++k)
      b.addNode(
          {{"mesh", b.addMesh({makeCube(0.2f, {0.3f + 0.41f * k, 0.1f, 0.2f + 0.37f * k})})}});
    Scene scene = loadBuilt(b, "contact_threads");
    cutAtContacts(scene, UnwrapOptions{});
    return scene;
  };
  const Scene one = cut(1), two = cut(2);
  EXPECT_GT(one.triangles.size(), 12u * 12u * 2u + 6u * 12u);
  EXPECT_EQ(one.positions, two.positions);
  EXPECT_EQ(one.triangles, two.triangles);
  EXPECT_EQ(one.triangleContactEdges, two.triangleContactEdges);
  EXPECT_FALSE(one.triangleHidden.empty()) << "the cubes' footprints";
  EXPECT_EQ(one.triangleHidden, two.triangleHidden);
}

TEST(ContactCuts, ExportWritesTheCutMeshWithBlendedAttributes) {
  Scene scene = floorWith(makeCube(0.5f, {0.3f, 0.5f, -0.2f}), "contact_export");
  cutAtContacts(scene, UnwrapOptions{});
  const Atlas atlas = unwrapAndPack(scene, UnwrapOptions{}, PackOptions{});
  const std::filesystem::path dir = tempDir("contact_export");
  ExportOptions options;
  options.uvs = &atlas.uvs;
  writeGltf(scene, dir / "cut.glb", options);
  const Scene back = loadScene((dir / "cut.glb").string());
  const std::uint32_t floor = instanceNamed(back, "floor");
  const std::uint32_t cutFloor = instanceNamed(scene, "floor");
  EXPECT_EQ(back.instances[floor].triangleCount, scene.instances[cutFloor].triangleCount);
  EXPECT_NEAR(instanceArea(back, floor), 16.0, 1e-5);
  const PrimitiveInstance& inst = back.instances[floor];
  for (std::uint32_t v = inst.firstVertex; v < inst.firstVertex + inst.vertexCount; ++v) {
    const glm::vec3 p = back.positions[v];
    EXPECT_NEAR(back.texcoords0[v].x, (p.x + 2.0f) / 4.0f, 1e-6f);
    EXPECT_NEAR(back.texcoords0[v].y, (p.z + 2.0f) / 4.0f, 1e-6f);
    EXPECT_NEAR(back.normals[v].y, 1.0f, 1e-6f);
  }
  // Read back, the contact edges are found again, and the footprint hidden again: the floor
  // keeps its one chart.
  Scene again = back;
  const ContactCuts cutAgain = cutAtContacts(again, UnwrapOptions{});
  EXPECT_EQ(cutAgain.trianglesCut, 0u);
  EXPECT_EQ(cutAgain.hiddenPieces, 2u) << "the footprint and the box's bottom";
  EXPECT_EQ(chartAreas(again, floor, UnwrapMode::Charts).size(), 1u);
  // The hidden footprint's TEXCOORD_1 collapsed onto a point: read back as it was written, its
  // triangles have no UV area and are measured apart (not as a density of 0).
  PackOptions keep;
  keep.pow2 = false;
  keep.maxSize = 4096;
  AtlasStats kept;
  atlasFromLightmapUVs(back, UnwrapOptions{}.texelsPerUnit, keep, &kept);
  EXPECT_EQ(kept.hiddenTriangles, static_cast<long long>(cutAgain.hiddenTriangles));
  EXPECT_NEAR(kept.hiddenArea, 2.0, 1e-5);
  EXPECT_LT(kept.densityCV, 1e-3) << "the footprint is no density of 0";
  EXPECT_EQ(kept.overlappingTexels, 0);
  removeTempDirUnlessFailed(dir, ::testing::Test::HasFailure());
}

// A cube without its bottom face (a level's brush often has none): the floor under it is still
// inside, the ray up meets the lid's back.
MeshData openBottomCube(float half, glm::vec3 centre) {
  MeshData cube = makeCube(half, centre);
  MeshData open;
  open.positions = cube.positions;
  open.normals = cube.normals;
  for (std::size_t k = 0; k + 2 < cube.indices.size(); k += 3) {
    float y = 0.0f;
    for (int c = 0; c < 3; ++c) y += cube.positions[cube.indices[k + c]].y;
    if (y / 3.0f < centre.y - half + 1e-4f) continue;  // the bottom face
    for (int c = 0; c < 3; ++c) open.indices.push_back(cube.indices[k + c]);
  }
  return open;
}

TEST(HiddenPieces, ABoxOnAFloorHidesItsFootprintWithOrWithoutABottom) {
  for (bool bottom : {true, false}) {
    const glm::vec3 centre(0.3f, 0.5f, -0.2f);
    Scene scene =
        floorWith(bottom ? makeCube(0.5f, centre) : openBottomCube(0.5f, centre), "hidden_box");
    const ContactCuts cuts = cutAtContacts(scene, UnwrapOptions{});
    // The footprint; and the closed box's bottom, which lies against the floor's front.
    const double expected = bottom ? 2.0 : 1.0;
    EXPECT_EQ(cuts.hiddenPieces, bottom ? 2u : 1u) << (bottom ? "closed box" : "no bottom face");
    EXPECT_NEAR(cuts.hiddenArea, expected, 1e-5);
    const Charts charts = unwrap(scene, UnwrapOptions{});
    double hiddenArea = 0.0;
    for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
      if (scene.triangleDegenerate[t]) continue;
      const bool hidden = !scene.triangleHidden.empty() && scene.triangleHidden[t];
      EXPECT_EQ(charts.chartOfTriangle[t] < 0, hidden) << "triangle " << t;
      if (hidden) {
        hiddenArea += area3(scene, t);
        // The footprint's triangles, and the box's bottom, lie under the box.
        for (int k = 0; k < 3; ++k) {
          EXPECT_NEAR(corner(scene, t, k).y, 0.0, 1e-5) << "instance " << scene.triangleInstance[t];
          EXPECT_LE(std::abs(corner(scene, t, k).x - centre.x), 0.5 + 1e-5);
          EXPECT_LE(std::abs(corner(scene, t, k).z - centre.z), 0.5 + 1e-5);
        }
      }
    }
    EXPECT_NEAR(hiddenArea, expected, 1e-5);
    // The atlas measures the hidden area apart, and the rest at its exact density.
    const Atlas atlas = pack(scene, charts, PackOptions{});
    const AtlasStats stats = measureAtlas(scene, atlas, PackOptions{}.padding);
    EXPECT_EQ(stats.hiddenTriangles, static_cast<long long>(cuts.hiddenTriangles));
    EXPECT_NEAR(stats.hiddenArea, expected, 1e-5);
    EXPECT_EQ(stats.degenerateUVs, 0);
    EXPECT_LT(stats.densityCV, 1e-4);
    EXPECT_EQ(stats.overlappingTexels, 0);
  }
}

// An open tube standing on the floor: the floor inside it is bounded by contacts just like a
// box's footprint, but seen from above; it keeps its chart.
TEST(HiddenPieces, AnOpenTubeOnAFloorKeepsTheFloorInsideIt) {
  constexpr int kSegments = 32;
  Scene scene = floorWith(cylinder(0.5, 1.0, kSegments), "hidden_tube");
  const ContactCuts cuts = cutAtContacts(scene, UnwrapOptions{});
  EXPECT_GT(cuts.contactEdges, 0u);
  EXPECT_EQ(cuts.hiddenPieces, 0u);
  EXPECT_TRUE(scene.triangleHidden.empty());
  const std::vector<double> areas =
      chartAreas(scene, instanceNamed(scene, "floor"), UnwrapMode::Charts);
  ASSERT_EQ(areas.size(), 2u) << "the floor round the tube, and inside it";
  const double disc = 0.5 * kSegments * 0.25 * std::sin(2.0 * M_PI / kSegments);
  EXPECT_NEAR(areas[1], disc, 1e-4);
  // A lid on the tube closes it: now the floor inside is hidden.
  MeshData lid;
  for (int j = 0; j < kSegments; ++j) {
    const double a = 2.0 * M_PI * j / kSegments;
    lid.positions.push_back(glm::vec3(0.5 * std::cos(a), 1.0, 0.5 * std::sin(a)));
  }
  lid.positions.push_back(glm::vec3(0.0f, 1.0f, 0.0f));
  for (std::uint32_t j = 0; j < kSegments; ++j)  // facing up: (centre, j + 1, j)
    lid.indices.insert(lid.indices.end(), {kSegments, (j + 1) % kSegments, j});
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f)})}, {"name", "floor"}});
  b.addNode({{"mesh", b.addMesh({cylinder(0.5, 1.0, kSegments), lid})}, {"name", "other"}});
  Scene closed = loadBuilt(b, "hidden_tube_lid");
  const ContactCuts closedCuts = cutAtContacts(closed, UnwrapOptions{});
  EXPECT_EQ(closedCuts.hiddenPieces, 1u);
  EXPECT_NEAR(closedCuts.hiddenArea, disc, 1e-4);
}

// Two cubes stacked: the lower one's top lies against the upper one's bottom, each inside the
// other cube, and both faces are hidden; the upper cube's bottom is no contact piece (its
// outline is the cube's own folds), so it is found face by face. The lower cube's bottom lies
// against the floor's front: covered, hidden too.
TEST(HiddenPieces, FacesAgainstEachOtherInsideSolidsAreHidden) {
  GltfBuilder b;
  b.addNode({{"mesh", b.addMesh({makeQuad(4.0f)})}, {"name", "floor"}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, {0.0f, 0.5f, 0.0f})})}, {"name", "lower"}});
  b.addNode({{"mesh", b.addMesh({makeCube(0.5f, {0.0f, 1.5f, 0.0f})})}, {"name", "upper"}});
  Scene scene = loadBuilt(b, "hidden_stacked");
  const ContactCuts cuts = cutAtContacts(scene, UnwrapOptions{});
  const std::uint32_t floor = instanceNamed(scene, "floor");
  const std::uint32_t lower = instanceNamed(scene, "lower"), upper = instanceNamed(scene, "upper");
  double hidden[3] = {0.0, 0.0, 0.0};  // floor, lower, upper
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleHidden.empty() || !scene.triangleHidden[t]) continue;
    const std::uint32_t i = scene.triangleInstance[t];
    const int k = i == floor ? 0 : i == lower ? 1 : i == upper ? 2 : -1;
    ASSERT_GE(k, 0);
    hidden[k] += area3(scene, t);
    const double y = (corner(scene, t, 0).y + corner(scene, t, 1).y + corner(scene, t, 2).y) / 3;
    EXPECT_TRUE(std::abs(y) < 1e-6 || (k > 0 && std::abs(y - 1.0) < 1e-6))
        << "only the footprint and the faces between, y = " << y;
  }
  EXPECT_NEAR(hidden[0], 1.0, 1e-5) << "the floor under the lower cube";
  EXPECT_NEAR(hidden[1], 2.0, 1e-5) << "the lower cube's top and bottom";
  EXPECT_NEAR(hidden[2], 1.0, 1e-5) << "the upper cube's bottom";
  EXPECT_NEAR(cuts.hiddenArea, 4.0, 1e-5);
  const Charts charts = unwrap(scene, UnwrapOptions{});
  EXPECT_EQ(charts.charts.size(), 1u + 4u + 5u) << "the floor, the cubes' faces in the open";
}

// The back of a double-sided surface is a solid's inside only where the surface closes round a
// volume: a closed double-sided box hides its footprint (and its bottom, against the floor); one
// without a bottom face (whose lid might as well be a sheet seen from below) does not.
TEST(HiddenPieces, ADoubleSidedBoxHidesItsFootprintOnlyWhenClosed) {
  for (bool closed : {true, false}) {
    GltfBuilder b;
    const int material = static_cast<int>(b.addMaterial({{"doubleSided", true}}));
    const glm::vec3 centre(0.3f, 0.5f, -0.2f);
    MeshData box = closed ? makeCube(0.5f, centre) : openBottomCube(0.5f, centre);
    box.material = material;
    b.addNode({{"mesh", b.addMesh({makeQuad(4.0f)})}, {"name", "floor"}});
    b.addNode({{"mesh", b.addMesh({box})}, {"name", "other"}});
    Scene scene = loadBuilt(b, "hidden_double_sided");
    const ContactCuts cuts = cutAtContacts(scene, UnwrapOptions{});
    EXPECT_GT(cuts.trianglesCut, 0u);
    // Closed: the footprint, and the box's bottom against the floor.
    EXPECT_EQ(cuts.hiddenPieces, closed ? 2u : 0u) << (closed ? "closed" : "open bottom");
  }
}

}  // namespace
}  // namespace lightbake::test
