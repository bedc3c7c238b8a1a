// emtc_fit: fit a polynomial calibration to a calibration table and save it as YAML.
#include <cmath>
#include <ctime>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "emtc/fitter.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/report.hpp"
#include "emtc/io/table_csv.hpp"

namespace {

const char* const kUsage =
    "usage: emtc_fit TABLE.csv -o CAL.yaml [--order N|auto] [--max-order N] [--rotation rotvec|euler|none]\n"
    "                [--basis monomial|legendre] [--length-unit m|mm|cm|ft|in] [--provenance TEXT]\n"
    "  --order N        total degree of the correction polynomials (default 3)\n"
    "  --order auto     each output at the order (0..--max-order, default 6, and at least 3\n"
    "                   stations per term) with the lowest leave-one-out error (PRESS);\n"
    "                   prints the table it chose from\n"
    "  --rotation MODE  rotvec (default): error rotation as a rotation vector, any true orientation;\n"
    "                   euler: the seed's Euler-angle method (true orientation must be 0,0,0);\n"
    "                   none: position only (default for tables without orientation columns)\n"
    "  --basis B        monomial (the seed's, default) or legendre (same fits, better conditioned)\n"
    "  --length-unit U  unit of the table's lengths, stored in the calibration (default m)\n"
    "  --provenance T   free text kept in the calibration file (rig, date, who)\n";

std::string utcNow() {
  char buf[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

int fitMain(int argc, char** argv) {
  using namespace emtc;
  cli::Args args(argc, argv);
  std::string table_path, out_path, provenance;
  FitOptions options;
  bool rotation_given = false;
  LengthUnit unit = LengthUnit::Metre;
  std::ostringstream command;
  command << "emtc_fit";
  for (int i = 1; i < argc; ++i) command << ' ' << argv[i];
  while (!args.done()) {
    const std::string a = args.next();
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "-o" || a == "--output") {
      out_path = args.value(a);
    } else if (a == "--order") {
      const std::string v = args.value(a);
      if (v == "auto") {
        options.auto_order = true;
      } else {
        options.order = cli::parseInt(a, v);
        if (options.order < 0 || options.order > kMaxOrder) {
          throw cli::UsageError("--order must be 0.." + std::to_string(kMaxOrder) + " or auto");
        }
      }
    } else if (a == "--max-order") {
      options.max_order = cli::parseInt(a, args.value(a));
      if (options.max_order < 0 || options.max_order > kMaxOrder) {
        throw cli::UsageError("--max-order must be 0.." + std::to_string(kMaxOrder));
      }
    } else if (a == "--rotation") {
      const std::string v = args.value(a);
      const auto m = parseRotationMode(v);
      if (!m) throw cli::UsageError("--rotation: unknown mode '" + v + "' (rotvec, euler, none)");
      options.rotation = *m;
      rotation_given = true;
    } else if (a == "--length-unit") {
      const std::string v = args.value(a);
      const auto u = parseLengthUnit(v);
      if (!u) throw cli::UsageError("--length-unit: unknown unit '" + v + "' (m, mm, cm, ft, in)");
      unit = *u;
    } else if (a == "--basis") {
      const std::string v = args.value(a);
      if (v == "monomial") options.basis = BasisType::Monomial;
      else if (v == "legendre") options.basis = BasisType::Legendre;
      else throw cli::UsageError("--basis: unknown basis '" + v + "' (monomial, legendre)");
    } else if (a == "--provenance") {
      provenance = args.value(a);
    } else if (!a.empty() && a[0] == '-') {
      throw cli::UsageError("unknown option " + a);
    } else if (table_path.empty()) {
      table_path = a;
    } else {
      throw cli::UsageError("unexpected argument " + a);
    }
  }
  if (table_path.empty()) throw cli::UsageError("no calibration table given");
  if (out_path.empty()) throw cli::UsageError("no output file given (-o CAL.yaml)");

  const CalibrationTabled table = io::readCalibrationTable<double>(table_path, unit);
  if (!rotation_given && !table.hasOrientation()) options.rotation = RotationMode::None;
  Calibrationd cal = fitCalibration(table, options);
  std::string prov = "fitted " + utcNow() + " by: " + command.str() + "\ntable: " + table_path + " (" +
                     std::to_string(table.size()) + " stations)\n";
  if (!provenance.empty()) prov += provenance + "\n";
  cal.setProvenance(prov);
  io::writeCalibration(out_path, cal);

  const FitSummary& f = cal.fitSummary();
  std::cout << "emtc_fit: " << table_path << ": " << table.size() << " stations, lengths in "
            << toString(unit) << ", orientation "
            << (table.orientation == OrientationColumns::Quaternion
                    ? "as quaternions"
                    : table.orientation == OrientationColumns::SeedAngles ? "as seed angles" : "absent")
            << "\n";
  std::cout << "model: polynomial of order " << cal.order() << " (" << f.design.terms
            << " terms per output, " << (cal.basis().type() == BasisType::Legendre ? "Legendre polynomials" : "monomials")
            << " on the normalised calibration box), rotation "
            << toString(cal.rotationMode()) << "\n";
  if (!f.output_orders.empty()) {
    // The cross-validation table: leave-one-out RMS per order and output; * marks the choice.
    const bool euler = cal.rotationMode() == RotationMode::Euler;
    const char* names[] = {"x", "y", "z", euler ? "azimuth" : "wx", euler ? "elevation" : "wy", euler ? "roll" : "wz"};
    std::cout << "leave-one-out RMS error by order (PRESS; lengths in " << toString(unit) << ", rotations in deg):\n";
    std::cout << "  order";
    for (std::size_t c = 0; c < f.output_orders.size(); ++c) std::cout << "  " << std::string(11 - std::string(names[c]).size(), ' ') << names[c];
    std::cout << "\n";
    for (std::size_t o = 0; o < f.loo_rms.size(); ++o) {
      std::cout << "  " << std::string(5 - std::to_string(o).size(), ' ') << o;
      for (std::size_t c = 0; c < f.output_orders.size(); ++c) {
        const double v = f.loo_rms[o][c] * (c >= 3 ? 180.0 / EIGEN_PI : 1.0);
        std::string cell = std::isfinite(v) ? io::formatFixed(v, c >= 3 ? 3 : 4) : "-";
        if (f.output_orders[c] == int(o)) cell += "*";
        std::cout << "  " << std::string(11 - std::min<std::size_t>(11, cell.size()), ' ') << cell;
      }
      std::cout << "\n";
    }
    std::cout << "orders chosen:";
    for (std::size_t c = 0; c < f.output_orders.size(); ++c) std::cout << " " << names[c] << " " << f.output_orders[c];
    std::cout << "\n";
  }
  std::cout << "design matrix: rank " << f.design.rank << " of " << f.design.terms << ", condition number "
            << io::formatFixed(f.design.condition, 1) << "\n";
  std::cout << "training residuals on the calibration table:\n";
  io::printBeforeAfter(std::cout, f.residuals_before, f.residuals_after, unit, "fitted");
  std::cout << "wrote " << out_path << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_fit", [&] { return fitMain(argc, argv); });
}
