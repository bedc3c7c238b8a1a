// emtc: the batch correction of a polynomial calibration, block by block in structure-of-arrays
// form: the basis by per-axis recurrences over a block, the six error values of a few readings at
// once in one pass over the terms (their accumulators held in vector registers), the
// rotation-vector exponential by its series (no trigonometry under 57 deg), the quaternion product
// and its normalisation by Newton steps (no square root), all lane-parallel. Written with the
// GCC/Clang vector extensions (SSE2 at any -O, no -march needed) and compiled a second time for
// AVX2 + FMA, which is chosen at run time when the CPU has it. The paper's Euler matrices are
// applied per reading. The same numbers as the single-pose Calibration::correct to rounding (a
// test holds them to 1e-12 relative in double).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstring>

#include "emtc/calibration/policies.hpp"
#include "emtc/core/pose.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/numerics/polynomial_basis.hpp"

#if (defined(__GNUC__) || defined(__clang__)) && !defined(EMTC_NO_VECTOR_EXTENSIONS)
#define EMTC_VECTOR_EXTENSIONS 1
#if (defined(__x86_64__) || defined(__i386__)) && !defined(EMTC_NO_AVX2_DISPATCH)
#define EMTC_AVX2_DISPATCH 1
#endif
#endif

namespace emtc {
namespace detail {

/// Readings per block: a block's basis values and error values stay in L1.
inline constexpr int kBatchBlock = 32;

/// What a block needs of a polynomial calibration (a view: nothing owned).
template <typename Scalar>
struct PolynomialBatchView {
  const Scalar* coefficients;  ///< n x 6, row-major (term j's six coefficients together)
  const Exponents* exponents;  ///< n terms
  int terms;
  int order;
  BasisType basis;
  RotationMode rotation;
  Eigen::Matrix<Scalar, 3, 1> center, inverse_half_extent;
};

#if EMTC_VECTOR_EXTENSIONS
/// 32 bytes of lanes: 4 doubles or 8 floats (two SSE registers, or one AVX register); may alias
/// its scalars, as the compilers' own __m256d does.
template <typename Scalar>
struct Lanes {
  typedef Scalar type __attribute__((vector_size(32), may_alias, aligned(32)));
  static constexpr int size = int(32 / sizeof(Scalar));
};
#else
template <typename Scalar>
struct Lanes {  // one lane: the same code, scalar
  using type = Scalar;
  static constexpr int size = 1;
};
#endif

/// The block kernel's body; instantiated once per instruction set (always inlined into each).
template <typename Scalar, int U>
#if EMTC_VECTOR_EXTENSIONS
__attribute__((always_inline))
#endif
inline void polynomialBlockBody(const PolynomialBatchView<Scalar>& v, const Pose<Scalar>* in, Pose<Scalar>* out, int m) {
  constexpr int B = kBatchBlock;
  // Per-axis basis values P_k(u_a) for the block's readings; lanes past m repeat reading 0
  // (finite, never written back).
  alignas(64) Scalar pw[3][kMaxOrder + 1][B];
  alignas(64) Scalar qw[B], qx[B], qy[B], qz[B];
  for (int i = 0; i < B; ++i) {
    const int s = i < m ? i : 0;
    pw[0][1][i] = (in[s].position.x() - v.center.x()) * v.inverse_half_extent.x();
    pw[1][1][i] = (in[s].position.y() - v.center.y()) * v.inverse_half_extent.y();
    pw[2][1][i] = (in[s].position.z() - v.center.z()) * v.inverse_half_extent.z();
    qw[i] = in[s].orientation.w();
    qx[i] = in[s].orientation.x();
    qy[i] = in[s].orientation.y();
    qz[i] = in[s].orientation.z();
  }
  for (int a = 0; a < 3; ++a) {
    for (int i = 0; i < B; ++i) pw[a][0][i] = Scalar(1);
    for (int k = 1; k < v.order; ++k) {
      Scalar* __restrict next = pw[a][k + 1];
      const Scalar* cur = pw[a][k];
      const Scalar* prev = pw[a][k - 1];
      const Scalar* u = pw[a][1];
      if (v.basis == BasisType::Legendre) {
        // Bonnet: (k+1) P_{k+1} = (2k+1) u P_k - k P_{k-1}.
        const Scalar p = Scalar(2 * k + 1) / Scalar(k + 1), q = Scalar(k) / Scalar(k + 1);
        for (int i = 0; i < B; ++i) next[i] = p * u[i] * cur[i] - q * prev[i];
      } else {
        for (int i = 0; i < B; ++i) next[i] = cur[i] * u[i];
      }
    }
  }
  using V = typename Lanes<Scalar>::type;
  constexpr int L = Lanes<Scalar>::size;
  static_assert(B % L == 0, "whole vectors");
  // Every row below starts on a 32-byte boundary and i0 is a multiple of L: aligned vectors.
  const auto lanes = [](Scalar* p) -> V& { return *reinterpret_cast<V*>(p); };
  const auto clanes = [](const Scalar* p) -> const V& { return *reinterpret_cast<const V*>(p); };
  // The six error values: one pass over the terms per U vectors of readings, each term's value
  // used for all six outputs, the 6 U accumulators in registers (U = 2 fits AVX's 16 registers,
  // U = 1 SSE2's).
  alignas(64) Scalar e[6][B];
  static_assert(U == 1 || U == 2, "one or two vectors at a time");
  // (Written out: the compilers keep named vectors in registers, not arrays of them.)
  for (int i0 = 0; i0 < B; i0 += U * L) {
    V a0{}, a1{}, a2{}, a3{}, a4{}, a5{}, b0{}, b1{}, b2{}, b3{}, b4{}, b5{};
    const Scalar* c = v.coefficients;
    for (int j = 0; j < v.terms; ++j, c += 6) {
      const Exponents& x = v.exponents[j];
      const Scalar *px = pw[0][x[0]] + i0, *py = pw[1][x[1]] + i0, *pz = pw[2][x[2]] + i0;
      const V f = clanes(px) * clanes(py) * clanes(pz);
      if constexpr (U == 2) {
        const V g = clanes(px + L) * clanes(py + L) * clanes(pz + L);
        a0 += c[0] * f;
        b0 += c[0] * g;
        a1 += c[1] * f;
        b1 += c[1] * g;
        a2 += c[2] * f;
        b2 += c[2] * g;
        a3 += c[3] * f;
        b3 += c[3] * g;
        a4 += c[4] * f;
        b4 += c[4] * g;
        a5 += c[5] * f;
        b5 += c[5] * g;
      } else {
        a0 += c[0] * f;
        a1 += c[1] * f;
        a2 += c[2] * f;
        a3 += c[3] * f;
        a4 += c[4] * f;
        a5 += c[5] * f;
      }
    }
    Scalar* o = e[0] + i0;
    lanes(o) = a0;
    lanes(o + B) = a1;
    lanes(o + 2 * B) = a2;
    lanes(o + 3 * B) = a3;
    lanes(o + 4 * B) = a4;
    lanes(o + 5 * B) = a5;
    if constexpr (U == 2) {
      lanes(o + L) = b0;
      lanes(o + B + L) = b1;
      lanes(o + 2 * B + L) = b2;
      lanes(o + 3 * B + L) = b3;
      lanes(o + 4 * B + L) = b4;
      lanes(o + 5 * B + L) = b5;
    }
  }
  bool redo = false;  // lanes the vector path does not cover: taken one by one below
  if (v.rotation == RotationMode::RotVec) {
    // q~ = exp(r) q / |exp(r) q|: the series for |r| < 1 rad; the norm by Newton steps from 1,
    // exact to rounding for a reading whose |q|^2 is within 1e-4 of 1 (three steps).
    for (int i0 = 0; i0 < B; i0 += L) {
      const V rx = clanes(e[3] + i0), ry = clanes(e[4] + i0), rz = clanes(e[5] + i0);
      const V w0 = clanes(qw + i0), x0 = clanes(qx + i0), y0 = clanes(qy + i0), z0 = clanes(qz + i0);
      const V t2 = rx * rx + ry * ry + rz * rz;
      V re, k;
      expRotationSeries<Scalar>(t2, re, k);
      const V ex = k * rx, ey = k * ry, ez = k * rz;
      const V w = re * w0 - ex * x0 - ey * y0 - ez * z0;
      const V x = re * x0 + ex * w0 + ey * z0 - ez * y0;
      const V yy = re * y0 - ex * z0 + ey * w0 + ez * x0;
      const V z = re * z0 + ex * y0 - ey * x0 + ez * w0;
      const V n2 = w * w + x * x + yy * yy + z * z;
      V s = Scalar(1.5) - Scalar(0.5) * n2;  // 1/sqrt(n2) by Newton from 1
      s = s * (Scalar(1.5) - Scalar(0.5) * n2 * s * s);
      s = s * (Scalar(1.5) - Scalar(0.5) * n2 * s * s);
      lanes(qw + i0) = w * s;
      lanes(qx + i0) = x * s;
      lanes(qy + i0) = yy * s;
      lanes(qz + i0) = z * s;
#if EMTC_VECTOR_EXTENSIONS
      const V d = n2 - Scalar(1);
      const auto bad = ~(t2 < Scalar(1)) | ~(d * d < Scalar(1e-8));  // lanes of -1 (true) or 0; NaN is bad
      for (int l = 0; l < L; ++l) redo |= bad[l] != 0;
#endif
    }
#if !EMTC_VECTOR_EXTENSIONS
    redo = true;
#endif
  }
  for (int i = 0; i < m; ++i) {
    const Eigen::Matrix<Scalar, 3, 1> r(e[3][i], e[4][i], e[5][i]);
    Eigen::Quaternion<Scalar> q;
    if (v.rotation == RotationMode::RotVec) {
      q = Eigen::Quaternion<Scalar>(qw[i], qx[i], qy[i], qz[i]);
      if (redo) {
        const Scalar n2 = in[i].orientation.squaredNorm(), d = n2 - Scalar(1);
        if (!(r.squaredNorm() < Scalar(1)) || !(d * d < Scalar(1e-8))) q = (expRotation(r) * in[i].orientation).normalized();
      }
    } else if (v.rotation == RotationMode::Euler) {
      // The paper's M~ = M M*, M = R^T, lane by lane (trigonometry of its angles): R~ = M*^T R.
      q = Eigen::Quaternion<Scalar>(paperMatrix(r[0], r[1], r[2]).transpose() * in[i].orientation.toRotationMatrix()).normalized();
    } else {
      q = in[i].orientation;
    }
    out[i].position = in[i].position + Eigen::Matrix<Scalar, 3, 1>(e[0][i], e[1][i], e[2][i]);
    out[i].orientation = q;
  }
}

template <typename Scalar>
void polynomialBlockDefault(const PolynomialBatchView<Scalar>& v, const Pose<Scalar>* in, Pose<Scalar>* out, int m) {
  polynomialBlockBody<Scalar, 1>(v, in, out, m);
}

#if EMTC_AVX2_DISPATCH
template <typename Scalar>
__attribute__((target("avx2,fma"))) void polynomialBlockAvx2(const PolynomialBatchView<Scalar>& v, const Pose<Scalar>* in, Pose<Scalar>* out, int m) {
  polynomialBlockBody<Scalar, 2>(v, in, out, m);
}

inline bool cpuHasAvx2Fma() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return has;
}
#endif

/// Corrects m <= kBatchBlock readings (tracker frame, calibration unit); in and out may alias.
template <typename Scalar>
void correctPolynomialBlock(const PolynomialBatchView<Scalar>& v, const Pose<Scalar>* in, Pose<Scalar>* out, int m) {
#if EMTC_AVX2_DISPATCH
  if (cpuHasAvx2Fma()) return polynomialBlockAvx2(v, in, out, m);
#endif
  polynomialBlockDefault(v, in, out, m);
}

}  // namespace detail
}  // namespace emtc
