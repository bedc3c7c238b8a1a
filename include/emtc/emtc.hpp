// emtc: electromagnetic tracker calibration. Core library (Eigen only).
#pragma once

#include "emtc/calibration.hpp"
#include "emtc/calibration_table.hpp"
#include "emtc/error.hpp"
#include "emtc/fitter.hpp"
#include "emtc/least_squares.hpp"
#include "emtc/monomial_basis.hpp"
#include "emtc/rotation.hpp"
#include "emtc/statistics.hpp"
#include "emtc/units.hpp"
