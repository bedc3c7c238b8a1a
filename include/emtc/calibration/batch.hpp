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
/// 32 bytes of lanes: 4 doubles or 8 floats (two SSE registers, or one AVX register), or 64 (one
/// AVX-512 register); may alias its scalars, as the compilers' own __m256d does.
template <typename Scalar, int Bytes = 32>
struct Lanes {
  typedef Scalar type __attribute__((vector_size(Bytes), may_alias, aligned(Bytes)));
  static constexpr int size = int(Bytes / sizeof(Scalar));
};
#else
template <typename Scalar, int Bytes = 32>
struct Lanes {  // one lane: the same code, scalar
  using type = Scalar;
  static constexpr int size = 1;
};
#endif

/// Whether a Pose<float> is one vector of eight floats [x y z pad | qx qy qz qw] (the position
/// padded to the quaternion's 16-byte alignment; Eigen stores a quaternion x y z w): then a block
/// is read and written eight readings at a time, by transposition. Float only: in double (a
/// reading's two halves, two 4 x 4 transposes) it measured 5% slower than the scalar conversion.
template <typename Scalar>
inline constexpr bool kPoseIsEightLanes = sizeof(Scalar) == 4 && sizeof(Pose<Scalar>) == 8 * sizeof(Scalar) && alignof(Pose<Scalar>) >= 16;

#if EMTC_VECTOR_EXTENSIONS
/// r[0..8) (8 floats each) become their transpose in place (AVX's unpack, shuffle, permute).
template <typename V>
__attribute__((always_inline)) inline void transpose8(V* r) {
  const V t0 = __builtin_shufflevector(r[0], r[1], 0, 8, 1, 9, 4, 12, 5, 13), t1 = __builtin_shufflevector(r[0], r[1], 2, 10, 3, 11, 6, 14, 7, 15);
  const V t2 = __builtin_shufflevector(r[2], r[3], 0, 8, 1, 9, 4, 12, 5, 13), t3 = __builtin_shufflevector(r[2], r[3], 2, 10, 3, 11, 6, 14, 7, 15);
  const V t4 = __builtin_shufflevector(r[4], r[5], 0, 8, 1, 9, 4, 12, 5, 13), t5 = __builtin_shufflevector(r[4], r[5], 2, 10, 3, 11, 6, 14, 7, 15);
  const V t6 = __builtin_shufflevector(r[6], r[7], 0, 8, 1, 9, 4, 12, 5, 13), t7 = __builtin_shufflevector(r[6], r[7], 2, 10, 3, 11, 6, 14, 7, 15);
  const V s0 = __builtin_shufflevector(t0, t2, 0, 1, 8, 9, 4, 5, 12, 13), s1 = __builtin_shufflevector(t0, t2, 2, 3, 10, 11, 6, 7, 14, 15);
  const V s2 = __builtin_shufflevector(t1, t3, 0, 1, 8, 9, 4, 5, 12, 13), s3 = __builtin_shufflevector(t1, t3, 2, 3, 10, 11, 6, 7, 14, 15);
  const V s4 = __builtin_shufflevector(t4, t6, 0, 1, 8, 9, 4, 5, 12, 13), s5 = __builtin_shufflevector(t4, t6, 2, 3, 10, 11, 6, 7, 14, 15);
  const V s6 = __builtin_shufflevector(t5, t7, 0, 1, 8, 9, 4, 5, 12, 13), s7 = __builtin_shufflevector(t5, t7, 2, 3, 10, 11, 6, 7, 14, 15);
  r[0] = __builtin_shufflevector(s0, s4, 0, 1, 2, 3, 8, 9, 10, 11);
  r[1] = __builtin_shufflevector(s1, s5, 0, 1, 2, 3, 8, 9, 10, 11);
  r[2] = __builtin_shufflevector(s2, s6, 0, 1, 2, 3, 8, 9, 10, 11);
  r[3] = __builtin_shufflevector(s3, s7, 0, 1, 2, 3, 8, 9, 10, 11);
  r[4] = __builtin_shufflevector(s0, s4, 4, 5, 6, 7, 12, 13, 14, 15);
  r[5] = __builtin_shufflevector(s1, s5, 4, 5, 6, 7, 12, 13, 14, 15);
  r[6] = __builtin_shufflevector(s2, s6, 4, 5, 6, 7, 12, 13, 14, 15);
  r[7] = __builtin_shufflevector(s3, s7, 4, 5, 6, 7, 12, 13, 14, 15);
}

/// Eight readings to their eight components f[0..8) by lane: x, y, z, padding, qx, qy, qz, qw.
template <typename Scalar, typename V>
__attribute__((always_inline)) inline void loadPoseLanes(const Pose<Scalar>* p, V* f) {
  static_assert(kPoseIsEightLanes<Scalar> && sizeof(V) == sizeof(Pose<Scalar>), "a reading is one vector");
  for (int l = 0; l < 8; ++l) std::memcpy(&f[l], p + l, sizeof(V));  // (unaligned loads)
  transpose8(f);
}

/// The inverse of loadPoseLanes: f (modified) written as eight readings.
template <typename Scalar, typename V>
__attribute__((always_inline)) inline void storePoseLanes(V* f, Pose<Scalar>* p) {
  transpose8(f);
  for (int l = 0; l < 8; ++l) std::memcpy(static_cast<void*>(p + l), &f[l], sizeof(V));
}
#endif

/// The block kernel's body; instantiated once per instruction set (always inlined into each), its
/// vectors of Bytes (32: SSE2 and AVX2; 64: AVX-512).
template <typename Scalar, int U, int Bytes = 32>
#if EMTC_VECTOR_EXTENSIONS
__attribute__((always_inline))
#endif
inline void polynomialBlockBody(const PolynomialBatchView<Scalar>& v, const Pose<Scalar>* in, Pose<Scalar>* out, int m) {
  constexpr int B = kBatchBlock;
  using V = typename Lanes<Scalar, Bytes>::type;
  constexpr int L = Lanes<Scalar, Bytes>::size;
  static_assert(B % (U * L) == 0, "whole vectors");
  // Every row below starts on a 64-byte boundary and i0 is a multiple of L: aligned vectors.
  const auto lanes = [](Scalar* p) -> V& { return *reinterpret_cast<V*>(p); };
  const auto clanes = [](const Scalar* p) -> const V& { return *reinterpret_cast<const V*>(p); };
  // Readings are read and written eight at a time (float), in 32-byte vectors whatever Bytes is.
  using V8 = typename Lanes<Scalar, 32>::type;
  const auto lanes8 = [](Scalar* p) -> V8& { return *reinterpret_cast<V8*>(p); };
  const auto clanes8 = [](const Scalar* p) -> const V8& { return *reinterpret_cast<const V8*>(p); };
  // Per-axis basis values P_k(u_a) for the block's readings; lanes past m repeat reading 0
  // (finite, never written back). The measured positions and orientations by component.
  alignas(64) Scalar pw[3][kMaxOrder + 1][B];
  alignas(64) Scalar mx[B], my[B], mz[B];
  alignas(64) Scalar qw[B], qx[B], qy[B], qz[B];
  int first_scalar = 0;  // readings before it are read (and written) eight at a time, by transposition
#if EMTC_VECTOR_EXTENSIONS
  if constexpr (kPoseIsEightLanes<Scalar>) {
    for (; first_scalar + 8 <= m; first_scalar += 8) {
      V8 f[8];
      loadPoseLanes<Scalar>(in + first_scalar, f);
      const int i = first_scalar;
      lanes8(mx + i) = f[0];
      lanes8(my + i) = f[1];
      lanes8(mz + i) = f[2];
      lanes8(pw[0][1] + i) = (f[0] - v.center.x()) * v.inverse_half_extent.x();
      lanes8(pw[1][1] + i) = (f[1] - v.center.y()) * v.inverse_half_extent.y();
      lanes8(pw[2][1] + i) = (f[2] - v.center.z()) * v.inverse_half_extent.z();
      lanes8(qx + i) = f[4];
      lanes8(qy + i) = f[5];
      lanes8(qz + i) = f[6];
      lanes8(qw + i) = f[7];
    }
  }
#endif
  for (int i = first_scalar; i < B; ++i) {
    const int s = i < m ? i : 0;
    mx[i] = in[s].position.x();
    my[i] = in[s].position.y();
    mz[i] = in[s].position.z();
    pw[0][1][i] = (mx[i] - v.center.x()) * v.inverse_half_extent.x();
    pw[1][1][i] = (my[i] - v.center.y()) * v.inverse_half_extent.y();
    pw[2][1][i] = (mz[i] - v.center.z()) * v.inverse_half_extent.z();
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
  // The readings the vector path leaves (rotations of 1 rad or more, readings not unit to
  // rounding, Euler angles), one by one into the same lanes; `in` is still unwritten.
  if (redo || v.rotation == RotationMode::Euler) {
    for (int i = 0; i < m; ++i) {
      const Eigen::Matrix<Scalar, 3, 1> r(e[3][i], e[4][i], e[5][i]);
      Eigen::Quaternion<Scalar> q;
      if (v.rotation == RotationMode::RotVec) {
        const Scalar n2 = in[i].orientation.squaredNorm(), d = n2 - Scalar(1);
        if (r.squaredNorm() < Scalar(1) && d * d < Scalar(1e-8)) continue;
        q = (expRotation(r) * in[i].orientation).normalized();
      } else {
        // The paper's M~ = M M*, M = R^T, lane by lane (trigonometry of its angles): R~ = M*^T R.
        q = Eigen::Quaternion<Scalar>(paperMatrix(r[0], r[1], r[2]).transpose() * in[i].orientation.toRotationMatrix()).normalized();
      }
      qw[i] = q.w();
      qx[i] = q.x();
      qy[i] = q.y();
      qz[i] = q.z();
    }
  }
  // (RotationMode::None: the lanes hold the measured orientation.)
#if EMTC_VECTOR_EXTENSIONS
  if constexpr (kPoseIsEightLanes<Scalar>) {
    for (int i = 0; i < first_scalar; i += 8) {
      V8 f[8];
      f[0] = clanes8(mx + i) + clanes8(e[0] + i);
      f[1] = clanes8(my + i) + clanes8(e[1] + i);
      f[2] = clanes8(mz + i) + clanes8(e[2] + i);
      f[3] = V8{};  // the padding
      f[4] = clanes8(qx + i);
      f[5] = clanes8(qy + i);
      f[6] = clanes8(qz + i);
      f[7] = clanes8(qw + i);
      storePoseLanes<Scalar>(f, out + i);
    }
  }
#endif
  for (int i = first_scalar; i < m; ++i) {
    out[i].position = Eigen::Matrix<Scalar, 3, 1>(mx[i] + e[0][i], my[i] + e[1][i], mz[i] + e[2][i]);
    out[i].orientation = Eigen::Quaternion<Scalar>(qw[i], qx[i], qy[i], qz[i]);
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

/// The same on AVX-512 registers (16 floats or 8 doubles a vector, the 12 accumulators of 2
/// vectors each in 32 registers), where the CPU has it.
template <typename Scalar>
__attribute__((target("avx512f,avx2,fma"))) void polynomialBlockAvx512(const PolynomialBatchView<Scalar>& v, const Pose<Scalar>* in,
                                                                      Pose<Scalar>* out, int m) {
  polynomialBlockBody<Scalar, 2, 64>(v, in, out, m);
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
  if (cpuHasAvx512()) return polynomialBlockAvx512(v, in, out, m);
  if (cpuHasAvx2Fma()) return polynomialBlockAvx2(v, in, out, m);
#endif
  polynomialBlockDefault(v, in, out, m);
}

}  // namespace detail
}  // namespace emtc
