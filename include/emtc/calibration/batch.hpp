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
#include <cstdlib>
#include <cstring>
#include <type_traits>

#include "emtc/calibration/policies.hpp"
#include "emtc/core/cpu_dispatch.hpp"
#include "emtc/core/pose.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/numerics/polynomial_basis.hpp"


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
      // (The basis as a constant in each loop: no branch inside, so that it vectorises at -O2.)
      if (v.basis == BasisType::Legendre) {
        for (int i = 0; i < B; ++i) next[i] = nextBasisValue<Scalar>(BasisType::Legendre, k, u[i], cur[i], prev[i]);
      } else {
        for (int i = 0; i < B; ++i) next[i] = nextBasisValue<Scalar>(BasisType::Monomial, k, u[i], cur[i], prev[i]);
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

#endif

/// Highest order the single-reading AVX2 kernels below are compiled for (56 terms); higher
/// orders take the generic loop.
inline constexpr int kSingleKernelMaxOrder = 5;

/// One term's six coefficients padded to eight lanes (the last two zero), on 32 bytes.
template <typename Scalar>
struct alignas(32) PaddedTerm {
  Scalar c[8] = {};
};

/// What the single-reading kernels need of a polynomial calibration (a view: nothing owned).
template <typename Scalar>
struct PolynomialPoseView {
  const Scalar* padded;  ///< n x 8, 32-byte aligned: term j's six coefficients, then two zeros
  BasisType basis;
  RotationMode rotation;
  Eigen::Matrix<Scalar, 3, 1> center, inverse_half_extent;
};

/// The six error values of one reading, e8[0..6), from its per-axis basis values px, py, pz
/// (P_k(u_a), k = 0..Order; P_0 = 1) and the padded coefficients, the terms in
/// PolynomialBasis's graded order. Each term's value times its eight lanes: two fused
/// multiply-adds in double, one in float. Order is a template parameter so that the loops
/// unroll, the axis values stay in registers and no exponent table is read.
template <typename Scalar, int Order, typename V>
#if EMTC_VECTOR_EXTENSIONS
__attribute__((always_inline))
#endif
inline void polynomialSumBody(const Scalar* padded, const Scalar* px, const Scalar* py, const Scalar* pz, V* out) {
  constexpr bool two = sizeof(Scalar) == 8;  // 8 doubles are two vectors of 32 bytes, 8 floats one
  const V* c = reinterpret_cast<const V*>(padded);
  // Four chains of additions, terms taken in turn: a chain's latency is a quarter of the sum's.
  V a0{}, a1{}, b0{}, b1{}, c0{}, c1{}, d0{}, d1{};
  int j = 0;
#pragma GCC unroll 8
  for (int d = 0; d <= Order; ++d) {
#pragma GCC unroll 8
    for (int p = d; p >= 0; --p) {
#pragma GCC unroll 8
      for (int q = d - p; q >= 0; --q, ++j) {
        const int r = d - p - q;  // (constants once unrolled: the factors P_0 = 1 are left out)
        const Scalar yz = q == 0 ? pz[r] : r == 0 ? py[q] : py[q] * pz[r];
        const Scalar t = p == 0 ? yz : px[p] * yz;
        const V* cj = c + (two ? 2 * j : j);
        V& s0 = (j & 3) == 0 ? a0 : (j & 3) == 1 ? b0 : (j & 3) == 2 ? c0 : d0;
        V& s1 = (j & 3) == 0 ? a1 : (j & 3) == 1 ? b1 : (j & 3) == 2 ? c1 : d1;
        s0 += t * cj[0];
        if constexpr (two) s1 += t * cj[1];
      }
    }
  }
  out[0] = (a0 + b0) + (c0 + d0);
  if constexpr (two) out[1] = (a1 + b1) + (c1 + d1);
}

/// The rest of a single-reading correction once its six error values e[0..6) are known: the
/// position added, then (RotVec) the exponential's series, the quaternion product and the
/// one-step renormalisation of Calibration::correctOrientation. Returns false, with `out`
/// unspecified, where the generic code must decide: a rotation of 1 rad or more
/// (trigonometry), a reading that is not unit to rounding, Euler angles. Inlined into each
/// AVX2 kernel, so that it is compiled with FMA there.
template <typename Scalar>
#if EMTC_VECTOR_EXTENSIONS
__attribute__((always_inline))
#endif
inline bool applySmallError(RotationMode rotation, const Scalar* e, const Pose<Scalar>& in, Pose<Scalar>& out) {
  if (rotation == RotationMode::Euler) return false;
  out.position = Eigen::Matrix<Scalar, 3, 1>(in.position.x() + e[0], in.position.y() + e[1], in.position.z() + e[2]);
  if (rotation == RotationMode::None) {
    out.orientation = in.orientation;
    return true;
  }
  const Scalar rx = e[3], ry = e[4], rz = e[5];
  const Scalar t2 = rx * rx + ry * ry + rz * rz;
  if (!(t2 < Scalar(1))) return false;
  Scalar re, k;
  expRotationSeries<Scalar>(t2, re, k);
  const Scalar ex = k * rx, ey = k * ry, ez = k * rz;
  const Scalar w0 = in.orientation.w(), x0 = in.orientation.x(), y0 = in.orientation.y(), z0 = in.orientation.z();
  const Scalar w = re * w0 - ex * x0 - ey * y0 - ez * z0;
  const Scalar x = re * x0 + ex * w0 + ey * z0 - ez * y0;
  const Scalar y = re * y0 - ex * z0 + ey * w0 + ez * x0;
  const Scalar z = re * z0 + ex * y0 - ey * x0 + ez * w0;
  const Scalar n2 = w * w + x * x + y * y + z * z, d = n2 - Scalar(1);
  if (!(d * d < Scalar(2) * Eigen::NumTraits<Scalar>::epsilon())) return false;
  const Scalar s = Scalar(1.5) - Scalar(0.5) * n2;  // 1/|q| by one Newton step from 1
  out.orientation = Eigen::Quaternion<Scalar>(w * s, x * s, y * s, z * s);
  return true;
}

/// The single-reading kernels' entry points (null: the generic code runs).
using PolynomialSumKernel = void (*)(const void* padded, const void* px, const void* py, const void* pz, void* e8);
template <typename Scalar>
using PolynomialPoseKernel = bool (*)(const PolynomialPoseView<Scalar>& v, const Pose<Scalar>& in, Pose<Scalar>& out);

#if EMTC_AVX2_DISPATCH
template <typename Scalar, int Order>
__attribute__((target("avx2,fma"), noinline)) void polynomialSumAvx2(const void* padded, const void* px, const void* py, const void* pz, void* e8) {
  typedef Scalar V __attribute__((vector_size(32), aligned(32)));
  polynomialSumBody<Scalar, Order, V>(static_cast<const Scalar*>(padded), static_cast<const Scalar*>(px), static_cast<const Scalar*>(py),
                                      static_cast<const Scalar*>(pz), static_cast<V*>(e8));
}

/// A whole correction of one reading by a polynomial calibration alone: normalisation, basis,
/// the six sums, then (RotVec) the exponential's series, the quaternion product and the
/// one-step renormalisation of Calibration::correctOrientation, all with fused multiply-adds.
/// Returns false, with `out` unspecified, where the generic code must decide: a rotation of
/// 1 rad or more (trigonometry), a reading that is not unit to rounding, Euler angles.
template <typename Scalar, int Order>
__attribute__((target("avx2,fma"))) bool polynomialPoseAvx2(const PolynomialPoseView<Scalar>& v, const Pose<Scalar>& in, Pose<Scalar>& out) {
  if (v.rotation == RotationMode::Euler) return false;
  Scalar pw[3][Order + 1];
  for (int a = 0; a < 3; ++a) {
    const Scalar u = (in.position[a] - v.center[a]) * v.inverse_half_extent[a];
    pw[a][0] = Scalar(1);
    pw[a][1] = u;
#pragma GCC unroll 8
    for (int k = 1; k < Order; ++k) {
      pw[a][k + 1] = nextBasisValue<Scalar>(v.basis, k, u, pw[a][k], pw[a][k - 1]);
    }
  }
  alignas(32) Scalar e[8];
  // (A call, not inlined here: inlined, the compiler hoists the terms' broadcasts and spills them.)
  polynomialSumAvx2<Scalar, Order>(v.padded, pw[0], pw[1], pw[2], e);
  return applySmallError<Scalar>(v.rotation, e, in, out);
}
#endif

#if EMTC_AVX2_DISPATCH
/// f(std::integral_constant<int, order>) for the orders the single-reading kernels are compiled
/// for, else null: the one switch of both kernels' look-ups.
template <typename F>
auto byKernelOrder(int order, F f) -> decltype(f(std::integral_constant<int, 1>{})) {
  static_assert(kSingleKernelMaxOrder == 5, "one case per order");
  switch (order) {
    case 1: return f(std::integral_constant<int, 1>{});
    case 2: return f(std::integral_constant<int, 2>{});
    case 3: return f(std::integral_constant<int, 3>{});
    case 4: return f(std::integral_constant<int, 4>{});
    case 5: return f(std::integral_constant<int, 5>{});
    default: return nullptr;
  }
}
#endif

/// The single-reading kernels for a polynomial of this order, or null (no AVX2 + FMA on this
/// CPU, or an order they are not compiled for).
template <typename Scalar>
PolynomialSumKernel polynomialSumKernel(int order) {
#if EMTC_AVX2_DISPATCH
  if (cpuHasAvx2Fma()) return byKernelOrder(order, [](auto o) -> PolynomialSumKernel { return &polynomialSumAvx2<Scalar, decltype(o)::value>; });
#endif
  (void)order;
  return nullptr;
}
template <typename Scalar>
PolynomialPoseKernel<Scalar> polynomialPoseKernel(int order) {
#if EMTC_AVX2_DISPATCH
  if (cpuHasAvx2Fma()) {
    return byKernelOrder(order, [](auto o) -> PolynomialPoseKernel<Scalar> { return &polynomialPoseAvx2<Scalar, decltype(o)::value>; });
  }
#endif
  (void)order;
  return nullptr;
}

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
