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
template <typename Scalar>
inline void catmullRomWeights(Scalar f, Scalar* w) {
  const Scalar f2 = f * f, f3 = f2 * f;
  w[0] = Scalar(0.5) * (-f3 + Scalar(2) * f2 - f);
  w[1] = Scalar(0.5) * (Scalar(3) * f3 - Scalar(5) * f2 + Scalar(2));
  w[2] = Scalar(0.5) * (Scalar(-3) * f3 + Scalar(4) * f2 + f);
  w[3] = Scalar(0.5) * (f3 - f2);
}

/// The 64-node sum: nodes padded to 8 scalars (one 64-byte line in double, so a row of 4 nodes
/// is 4 lines), summed 32 bytes of lanes at a time; each row along x first, then weighted by y, z.
template <typename Scalar>
#if EMTC_VECTOR_EXTENSIONS
__attribute__((always_inline))
#endif
inline void tricubicSumBody(const Scalar* base, long nx, long nxy, const Scalar (&w)[3][4], Scalar* e) {
  using V = typename Lanes<Scalar>::type;
  constexpr int L = Lanes<Scalar>::size, K = 8 / L;
  // Two accumulators (even and odd k) so that the additions form two short chains; read out
  // lane by lane (no memcpy: the accumulators stay in registers).
  V acc[2][K];
  for (int q = 0; q < K; ++q) acc[0][q] = acc[1][q] = V{} * Scalar(0);
#pragma GCC unroll 4
  for (int k = 0; k < 4; ++k) {
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) {
      const Scalar* v = base + 8 * (nx * j + nxy * k);
      const Scalar wjk = w[1][j] * w[2][k];
      for (int q = 0; q < K; ++q) {
        V n0, n1, n2, n3;  // (memcpy: unaligned loads, no aliasing question)
        std::memcpy(&n0, v + q * L, sizeof n0);
        std::memcpy(&n1, v + 8 + q * L, sizeof n1);
        std::memcpy(&n2, v + 16 + q * L, sizeof n2);
        std::memcpy(&n3, v + 24 + q * L, sizeof n3);
        acc[k & 1][q] += (n0 * w[0][0] + n1 * w[0][1] + n2 * w[0][2] + n3 * w[0][3]) * wjk;
      }
    }
  }
#if EMTC_VECTOR_EXTENSIONS
  for (int o = 0; o < 6; ++o) e[o] = acc[0][o / L][o % L] + acc[1][o / L][o % L];
#else
  for (int o = 0; o < 6; ++o) e[o] = acc[0][o] + acc[1][o];
#endif
}

template <typename Scalar>
void tricubicSumDefault(const Scalar* base, long nx, long nxy, const Scalar (&w)[3][4], Scalar* e) {
  tricubicSumBody(base, nx, nxy, w, e);
}

#if EMTC_AVX2_DISPATCH
template <typename Scalar>
__attribute__((target("avx2,fma"))) void tricubicSumAvx2(const Scalar* base, long nx, long nxy, const Scalar (&w)[3][4], Scalar* e) {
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
      : lower_(lower), upper_(upper), cells_(cells), deviation_(deviation) {
    for (int a = 0; a < 3; ++a) {
      if (cells_[std::size_t(a)] < 1 || cells_[std::size_t(a)] > 4096) throw InputError("compiled: cells must be 1..4096 per axis");
      if (!(upper_[a] > lower_[a]) || !std::isfinite(double(lower_[a])) || !std::isfinite(double(upper_[a]))) {
        throw InputError("compiled: lower must be below upper on every axis, both finite");
      }
      nodes_[std::size_t(a)] = cells_[std::size_t(a)] + 3;
      step_[a] = (upper_[a] - lower_[a]) / Scalar(cells_[std::size_t(a)]);
      inverse_step_[a] = Scalar(1) / step_[a];
    }
    if (values.rows() != long(nodeCount(cells_))) {
      throw InputError("compiled: " + std::to_string(nodeCount(cells_)) + " nodes need as many value rows, got " +
                       std::to_string(values.rows()));
    }
    // (Bounded, so that no sum of 64 weighted values overflows: a corrected pose stays finite.)
    if (!values.allFinite() || !(values.cwiseAbs().maxCoeff() <= Scalar(1e100))) {
      throw InputError("compiled: every value must be finite and at most 1e100 in magnitude");
    }
    padded_.assign(8 * std::size_t(values.rows()), Scalar(0));
    for (long i = 0; i < values.rows(); ++i) {
      for (int o = 0; o < 6; ++o) padded_[std::size_t(8 * i + o)] = values(i, o);
    }
  }

  static std::size_t nodeCount(const std::array<int, 3>& cells) {
    return std::size_t(cells[0] + 3) * std::size_t(cells[1] + 3) * std::size_t(cells[2] + 3);
  }

  const Vector3& lower() const { return lower_; }
  const Vector3& upper() const { return upper_; }
  const std::array<int, 3>& cells() const { return cells_; }
  /// The node values, one row per node (a copy: the lattice keeps them padded to 8 a node).
  Values values() const {
    Values v(long(padded_.size() / 8), 6);
    for (long i = 0; i < v.rows(); ++i) {
      for (int o = 0; o < 6; ++o) v(i, o) = padded_[std::size_t(8 * i + o)];
    }
    return v;
  }
  const CompiledDeviation& deviation() const { return deviation_; }

  /// The normalised point of node (i, j, k).
  Vector3 nodePoint(int i, int j, int k) const {
    return lower_ + Vector3(Scalar(i - 1) * step_[0], Scalar(j - 1) * step_[1], Scalar(k - 1) * step_[2]);
  }

  /// u inside the lattice's box (false for NaN): only there is the compiled form used.
  bool covers(const Vector3& u) const { return (u.array() >= lower_.array()).all() && (u.array() <= upper_.array()).all(); }

  /// Sets e[0..6) to the interpolated error values at u, which covers() must accept.
  void evaluate(const Vector3& u, Scalar* e) const {
    Scalar w[3][4];
    long nx, nxy;
    const Scalar* base = stencil(u, w, &nx, &nxy);
#if EMTC_AVX2_DISPATCH
    if (detail::cpuHasAvx2Fma()) return detail::tricubicSumAvx2(base, nx, nxy, w, e);
#endif
    detail::tricubicSumDefault(base, nx, nxy, w, e);
  }

  /// The 4 x 4 x 4 stencil of u (which covers() must accept): its per-axis weights, its first
  /// node's padded values, and the strides of j and k in nodes.
  const Scalar* stencil(const Vector3& u, Scalar (&w)[3][4], long* nx, long* nxy) const {
    long first[3];
    for (int a = 0; a < 3; ++a) {
      const Scalar t = (u[a] - lower_[a]) * inverse_step_[a];
      int c = int(t);
      if (c > cells_[std::size_t(a)] - 1) c = cells_[std::size_t(a)] - 1;
      detail::catmullRomWeights(t - Scalar(c), w[a]);
      first[a] = c;  // stencil nodes c .. c + 3
    }
    *nx = nodes_[0];
    *nxy = long(nodes_[0]) * nodes_[1];
    return padded_.data() + 8 * (first[0] + *nx * first[1] + *nxy * first[2]);
  }

  template <typename Other>
  TricubicLattice<Other> cast() const {
    return TricubicLattice<Other>(lower_.template cast<Other>(), upper_.template cast<Other>(), cells_, values().template cast<Other>(),
                                  deviation_);
  }

 private:
  Vector3 lower_ = -Vector3::Ones(), upper_ = Vector3::Ones();
  std::array<int, 3> cells_{{1, 1, 1}};
  std::array<int, 3> nodes_{{4, 4, 4}};
  Vector3 step_ = Vector3::Constant(Scalar(2)), inverse_step_ = Vector3::Constant(Scalar(0.5));
  std::vector<Scalar> padded_ = std::vector<Scalar>(8 * 64, Scalar(0));  ///< 8 a node: the six values, two zeros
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
  Scalar w[3][4];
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
