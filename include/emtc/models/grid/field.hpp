// emtc: trilinear interpolation of correction values on a regular lattice (the CAVE library's
// look-up table, Ghazisaedy et al.), in coordinates normalised to the calibration box.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

#include "emtc/core/error.hpp"

namespace emtc {

/// A regular lattice of nodes[0] x nodes[1] x nodes[2] nodes spanning the normalised box
/// [-1, 1]^3; each node holds the six error values (dx, dy, dz, r0, r1, r2). Node (i, j, k) is
/// row i + nx (j + ny k). Outside the lattice the value of the nearest boundary point is used.
template <typename Scalar>
class GridField {
 public:
  using Values = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;

  GridField() = default;
  GridField(const std::array<int, 3>& nodes, const Values& values) : nodes_(nodes), values_(values) {
    for (int a = 0; a < 3; ++a) {
      if (nodes_[std::size_t(a)] < 2) throw InputError("grid: every axis needs at least 2 nodes");
    }
    if (values_.rows() != long(nodeCount(nodes_))) {
      throw InputError("grid: " + std::to_string(nodeCount(nodes_)) + " nodes need as many value rows, got " +
                       std::to_string(values_.rows()));
    }
  }

  static std::size_t nodeCount(const std::array<int, 3>& n) { return std::size_t(n[0]) * std::size_t(n[1]) * std::size_t(n[2]); }
  const std::array<int, 3>& nodes() const { return nodes_; }
  const Values& values() const { return values_; }
  int index(int i, int j, int k) const { return i + nodes_[0] * (j + nodes_[1] * k); }
  /// Normalised coordinate of node index i along axis a.
  Scalar nodeCoordinate(int a, int i) const { return Scalar(-1) + Scalar(2) * Scalar(i) / Scalar(nodes_[std::size_t(a)] - 1); }

  /// The 8 nodes around u and their trilinear weights (clamped to the lattice). No heap use.
  void stencil(const Vector3& u, int* node, Scalar* weight) const {
    int i0[3];
    Scalar f[3];
    for (int a = 0; a < 3; ++a) {
      const int n = nodes_[std::size_t(a)];
      Scalar t = (u[a] + Scalar(1)) * Scalar(0.5) * Scalar(n - 1);
      t = t < Scalar(0) ? Scalar(0) : (t > Scalar(n - 1) ? Scalar(n - 1) : t);
      int i = int(t);
      if (i > n - 2) i = n - 2;
      i0[a] = i;
      f[a] = t - Scalar(i);
    }
    int c = 0;
    for (int dk = 0; dk < 2; ++dk)
      for (int dj = 0; dj < 2; ++dj)
        for (int di = 0; di < 2; ++di, ++c) {
          node[c] = index(i0[0] + di, i0[1] + dj, i0[2] + dk);
          weight[c] = (di ? f[0] : 1 - f[0]) * (dj ? f[1] : 1 - f[1]) * (dk ? f[2] : 1 - f[2]);
        }
  }

  /// Adds the interpolated six values at normalised point u to e[0..6).
  void addTo(const Vector3& u, Scalar* e) const {
    int node[8];
    Scalar w[8];
    stencil(u, node, w);
    for (int c = 0; c < 8; ++c) {
      const Scalar* v = values_.data() + 6 * long(node[c]);
      for (int o = 0; o < 6; ++o) e[o] += w[c] * v[o];
    }
  }

  template <typename Other>
  GridField<Other> cast() const { return GridField<Other>(nodes_, values_.template cast<Other>()); }

 private:
  std::array<int, 3> nodes_{{2, 2, 2}};
  Values values_ = Values::Zero(8, 6);
};

}  // namespace emtc
