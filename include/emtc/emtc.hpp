// emtc: electromagnetic tracker calibration. Core library (Eigen only).
#pragma once

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/models/polynomial/fit.hpp"
#include "emtc/numerics/least_squares.hpp"
#include "emtc/numerics/polynomial_basis.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/core/statistics.hpp"
#include "emtc/core/units.hpp"
