// emtc: a Householder QR's reflectors as one block reflector (LAPACK's dlarft), so that applying
// them is a few matrix products instead of one memory-bound pass per reflector.
//
// Eigen's HouseholderSequence blocks only from 48 reflectors on; an RBF fit's tail has 4 over an
// m x m kernel matrix, and a grid fit's row-by-row QR has hundreds, applied one at a time.
#pragma once

#include <Eigen/Dense>
#include <type_traits>

#include "emtc/numerics/gemm.hpp"

namespace emtc {

/// Q = H_0 H_1 ... H_{p-1} = I - V T V^T, H_i = I - tau_i v_i v_i^T: V is m x p unit lower
/// trapezoidal (the reflectors as Eigen's QR stores them), T is p x p upper triangular.
template <typename Scalar>
struct BlockReflector {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  Matrix v;
  Matrix t;

  /// From a QR's packed factor (its strictly lower part holds the reflectors' essential parts)
  /// and its Householder coefficients: forward, columnwise, as dlarft.
  template <typename Packed, typename Tau>
  BlockReflector(const Eigen::MatrixBase<Packed>& packed, const Eigen::MatrixBase<Tau>& tau) {
    const Eigen::Index p = tau.size();
    v = packed.leftCols(p).template triangularView<Eigen::StrictlyLower>();
    v.diagonal().setOnes();
    t = Matrix::Zero(p, p);
    for (Eigen::Index i = 0; i < p; ++i) {
      t(i, i) = tau(i);
      if (i == 0) continue;
      // (I - V_i T_i V_i^T)(I - tau_i v_i v_i^T) = I - V_{i+1} T_{i+1} V_{i+1}^T gives the new column.
      const Vector vtv = v.leftCols(i).transpose() * v.col(i);
      const Vector tvtv = t.topLeftCorner(i, i).template triangularView<Eigen::Upper>() * vtv;
      t.col(i).head(i) = -tau(i) * tvtv;
    }
  }

  /// C <- Q^T C for C stacked from `head` (its first rows) and `tail` (the rest), which may live
  /// in different matrices: C -= V (T^T (V^T C)).
  void applyTransposeOnTheLeft(Eigen::Ref<Matrix> head, Eigen::Ref<Matrix> tail) const {
    const Eigen::Index h = head.rows();
    if constexpr (std::is_same_v<Scalar, double>) {
      if (packedProductsRun()) {  // the products on AVX2 or AVX-512 (gemm.hpp)
        Matrix vc = Matrix::Zero(v.cols(), head.cols());
        addProduct(vc, 1, v.topRows(h), true, head);
        addProduct(vc, 1, v.bottomRows(v.rows() - h), true, tail);
        const Matrix m = t.template triangularView<Eigen::Upper>().transpose() * vc;
        addProduct(head, -1, v.topRows(h), false, m);
        addProduct(tail, -1, v.bottomRows(v.rows() - h), false, m);
        return;
      }
    }
    Matrix vc = v.topRows(h).transpose() * head;
    vc.noalias() += v.bottomRows(v.rows() - h).transpose() * tail;
    const Matrix m = t.template triangularView<Eigen::Upper>().transpose() * vc;
    head.noalias() -= v.topRows(h) * m;
    tail.noalias() -= v.bottomRows(v.rows() - h) * m;
  }

  /// Overwrites the lower triangle of the symmetric `g` (m x m; its lower triangle is read) with
  /// that of Q^T G Q; the strictly upper triangle is left as it was.
  ///   Q^T G Q = G - B V^T - V B^T,  W = G V, A = W T, C = T^T V^T A, B = A - V C / 2
  /// (C is symmetric, as V^T G V is).
  void transformSymmetricLower(Eigen::Ref<Matrix> g) const {
    const Eigen::Index m = v.rows(), p = v.cols();
    const Matrix a = (g.template selfadjointView<Eigen::Lower>() * v) * t.template triangularView<Eigen::Upper>();
    const Matrix c = t.template triangularView<Eigen::Upper>().transpose() * (v.transpose() * a);
    Matrix left(m, 2 * p), right(m, 2 * p);
    left << a - Scalar(0.5) * (v * c), v;
    right << v, left.leftCols(p);
    if constexpr (std::is_same_v<Scalar, double>) subtractProductLower(g, left, right);
    else g.template triangularView<Eigen::Lower>() -= left * right.transpose();
  }
};

using BlockReflectord = BlockReflector<double>;
using BlockReflectorf = BlockReflector<float>;

}  // namespace emtc
