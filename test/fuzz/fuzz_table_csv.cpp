// Fuzzes the calibration table reader: a table either parses with every value finite and every
// quaternion unit, or throws InputError naming the file and a line.
#include <sstream>

#include "emtc/io/table_csv.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  try {
    const emtc::CalibrationTabled t = emtc::io::parseCalibrationTable<double>(in, "fuzz.csv", emtc::LengthUnit::Foot);
    for (const auto& s : t.stations) {
      EMTC_FUZZ_CHECK(s.measured.position.allFinite() && s.true_pose.position.allFinite(), "stations are finite");
      EMTC_FUZZ_CHECK(s.measured.orientation.coeffs().allFinite() && s.true_pose.orientation.coeffs().allFinite(), "orientations are finite");
      EMTC_FUZZ_CHECK(std::abs(s.measured.orientation.norm() - 1) <= 1e-3 && std::abs(s.true_pose.orientation.norm() - 1) <= 1e-3, "unit quaternions");
    }
  } catch (const emtc::InputError& e) {
    emtc::fuzz::checkNamesWhere(e, "fuzz.csv", "");
  }
  return 0;
}
