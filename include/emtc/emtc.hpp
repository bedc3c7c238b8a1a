// emtc: electromagnetic tracker calibration. What a C++ engine needs to load a calibration file
// and correct readings with it (targets emtc::io: Eigen and yaml-cpp):
//
//   const emtc::Calibrationd cal = emtc::io::readCalibration("cave.yaml");
//   const emtc::Correction<double> c = cal.correct(measured, emtc::OutOfVolume::Clamp);
//
// Fitting a calibration is <emtc/fitting.hpp> (Eigen only).
#pragma once

#include "emtc/calibration/calibration.hpp"
#include "emtc/calibration/compile.hpp"
#include "emtc/calibration/lattice.hpp"
#include "emtc/calibration/policies.hpp"
#include "emtc/calibration/hand_eye.hpp"
#include "emtc/calibration/registration.hpp"
#include "emtc/calibration/volume.hpp"
#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/core/pose.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/core/units.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/stream/tf_corrector.hpp"
