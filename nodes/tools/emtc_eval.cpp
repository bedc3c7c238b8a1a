// emtc_eval: apply a calibration to a table's measured poses and report errors before and after.
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "emtc/models/common.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/report.hpp"
#include "emtc/io/table_csv.hpp"

namespace {

const char* const kUsage =
    "usage: emtc_eval CAL.yaml TABLE.csv [--json] [--residuals OUT.csv] [--length-unit m|mm|cm|ft|in]\n"
    "                 [--out-of-volume clamp|extrapolate|passthrough|drop]\n"
    "  --json            print one JSON object instead of the table\n"
    "  --residuals F     write per-point true, measured and corrected values to F (CSV)\n"
    "  --length-unit U   unit of the table's lengths (default: the calibration's)\n"
    "  --out-of-volume P what to do with readings outside the calibrated volume, as the node does\n"
    "                    (default clamp); points inside and outside are also reported apart\n"
    "  A calibration fitted with --register rigid carries the table's true poses from the\n"
    "  reference frame into the tracker frame before comparing.\n";

std::string residualsCsv(const emtc::CalibrationTabled& table, const std::vector<emtc::Posed>& corrected) {
  using emtc::io::formatExact;
  constexpr double kDeg = 180.0 / EIGEN_PI;
  const bool o = table.hasOrientation();
  std::ostringstream out;
  out << "# emtc_eval residuals of " << table.source << "; lengths in " << emtc::toString(table.length_unit)
      << ", angles in degrees\n";
  out << "line,true_x,true_y,true_z,meas_x,meas_y,meas_z,corr_x,corr_y,corr_z";
  if (o) {
    for (const char* p : {"true", "meas", "corr"}) out << ',' << p << "_qw," << p << "_qx," << p << "_qy," << p << "_qz";
    for (const char* p : {"true", "meas", "corr"}) out << ',' << p << "_azimuth," << p << "_elevation," << p << "_roll";
  }
  out << ",meas_error_d,corr_error_d";
  if (o) out << ",meas_error_angle,corr_error_angle";
  out << "\n";
  for (std::size_t i = 0; i < table.size(); ++i) {
    const auto& s = table.stations[i];
    const emtc::Posed* poses[] = {&s.true_pose, &s.measured, &corrected[i]};
    out << s.line;
    for (const auto* p : poses) {
      for (int k = 0; k < 3; ++k) out << ',' << formatExact(p->position[k]);
    }
    if (o) {
      for (const auto* p : poses) {
        const auto& q = p->orientation;
        out << ',' << formatExact(q.w()) << ',' << formatExact(q.x()) << ',' << formatExact(q.y()) << ','
            << formatExact(q.z());
      }
      for (const auto* p : poses) {
        const Eigen::Vector3d a = emtc::paperAnglesFromRotation(p->orientation) * kDeg;
        out << ',' << formatExact(a.x()) << ',' << formatExact(a.y()) << ',' << formatExact(a.z());
      }
    }
    const emtc::PoseError before = emtc::poseError(s.true_pose, s.measured, o);
    const emtc::PoseError after = emtc::poseError(s.true_pose, corrected[i], o);
    out << ',' << formatExact(before.d) << ',' << formatExact(after.d);
    if (o) out << ',' << formatExact(before.angle) << ',' << formatExact(after.angle);
    out << "\n";
  }
  return out.str();
}

int evalMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"--out-of-volume", "--residuals", "--length-unit"}) args.option(o);
  args.flag("--json");
  if (!args.parse(argc, argv)) return 0;
  std::string cal_path, table_path, residuals_path;
  const bool json = args.given("--json");
  std::optional<LengthUnit> unit;
  OutOfVolume policy = OutOfVolume::Clamp;
  if (args.given("--out-of-volume")) {
    const std::string v = args.value("--out-of-volume");
    const auto p = parseOutOfVolume(v);
    if (!p) throw cli::UsageError("--out-of-volume: unknown policy '" + v + "' (clamp, extrapolate, passthrough, drop)");
    policy = *p;
  }
  if (args.given("--residuals")) residuals_path = args.value("--residuals");
  if (args.given("--length-unit")) unit = cli::parseLengthUnitOption("--length-unit", args.value("--length-unit"));
  const auto& positionals = args.positionals(2);
  if (positionals.size() > 0) cal_path = positionals[0];
  if (positionals.size() > 1) table_path = positionals[1];
  if (table_path.empty()) throw cli::UsageError("need a calibration file and a table");

  const io::CalibrationFile file = io::readCalibrationFile(cal_path);
  const Calibrationd& cal = file.calibration;
  CalibrationTabled table = io::readCalibrationTable<double>(table_path, unit.value_or(cal.lengthUnit()));
  if (table.length_unit != cal.lengthUnit()) {
    // Work and report in the calibration's unit.
    const double scale = metresPer(table.length_unit) / metresPer(cal.lengthUnit());
    for (auto& s : table.stations) {
      s.true_pose.position *= scale;
      s.measured.position *= scale;
    }
    table.length_unit = cal.lengthUnit();
  }
  if (cal.registration()) table = registeredTable(table, *cal.registration());
  // Corrected as the node corrects: the out-of-volume policy, inside and outside apart.
  std::vector<Posed> corrected(table.size());
  std::vector<char> inside(table.size()), kept(table.size());
  for (std::size_t i = 0; i < table.size(); ++i) {
    const Correction<double> c = cal.correct(table.stations[i].measured, policy);
    corrected[i] = c.pose;
    kept[i] = c.kept ? 1 : 0;
    inside[i] = c.inside ? 1 : 0;
  }
  auto subset = [&](int where) {  // 1 inside, 0 outside, -1 all; dropped points are left out
    auto keep = [&](std::size_t i) { return kept[i] && (where < 0 || inside[i] == where); };
    std::vector<Posed> c;
    for (std::size_t i = 0; i < table.size(); ++i)
      if (keep(i)) c.push_back(corrected[i]);
    return std::make_pair(selectStations(table, keep), c);
  };
  const auto [kept_table, kept_corrected] = subset(-1);
  const ErrorStatistics before = uncorrectedStatistics(kept_table);
  const ErrorStatistics after = tableStatistics(kept_table, kept_corrected);
  if (!residuals_path.empty()) io::writeFileAtomically(residuals_path, residualsCsv(kept_table, kept_corrected));
  std::size_t n_inside = 0, n_dropped = 0;
  for (std::size_t i = 0; i < table.size(); ++i) {
    n_inside += inside[i] ? 1 : 0;
    n_dropped += kept[i] ? 0 : 1;
  }
  if (json) {
    // The before/after object of all points kept, with the inside / outside split added.
    std::string all = io::beforeAfterJson(before, after, table.length_unit);
    all.pop_back();  // the closing brace
    std::cout << all << ",\"inside\":" << n_inside << ",\"outside\":" << table.size() - n_inside << ",\"dropped\":" << n_dropped
              << ",\"out_of_volume\":\"" << toString(policy) << "\"";
    for (int where : {1, 0}) {
      const auto [t, c] = subset(where);
      std::cout << ",\"" << (where ? "inside" : "outside") << "_points\":";
      if (t.size() == 0) std::cout << "null";
      else std::cout << io::beforeAfterJson(uncorrectedStatistics(t), tableStatistics(t, c), table.length_unit);
    }
    const UncertaintyCoverage cov = uncertaintyCoverage(cal, kept_table, policy);
    if (cov.points > 0) {
      std::cout << ",\"uncertainty\":{\"points\":" << cov.points << ",\"position_within_1sigma\":" << io::formatExact(cov.position_1sigma)
                << ",\"position_within_2sigma\":" << io::formatExact(cov.position_2sigma);
      if (std::isfinite(cov.rotation_1sigma)) {
        std::cout << ",\"rotation_within_1sigma\":" << io::formatExact(cov.rotation_1sigma)
                  << ",\"rotation_within_2sigma\":" << io::formatExact(cov.rotation_2sigma);
      }
      std::cout << "}";
    }
    std::cout << "}\n";
    return 0;
  }
  std::cout << "emtc_eval: " << table_path << ": " << table.size() << " points (" << n_inside
            << " inside the calibrated volume, " << table.size() - n_inside << " outside, out_of_volume " << toString(policy);
  if (n_dropped) std::cout << ", " << n_dropped << " dropped";
  std::cout << "), calibration " << cal_path << " (";
  if (cal.modelType() == ModelType::Polynomial) std::cout << "polynomial order " << cal.order();
  else std::cout << (!file.report || file.report->settings.empty() ? std::string(toString(cal.modelType())) : file.report->settings);
  std::cout << ", rotation " << toString(cal.rotationMode()) << (cal.registration() ? std::string(", registered ") + (cal.registration()->type == RegistrationType::HandEye ? "hand-eye" : "rigidly") : std::string()) << ")\n";
  io::printBeforeAfter(std::cout, before, after, table.length_unit);
  const double gain_d = after.d.mean > 0 ? before.d.mean / after.d.mean : 0;
  std::cout << "mean |dd| " << io::formatFixed(before.d.mean, 3) << " -> " << io::formatFixed(after.d.mean, 3) << " "
            << toString(table.length_unit) << " (" << io::formatFixed(gain_d, 2) << "x smaller)";
  if (table.hasOrientation()) {
    std::cout << ", max rotation error " << io::formatFixed(before.angle.max, 2) << " -> "
              << io::formatFixed(after.angle.max, 2) << " deg";
  }
  std::cout << "\n";
  for (int where : {1, 0}) {
    const auto [t, c] = subset(where);
    if (t.size() == 0 || t.size() == kept_table.size()) continue;
    const ErrorStatistics b = uncorrectedStatistics(t), a = tableStatistics(t, c);
    std::cout << (where ? "inside " : "outside") << " (" << t.size() << " points): mean |dd| " << io::formatFixed(b.d.mean, 3)
              << " -> " << io::formatFixed(a.d.mean, 3) << ", max |dd| " << io::formatFixed(b.d.max, 3) << " -> "
              << io::formatFixed(a.d.max, 3) << " " << toString(table.length_unit);
    if (t.hasOrientation()) std::cout << ", mean rotation error " << io::formatFixed(b.angle.mean, 2) << " -> " << io::formatFixed(a.angle.mean, 2) << " deg";
    std::cout << "\n";
  }
  const UncertaintyCoverage cov = uncertaintyCoverage(cal, kept_table, policy);
  if (cov.points > 0) {
    // The model's own standard deviations against its errors: about 68% and 95% if calibrated.
    std::cout << "uncertainty (" << cov.points << " points): per-axis position errors within 1 / 2 sigma "
              << io::formatFixed(100 * cov.position_1sigma, 1) << "% / " << io::formatFixed(100 * cov.position_2sigma, 1) << "%";
    if (std::isfinite(cov.rotation_1sigma)) {
      std::cout << ", rotation " << io::formatFixed(100 * cov.rotation_1sigma, 1) << "% / " << io::formatFixed(100 * cov.rotation_2sigma, 1) << "%";
    }
    std::cout << " (a calibrated Gaussian: 68.3% / 95.4%)\n";
  }
  if (!residuals_path.empty()) std::cout << "wrote " << residuals_path << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_eval", [&] { return evalMain(argc, argv); });
}
