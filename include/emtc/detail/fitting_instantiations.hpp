// emtc: the double instantiations of the fitting templates, for builds that compile them once.
//
// The library stays header-only. A program built from many translation units that each fit or
// select models (emtc's own tools and tests) instantiates the whole model selection in every one
// of them (about 100 s of compile each); linking the target emtc::fitting (src/fitting/*.cpp)
// defines EMTC_FITTING_COMPILED, which declares these instantiations extern here.
#pragma once

#include "emtc/fitting.hpp"

// Four groups, one translation unit each (so that they compile side by side): `GROUP(extern)`
// declares a group's instantiations, `GROUP()` defines them.
#define EMTC_FITTING_LOCAL_MODELS(EXTERN)                                                                                     \
  EXTERN template FitResult<double> fitPolynomial<double>(const CalibrationTable<double>&, const PolynomialSpec&,             \
                                                          const FitOptions&);                                                 \
  EXTERN template FitResult<double> fitGrid<double>(const CalibrationTable<double>&, const GridSpec&, const FitOptions&);     \
  EXTERN template FitResult<double> fitLookup<double>(const CalibrationTable<double>&, const LookupSpec&, const FitOptions&);
#define EMTC_FITTING_KERNEL_MODELS(EXTERN)                                                                                    \
  EXTERN template FitResult<double> fitRbf<double>(const CalibrationTable<double>&, const RbfSpec&, const FitOptions&);       \
  EXTERN template FitResult<double> fitGp<double>(const CalibrationTable<double>&, const GpSpec&, const FitOptions&);
#define EMTC_FITTING_ANY_MODEL(EXTERN) \
  EXTERN template FitResult<double> fitModel<double>(const CalibrationTable<double>&, const ModelSpec&, const FitOptions&);
#define EMTC_FITTING_SELECTION(EXTERN)                                                                                        \
  EXTERN template FitResult<double> fitRequested<double>(const CalibrationTable<double>&, const FitRequest&, const FitOptions&, \
                                                         const SelectionOptions&);                                            \
  EXTERN template FitResult<double> fitSelected<double>(const CalibrationTable<double>&, const std::vector<ModelSpec>&,       \
                                                        const FitOptions&, const SelectionOptions&,                           \
                                                        std::vector<std::optional<Calibration<double>>>*);                    \
  EXTERN template FitReport::Candidate crossValidate<double>(const CalibrationTable<double>&, const ModelSpec&,               \
                                                             const FitOptions&, const SelectionOptions&);                     \
  EXTERN template HeldOut heldOutErrors<double>(const CalibrationTable<double>&, const ModelSpec&, const FitOptions&,         \
                                                const std::vector<std::vector<int>>&, bool);                                  \
  EXTERN template std::vector<LearningPoint> learningCurve<double>(const CalibrationTable<double>&,                           \
                                                                   const std::vector<ModelSpec>&, const FitOptions&,          \
                                                                   const SelectionOptions&, int);

#ifdef EMTC_FITTING_COMPILED
namespace emtc {
EMTC_FITTING_LOCAL_MODELS(extern)
EMTC_FITTING_KERNEL_MODELS(extern)
EMTC_FITTING_ANY_MODEL(extern)
EMTC_FITTING_SELECTION(extern)
}  // namespace emtc
#endif
