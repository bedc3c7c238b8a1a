// emtc: linear least squares by Householder QR, streamed over the rows.
//
// Minimises |A X - B|_F for an m x n design A and m x k right-hand sides B without forming
// A^T A (the normal equations square the condition number). The rows arrive in blocks; the
// state is the (n+k) x (n+k) triangular factor of the augmented matrix [A | B], so memory is
// O(block * n) however many stations there are (tall-skinny QR).
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <string>

#include "emtc/core/error.hpp"

namespace emtc {

/// What the solve learned about the design matrix.
struct LeastSquaresReport {
  long rows = 0;          ///< m, stations
  int terms = 0;          ///< n, unknowns per output
  int rank = 0;           ///< numerical rank of A (singular values above tolerance)
  double condition = 0;   ///< 2-norm condition number sigma_max / sigma_min of A
};

template <typename Scalar>
class StreamingLeastSquares {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  /// n unknowns per output, k outputs (right-hand sides).
  StreamingLeastSquares(int n, int k, int block_rows = 1024)
      : n_(n), k_(k), block_rows_(block_rows), work_(Matrix::Zero(n + k + block_rows, n + k)) {}

  /// Appends one row: basis values phi[0..n) and targets b[0..k).
  void addRow(const Scalar* phi, const Scalar* b) {
    const int r = n_ + k_ + filled_;
    for (int j = 0; j < n_; ++j) work_(r, j) = phi[j];
    for (int j = 0; j < k_; ++j) work_(r, n_ + j) = b[j];
    ++rows_;
    if (++filled_ == block_rows_) reduce();
  }

  long rows() const { return rows_; }

  /// The n x n upper-triangular factor R of A (A = Q R), for leverages h_i = |R^-T phi_i|^2.
  Matrix triangularFactor() {
    reduce();
    return work_.topLeftCorner(n_, n_).template triangularView<Eigen::Upper>();
  }

  /// Adds the rows another accumulator has seen (its triangular state stands for them all).
  void merge(StreamingLeastSquares& other) {
    other.reduce();
    const int w = n_ + k_;
    for (int i = 0; i < w; ++i) {
      work_.row(n_ + k_ + filled_) = other.work_.row(i);
      if (++filled_ == block_rows_) reduce();
    }
    rows_ += other.rows_;
  }

  /// Solves; throws FitError when rank(A) < n. `what` names the model in the message.
  Matrix solve(LeastSquaresReport* report, const std::string& what) {
    reduce();
    const Matrix r = work_.topLeftCorner(n_, n_).template triangularView<Eigen::Upper>();
    // Singular values of A equal those of its triangular factor R.
    Eigen::JacobiSVD<Matrix> svd(r);
    const auto& s = svd.singularValues();
    const Scalar smax = n_ > 0 ? s(0) : Scalar(0);
    const Scalar tol = smax * Scalar(std::max<long>(rows_, n_)) * std::numeric_limits<Scalar>::epsilon();
    int rank = 0;
    for (int i = 0; i < n_; ++i) rank += s(i) > tol ? 1 : 0;
    LeastSquaresReport rep;
    rep.rows = rows_;
    rep.terms = n_;
    rep.rank = rank;
    rep.condition = (n_ > 0 && s(n_ - 1) > 0) ? double(smax / s(n_ - 1))
                                               : std::numeric_limits<double>::infinity();
    if (report) *report = rep;
    if (rows_ < n_) {
      throw FitError(what + " has " + std::to_string(n_) + " terms and needs at least " +
                     std::to_string(n_) + " stations; the table has " + std::to_string(rows_));
    }
    if (rank < n_) {
      throw FitError(what + " needs at least " + std::to_string(n_) +
                     " stations spread in all three dimensions; the design matrix of these " +
                     std::to_string(rows_) + " stations has rank " + std::to_string(rank) + " of " +
                     std::to_string(n_) + " (stations in one plane or on one line?)");
    }
    // Full rank: R X = Q^T B by back substitution is the Householder least-squares solution.
    return r.template triangularView<Eigen::Upper>().solve(work_.block(0, n_, n_, k_));
  }

 private:
  // QR of [state; new rows], keeping the triangle as the new state.
  void reduce() {
    if (filled_ == 0) return;
    const int w = n_ + k_;
    auto active = work_.topRows(w + filled_);
    Eigen::HouseholderQR<Eigen::Ref<Matrix>> qr(active);
    // In-place: the upper triangle of `active` now holds R of the augmented matrix.
    active.template triangularView<Eigen::StrictlyLower>().setZero();
    filled_ = 0;
  }

  int n_, k_, block_rows_;
  int filled_ = 0;
  long rows_ = 0;
  Matrix work_;
};

}  // namespace emtc
