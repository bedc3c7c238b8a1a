// emtc_compare: fit every model to a calibration table and compare them on a validation table.
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "emtc/fitting.hpp"
#include "emtc/io/report.hpp"
#include "emtc/io/table_csv.hpp"

namespace {

const char* const kUsage =
    "usage: emtc_compare CAL_TABLE.csv VAL_TABLE.csv [--length-unit U] [--rotation rotvec|euler|none]\n"
    "                    [--folds K] [--physics [--transmitter X,Y,Z[,QW,QX,QY,QZ]]] [--markdown]\n"
    "  Fits the polynomials of orders 1-7 (where the table allows), --order auto, and ridge, RBF,\n"
    "  grid and look-up models with their settings chosen by cross-validation on the calibration\n"
    "  table, the Gaussian process, and --model auto; prints each one's errors on the validation table\n"
    "  (corrections as fitted, no out-of-volume policy), fit time and correction time per pose.\n"
    "  --physics    also fit the physics model (the metal itself; slower), with the transmitter\n"
    "               at --transmitter in the table's frame (default the origin)\n"
    "  --markdown   print the table as Markdown (for docs/)\n";

struct Row {
  std::string name, chosen;
  emtc::ErrorStatistics after;
  double fit_s = 0, correct_ns = 0, cv = std::numeric_limits<double>::quiet_NaN();
  bool ok = false;
  std::string error;
};

int compareMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"--length-unit", "--rotation", "--folds", "--transmitter"}) args.option(o);
  args.flag("--physics");
  args.flag("--markdown");
  if (!args.parse(argc, argv)) return 0;
  std::string cal_path, val_path;
  LengthUnit unit = LengthUnit::Metre;
  FitOptions options;
  const bool rotation_given = args.given("--rotation"), markdown = args.given("--markdown"), physics = args.given("--physics");
  PhysicsSpec physics_options;
  SelectionOptions sel;
  if (args.given("--length-unit")) unit = cli::parseLengthUnitOption("--length-unit", args.value("--length-unit"));
  if (rotation_given) options.rotation = cli::parseRotationOption("--rotation", args.value("--rotation"));
  if (args.given("--folds")) {
    sel.folds = cli::parseInt("--folds", args.value("--folds"));
    if (sel.folds < 2) throw cli::UsageError("--folds must be at least 2");
  }
  if (args.given("--transmitter")) {
    cli::parseTransmitter("--transmitter", args.value("--transmitter"), &physics_options.transmitter_position,
                          &physics_options.transmitter_orientation);
    sel.physics = physics_options;  // --model auto's physics candidate, as emtc_fit --transmitter gives it
  }
  const auto& positionals = args.positionals(2);
  if (positionals.size() > 0) cal_path = positionals[0];
  if (positionals.size() > 1) val_path = positionals[1];
  if (val_path.empty()) throw cli::UsageError("need a calibration table and a validation table");
  const CalibrationTabled table = io::readCalibrationTable<double>(cal_path, unit);
  const CalibrationTabled val = io::readCalibrationTable<double>(val_path, unit);
  if (!rotation_given && !table.hasOrientation()) options.rotation = RotationMode::None;

  using Clock = std::chrono::steady_clock;
  std::vector<Row> rows;
  auto evaluate = [&](const std::string& name, const std::function<FitResult<double>()>& fit) {
    Row r;
    r.name = name;
    const auto t0 = Clock::now();
    try {
      const FitResult<double> fitted = fit();
      const Calibrationd& cal = fitted.calibration;
      r.fit_s = std::chrono::duration<double>(Clock::now() - t0).count();
      // Correction time: the whole validation table, repeated to at least 20 ms.
      std::vector<Posed> out(val.size());
      int reps = 0;
      const auto c0 = Clock::now();
      do {
        for (std::size_t i = 0; i < val.size(); ++i) out[i] = cal.correct(val.stations[i].measured);
        ++reps;
      } while (std::chrono::duration<double>(Clock::now() - c0).count() < 0.02);
      r.correct_ns = std::chrono::duration<double, std::nano>(Clock::now() - c0).count() / (double(reps) * double(val.size()));
      r.after = tableStatistics(val, out);
      const FitReport& f = fitted.report;
      if (f.chosen >= 0) {
        r.chosen = f.candidates[std::size_t(f.chosen)].label;
        r.cv = f.candidates[std::size_t(f.chosen)].cv_mean_d;
      } else if (cal.modelType() == ModelType::Physics) {
        r.chosen = f.settings.substr(f.settings.find(' ') + 1);  // dipoles, planes, residual, grid
      }
      r.ok = true;
    } catch (const FitError& e) {
      r.error = e.what();
    }
    rows.push_back(r);
  };
  for (int order = 1; order <= 7; ++order) {
    PolynomialSpec s;
    s.order = order;
    evaluate("polynomial order " + std::to_string(order), [&] { return fitPolynomial(table, s, options); });
  }
  {
    PolynomialSpec s;
    s.auto_order = true;
    evaluate("--order auto", [&] { return fitPolynomial(table, s, options); });
  }
  for (const char* family : {"ridge", "rbf", "grid", "lookup"}) {
    evaluate(family, [&] { return fitSelected(table, candidateModels(table, sel, family), options, sel); });
  }
  evaluate("gp", [&] { return fitModel(table, GpSpec{}, options); });
  evaluate("--model auto", [&] { return fitSelected(table, candidateModels(table, sel), options, sel); });
  if (physics) {
    evaluate("physics", [&] { return fitPhysics(table, physics_options, options); });
  }

  const CalibrationTabled& t = val;
  const ErrorStatistics before = uncorrectedStatistics(t);
  const bool o = t.hasOrientation();
  std::cout << "emtc_compare: fitted to " << cal_path << " (" << table.size() << " stations), validated on " << val_path
            << " (" << val.size() << " points); lengths in " << toString(unit) << ", angles in deg; cross-validation " << sel.folds
            << "-fold x " << sel.repeats << " on the calibration table only\n";
  auto fmt = [](double v, int d) { return std::isfinite(v) ? emtc::io::formatFixed(v, d) : std::string("-"); };
  const int dig = unit == LengthUnit::Millimetre ? 3 : 4;
  if (markdown) {
    std::cout << "| model | chosen setting | CV mean \\|dd\\| | mean \\|dd\\| | RMS \\|dd\\| | p95 \\|dd\\| | max \\|dd\\| |";
    if (o) std::cout << " mean angle | p95 angle | max angle |";
    std::cout << " fit s | correct ns/pose |\n|---|---|---:|---:|---:|---:|---:|";
    if (o) std::cout << "---:|---:|---:|";
    std::cout << "---:|---:|\n";
    std::cout << "| uncorrected | | | " << fmt(before.d.mean, dig) << " | " << fmt(before.d.rms, dig) << " | " << fmt(before.d.p95, dig)
              << " | " << fmt(before.d.max, dig) << " |";
    if (o) std::cout << " " << fmt(before.angle.mean, 3) << " | " << fmt(before.angle.p95, 3) << " | " << fmt(before.angle.max, 3) << " |";
    std::cout << " | |\n";
    for (const Row& r : rows) {
      if (!r.ok) {
        std::cout << "| " << r.name << " | not fitted: " << r.error << " |";
        for (int c = 0; c < (o ? 10 : 7); ++c) std::cout << " |";
        std::cout << "\n";
        continue;
      }
      std::cout << "| " << r.name << " | " << r.chosen << " | " << fmt(r.cv, dig) << " | " << fmt(r.after.d.mean, dig) << " | "
                << fmt(r.after.d.rms, dig) << " | " << fmt(r.after.d.p95, dig) << " | " << fmt(r.after.d.max, dig) << " |";
      if (o) std::cout << " " << fmt(r.after.angle.mean, 3) << " | " << fmt(r.after.angle.p95, 3) << " | " << fmt(r.after.angle.max, 3) << " |";
      std::cout << " " << fmt(r.fit_s, 3) << " | " << fmt(r.correct_ns, 0) << " |\n";
    }
    return 0;
  }
  std::cout << std::left << std::setw(22) << "model" << std::right << std::setw(10) << "mean|dd|" << std::setw(10) << "rms"
            << std::setw(10) << "p95" << std::setw(10) << "max";
  if (o) std::cout << std::setw(9) << "mean deg" << std::setw(9) << "p95" << std::setw(9) << "max";
  std::cout << std::setw(9) << "fit s" << std::setw(10) << "ns/pose" << "  chosen setting (CV mean |dd|)\n";
  auto line = [&](const std::string& name, const ErrorStatistics& s) {
    std::cout << std::left << std::setw(22) << name << std::right << std::setw(10) << fmt(s.d.mean, dig) << std::setw(10)
              << fmt(s.d.rms, dig) << std::setw(10) << fmt(s.d.p95, dig) << std::setw(10) << fmt(s.d.max, dig);
    if (o) std::cout << std::setw(9) << fmt(s.angle.mean, 3) << std::setw(9) << fmt(s.angle.p95, 3) << std::setw(9) << fmt(s.angle.max, 3);
  };
  line("uncorrected", before);
  std::cout << "\n";
  for (const Row& r : rows) {
    if (!r.ok) {
      std::cout << std::left << std::setw(22) << r.name << " not fitted: " << r.error << "\n";
      continue;
    }
    line(r.name, r.after);
    std::cout << std::setw(9) << fmt(r.fit_s, 3) << std::setw(10) << fmt(r.correct_ns, 0);
    if (!r.chosen.empty()) std::cout << "  " << r.chosen << " (" << fmt(r.cv, dig) << ")";
    std::cout << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_compare", [&] { return compareMain(argc, argv); });
}
