// emtc: hand-eye registration jointly with the distortion correction. A registration computed
// on raw readings is biased by the distortion (the lever arm and X's rotation absorb whatever
// the metal does where the marker happened to be turned); so registration and an order-3
// correction alternate: register, fit the correction to the registered table, correct the
// readings, re-register on the corrected readings. The correction's affine part and Y trade off
// (a polynomial can absorb a rigid shift of the truth); X cannot be absorbed, since the
// correction sees the sensor's position only, so it is X the alternation improves.
#pragma once

#include <vector>

#include "emtc/calibration/hand_eye.hpp"
#include "emtc/models/model_spec.hpp"

namespace emtc {

struct JointHandEye {
  HandEyeResult hand_eye;          ///< at the last pass, on corrected readings
  std::vector<double> pass_rms;    ///< RMS position residual of the registration at each pass (0: raw readings)
  int order = 0;                   ///< of the polynomial correction alternated with
};

/// `passes` alternations of hand-eye registration and a polynomial correction (order 3, or the
/// highest the stations over-determine twice). Throws FitError for an unobservable table.
inline JointHandEye jointHandEye(const CalibrationTabled& recorded, const FitOptions& options, int passes = 4,
                                 const HandEyeOptions& o = {}) {
  JointHandEye j;
  j.hand_eye = estimateHandEye(recorded, o);
  auto rms = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x * x;
    return v.empty() ? 0.0 : std::sqrt(s / double(v.size()));
  };
  j.pass_rms.push_back(rms(j.hand_eye.position_residual));
  j.order = 3;
  while (j.order > 0 && long(recorded.size()) < 2 * long(termCount(j.order))) --j.order;
  if (j.order == 0) return j;
  FitOptions fo = options;
  if (fo.rotation == RotationMode::Euler) fo.rotation = RotationMode::RotVec;
  for (int pass = 0; pass < passes; ++pass) {
    const CalibrationTabled table = registeredTable(recorded, j.hand_eye.registration());
    const Calibrationd cal = fitPolynomial(table, PolynomialSpec{j.order}, fo).calibration;
    CalibrationTabled corrected = recorded;
    for (auto& s : corrected.stations) s.measured = cal.correct(s.measured);
    j.hand_eye = refineHandEye(corrected, j.hand_eye, o);
    j.pass_rms.push_back(rms(j.hand_eye.position_residual));
  }
  return j;
}

}  // namespace emtc
