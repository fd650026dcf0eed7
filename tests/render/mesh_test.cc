#include "render/mesh.h"

#include <gtest/gtest.h>

#include <algorithm>

#include <Eigen/Geometry>

#include <cmath>

namespace legtrack {
namespace {

// Signed volume by the divergence theorem: positive for an outward-oriented closed mesh.
double SignedVolume(const TriMesh& mesh) {
  double v = 0.0;
  for (const MeshTriangle& t : mesh.triangles) {
    v += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]])) / 6.0;
  }
  return v;
}

// Every triangle's normal points away from `inside` (true for convex meshes around it).
bool AllOutward(const TriMesh& mesh, const Eigen::Vector3d& inside) {
  for (const MeshTriangle& t : mesh.triangles) {
    const Eigen::Vector3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    if ((b - a).cross(c - a).dot((a + b + c) / 3.0 - inside) <= 0.0) return false;
  }
  return true;
}

TEST(RenderMesh, IcosphereIsOutwardWithTheDocumentedCount) {
  const Eigen::Vector3d c(1, 2, 3);
  for (int s = 0; s <= 4; ++s) {
    const TriMesh m = MakeIcosphere(c, 0.5, s);
    EXPECT_EQ(m.triangles.size(), 20u * (1u << (2 * s)));
    EXPECT_TRUE(AllOutward(m, c));
    for (const Eigen::Vector3d& v : m.vertices) EXPECT_NEAR((v - c).norm(), 0.5, 1e-12);
  }
  EXPECT_NEAR(SignedVolume(MakeIcosphere(c, 0.5, 5)), 4.0 / 3.0 * M_PI * 0.125, 2e-3 * 0.52);
}

TEST(RenderMesh, BoxAndCapsuleAreOutward) {
  const TriMesh box = MakeBox(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(AllOutward(box, Eigen::Vector3d(0.5, 1, 1.5)));
  EXPECT_NEAR(SignedVolume(box), 6.0, 1e-12);
  const TriMesh capsule = MakeCapsule(Eigen::Vector3d(0, 0, 0), 0.1, 0.4, 32, 8, 4);
  EXPECT_EQ(capsule.triangles.size(), 2u * 32 * (2 * 8 + 4 - 1));
  EXPECT_TRUE(AllOutward(capsule, Eigen::Vector3d(0, 0, 0.2)));
  const double exact = M_PI * 0.01 * 0.4 + 4.0 / 3.0 * M_PI * 0.001;
  EXPECT_NEAR(SignedVolume(capsule), exact, 0.03 * exact);
}

TEST(RenderMesh, VertexNormalsOfASphereAreRadial) {
  const TriMesh m = MakeIcosphere(Eigen::Vector3d(0, 0, 1), 2.0, 3);
  std::vector<Eigen::Vector3d> normals;
  ComputeVertexNormals(m.vertices, m.triangles, &normals);
  ASSERT_EQ(normals.size(), m.vertices.size());
  for (size_t i = 0; i < normals.size(); ++i) {
    EXPECT_GT(normals[i].dot((m.vertices[i] - Eigen::Vector3d(0, 0, 1)).normalized()), 0.999);
  }
}

TEST(RenderMesh, AppendShiftsIndicesAndKeepsSegments) {
  TriMesh a = MakeBox(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  a.Append(MakeBox(Eigen::Vector3d::Ones(), 2 * Eigen::Vector3d::Ones()), 4);
  ASSERT_EQ(a.triangles.size(), 24u);
  EXPECT_EQ(a.triangles[0].segment, 0);
  EXPECT_EQ(a.triangles[12].segment, 4);
  EXPECT_EQ(std::ranges::min(a.triangles[12].vertices), 8);
  // Without a segment, the appended triangles keep theirs.
  TriMesh b;
  b.Append(a);
  EXPECT_EQ(b, a);
  b.Append(a);
  EXPECT_EQ(b.triangles[36].segment, 4);
  EXPECT_EQ(b.triangles[36][0], a.triangles[12][0] + 16);
}

}  // namespace
}  // namespace legtrack
