// emtc_fit: fit a calibration (any model) to a calibration table and save it as YAML.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "emtc/calibration/compile.hpp"
#include "emtc/fitting.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/report.hpp"
#include "emtc/io/table_csv.hpp"

namespace {

const char* const kUsage =
    "usage: emtc_fit TABLE.csv -o CAL.yaml [--model M] [--order N|auto] [--max-order N]\n"
    "                [--rotation rotvec|euler|none] [--basis monomial|legendre] [--length-unit m|mm|cm|ft|in]\n"
    "                [model settings] [--register rigid] [--margin LEN] [--folds K] [--learning-curve]\n"
    "                [--max-correction-ns N] [--repeats R] [--exact] [--provenance TEXT]\n"
    "  --model M        auto (default when neither --model nor --order is given): every model and\n"
    "                   setting below, chosen by cross-validation on this table (spatial blocks\n"
    "                   when the stations cluster, repeated, the worst 10% of stations left out of\n"
    "                   the score, then the cheapest within one standard error of the best); or\n"
    "                   one of polynomial, ridge, rbf, grid, lookup, gp (Gaussian process, with a\n"
    "                   standard deviation per correction), physics, with the settings not given\n"
    "                   chosen by cross-validation. Prints the table it chose from and the stations\n"
    "                   that disagree with their neighbours.\n"
    "  --order N        total degree of the correction polynomials (alone: the seed's polynomial)\n"
    "  --order auto     each output at the order (0..--max-order, default 7, and at least 2\n"
    "                   stations per term) with the lowest cross-validated error (10-fold, held-out\n"
    "                   stations corrected under clamp; leave-one-out by PRESS above 20000\n"
    "                   stations); prints the table it chose from\n"
    "  --rotation MODE  rotvec (default): error rotation as a rotation vector, any true orientation;\n"
    "                   euler: the seed's Euler-angle method (true orientation must be 0,0,0);\n"
    "                   none: position only (default for tables without orientation columns)\n"
    "  --basis B        monomial (the seed's, default) or legendre (same fits, better conditioned)\n"
    "  --length-unit U  unit of the table's lengths, stored in the calibration (default m)\n"
    "  model settings:  --ridge LAMBDA (ridge), --kernel r|r3 and --smoothing S (rbf),\n"
    "                   --grid-nodes N and --smoothing S (grid), --weight linear|bump and --radius R\n"
    "                   (lookup; R in normalised units, the box is [-1,1]^3), --distorters N and\n"
    "                   --transmitter X,Y,Z[,QW,QX,QY,QZ]|none (physics: induced dipoles to fit, and the\n"
    "                   transmitter's pose in the table's frame, default the origin; physics is a\n"
    "                   candidate of --model auto unless none)\n"
    "  --register rigid|hand-eye\n"
    "                   true poses are in another frame (robot base, optical tracker): estimate the\n"
    "                   transform to the tracker frame, store it, and fit the correction to the\n"
    "                   registered true poses. rigid: Umeyama on positions and the mounting rotation;\n"
    "                   hand-eye: the true poses are the marker's (tool flange's) poses in the\n"
    "                   reference frame, and both the reference frame (Y) and the sensor on the\n"
    "                   marker (X, with its lever arm) are estimated (AX = YB), robustly and\n"
    "                   alternating with an order-3 correction\n"
    "  --margin LEN     readings this far outside the stations' box and hull still count as inside\n"
    "  --folds K        k of the k-fold cross-validation of the model choice (default 5)\n"
    "  --repeats R      fold splits the choice averages over (default 2)\n"
    "  --max-correction-ns N  do not choose models estimated to cost more per correction\n"
    "                   (default 5000 ns, about the node's own work per transform; 0: no limit)\n"
    "  --learning-curve print the cross-validated error against the number of stations per model\n"
    "  --exact          store the model only. By default an RBF, look-up, Gaussian process or ensemble\n"
    "                   is also compiled: tabulated on a tricubic lattice over the volume, so that it\n"
    "                   corrects in O(1), with its measured deviation from the exact model stored (at\n"
    "                   most 1% of the largest correction and 10% of the held-out error; else the\n"
    "                   model stays exact and emtc_fit says why)\n"
    "  --provenance T   free text kept in the calibration file (rig, date, who)\n";

std::string utcNow() {
  char buf[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

int fitMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"-o,--output", "--model", "--order", "--max-order", "--rotation", "--basis", "--length-unit", "--ridge",
                        "--kernel", "--smoothing", "--grid-nodes", "--weight", "--radius", "--distorters", "--transmitter",
                        "--register", "--margin", "--folds", "--provenance", "--repeats", "--max-correction-ns"}) {
    args.option(o);
  }
  args.flag("--learning-curve");
  args.flag("--exact");
  if (!args.parse(argc, argv)) return 0;
  std::string table_path, out_path, provenance;
  FitOptions options;
  SelectionOptions sel;
  FitRequest request;  // what was asked for; the rest is chosen by cross-validation
  LengthUnit unit = LengthUnit::Metre;
  std::ostringstream command;
  command << "emtc_fit";
  for (int i = 1; i < argc; ++i) command << ' ' << argv[i];
  auto given = [&](const char* name) { return args.given(name); };
  auto text = [&](const char* name) { return args.value(name); };
  if (given("--output")) out_path = text("--output");
  if (given("--model")) {
    const std::string v = text("--model");
    if (v == "auto") {
      request.model_auto = true;
    } else if (v == "ridge" || parseModelType(v)) {
      request.model = v;
    } else {
      throw cli::UsageError("--model: unknown model '" + v + "' (auto, polynomial, ridge, rbf, grid, lookup, gp, physics)");
    }
  }
  if (given("--ridge")) {
    request.ridge = cli::parseDouble("--ridge", text("--ridge"));
    if (!(*request.ridge > 0)) throw cli::UsageError("--ridge must be positive");
  }
  if (given("--smoothing")) {
    request.smoothing = cli::parseDouble("--smoothing", text("--smoothing"));
    if (!(*request.smoothing >= 0)) throw cli::UsageError("--smoothing must be 0 or positive");
  }
  if (given("--radius")) {
    request.radius = cli::parseDouble("--radius", text("--radius"));
    if (!(*request.radius > 0)) throw cli::UsageError("--radius must be positive");
  }
  if (given("--grid-nodes")) {
    request.grid_nodes = cli::parseInt("--grid-nodes", text("--grid-nodes"));
    if (*request.grid_nodes < 2 || *request.grid_nodes > 64) throw cli::UsageError("--grid-nodes must be 2..64");
  }
  if (given("--distorters")) {
    request.distorters = cli::parseInt("--distorters", text("--distorters"));
    if (*request.distorters < 0 || *request.distorters > 8) throw cli::UsageError("--distorters must be 0..8");
  }
  if (given("--transmitter") && text("--transmitter") == "none") {
    sel.physics.reset();  // not a candidate of --model auto
  } else if (given("--transmitter")) {
    cli::parseTransmitter("--transmitter", text("--transmitter"), &request.physics.transmitter_position, &request.physics.transmitter_orientation);
  }
  if (given("--kernel")) {
    const std::string v = text("--kernel");
    request.kernel = parseRbfKernel(v);
    if (!request.kernel) throw cli::UsageError("--kernel: unknown kernel '" + v + "' (r, r3)");
  }
  if (given("--weight")) {
    const std::string v = text("--weight");
    request.weight = parseLookupWeight(v);
    if (!request.weight) throw cli::UsageError("--weight: unknown weight '" + v + "' (linear, bump)");
  }
  const bool register_rigid = given("--register") && text("--register") == "rigid";
  const bool register_hand_eye = given("--register") && text("--register") == "hand-eye";
  if (given("--register") && !register_rigid && !register_hand_eye) {
    throw cli::UsageError("--register: unknown registration '" + text("--register") + "' (rigid, hand-eye)");
  }
  if (given("--margin")) {
    options.volume_margin = cli::parseDouble("--margin", text("--margin"));
    if (!(options.volume_margin >= 0)) throw cli::UsageError("--margin must be 0 or positive");
  }
  if (given("--folds")) {
    sel.folds = cli::parseInt("--folds", text("--folds"));
    if (sel.folds < 2) throw cli::UsageError("--folds must be at least 2");
  }
  if (given("--repeats")) {
    sel.repeats = cli::parseInt("--repeats", text("--repeats"));
    if (sel.repeats < 1) throw cli::UsageError("--repeats must be at least 1");
  }
  if (given("--max-correction-ns")) {
    sel.max_correction_ns = cli::parseDouble("--max-correction-ns", text("--max-correction-ns"));
    if (!(sel.max_correction_ns >= 0)) throw cli::UsageError("--max-correction-ns must be 0 (no limit) or positive");
  }
  const bool learning_curve = given("--learning-curve");
  if (given("--order")) {
    const std::string v = text("--order");
    if (v == "auto") {
      request.auto_order = true;
    } else {
      request.order = cli::parseInt("--order", v);
      if (*request.order < 0 || *request.order > kMaxOrder) {
        throw cli::UsageError("--order must be 0.." + std::to_string(kMaxOrder) + " or auto");
      }
    }
  }
  if (given("--max-order")) {
    request.max_order = cli::parseInt("--max-order", text("--max-order"));
    if (request.max_order < 0 || request.max_order > kMaxOrder) {
      throw cli::UsageError("--max-order must be 0.." + std::to_string(kMaxOrder));
    }
  }
  const bool rotation_given = given("--rotation");
  if (rotation_given) options.rotation = cli::parseRotationOption("--rotation", text("--rotation"));
  if (given("--length-unit")) unit = cli::parseLengthUnitOption("--length-unit", text("--length-unit"));
  if (given("--basis")) {
    const std::string v = text("--basis");
    if (v == "monomial") request.basis = BasisType::Monomial;
    else if (v == "legendre") request.basis = BasisType::Legendre;
    else throw cli::UsageError("--basis: unknown basis '" + v + "' (monomial, legendre)");
  }
  if (given("--provenance")) provenance = text("--provenance");
  const auto& positionals = args.positionals(1);
  if (!positionals.empty()) table_path = positionals[0];
  if (table_path.empty()) throw cli::UsageError("no calibration table given");
  if (out_path.empty()) throw cli::UsageError("no output file given (-o CAL.yaml)");

  const bool order_given = request.order || request.auto_order;
  if (request.model_auto && (request.model || order_given)) throw cli::UsageError("--model auto chooses the model and order; drop --order / the other --model");
  const CalibrationTabled recorded = io::readCalibrationTable<double>(table_path, unit);
  if (!rotation_given && !recorded.hasOrientation()) options.rotation = RotationMode::None;
  sel.max_order = std::max(request.max_order, 1);
  std::optional<Registrationd> registration;
  std::optional<JointHandEye> hand_eye;
  if (register_rigid) registration = estimateRegistration(recorded);
  if (register_hand_eye) {
    hand_eye = jointHandEye(recorded, options);
    registration = hand_eye->hand_eye.registration();
  }
  const CalibrationTabled table = registration ? registeredTable(recorded, *registration) : recorded;

  // The candidates: the models asked for, with the settings given fixed and the rest open.
  const std::vector<ModelSpec> candidates = candidatesFor(table, request, sel);
  FitResult<double> fitted = candidates.size() == 1 ? fitModel(table, candidates[0], options) : fitSelected(table, candidates, options, sel);
  std::string prov = "fitted " + utcNow() + " by: " + command.str() + "\ntable: " + table_path + " (" +
                     std::to_string(table.size()) + " stations)\n";
  if (!provenance.empty()) prov += provenance + "\n";
  // The error model (per-place uncertainty for PoseWithCovarianceStamped) from held-out errors.
  const Calibrationd with_errors = withHeldOutErrorModel(fitted.calibration, table, chosenSpec(candidates, fitted.report), options, sel, &fitted.report);
  const Calibrationd exact_cal = with_errors.withRegistration(registration).withProvenance(prov);
  std::optional<CompileResult<double>> compiled;
  if (!given("--exact") && worthCompiling(exact_cal.modelType())) compiled = compileCalibration(exact_cal);
  const Calibrationd& cal = compiled ? compiled->calibration : exact_cal;
  io::writeCalibration(out_path, cal, &fitted.report);

  const FitReport& f = fitted.report;
  std::cout << "emtc_fit: " << table_path << ": " << table.size() << " stations, lengths in "
            << toString(unit) << ", orientation "
            << (table.orientation == OrientationColumns::Quaternion
                    ? "as quaternions"
                    : table.orientation == OrientationColumns::PaperAngles ? "as seed angles" : "absent")
            << "\n";
  auto cell = [](double v, int d) { return std::isfinite(v) ? io::formatFixed(v, d) : std::string("-"); };
  if (!f.candidates.empty()) {
    // The cross-validation table the model was chosen from; * marks the choice.
    const bool o = table.hasOrientation();
    std::cout << "cross-validation on the calibration table (" << f.cv_scheme << "; held-out stations corrected as\n"
              << "the node would, out_of_volume clamp; lengths in " << toString(unit)
              << "; score: mean |dd| without the 10% of stations every model misses most; se: its paired\n"
              << "standard error against the best; ns: estimated cost per correction):\n";
    std::cout << "  " << io::pad("model", 42, true) << io::pad("score", 10) << io::pad("se", 9) << io::pad("mean |dd|", 11)
              << io::pad("p95", 10) << (o ? io::pad("mean deg", 10) : "") << io::pad("ns", 8) << "\n";
    for (std::size_t i = 0; i < f.candidates.size(); ++i) {
      const auto& c = f.candidates[i];
      std::cout << (int(i) == f.chosen ? "* " : "  ") << io::pad(c.label, 42, true) << io::pad(cell(c.cv_score, 4), 10)
                << io::pad(cell(c.cv_se, 4), 9) << io::pad(cell(c.cv_mean_d, 4), 11) << io::pad(cell(c.cv_p95_d, 4), 10)
                << (o ? io::pad(cell(c.cv_mean_angle * 180 / EIGEN_PI, 3), 10) : "") << io::pad(cell(c.correction_ns, 0), 8)
                << (c.note.empty() ? "" : "  " + c.note) << "\n";
    }
    for (const auto& s : f.suspects) {
      std::cout << "suspect station: " << table.source << (s.line > 0 ? ":" + std::to_string(s.line) : "") << " (station "
                << s.index << "): every model misses it by about " << io::formatFixed(s.error, 4) << " " << toString(unit)
                << " held out, " << io::formatFixed(s.error / s.typical, 1)
                << "x the typical station; check its true pose, or metal next to it"
                << (s.excluded ? " (left out of the fit: the model cross-validates better without the suspect stations)" : "") << "\n";
    }
  }
  if (learning_curve) {
    // One curve per model family: its setting chosen above (or its first candidate).
    const std::vector<ModelSpec> specs = bestPerFamily(candidates, f.candidates);
    const auto curve = learningCurve(table, specs, options, sel);
    std::cout << "learning curve (" << sel.folds << "-fold cross-validated mean |dd| in " << toString(unit)
              << " on nested random subsets):\n  " << io::pad("model", 42, true) << io::pad("stations", 10)
              << io::pad("mean |dd|", 11) << (table.hasOrientation() ? io::pad("mean deg", 10) : "") << "\n";
    for (const LearningPoint& p : curve) {
      std::cout << "  " << io::pad(p.label, 42, true) << io::pad(std::to_string(p.stations), 10) << io::pad(cell(p.cv_mean_d, 4), 11)
                << (table.hasOrientation() ? io::pad(cell(p.cv_mean_angle * 180 / EIGEN_PI, 3), 10) : "") << "\n";
    }
  }
  if (registration) {
    const Eigen::Vector3d t = registration->translation;
    const Eigen::Vector3d w = logRotation(registration->rotation) * 180 / EIGEN_PI;
    std::cout << "registration (reference frame -> tracker frame): translation [" << io::formatFixed(t.x(), 4) << ", "
              << io::formatFixed(t.y(), 4) << ", " << io::formatFixed(t.z(), 4) << "] " << toString(unit)
              << ", rotation vector [" << io::formatFixed(w.x(), 3) << ", " << io::formatFixed(w.y(), 3) << ", "
              << io::formatFixed(w.z(), 3) << "] deg, sensor offset "
              << io::formatFixed(rotationAngle(registration->sensor_offset, Eigen::Quaterniond::Identity()) * 180 / EIGEN_PI, 3)
              << " deg";
    if (hand_eye) {
      const HandEyeResult& h = hand_eye->hand_eye;
      const Eigen::Vector3d l = registration->sensor_translation;
      const double deg = 180 / EIGEN_PI;
      auto worst = [&](int from, double scale) { return scale * h.sd.segment<3>(from).maxCoeff(); };
      std::cout << ", lever arm (sensor in the marker frame) [" << io::formatFixed(l.x(), 4) << ", " << io::formatFixed(l.y(), 4) << ", "
                << io::formatFixed(l.z(), 4) << "] " << toString(unit) << "\n";
      if (!h.unobservable_axis.isZero()) {
        const Eigen::Vector3d a = h.unobservable_axis;
        std::cout << "  the marker turned about one axis only, [" << io::formatFixed(a.x(), 3) << ", " << io::formatFixed(a.y(), 3) << ", "
                  << io::formatFixed(a.z(), 3) << "] in its frame: the lever arm along it is not determined (0 above; at these"
                  << " orientations it is part of the reference frame's translation)\n";
      }
      std::cout << "hand-eye (AX = YB, alternated " << hand_eye->pass_rms.size() - 1 << " times with an order-" << hand_eye->order
                << " correction): RMS position residual " << io::formatFixed(hand_eye->pass_rms.front(), 4) << " on raw readings, "
                << io::formatFixed(hand_eye->pass_rms.back(), 4) << " " << toString(unit) << " on corrected ones; median rotation residual "
                << io::formatFixed(hand_eye_detail::median(h.angle_residual) * deg, 3) << " deg; "
                << std::count(h.downweighted.begin(), h.downweighted.end(), char(1)) << " of " << h.downweighted.size()
                << " stations down-weighted (Huber)\n"
                << "  standard deviations (largest axis): reference frame " << io::formatFixed(worst(3, 1), 4) << " " << toString(unit) << ", "
                << io::formatFixed(worst(0, deg), 4) << " deg; sensor on the marker " << io::formatFixed(worst(9, 1), 4) << " "
                << toString(unit) << ", " << io::formatFixed(worst(6, deg), 4) << " deg";
    }
    std::cout << "\n";
  }
  if (cal.modelType() == ModelType::Polynomial) {
    std::cout << "model: " << (f.ridge > 0 ? "ridge " : "") << "polynomial of order " << cal.order() << " (" << f.design.terms
              << " terms per output, " << (cal.basis().type() == BasisType::Legendre ? "Legendre polynomials" : "monomials")
              << " on the normalised calibration box";
    if (f.ridge > 0) std::cout << ", lambda " << f.ridge;
    std::cout << "), rotation " << toString(cal.rotationMode()) << "\n";
  } else {
    std::cout << "model: " << f.settings << ", rotation " << toString(cal.rotationMode()) << "\n";
  }
  if (!f.output_orders.empty()) {
    // The cross-validation table: RMS per order and output; * marks the choice.
    const bool euler = cal.rotationMode() == RotationMode::Euler;
    const char* names[] = {"x", "y", "z", euler ? "azimuth" : "wx", euler ? "elevation" : "wy", euler ? "roll" : "wz"};
    std::cout << "cross-validated RMS error by order ("
              << (f.order_cv == "press" ? std::string("leave-one-out by PRESS") : f.order_cv + ", held-out stations corrected under clamp")
              << "; lengths in " << toString(unit) << ", rotations in deg):\n";
    std::cout << "  order";
    for (std::size_t c = 0; c < f.output_orders.size(); ++c) std::cout << "  " << std::string(11 - std::string(names[c]).size(), ' ') << names[c];
    std::cout << "\n";
    for (std::size_t o = 0; o < f.cv_rms.size(); ++o) {
      std::cout << "  " << std::string(5 - std::to_string(o).size(), ' ') << o;
      for (std::size_t c = 0; c < f.output_orders.size(); ++c) {
        const double v = f.cv_rms[o][c] * (c >= 3 ? 180.0 / EIGEN_PI : 1.0);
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
  if (cal.modelType() == ModelType::Polynomial || cal.modelType() == ModelType::Rbf) {
    std::cout << (cal.modelType() == ModelType::Rbf ? "interpolation system: size " : "design matrix: rank ")
              << (cal.modelType() == ModelType::Rbf ? f.design.terms : f.design.rank)
              << (cal.modelType() == ModelType::Rbf ? "" : " of " + std::to_string(f.design.terms)) << ", condition number "
              << (cal.modelType() == ModelType::Rbf ? "about " : "") << io::formatFixed(f.design.condition, 1) << "\n";
  }
  std::cout << "calibrated volume: box and " << cal.volume().hull.size() << "-facet convex hull of the stations"
            << (options.volume_margin > 0 ? " + " + io::formatFixed(options.volume_margin, 3) + " " + std::string(toString(unit)) : std::string())
            << "; corrections outside capped at " << io::formatFixed(cal.volume().max_position_correction, 4) << " "
            << toString(unit) << " and "
            << io::formatFixed(cal.volume().max_rotation_correction * 180 / EIGEN_PI, 2) << " deg under clamp\n";
  std::cout << "training residuals on the calibration table:\n";
  io::printBeforeAfter(std::cout, f.residuals_before, f.residuals_after, unit, "fitted");
  if (compiled) std::cout << compiled->note << "\n";
  std::cout << "wrote " << out_path << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_fit", [&] { return fitMain(argc, argv); });
}
