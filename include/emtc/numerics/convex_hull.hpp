// emtc: the convex hull of a point set, as facet planes.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <random>
#include <unordered_map>
#include <utility>
#include <vector>

namespace emtc {

/// Facets n . p <= d (n unit length) of the convex hull of `points`, duplicate planes merged.
/// Empty when the points do not span three dimensions (all in a plane or on a line).
/// Incremental hull (Clarkson-Shor style, visible facets replaced by a cone to the new point);
/// points within `tolerance` of a facet count as inside, which keeps grids (many coplanar
/// points) stable.
inline std::vector<Eigen::Vector4d> convexHullPlanes(const std::vector<Eigen::Vector3d>& points) {
  std::vector<Eigen::Vector4d> planes;
  const std::size_t n = points.size();
  if (n < 4) return planes;
  Eigen::AlignedBox3d box;
  for (const auto& p : points) box.extend(p);
  const double scale = std::max(box.diagonal().norm(), 1e-300);
  const double tol = 1e-9 * scale;

  // Initial tetrahedron: two extreme points, the farthest from their line, the farthest from
  // their plane.
  std::size_t a = 0, b = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (points[i].x() < points[a].x()) a = i;
    if (points[i].x() > points[b].x()) b = i;
  }
  if ((points[b] - points[a]).norm() <= tol) {
    for (std::size_t i = 0; i < n; ++i)
      if ((points[i] - points[a]).norm() > (points[b] - points[a]).norm()) b = i;
  }
  const Eigen::Vector3d ab = (points[b] - points[a]).normalized();
  std::size_t c = a;
  double best = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = ab.cross(points[i] - points[a]).norm();
    if (d > best) best = d, c = i;
  }
  if (best <= tol) return planes;
  const Eigen::Vector3d nabc = (points[b] - points[a]).cross(points[c] - points[a]).normalized();
  std::size_t d4 = a;
  best = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = std::abs(nabc.dot(points[i] - points[a]));
    if (d > best) best = d, d4 = i;
  }
  if (best <= tol) return planes;

  struct Facet {
    std::size_t v[3];
    Eigen::Vector3d normal;
    double offset;
    bool alive;
  };
  std::vector<Facet> facets;
  std::map<std::pair<std::size_t, std::size_t>, std::size_t> edge_owner;  // directed edge -> facet
  const Eigen::Vector3d inner = (points[a] + points[b] + points[c] + points[d4]) / 4;
  auto add = [&](std::size_t i, std::size_t j, std::size_t k) {
    Eigen::Vector3d nrm = (points[j] - points[i]).cross(points[k] - points[i]);
    if (nrm.dot(points[i] - inner) < 0) {
      std::swap(j, k);
      nrm = -nrm;
    }
    nrm.normalize();
    facets.push_back({{i, j, k}, nrm, nrm.dot(points[i]), true});
    const std::size_t f = facets.size() - 1;
    edge_owner[{i, j}] = f;
    edge_owner[{j, k}] = f;
    edge_owner[{k, i}] = f;
  };
  add(a, b, c);
  add(a, b, d4);
  add(a, c, d4);
  add(b, c, d4);

  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 rng(12345);  // fixed: the same table gives the same hull
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::size_t> visible, live{0, 1, 2, 3};
  std::size_t last_hit = 0;
  for (std::size_t idx : order) {
    const Eigen::Vector3d& p = points[idx];
    visible.clear();
    // Most stations are inside: test the facet that last saw a point first, then all.
    if (!(facets[last_hit].alive && facets[last_hit].normal.dot(p) - facets[last_hit].offset > tol)) {
      bool outside = false;
      for (std::size_t f : live) {
        if (facets[f].normal.dot(p) - facets[f].offset > tol) {
          outside = true;
          break;
        }
      }
      if (!outside) continue;
    }
    for (std::size_t f : live) {
      if (facets[f].normal.dot(p) - facets[f].offset > tol) visible.push_back(f);
    }
    last_hit = visible.front();
    std::vector<std::pair<std::size_t, std::size_t>> horizon;
    for (std::size_t f : visible) facets[f].alive = false;
    for (std::size_t f : visible) {
      for (int e = 0; e < 3; ++e) {
        const std::size_t u = facets[f].v[e], v = facets[f].v[(e + 1) % 3];
        const auto twin = edge_owner.find({v, u});
        if (twin != edge_owner.end() && facets[twin->second].alive) horizon.emplace_back(u, v);
      }
    }
    for (std::size_t f : visible) {
      for (int e = 0; e < 3; ++e) edge_owner.erase({facets[f].v[e], facets[f].v[(e + 1) % 3]});
    }
    for (const auto& [u, v] : horizon) {
      Eigen::Vector3d nrm = (points[v] - points[u]).cross(p - points[u]);
      if (nrm.norm() <= tol * tol) continue;
      nrm.normalize();
      facets.push_back({{u, v, idx}, nrm, nrm.dot(points[u]), true});
      const std::size_t f = facets.size() - 1;
      edge_owner[{u, v}] = f;
      edge_owner[{v, idx}] = f;
      edge_owner[{idx, u}] = f;
    }
    live.clear();
    for (std::size_t f = 0; f < facets.size(); ++f)
      if (facets[f].alive) live.push_back(f);
  }
  for (const Facet& f : facets) {
    if (!f.alive) continue;
    bool dup = false;
    for (const auto& q : planes) {
      if ((q.head<3>() - f.normal).norm() < 1e-9 && std::abs(q[3] - f.offset) <= tol) dup = true;
    }
    if (!dup) planes.emplace_back(f.normal.x(), f.normal.y(), f.normal.z(), f.offset);
  }
  return planes;
}

/// Hulls already made, by their points bit for bit: cross-validation fits every candidate to the
/// same folds, and each fit's calibrated volume needs the hull of its stations, the same for all
/// of them (4% of a 1277-station `--model auto` when each fit made its own). Thread-safe; a new
/// hull is made outside the lock, so two threads asking for the same one at once both make it
/// (the same planes).
class HullCache {
 public:
  /// convexHullPlanes(points), made once per distinct point set.
  std::vector<Eigen::Vector4d> planes(const std::vector<Eigen::Vector3d>& points) {
    const std::uint64_t key = fingerprint(points);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const auto range = hulls_.equal_range(key);
      for (auto it = range.first; it != range.second; ++it)
        if (it->second.points == points) return it->second.planes;
    }
    Entry e{points, convexHullPlanes(points)};
    std::vector<Eigen::Vector4d> out = e.planes;
    std::lock_guard<std::mutex> lock(mutex_);
    const auto range = hulls_.equal_range(key);
    for (auto it = range.first; it != range.second; ++it)
      if (it->second.points == points) return out;  // another thread made it meanwhile
    hulls_.emplace(key, std::move(e));
    return out;
  }

  /// Distinct point sets held.
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return hulls_.size();
  }

 private:
  struct Entry {
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector4d> planes;
  };

  /// FNV-1a over the coordinates' bits and the count (equal points: equal keys; a collision only
  /// costs the comparison of the points).
  static std::uint64_t fingerprint(const std::vector<Eigen::Vector3d>& points) {
    std::uint64_t h = 1469598103934665603ull;
    for (const auto& p : points)
      for (int a = 0; a < 3; ++a) {
        std::uint64_t bits;
        std::memcpy(&bits, &p[a], sizeof bits);
        h = (h ^ bits) * 1099511628211ull;
      }
    return h ^ std::uint64_t(points.size());
  }

  mutable std::mutex mutex_;
  std::unordered_multimap<std::uint64_t, Entry> hulls_;
};

}  // namespace emtc
