// Forward kinematics and Jacobians of the leg model: finite differences, zero pose, signs,
// mirror symmetry, eq. (3), thread safety and no allocation per call.
#include <atomic>
#include <map>
#include <cstdlib>
#include <new>
#include <random>
#include <thread>

#include <yaml-cpp/yaml.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "model/model_io.h"
#include "tests/jacobian_check.h"
#include "tests/test_util.h"

// The replaced global operator new/delete below use malloc/free on purpose.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// Counts heap allocations of this test binary (for the no-allocation test).
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace legtrack {
namespace {

using ::legtrack::test::ExpectJacobianNear;
using ::legtrack::test::NumericJacobian;

const LegModel& Model() {
  static const LegModel model = GenerateLegModel(AnthropometricMeasures{});
  return model;
}

PoseParameters RandomPose(const LegModel& model, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PoseParameters p;
  p.head<3>() = Eigen::Vector3d(u(rng), u(rng), 0.9 + 0.1 * u(rng));
  p.segment<3>(3) = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.8;
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& l = model.joint_limits()[j];
    p[kNumRootParameters + j] = l.lower + (l.upper - l.lower) * 0.5 * (1.0 + u(rng));
  }
  return p;
}

// Points (vertices or markers) as a function of the parameters.
using PointsFn = std::function<std::vector<Eigen::Vector3d>(const PoseParameters&, const Eigen::VectorXd&)>;

std::vector<int> SampleVertices(const LegModel& model) {
  // A few vertices of every segment that has any.
  std::vector<int> ids;
  std::vector<int> count(model.num_segments(), 0);
  for (int v = 0; v < model.num_vertices(); v += 37) {
    if (count[model.vertex_segment()[v]]++ < 4) ids.push_back(v);
  }
  return ids;
}

std::vector<Eigen::Vector3d> PosedVertices(const LegModel& model, const std::vector<int>& ids,
                                           const PoseParameters& p, const Eigen::VectorXd& shape) {
  LegState state(model);
  UpdateKinematics(model, p, shape, &state);
  std::vector<Eigen::Vector3d> out;
  for (int v : ids) out.push_back(VertexInWorld(model, state, v));
  return out;
}

std::vector<Eigen::Vector3d> PosedMarkers(const LegModel& model, const std::vector<int>& ids,
                                          const PoseParameters& p, const Eigen::VectorXd& shape) {
  LegState state(model);
  UpdateKinematics(model, p, shape, &state);
  std::vector<Eigen::Vector3d> out;
  for (int m : ids) out.push_back(MarkerInWorld(model, state, m));
  return out;
}

Eigen::VectorXd Flatten(const std::vector<Eigen::Vector3d>& points) {
  Eigen::VectorXd out(3 * points.size());
  for (size_t i = 0; i < points.size(); ++i) out.segment<3>(3 * i) = points[i];
  return out;
}

// Numeric 3N x 18 Jacobian by central differences (step 1e-6) of the points at p perturbed by delta:
// for kWorldTwist the root part of delta is a left world twist exp(delta_root^) world_from_pelvis,
// otherwise every parameter is perturbed additively.
Eigen::MatrixXd NumericPoseJacobian(const PointsFn& f, const PoseParameters& p, const Eigen::VectorXd& shape,
                                    RootJacobian root) {
  const auto perturbed = [&](const Eigen::VectorXd& delta) {
    PoseParameters q = p + delta;
    if (root == RootJacobian::kWorldTwist && !delta.head<kNumRootParameters>().isZero(0.0)) {
      LegPose pose = LegPose::FromParameters(p);
      pose.world_from_pelvis = ExpSE3(delta.head<kNumRootParameters>()) * pose.world_from_pelvis;
      q.head<kNumRootParameters>() = pose.ToParameters().head<kNumRootParameters>();
    }
    return Flatten(f(q, shape));
  };
  return NumericJacobian(perturbed, Eigen::VectorXd::Zero(kNumPoseParameters),
                         Eigen::VectorXd::Constant(kNumPoseParameters, 1e-6));
}

Eigen::MatrixXd Stack(const std::vector<PointPoseJacobian>& J) {
  Eigen::MatrixXd out(3 * J.size(), kNumPoseParameters);
  for (size_t i = 0; i < J.size(); ++i) out.middleRows<3>(3 * i) = J[i];
  return out;
}

TEST(Kinematics, VertexJacobiansMatchFiniteDifferencesForBothRootParameterisations) {
  const LegModel& model = Model();
  const std::vector<int> ids = SampleVertices(model);
  std::mt19937 rng(7);
  LegState state(model);
  for (int trial = 0; trial < 5; ++trial) {
    const PoseParameters p = RandomPose(model, rng);
    UpdateKinematics(model, p, &state);
    for (RootJacobian root : {RootJacobian::kWorldTwist, RootJacobian::kStoredParameters}) {
      std::vector<Eigen::Vector3d> points(ids.size());
      std::vector<PointPoseJacobian> J(ids.size());
      LinearizeVertices(model, state, ids, root, points, J);
      const PointsFn f = [&](const PoseParameters& q, const Eigen::VectorXd& s) { return PosedVertices(model, ids, q, s); };
      ExpectJacobianNear(Stack(J), NumericPoseJacobian(f, p, model.reference_shape(), root),
                         "vertices, " + RootJacobianToString(root));
      for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(points[i], VertexInWorld(model, state, ids[i]));
    }
  }
}

TEST(Kinematics, MarkerJacobiansMatchFiniteDifferences) {
  const LegModel& model = Model();
  std::vector<int> ids(model.num_markers());
  for (int m = 0; m < model.num_markers(); ++m) ids[m] = m;
  std::mt19937 rng(11);
  LegState state(model);
  for (int trial = 0; trial < 5; ++trial) {
    const PoseParameters p = RandomPose(model, rng);
    UpdateKinematics(model, p, &state);
    for (RootJacobian root : {RootJacobian::kWorldTwist, RootJacobian::kStoredParameters}) {
      std::vector<PointPoseJacobian> J(ids.size());
      LinearizeMarkers(model, state, ids, root, {}, J);
      const PointsFn f = [&](const PoseParameters& q, const Eigen::VectorXd& s) { return PosedMarkers(model, ids, q, s); };
      ExpectJacobianNear(Stack(J), NumericPoseJacobian(f, p, model.reference_shape(), root),
                         "markers, " + RootJacobianToString(root));
    }
  }
}

TEST(Kinematics, ShapeJacobiansOfVerticesAndMarkersMatchFiniteDifferences) {
  const LegModel& model = Model();
  const std::vector<int> vertex_ids = SampleVertices(model);
  std::vector<int> marker_ids(model.num_markers());
  for (int m = 0; m < model.num_markers(); ++m) marker_ids[m] = m;
  const int k = model.num_shape_parameters();
  ASSERT_EQ(k, 14);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.8, 1.25);
  LegState state(model);
  for (int trial = 0; trial < 4; ++trial) {
    const PoseParameters p = RandomPose(model, rng);
    Eigen::VectorXd shape = model.reference_shape();
    if (trial > 0) {
      for (int i = 0; i < k; ++i) shape[i] *= u(rng);
    }
    UpdateKinematics(model, p, shape, &state);
    for (int pass = 0; pass < 2; ++pass) {
      const std::vector<int>& ids = pass == 0 ? vertex_ids : marker_ids;
      Eigen::MatrixXd J(3 * ids.size(), k);
      if (pass == 0) ShapeJacobianVertices(model, state, ids, J);
      else ShapeJacobianMarkers(model, state, ids, J);
      const auto points = [&](const Eigen::VectorXd& s) {
        return Flatten(pass == 0 ? PosedVertices(model, ids, p, s) : PosedMarkers(model, ids, p, s));
      };
      ExpectJacobianNear(J, NumericJacobian(points, shape, Eigen::VectorXd::Constant(k, 1e-6)),
                         pass == 0 ? "vertex shape" : "marker shape");
    }
  }
}

TEST(Kinematics, ZeroPosePutsJointCentresWhereTheModelFileSays) {
  const LegModel& model = Model();
  const auto dir = ::legtrack::test::TempDir("zero");
  std::filesystem::create_directories(dir);
  WriteLegModel(dir / "m.yaml", model);
  // Read the raw YAML (not through the model reader) and compose the origins.
  const YAML::Node root = YAML::LoadFile((dir / "m.yaml").string());
  std::map<std::string, Eigen::Vector3d> centre;
  centre["pelvis"] = Eigen::Vector3d::Zero();
  LegState state(model);
  LegPose pose;  // identity root, zero angles
  UpdateKinematics(model, pose, &state);
  for (const auto& s : root["segments"]) {
    const std::string name = s["name"].as<std::string>();
    if (!s["parent"]) continue;
    const auto o = s["origin_in_parent"].as<std::vector<double>>();
    centre[name] = centre.at(s["parent"].as<std::string>()) + Eigen::Vector3d(o[0], o[1], o[2]);
    const int k = model.SegmentIndex(name);
    EXPECT_LT((state.world_from_segment(k).translation - centre[name]).norm(), 1e-15) << name;
    EXPECT_LT((state.world_from_segment(k).rotation - Eigen::Matrix3d::Identity()).norm(), 1e-15) << name;
  }
  const double w = root["segments"][0]["scaling"]["length"].as<double>();
  EXPECT_NEAR(centre["thigh_r"].y(), -w / 2, 1e-15);
  EXPECT_NEAR(centre["thigh_l"].y(), w / 2, 1e-15);
}

TEST(Kinematics, PoseMeshIntoGivesThePosedVerticesAndTheModelsTrianglesWithoutReallocating) {
  const LegModel& model = Model();
  LegState state(model);
  LegPose pose = model.StandingPose();
  pose.angles[kKneeAngleR] = 0.7;
  UpdateKinematics(model, pose, &state);
  PoseVertices(model, &state);
  TriMesh mesh;
  PoseMeshInto(model, state, &mesh);
  EXPECT_EQ(mesh.vertices, state.vertices_in_world());
  EXPECT_EQ(mesh.triangles, model.triangles());
  for (const MeshTriangle& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ASSERT_EQ(t.segment, model.vertex_segment()[t[k]]);
  }
  // Another pose into the same mesh: the same buffers, the new positions.
  const Eigen::Vector3d* const vertices = mesh.vertices.data();
  const MeshTriangle* const triangles = mesh.triangles.data();
  pose.angles[kKneeAngleR] = 0.2;
  UpdateKinematics(model, pose, &state);
  PoseVertices(model, &state);
  PoseMeshInto(model, state, &mesh);
  EXPECT_EQ(mesh.vertices.data(), vertices);
  EXPECT_EQ(mesh.triangles.data(), triangles);
  EXPECT_EQ(mesh.vertices, state.vertices_in_world());
  // A mesh holding other triangles gets the model's.
  mesh.triangles.resize(3);
  PoseMeshInto(model, state, &mesh);
  EXPECT_EQ(mesh.triangles, model.triangles());
}

TEST(Kinematics, StandingPosePutsTheSolesOnTheFloor) {
  const LegModel& model = Model();
  LegState state(model);
  UpdateKinematics(model, model.StandingPose(), &state);
  PoseVertices(model, &state);
  double min_z = 1e9;
  for (const auto& p : state.vertices_in_world()) min_z = std::min(min_z, p.z());
  EXPECT_NEAR(min_z, 0.0, 2e-3);
  const double pelvis_top = [&] {
    double z = -1e9;
    for (int v = 0; v < model.num_vertices(); ++v) z = std::max(z, state.vertices_in_world()[v].z());
    return z;
  }();
  EXPECT_GT(pelvis_top, 1.0);
  EXPECT_LT(pelvis_top, 1.3);
}

TEST(Kinematics, ChainEqualsTheProductOfExponentialsOfEquation3) {
  // world_from_segment = exp(xi^) prod_j exp(theta_j xi_j^) pelvis_from_segment(0), with the
  // zero-pose twists of LegModel::JointTwistZero, in chain order.
  const LegModel& model = Model();
  std::mt19937 rng(5);
  LegState state(model);
  const PoseParameters p = RandomPose(model, rng);
  UpdateKinematics(model, p, &state);
  const Rigid3d world_from_pelvis = LegPose::FromParameters(p).world_from_pelvis;
  for (int k = 1; k < model.num_segments(); ++k) {
    const auto& d = model.segment_data(k);
    Rigid3d chain = world_from_pelvis;
    for (int c = 0; c < d.num_chain_joints; ++c) {
      const int j = d.chain_joints[c];
      chain = chain * ExpSE3(p[kNumRootParameters + j] * model.JointTwistZero(j));
    }
    chain = chain * model.pelvis_from_segment_zero(k);
    EXPECT_LT((chain.rotation - state.world_from_segment(k).rotation).norm(), 1e-12) << model.segment_name(k);
    EXPECT_LT((chain.translation - state.world_from_segment(k).translation).norm(), 1e-12) << model.segment_name(k);
  }
}

Eigen::Vector3d SegmentCentroid(const LegModel& model, const LegState& state, const std::string& segment) {
  const int k = model.SegmentIndex(segment);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int v = 0; v < model.num_vertices(); ++v) {
    if (model.vertex_segment()[v] == k) {
      sum += VertexInWorld(model, state, v);
      ++n;
    }
  }
  return sum / n;
}

TEST(Kinematics, AnatomicalSignsHoldOnBothSides) {
  const LegModel& model = Model();
  LegState zero(model), moved(model);
  UpdateKinematics(model, model.StandingPose(), &zero);
  for (const bool left : {false, true}) {
    const std::string side = left ? "_l" : "_r";
    const int j0 = left ? kHipFlexionL : kHipFlexionR;
    const double medial = left ? -1.0 : 1.0;  // +y is medial for the right leg
    auto with = [&](int joint, double angle) {
      LegPose pose = model.StandingPose();
      pose.angles[joint] = angle;
      UpdateKinematics(model, pose, &moved);
    };
    const int shank = model.SegmentIndex("shank" + side);
    // Hip flexion moves the knee forward.
    with(j0 + 0, 0.5);
    EXPECT_GT(moved.world_from_segment(shank).translation.x(), zero.world_from_segment(shank).translation.x() + 0.1) << side;
    // Hip adduction moves the knee toward the midline.
    with(j0 + 1, 0.3);
    EXPECT_GT(medial * (moved.world_from_segment(shank).translation.y() - zero.world_from_segment(shank).translation.y()), 0.05) << side;
    // Internal hip rotation turns the toes medially.
    with(j0 + 2, 0.4);
    const int toe = model.MarkerIndex(std::string(left ? "L" : "R") + "TOE");
    EXPECT_GT(medial * (MarkerInWorld(model, moved, toe).y() - MarkerInWorld(model, zero, toe).y()), 0.03) << side;
    // Knee flexion moves the foot backward.
    with(j0 + 3, 0.8);
    EXPECT_LT(SegmentCentroid(model, moved, "foot" + side).x(), SegmentCentroid(model, zero, "foot" + side).x() - 0.1) << side;
    // Ankle dorsiflexion lifts the toes.
    with(j0 + 4, 0.3);
    EXPECT_GT(MarkerInWorld(model, moved, toe).z(), MarkerInWorld(model, zero, toe).z() + 0.02) << side;
    // Subtalar inversion turns the sole toward the midline.
    with(j0 + 5, 0.4);
    const int foot = model.SegmentIndex("foot" + side);
    const Eigen::Vector3d sole_normal = moved.world_from_segment(foot).rotation * -Eigen::Vector3d::UnitZ();
    EXPECT_GT(medial * sole_normal.y(), 0.1) << side;
  }
}

TEST(Kinematics, MirroredPoseGivesMirroredPoints) {
  const LegModel& model = Model();
  const Eigen::Matrix3d M = Eigen::Vector3d(1, -1, 1).asDiagonal();
  std::mt19937 rng(13);
  LegState a(model), b(model);
  for (int trial = 0; trial < 3; ++trial) {
    const LegPose pose = LegPose::FromParameters(RandomPose(model, rng));
    UpdateKinematics(model, pose, &a);
    UpdateKinematics(model, MirrorPose(pose), &b);
    for (int m = 0; m < model.num_markers(); ++m) {
      std::string mirror_name = model.marker(m).name;
      mirror_name[0] = mirror_name[0] == 'R' ? 'L' : 'R';
      const int mm = model.MarkerIndex(mirror_name);
      ASSERT_GE(mm, 0);
      EXPECT_LT((M * MarkerInWorld(model, a, m) - MarkerInWorld(model, b, mm)).norm(), 1e-12) << mirror_name;
    }
    // The vertex sets coincide: every mirrored vertex has a vertex of the mirrored pose on it.
    PoseVertices(model, &a);
    PoseVertices(model, &b);
    int misses = 0;
    for (int v = 0; v < model.num_vertices(); ++v) {
      const Eigen::Vector3d target = M * a.vertices_in_world()[v];
      double best = 1e9;
      for (const auto& q : b.vertices_in_world()) best = std::min(best, (q - target).squaredNorm());
      if (best > 1e-20) ++misses;
    }
    EXPECT_EQ(misses, 0);
  }
}

TEST(Kinematics, SeveralThreadsPosingOneModelGiveIdenticalResults) {
  const LegModel& model = Model();
  std::mt19937 rng(17);
  std::vector<PoseParameters> poses;
  for (int i = 0; i < 20; ++i) poses.push_back(RandomPose(model, rng));
  std::vector<int> ids(model.num_vertices());
  for (int v = 0; v < model.num_vertices(); ++v) ids[v] = v;
  auto run = [&](std::vector<double>* checksum) {
    LegState state(model);
    std::vector<Eigen::Vector3d> points(ids.size());
    std::vector<PointPoseJacobian> J(ids.size());
    for (const auto& p : poses) {
      UpdateKinematics(model, p, &state);
      LinearizeVertices(model, state, ids, RootJacobian::kWorldTwist, points, J);
      double s = 0;
      for (size_t i = 0; i < ids.size(); ++i) s += points[i].sum() + J[i].sum();
      checksum->push_back(s);
    }
  };
  std::vector<double> reference;
  run(&reference);
  std::vector<std::vector<double>> results(4);
  std::vector<std::thread> threads;
  for (auto& r : results) threads.emplace_back(run, &r);
  for (auto& t : threads) t.join();
  for (const auto& r : results) EXPECT_EQ(r, reference);
}

TEST(Kinematics, PosingAndLinearisingDoNotAllocate) {
  const LegModel& model = Model();
  std::mt19937 rng(19);
  const PoseParameters p = RandomPose(model, rng);
  Eigen::VectorXd shape = model.reference_shape() * 1.05;
  std::vector<int> ids(model.num_vertices());
  for (int v = 0; v < model.num_vertices(); ++v) ids[v] = v;
  LegState state(model);
  std::vector<Eigen::Vector3d> points(ids.size());
  std::vector<PointPoseJacobian> J(ids.size());
  Eigen::MatrixXd J_shape(3 * 10, model.num_shape_parameters());
  const std::span<const int> some(ids.data(), 10);
  const long before = g_allocations.load();
  UpdateKinematics(model, p, shape, &state);
  UpdateKinematics(model, LegPose::FromParameters(p), &state);
  PoseVertices(model, &state);
  LinearizeVertices(model, state, ids, RootJacobian::kWorldTwist, points, J);
  LinearizeVertices(model, state, ids, RootJacobian::kStoredParameters, points, J);
  ShapeJacobianVertices(model, state, some, J_shape);
  EXPECT_EQ(g_allocations.load(), before);
}

TEST(Kinematics, RootJacobianNamesRoundTrip) {
  for (RootJacobian r : {RootJacobian::kWorldTwist, RootJacobian::kStoredParameters}) {
    EXPECT_EQ(StringToRootJacobian(RootJacobianToString(r)), r);
  }
  EXPECT_THROW(StringToRootJacobian("euler"), InputError);
}

}  // namespace
}  // namespace legtrack
