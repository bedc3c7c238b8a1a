// Fuzzes the calibration table reader and the self-calibration's live table reader over the
// same input: a table either parses with every value finite and every quaternion unit, or
// throws InputError naming the file and a line; a live table the same, and when both read it,
// its station rows are the table's stations, in order.
#include <sstream>

#include "emtc/io/table_csv.hpp"
#include "emtc/online/live_table.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  emtc::CalibrationTabled t;
  bool table_read = false;
  try {
    t = emtc::io::parseCalibrationTable<double>(in, "fuzz.csv", emtc::LengthUnit::Foot);
    table_read = true;
    for (const auto& s : t.stations) {
      EMTC_FUZZ_CHECK(s.measured.position.allFinite() && s.true_pose.position.allFinite(), "stations are finite");
      EMTC_FUZZ_CHECK(s.measured.orientation.coeffs().allFinite() && s.true_pose.orientation.coeffs().allFinite(), "orientations are finite");
      EMTC_FUZZ_CHECK(std::abs(s.measured.orientation.norm() - 1) <= 1e-3 && std::abs(s.true_pose.orientation.norm() - 1) <= 1e-3, "unit quaternions");
    }
  } catch (const emtc::InputError& e) {
    emtc::fuzz::checkNamesWhere(e, "fuzz.csv", "");
  }
  std::istringstream live_in(text);
  try {
    const emtc::LiveTable live = emtc::io::parseLiveTable(live_in, "live.csv", emtc::LengthUnit::Foot);
    std::size_t k = 0;
    for (const emtc::LiveTableRecord& r : live.records) {
      if (r.is_change) {
        EMTC_FUZZ_CHECK(std::isfinite(r.change.t) && r.change.region.min().allFinite() && r.change.region.max().allFinite(), "changes are finite");
        EMTC_FUZZ_CHECK((r.change.region.min().array() <= r.change.region.max().array()).all(), "change regions are boxes");
        continue;
      }
      EMTC_FUZZ_CHECK(std::isfinite(r.station.t), "station times are finite");
      EMTC_FUZZ_CHECK(table_read && k < t.size(), "a live table's rows are a table's stations");
      EMTC_FUZZ_CHECK(r.station.station.measured.position == t.stations[k].measured.position, "the same stations, in order");
      ++k;
    }
    EMTC_FUZZ_CHECK(k == 0 || k == t.size(), "every station of the table is a row of the live table");
  } catch (const emtc::InputError& e) {
    emtc::fuzz::checkNamesWhere(e, "live.csv", "");
  }
  return 0;
}
