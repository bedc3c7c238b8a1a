// emtc: linear least squares by Householder QR, streamed over the rows.
//
// Minimises |A X - B|_F for an m x n design A and m x k right-hand sides B without forming
// A^T A (the normal equations square the condition number). The rows arrive in blocks; the
// state is the (n+k) x (n+k) triangular factor of the augmented matrix [A | B], so memory is
// O(block * n) however many stations there are (tall-skinny QR).
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "emtc/core/error.hpp"
#include "emtc/numerics/block_reflector.hpp"

namespace emtc {

/// What the solve learned about the design matrix.
struct LeastSquaresReport {
  long rows = 0;          ///< m, stations
  int terms = 0;          ///< n, unknowns per output
  int rank = 0;           ///< numerical rank of A (singular values above tolerance)
  double condition = 0;   ///< 2-norm condition number sigma_max / sigma_min of A
};

/// The QR of a stacked system [T; A] whose top block T (n x w, w >= n) is already upper
/// triangular in its first n columns, as a penalty's factor reused across fits is. Column j's
/// reflector acts on T's row j and only the rows of A that reach column j (A's rows taken in the
/// order of their first nonzero: a sparse row joins at its first column and fills in from there),
/// so a sparse A costs far less than the O((m + n) w n) of a QR of the whole stack; T's rows below
/// j are zero in column j, so leaving them out changes no reflector. The columns are reduced in
/// panels of kPanel: a panel's reflectors by Householder QR of its columns alone, then applied to
/// the columns right of it as one block reflector (matrix products, not one pass per column).
/// Returns [R | Q^T B] (n x w) for the augmented [A | B].
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> qrOfRowsBelowTriangle(Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> top,
                                                                            const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& rows) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  constexpr Eigen::Index kPanel = 32;
  const Eigen::Index n = top.rows(), w = top.cols(), m = rows.rows();
  std::vector<std::pair<Eigen::Index, Eigen::Index>> first(static_cast<std::size_t>(m));  // (first nonzero column, row)
  for (Eigen::Index i = 0; i < m; ++i) {
    Eigen::Index c = 0;
    while (c < w && rows(i, c) == Scalar(0)) ++c;
    first[std::size_t(i)] = {c, i};
  }
  std::sort(first.begin(), first.end());  // the row index breaks ties: the order is stable
  Matrix work(m, w);  // A's rows, by first column
  for (Eigen::Index i = 0; i < m; ++i) work.row(i) = rows.row(first[std::size_t(i)].second);
  Eigen::Index active = 0;  // A's rows that reach the panel
  for (Eigen::Index j0 = 0; j0 < n; j0 += kPanel) {
    const Eigen::Index j1 = std::min(n, j0 + kPanel), nb = j1 - j0, right = w - j1;
    while (active < m && first[std::size_t(active)].first < j1) ++active;
    // The panel's columns of T's rows j0..j1 (upper triangular) over those of A's active rows.
    Matrix panel(nb + active, nb);
    panel.topRows(nb) = top.block(j0, j0, nb, nb);
    panel.bottomRows(active) = work.block(0, j0, active, nb);
    const Eigen::HouseholderQR<Matrix> qr(panel);
    top.block(j0, j0, nb, nb) = qr.matrixQR().topRows(nb).template triangularView<Eigen::Upper>();
    if (right > 0) {
      BlockReflector<Scalar>(qr.matrixQR(), qr.hCoeffs()).applyTransposeOnTheLeft(top.block(j0, j1, nb, right), work.block(0, j1, active, right));
    }
  }
  return top;
}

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
  Matrix solve(LeastSquaresReport* report, const std::string& what) { return solveLeading(n_, report, what); }

  /// Solves for the first `terms` unknowns alone (the fit of A's first `terms` columns): A's
  /// factor's leading block is the factor of those columns, so a graded basis gets every lower
  /// order's fit from one QR. Throws FitError when that block's rank is below `terms`.
  /// Without a report, the SVD is skipped when a bound on the singular values already passes the
  /// test, or when `known_full_rank`: the caller has seen a wider leading block pass it, which
  /// implies this one does (dropping columns cannot lower the smallest singular value nor raise
  /// the largest).
  Matrix solveLeading(int terms, LeastSquaresReport* report, const std::string& what, bool known_full_rank = false) {
    reduce();
    const int t = std::max(0, std::min(terms, n_));
    const Matrix r = work_.topLeftCorner(t, t).template triangularView<Eigen::Upper>();
    if (!report && rows_ >= t && (known_full_rank || clearlyFullRank(r))) {
      return r.template triangularView<Eigen::Upper>().solve(work_.block(0, n_, t, k_));
    }
    // Singular values of A equal those of its triangular factor R.
    // Divide and conquer: twice as fast as one-sided Jacobi at 56 terms (order 5), and backward
    // stable, which is what a rank decision at smax * max(m, n) * eps needs.
    Eigen::BDCSVD<Matrix> svd(r);
    const auto& s = svd.singularValues();
    const Scalar smax = t > 0 ? s(0) : Scalar(0);
    const Scalar tol = smax * Scalar(std::max<long>(rows_, t)) * std::numeric_limits<Scalar>::epsilon();
    int rank = 0;
    for (int i = 0; i < t; ++i) rank += s(i) > tol ? 1 : 0;
    LeastSquaresReport rep;
    rep.rows = rows_;
    rep.terms = t;
    rep.rank = rank;
    rep.condition = (t > 0 && s(t - 1) > 0) ? double(smax / s(t - 1))
                                             : std::numeric_limits<double>::infinity();
    if (report) *report = rep;
    if (rows_ < t) {
      throw FitError(what + " has " + std::to_string(t) + " terms and needs at least " +
                     std::to_string(t) + " stations; the table has " + std::to_string(rows_));
    }
    if (rank < t) {
      throw FitError(what + " needs at least " + std::to_string(t) +
                     " stations spread in all three dimensions; the design matrix of these " +
                     std::to_string(rows_) + " stations has rank " + std::to_string(rank) + " of " +
                     std::to_string(t) + " (stations in one plane or on one line?)");
    }
    // Full rank: R X = Q^T B by back substitution is the Householder least-squares solution.
    return r.template triangularView<Eigen::Upper>().solve(work_.block(0, n_, t, k_));
  }

 private:
  // Whether R passes the rank test below without its SVD: sigma_min >= 1 / |R^-1|_F and
  // sigma_max <= |R|_F, so when these bounds clear the test (by a factor 2 for the rounding of
  // R^-1, whose relative error is about cond(R) eps) the singular values can only agree. An
  // n^3 / 3 triangular inverse instead of the SVD; a block that fails it gets the SVD.
  bool clearlyFullRank(const Matrix& r) const {
    const Eigen::Index t = r.rows();
    if (t == 0) return true;
    const Matrix inverse = r.template triangularView<Eigen::Upper>().solve(Matrix::Identity(t, t));
    const Scalar lower = Scalar(1) / inverse.norm(), upper = r.norm();
    return std::isfinite(double(lower)) && lower > Scalar(2) * upper * Scalar(std::max<long>(rows_, long(t))) * std::numeric_limits<Scalar>::epsilon();
  }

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
