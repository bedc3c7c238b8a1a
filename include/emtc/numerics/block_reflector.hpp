// emtc: a Householder QR's reflectors as one block reflector, for the two-sided product
// Q^T G Q of a symmetric matrix in two passes over G (LAPACK's dlarft and dsyr2k).
//
// Applying p reflectors one at a time (Eigen's HouseholderSequence blocks only from 48 of them)
// reads and writes all of G 2p times; an RBF fit's tail has 4, over an m x m kernel matrix.
#pragma once

#include <Eigen/Dense>

namespace emtc {

/// Q = H_0 H_1 ... H_{p-1} = I - V T V^T, H_i = I - tau_i v_i v_i^T: V is m x p unit lower
/// trapezoidal (the reflectors as Eigen's QR stores them), T is p x p upper triangular.
struct BlockReflector {
  Eigen::MatrixXd v;
  Eigen::MatrixXd t;

  /// From a QR's packed factor (its strictly lower part holds the reflectors' essential parts)
  /// and its Householder coefficients: forward, columnwise, as dlarft.
  BlockReflector(const Eigen::MatrixXd& packed, const Eigen::VectorXd& tau) {
    const long p = tau.size();
    v = packed.leftCols(p).triangularView<Eigen::StrictlyLower>();
    v.diagonal().setOnes();
    t = Eigen::MatrixXd::Zero(p, p);
    for (long i = 0; i < p; ++i) {
      t(i, i) = tau(i);
      if (i == 0) continue;
      // H_0..H_{i-1} H_i = (I - V_i T_i V_i^T)(I - tau_i v_i v_i^T) gives the new column.
      const Eigen::VectorXd vtv = v.leftCols(i).transpose() * v.col(i);
      const Eigen::VectorXd tvtv = t.topLeftCorner(i, i).triangularView<Eigen::Upper>() * vtv;
      t.col(i).head(i) = -tau(i) * tvtv;
    }
  }

  /// Overwrites the lower triangle of the symmetric `g` (m x m; its lower triangle is read) with
  /// that of Q^T G Q; the strictly upper triangle is left as it was.
  ///   Q^T G Q = G - B V^T - V B^T,  W = G V, A = W T, C = T^T V^T A, B = A - V C / 2
  /// (C is symmetric, as V^T G V is).
  void transformSymmetricLower(Eigen::Ref<Eigen::MatrixXd> g) const {
    const long m = v.rows(), p = v.cols();
    const Eigen::MatrixXd a = (g.selfadjointView<Eigen::Lower>() * v) * t.triangularView<Eigen::Upper>();
    const Eigen::MatrixXd c = t.triangularView<Eigen::Upper>().transpose() * (v.transpose() * a);
    Eigen::MatrixXd left(m, 2 * p), right(m, 2 * p);
    left << a - 0.5 * (v * c), v;
    right << v, left.leftCols(p);
    g.triangularView<Eigen::Lower>() -= left * right.transpose();
  }
};

}  // namespace emtc
