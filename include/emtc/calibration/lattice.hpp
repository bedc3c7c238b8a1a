// emtc: a calibration's compiled form: its six error values (dx, dy, dz, r0, r1, r2) tabulated
// on a regular lattice over the calibrated volume plus a margin, interpolated tricubically
// (Catmull-Rom, per axis), so that a model whose exact evaluation grows with its stations or
// centres (RBF, look-up, Gaussian process, ensemble) corrects in O(1), about as fast as the
// order-3 polynomial. compile.hpp builds it and measures how far it is from the exact model.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <cstring>
#include <string>
#include <vector>

#include "emtc/calibration/batch.hpp"
#include "emtc/core/error.hpp"

namespace emtc {
namespace detail {

/// Catmull-Rom weights of the 4 stencil nodes at fraction f of a cell: interpolates the nodes,
/// exact for quadratics, C1 across cells.
/// T: Scalar, or a vector of Scalar lanes (one fraction per lane).
template <typename Scalar, typename T>
inline void catmullRomWeights(const T& f, T (&w)[4]) {
  const T f2 = f * f, f3 = f2 * f;
  w[0] = Scalar(0.5) * (-f3 + Scalar(2) * f2 - f);
  w[1] = Scalar(0.5) * (Scalar(3) * f3 - Scalar(5) * f2 + Scalar(2));
  w[2] = Scalar(0.5) * (Scalar(-3) * f3 + Scalar(4) * f2 + f);
  w[3] = Scalar(0.5) * (f3 - f2);
}

/// The 64-node sum. Nodes hold their six values unpadded, so a row of 4 nodes along x is 24
/// contiguous scalars: each row is summed as it is, weighted along y (one product per vector of
/// lanes), the rows of a z layer added, the layers weighted along z, and only then the x weights
/// applied, once, to the 24 sums (fewer loads and products than node by node; w[n][a] is node n's
/// weight along axis a).
template <typename Scalar>
#if EMTC_VECTOR_EXTENSIONS
__attribute__((always_inline))
#endif
inline void tricubicSumBody(const Scalar* base, long nx, long nxy, const Scalar (&w)[4][4], Scalar* e) {
  using V = typename Lanes<Scalar>::type;
  constexpr int L = Lanes<Scalar>::size, M = 24 / L;
  V acc[M];
#pragma GCC unroll 4
  for (int k = 0; k < 4; ++k) {
    // (A fresh sum per layer: four short chains of additions instead of one long.)
    V layer[M];
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) {
      const Scalar* v = base + 6 * (nx * j + nxy * k);
      const Scalar wj = w[j][1];
#pragma GCC unroll 24
      for (int m = 0; m < M; ++m) {
        V r;  // (memcpy: an unaligned load, no aliasing question)
        std::memcpy(&r, v + m * L, sizeof r);
        layer[m] = j == 0 ? r * wj : layer[m] + r * wj;
      }
    }
    const Scalar wk = w[k][2];
#pragma GCC unroll 24
    for (int m = 0; m < M; ++m) acc[m] = k == 0 ? layer[m] * wk : acc[m] + layer[m] * wk;
  }
  Scalar row[24];  // the y-z weighted sum of each of a row's 24 values
#pragma GCC unroll 24
  for (int m = 0; m < M; ++m) std::memcpy(row + m * L, &acc[m], sizeof acc[m]);
  for (int o = 0; o < 6; ++o) e[o] = row[o] * w[0][0] + row[6 + o] * w[1][0] + row[12 + o] * w[2][0] + row[18 + o] * w[3][0];
}

template <typename Scalar>
void tricubicSumDefault(const Scalar* base, long nx, long nxy, const Scalar (&w)[4][4], Scalar* e) {
  tricubicSumBody(base, nx, nxy, w, e);
}

#if EMTC_AVX2_DISPATCH
template <typename Scalar>
__attribute__((target("avx2,fma"))) void tricubicSumAvx2(const Scalar* base, long nx, long nxy, const Scalar (&w)[4][4], Scalar* e) {
  tricubicSumBody(base, nx, nxy, w, e);
}
#endif

}  // namespace detail

/// How far a compiled form is from the exact model, measured over a check set when it was built.
/// Lengths in the calibration's unit, rotations in radians (norm of the rotation-part difference).
struct CompiledDeviation {
  double max_position = 0;  ///< largest |position error, compiled - exact| over the check set
  double max_rotation = 0;  ///< largest |rotation error values, compiled - exact|, rad
  double position_tolerance = std::numeric_limits<double>::infinity();  ///< what it had to meet
  double rotation_tolerance = std::numeric_limits<double>::infinity();
  long check_points = 0;  ///< how many points it was checked at
};

/// Nodes at u = lower + (n - 1) h_a, n = 0 .. cells_a + 2 along axis a (one node beyond each end
/// so that every cell has its full 4-node stencil); u in the normalised coordinates of the
/// calibration. Node (i, j, k) is row i + nx (j + ny k) of the values. No heap use per call.
template <typename Scalar>
class TricubicLattice {
 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Values = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;

  TricubicLattice() = default;
  /// Throws InputError when the shape and the values disagree, or a value is not finite or is
  /// beyond 1e100.
  TricubicLattice(const Vector3& lower, const Vector3& upper, const std::array<int, 3>& cells, Values values, CompiledDeviation deviation)
      : upper_(upper), cells_(cells), deviation_(deviation) {
    for (int a = 0; a < 3; ++a) {
      lower_[a] = lower[a];
      if (cells_[std::size_t(a)] < 1 || cells_[std::size_t(a)] > 4096) throw InputError("compiled: cells must be 1..4096 per axis");
      if (!(upper_[a] > lower_[a]) || !std::isfinite(double(lower_[a])) || !std::isfinite(double(upper_[a]))) {
        throw InputError("compiled: lower must be below upper on every axis, both finite");
      }
      nodes_[std::size_t(a)] = cells_[std::size_t(a)] + 3;
      step_[a] = (upper_[a] - lower_[a]) / Scalar(cells_[std::size_t(a)]);
      inverse_step_[a] = Scalar(1) / step_[a];
      last_cell_[a] = cells_[std::size_t(a)] - 1;
    }
    if (values.rows() != long(nodeCount(cells_))) {
      throw InputError("compiled: " + std::to_string(nodeCount(cells_)) + " nodes need as many value rows, got " +
                       std::to_string(values.rows()));
    }
    // (Bounded, so that no sum of 64 weighted values overflows: a corrected pose stays finite.)
    if (!values.allFinite() || !(values.cwiseAbs().maxCoeff() <= Scalar(1e100))) {
      throw InputError("compiled: every value must be finite and at most 1e100 in magnitude");
    }
    node_values_.assign(values.data(), values.data() + values.size());
  }

  static std::size_t nodeCount(const std::array<int, 3>& cells) {
    return std::size_t(cells[0] + 3) * std::size_t(cells[1] + 3) * std::size_t(cells[2] + 3);
  }

  Vector3 lower() const { return lowerPoint(); }
  const Vector3& upper() const { return upper_; }
  const std::array<int, 3>& cells() const { return cells_; }
  /// The node values, one row per node (a copy).
  Values values() const { return Eigen::Map<const Values>(node_values_.data(), long(node_values_.size() / 6), 6); }
  const CompiledDeviation& deviation() const { return deviation_; }

  /// The normalised point of node (i, j, k).
  Vector3 nodePoint(int i, int j, int k) const {
    return lowerPoint() + Vector3(Scalar(i - 1) * step_[0], Scalar(j - 1) * step_[1], Scalar(k - 1) * step_[2]);
  }

  /// u inside the lattice's box (false for NaN): only there is the compiled form used.
  bool covers(const Vector3& u) const { return (u.array() >= lowerPoint().array()).all() && (u.array() <= upper_.array()).all(); }

  /// Sets e[0..6) to the interpolated error values at u, which covers() must accept.
  void evaluate(const Vector3& u, Scalar* e) const {
    Scalar w[4][4];
    long nx, nxy;
    const Scalar* base = stencil(u, w, &nx, &nxy);
#if EMTC_AVX2_DISPATCH
    if (detail::cpuHasAvx2Fma()) return detail::tricubicSumAvx2(base, nx, nxy, w, e);
#endif
    detail::tricubicSumDefault(base, nx, nxy, w, e);
  }

  /// The 4 x 4 x 4 stencil of u (which covers() must accept): w[n][a], the weight of its node n
  /// along axis a, its first node's values, and the strides of j and k in nodes. The three axes
  /// in the lanes of one vector (the fourth: lower, step 0, so cell 0).
#if EMTC_VECTOR_EXTENSIONS
  __attribute__((always_inline))
#endif
  inline const Scalar* stencil(const Vector3& u, Scalar (&w)[4][4], long* nx, long* nxy) const {
    long first[3];
#if EMTC_VECTOR_EXTENSIONS
    typedef Scalar V4 __attribute__((vector_size(4 * sizeof(Scalar))));
    typedef int I4 __attribute__((vector_size(16)));
    V4 lo, inverse_step;
    I4 last;
    std::memcpy(&lo, lower_, sizeof lo);
    std::memcpy(&inverse_step, inverse_step_, sizeof inverse_step);
    std::memcpy(&last, last_cell_, sizeof last);
    const V4 p = {u[0], u[1], u[2], lower_[3]};
    const V4 t = (p - lo) * inverse_step;  // >= 0: covers() holds
    I4 c = __builtin_convertvector(t, I4);  // truncation, as int(t)
    c += (c > last) & (last - c);           // the last cell takes the upper face
    V4 wv[4];
    detail::catmullRomWeights<Scalar>(V4(t - __builtin_convertvector(c, V4)), wv);
    for (int n = 0; n < 4; ++n) std::memcpy(w[n], &wv[n], sizeof wv[n]);
    for (int a = 0; a < 3; ++a) first[a] = c[a];  // stencil nodes c .. c + 3
#else
    for (int a = 0; a < 3; ++a) {
      const Scalar t = (u[a] - lower_[a]) * inverse_step_[a];
      int c = int(t);
      if (c > last_cell_[a]) c = last_cell_[a];
      Scalar wa[4];
      detail::catmullRomWeights<Scalar>(Scalar(t - Scalar(c)), wa);
      for (int n = 0; n < 4; ++n) w[n][a] = wa[n];
      first[a] = c;  // stencil nodes c .. c + 3
    }
#endif
    *nx = nodes_[0];
    *nxy = long(nodes_[0]) * nodes_[1];
    return node_values_.data() + 6 * (first[0] + *nx * first[1] + *nxy * first[2]);
  }

  template <typename Other>
  TricubicLattice<Other> cast() const {
    return TricubicLattice<Other>(lower().template cast<Other>(), upper_.template cast<Other>(), cells_, values().template cast<Other>(),
                                  deviation_);
  }

 private:
  Eigen::Map<const Vector3> lowerPoint() const { return Eigen::Map<const Vector3>(lower_); }

  // The stencil's per-axis constants as four lanes, the fourth a dummy axis (step 0: cell 0).
  Scalar lower_[4] = {Scalar(-1), Scalar(-1), Scalar(-1), Scalar(-1)};
  Scalar inverse_step_[4] = {Scalar(0.5), Scalar(0.5), Scalar(0.5), Scalar(0)};
  int last_cell_[4] = {0, 0, 0, 0};
  Vector3 upper_ = Vector3::Ones();
  std::array<int, 3> cells_{{1, 1, 1}};
  std::array<int, 3> nodes_{{4, 4, 4}};
  Vector3 step_ = Vector3::Constant(Scalar(2));
  std::vector<Scalar> node_values_ = std::vector<Scalar>(6 * 64, Scalar(0));  ///< six a node, row i + nx (j + ny k)
  CompiledDeviation deviation_;
};

namespace detail {

/// A single-reading kernel for a compiled calibration (no exact members): the whole correction.
template <typename Scalar>
using CompiledPoseKernel = bool (*)(const TricubicLattice<Scalar>& lattice, const Eigen::Matrix<Scalar, 3, 1>& center,
                                    const Eigen::Matrix<Scalar, 3, 1>& inverse_half_extent, RotationMode rotation,
                                    const Pose<Scalar>& in, Pose<Scalar>& out);

#if EMTC_AVX2_DISPATCH
/// A whole correction of one reading by a compiled form alone: normalisation, stencil, the
/// 64-node sum (the same call errorAt makes), then applySmallError, all with FMA. Returns false
/// where the generic code decides: a reading the lattice does not cover, and applySmallError's cases.
template <typename Scalar>
__attribute__((target("avx2,fma"))) bool compiledPoseAvx2(const TricubicLattice<Scalar>& lattice, const Eigen::Matrix<Scalar, 3, 1>& center,
                                                         const Eigen::Matrix<Scalar, 3, 1>& inverse_half_extent, RotationMode rotation,
                                                         const Pose<Scalar>& in, Pose<Scalar>& out) {
  if (rotation == RotationMode::Euler) return false;
  // (As errorAt normalises: a product by the inverse half extent.)
  const Eigen::Matrix<Scalar, 3, 1> u = (in.position - center).cwiseProduct(inverse_half_extent);
  if (!lattice.covers(u)) return false;
  Scalar w[4][4];
  long nx, nxy;
  const Scalar* base = lattice.stencil(u, w, &nx, &nxy);
  alignas(32) Scalar e[8];
  tricubicSumAvx2(base, nx, nxy, w, e);
  return applySmallError<Scalar>(rotation, e, in, out);
}
#endif

/// The compiled single-reading kernel, or null (no AVX2 + FMA on this CPU).
template <typename Scalar>
CompiledPoseKernel<Scalar> compiledPoseKernel() {
#if EMTC_AVX2_DISPATCH
  if (cpuHasAvx2Fma()) return &compiledPoseAvx2<Scalar>;
#endif
  return nullptr;
}

}  // namespace detail
}  // namespace emtc
