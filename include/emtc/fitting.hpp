// emtc: fitting calibrations (Eigen only, target emtc::emtc): every model behind one ModelSpec,
// k-fold model selection, learning curves, rigid registration of a reference frame.
//
//   const emtc::FitResult<double> fit = emtc::fitPolynomial(table, emtc::PolynomialSpec{3});
//   const emtc::FitResult<double> best = emtc::fitRequested(table, emtc::FitRequest{}, {}, {});
#pragma once

#include "emtc/calibration/calibration.hpp"
#include "emtc/calibration/hand_eye_fit.hpp"
#include "emtc/calibration/registration.hpp"
#include "emtc/core/calibration_table.hpp"
#include "emtc/core/statistics.hpp"
#include "emtc/models/common.hpp"
#include "emtc/models/model_spec.hpp"
#include "emtc/selection/candidates.hpp"
#include "emtc/selection/cross_validation.hpp"
#include "emtc/selection/error_estimate.hpp"
#include "emtc/selection/learning_curve.hpp"

// emtc::fitting (a compiled library of the double instantiations) declares them extern here.
#include "emtc/detail/fitting_instantiations.hpp"
