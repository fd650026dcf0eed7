// Closest points on the posed model surface (model/scan_fit_internal.h SurfaceMatcher).
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>

#include "core/parallel.h"
#include "model/scan_fit_internal.h"

namespace legtrack::internal {
namespace {

// Nearest vertices whose triangles are tried.
constexpr int kNearestVertices = 8;

// Closest point to p on triangle (a, b, c) as barycentric weights (Ericson, Real-Time Collision
// Detection, 5.1.5).
Eigen::Vector3d ClosestBarycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {1, 0, 0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

}  // namespace

struct SurfaceMatcher::Impl {
  const LegModel* model = nullptr;
  std::vector<Eigen::Vector3d> posed;
  std::vector<Eigen::Vector3d> triangle_normal;
  // Triangles around each vertex (CSR).
  std::vector<int> first, around;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
};

SurfaceMatcher::SurfaceMatcher(const LegModel& model) : impl_(new Impl) {
  impl_->model = &model;
  const int nv = model.num_vertices();
  impl_->posed.resize(nv);
  impl_->triangle_normal.resize(model.num_triangles());
  std::vector<int> count(nv + 1, 0);
  for (const auto& t : model.triangles()) {
    for (int c = 0; c < 3; ++c) ++count[t[c] + 1];
  }
  for (int v = 0; v < nv; ++v) count[v + 1] += count[v];
  impl_->first = count;
  impl_->around.resize(count[nv]);
  std::vector<int> fill(count.begin(), count.end() - 1);
  for (int t = 0; t < model.num_triangles(); ++t) {
    for (int c = 0; c < 3; ++c) impl_->around[fill[model.triangles()[t][c]]++] = t;
  }
  impl_->cloud->resize(nv);
}

SurfaceMatcher::~SurfaceMatcher() { delete impl_; }

void SurfaceMatcher::Update(const LegState& state) {
  Impl& m = *impl_;
  PoseVertices(*m.model, state, m.posed);
  for (size_t t = 0; t < m.triangle_normal.size(); ++t) {
    const MeshTriangle& tri = m.model->triangles()[t];
    const Eigen::Vector3d n = (m.posed[tri[1]] - m.posed[tri[0]]).cross(m.posed[tri[2]] - m.posed[tri[0]]);
    const double norm = n.norm();
    m.triangle_normal[t] = norm > 0.0 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::Zero();
  }
  for (size_t v = 0; v < m.posed.size(); ++v) (*m.cloud)[v].getVector3fMap() = m.posed[v].cast<float>();
  m.tree.setInputCloud(m.cloud);
}

MatchCounts SurfaceMatcher::Match(const PreparedScan& scan, const std::vector<int>& ids, double gate, double cos_max,
                                  int threads, std::vector<SurfaceMatch>* matches) const {
  const Impl& m = *impl_;
  const int n = static_cast<int>(ids.size());
  std::vector<SurfaceMatch> found(n);
  std::vector<char> state(n, 0);  // 0 matched, 1 far, 2 unmatched
  ParallelOptions parallel;
  parallel.num_threads = threads;
  parallel.grain = 256;
  ParallelForRanges(0, n, [&](int64_t begin, int64_t end) {
    std::vector<int> k(kNearestVertices);
    std::vector<float> d2(kNearestVertices);
    for (int64_t i = begin; i < end; ++i) {
      const Eigen::Vector3d& p = scan.points[ids[i]];
      const Eigen::Vector3d& ns = scan.normals[ids[i]];
      const int got = m.tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), kNearestVertices, k, d2);
      double best = gate, nearest = std::numeric_limits<double>::infinity();
      SurfaceMatch& out = found[i];
      out.segment = -1;
      for (int j = 0; j < got; ++j) {
        for (int a = m.first[k[j]]; a < m.first[k[j] + 1]; ++a) {
          const int t = m.around[a];
          const MeshTriangle& tri = m.model->triangles()[t];
          const Eigen::Vector3d w = ClosestBarycentric(p, m.posed[tri[0]], m.posed[tri[1]], m.posed[tri[2]]);
          const Eigen::Vector3d q = w[0] * m.posed[tri[0]] + w[1] * m.posed[tri[1]] + w[2] * m.posed[tri[2]];
          const double dist = (q - p).norm();
          nearest = std::min(nearest, dist);
          if (dist >= best) continue;
          if (std::abs(ns.dot(m.triangle_normal[t])) < cos_max && ns.squaredNorm() > 0.0) continue;
          best = dist;
          const auto& vs = m.model->vertices_in_segment();
          out.segment = tri.segment;
          out.point_in_segment = w[0] * vs[tri[0]] + w[1] * vs[tri[1]] + w[2] * vs[tri[2]];
          out.normal = m.triangle_normal[t];
          out.distance = dist;
        }
      }
      out.scan_index = ids[i];
      if (out.segment < 0) state[i] = nearest >= gate ? 1 : 2;
    }
  }, parallel);
  MatchCounts counts;
  matches->clear();
  for (int i = 0; i < n; ++i) {
    if (state[i] == 0) {
      matches->push_back(found[i]);
    } else if (state[i] == 1) {
      ++counts.far;
    } else {
      ++counts.unmatched;
    }
  }
  return counts;
}

}  // namespace legtrack::internal
