// emtc: what one correction costs, estimated from a calibration's structure (not timed, so that
// a model choice that weighs cost is the same on every machine). The constants are this
// project's bench_correction figures on a 2-core x86-64 (README "Performance"): a polynomial
// costs a fixed part and a few ns per term; a grid or a tabulated physics model a trilinear
// look-up; RBFs, look-ups and Gaussian processes a few ns per station they sum over.
#pragma once

#include <type_traits>
#include <variant>

#include "emtc/calibration/calibration.hpp"

namespace emtc {

/// Estimated ns per corrected pose (Calibration::correct under an out-of-volume policy).
template <typename Scalar>
double estimatedCorrectionNs(const Calibration<Scalar>& cal) {
  double ns = 45 + 1.6 * cal.basis().size();
  std::visit([&](const auto& f) {
    using F = std::decay_t<decltype(f)>;
    if constexpr (std::is_same_v<F, GridField<Scalar>> || std::is_same_v<F, PhysicsField<Scalar>>) ns += 12;
    else if constexpr (std::is_same_v<F, LookupField<Scalar>>) ns += 2.6 * double(f.centers().rows());
    else if constexpr (std::is_same_v<F, RbfField<Scalar>>) ns += 2.8 * double(f.centers().rows());
    else if constexpr (std::is_same_v<F, GpField<Scalar>>) ns += f.estimatedNs();
    else if constexpr (std::is_same_v<F, EnsembleField<Scalar>>) {
      for (const auto& m : f.members()) ns += estimatedCorrectionNs(m) - 30;  // one pose's overhead, not one per member
    }
  }, cal.field());
  return ns;
}

}  // namespace emtc
