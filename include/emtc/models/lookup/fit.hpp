// emtc: fitting Bryson's weighted look-up model to a calibration table.
#pragma once

#include <limits>
#include <sstream>
#include <string>

#include "emtc/models/common.hpp"
#include "emtc/models/lookup/field.hpp"

namespace emtc {

/// The look-up model's settings: weight function and radius (normalised units: the box is [-1, 1]^3).
struct LookupSpec {
  LookupWeight weight = LookupWeight::Bump;
  double radius = 0.5;

  std::string label() const {
    std::ostringstream s;
    s.precision(3);
    s << "lookup " << toString(weight) << " radius " << radius;
    return s.str();
  }
  std::string family() const { return "lookup"; }
};

/// Bryson's weighted look-up over the stations.
template <typename Scalar>
FitResult<Scalar> fitLookup(const CalibrationTable<Scalar>& table, const LookupSpec& spec, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  checkTable(table, mode);
  const ScatteredData<Scalar> d(table, mode, options);
  FitReport summary;
  summary.design.rows = d.u.rows();
  summary.design.terms = int(d.u.rows());
  summary.design.rank = int(d.u.rows());
  summary.design.condition = std::numeric_limits<double>::quiet_NaN();
  return scatteredFit(table, d, options, LookupField<Scalar>(d.u, d.b, spec.weight, Scalar(spec.radius)), std::move(summary),
                      spec.label());
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/local_models.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_FIT_LOOKUP_INSTANTIATION(EXTERN) \
  EXTERN template FitResult<double> fitLookup<double>(const CalibrationTable<double>&, const LookupSpec&, const FitOptions&);
#ifdef EMTC_FITTING_COMPILED
EMTC_FIT_LOOKUP_INSTANTIATION(extern)
#endif

}  // namespace emtc
