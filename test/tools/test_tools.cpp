// The command-line tools, run as a user runs them: exit codes, messages, JSON, files left behind.
#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>
#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <tuple>
#include <sstream>

#include "emtc/fitting.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/table_csv.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace emtc;

namespace {

struct ToolResult {
  int code;
  std::string out;
  std::string err;
};

fs::path g_dir;

ToolResult runTool(const std::string& args) {
  const std::string err_file = (g_dir / "stderr.txt").string();
  const std::string cmd = args + " 2>" + err_file;
  ToolResult r{};
  FILE* pipe = ::popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_file);
  std::stringstream s;
  s << e.rdbuf();
  r.err = s.str();
  return r;
}

const std::string kFit = EMTC_FIT_EXE;
const std::string kEval = EMTC_EVAL_EXE;
const std::string kSimulate = EMTC_SIMULATE_EXE;
const std::string kPair = EMTC_PAIR_EXE;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Largest difference between two tables of the same stations (positions and rotations).
double tableDifference(const CalibrationTabled& a, const CalibrationTabled& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    const auto& s = a.stations[i];
    const auto& t = b.stations[i];
    worst = std::max({worst, (s.true_pose.position - t.true_pose.position).norm(),
                      (s.measured.position - t.measured.position).norm(),
                      s.measured.orientation.angularDistance(t.measured.orientation),
                      s.true_pose.orientation.angularDistance(t.true_pose.orientation)});
  }
  return worst;
}

class Tools : public ::testing::Test {
 protected:
  void SetUp() override {
    g_dir = fs::temp_directory_path() / ("emtc_tools_" + std::to_string(::getpid()));
    fs::remove_all(g_dir);
    fs::create_directories(g_dir);
    // A tiny table in mm: 30 stations, distortion linear in the measured position, so order 1
    // corrects it exactly; orientation from paper angles with true (0,0,0).
    std::mt19937 rng(4);
    std::ofstream t(g_dir / "tiny.csv");
    t << "# tiny test table\ntrue_x,true_y,true_z,meas_x,meas_y,meas_z,meas_azimuth,meas_elevation,meas_roll\n";
    for (int i = 0; i < 30; ++i) {
      const Eigen::Vector3d m = test::randomPoint(rng, {-200, -200, 0}, {200, 200, 300});
      const Eigen::Vector3d tr = m + Eigen::Vector3d(0.01 * m.x() + 2, -0.02 * m.z(), 0.005 * m.y() - 1);
      t.precision(17);
      t << tr.x() << ',' << tr.y() << ',' << tr.z() << ',' << m.x() << ',' << m.y() << ',' << m.z() << ','
        << 0.01 * m.x() << ',' << -0.005 * m.y() << ',' << 0.002 * m.z() << "\n";
    }
  }
  void TearDown() override { fs::remove_all(g_dir); }
  std::string path(const std::string& f) const { return (g_dir / f).string(); }
  /// emtc_simulate SCENARIO --reference KIND --places N, then emtc_pair of its two streams into
  /// TABLE (with PAIR_ARGS, --json): the report, its clock offset checked against the truth file's.
  YAML::Node simulateAndPair(const std::string& scenario, const std::string& kind, int places, const std::string& table,
                             const std::string& pair_args, double offset_tolerance) const {
    EXPECT_EQ(runTool(kSimulate + " " + scenario + " --reference " + kind + " --places " + std::to_string(places) + " -o " + path("")).code, 0);
    const YAML::Node truth = YAML::LoadFile(path(scenario + "_reference_truth.yaml"));
    const ToolResult p = runTool(kPair + " " + path(scenario + "_em.csv") + " " + path(scenario + "_ref.csv") + " -o " + path(table) + " " +
                                 pair_args + " --json");
    EXPECT_EQ(p.code, 0) << p.err;
    const YAML::Node j = YAML::Load(p.out);
    EXPECT_NEAR(j["time_offset_s"].as<double>(), truth["time_offset_s"].as<double>(), offset_tolerance);
    return j;
  }
};

}  // namespace

TEST_F(Tools, FitThenEvalJsonMatchesTheLibrary) {
  const ToolResult fit = runTool(kFit + " " + path("tiny.csv") + " -o " + path("cal.yaml") + " --order 1 --length-unit mm");
  ASSERT_EQ(fit.code, 0) << fit.err;
  EXPECT_NE(fit.out.find("30 stations"), std::string::npos) << fit.out;
  EXPECT_NE(fit.out.find("rank 4 of 4"), std::string::npos) << fit.out;

  const ToolResult eval = runTool(kEval + " " + path("cal.yaml") + " " + path("tiny.csv") + " --json --residuals " + path("res.csv"));
  ASSERT_EQ(eval.code, 0) << eval.err;
  const YAML::Node j = YAML::Load(eval.out);  // JSON is YAML
  EXPECT_EQ(j["points"].as<int>(), 30);
  EXPECT_EQ(j["length_unit"].as<std::string>(), "mm");
  EXPECT_EQ(j["angle_unit"].as<std::string>(), "deg");
  for (const char* k : {"x", "y", "z", "d", "azimuth", "elevation", "roll", "angle"}) {
    for (const char* s : {"mean", "std", "min", "max", "rms", "p95"}) {
      EXPECT_TRUE(j["before"][k][s].IsDefined()) << k << "." << s;
      EXPECT_TRUE(j["after"][k][s].IsDefined()) << k << "." << s;
    }
  }
  // Same numbers as the library computes on the same files.
  const Calibrationd cal = io::readCalibration(path("cal.yaml"));
  const auto table = io::readCalibrationTable<double>(path("tiny.csv"), LengthUnit::Millimetre);
  const ErrorStatistics before = uncorrectedStatistics(table);
  const ErrorStatistics after = tableStatistics(table, correctTable(cal, table));
  EXPECT_EQ(j["before"]["d"]["mean"].as<double>(), before.d.mean);
  EXPECT_EQ(j["before"]["elevation"]["max"].as<double>(), before.elevation.max);
  EXPECT_EQ(j["after"]["d"]["p95"].as<double>(), after.d.p95);
  EXPECT_GT(before.d.mean, 1.0);
  EXPECT_LT(after.d.max, 1e-9);  // linear distortion, order 1: exact
  // Residuals file: header plus one row per point.
  std::ifstream res(path("res.csv"));
  int rows = 0;
  for (std::string l; std::getline(res, l);) rows += (!l.empty() && l[0] != '#') ? 1 : 0;
  EXPECT_EQ(rows, 31);
}

TEST_F(Tools, EvalConvertsTableUnits) {
  ASSERT_EQ(runTool(kFit + " " + path("tiny.csv") + " -o " + path("cal.yaml") + " --order 1 --length-unit mm").code, 0);
  // The same table read as cm is 10x larger in mm: the report is in the calibration's unit (mm).
  const ToolResult mm = runTool(kEval + " " + path("cal.yaml") + " " + path("tiny.csv") + " --json");
  const ToolResult cm = runTool(kEval + " " + path("cal.yaml") + " " + path("tiny.csv") + " --json --length-unit cm");
  ASSERT_EQ(cm.code, 0) << cm.err;
  const double d_mm = YAML::Load(mm.out)["before"]["d"]["mean"].as<double>();
  const double d_cm = YAML::Load(cm.out)["before"]["d"]["mean"].as<double>();
  EXPECT_NEAR(d_cm, 10 * d_mm, 1e-9 * d_cm);
}

TEST_F(Tools, BadInputGivesOneLineExitTwoAndKeepsTheOldCalibration) {
  ASSERT_EQ(runTool(kFit + " " + path("tiny.csv") + " -o " + path("cal.yaml") + " --order 1").code, 0);
  const std::string good = [&] {
    std::ifstream in(path("cal.yaml"));
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }();
  {
    std::ofstream bad(path("bad.csv"));
    bad << "true_x,true_y,true_z,meas_x,meas_y,meas_z\n1,2,3,4,5,6\n1,2,3,4,five,6\n";
  }
  ToolResult r = runTool(kFit + " " + path("bad.csv") + " -o " + path("cal.yaml"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "emtc_fit: error: " + path("bad.csv") + ":3: column 5 'meas_y': 'five' is not a finite number\n");
  // Too few stations for the order: refused, calibration untouched.
  r = runTool(kFit + " " + path("tiny.csv") + " -o " + path("cal.yaml") + " --order 4");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("needs at least 35 stations; the table has 30"), std::string::npos) << r.err;
  std::ifstream in(path("cal.yaml"));
  std::stringstream now;
  now << in.rdbuf();
  EXPECT_EQ(now.str(), good);

  r = runTool(kFit + " " + path("tiny.csv"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "emtc_fit: error: no output file given (-o CAL.yaml) (see emtc_fit --help)\n");
  r = runTool(kFit + " " + path("tiny.csv") + " -o x.yaml --rotation sideways");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--rotation: unknown mode 'sideways'"), std::string::npos);

  {
    std::ofstream bad(path("bad.yaml"));
    bad << good.substr(0, good.find("coefficients:"));
  }
  r = runTool(kEval + " " + path("bad.yaml") + " " + path("tiny.csv"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "emtc_eval: error: " + path("bad.yaml") + ":1: key 'coefficients': missing\n");
  r = runTool(kEval + " " + path("cal.yaml") + " " + path("nope.csv"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "emtc_eval: error: " + path("nope.csv") + ": cannot open file\n");
}

TEST_F(Tools, SimulateIsDeterministicBySeed) {
  ASSERT_EQ(runTool(kSimulate + " cave --seed 3 -o " + path("")).code, 0);
  const std::string first = slurp(path("cave_calibration.csv"));
  ASSERT_EQ(runTool(kSimulate + " cave --seed 3 -o " + path("")).code, 0);
  EXPECT_EQ(slurp(path("cave_calibration.csv")), first);
  ASSERT_EQ(runTool(kSimulate + " cave --seed 4 -o " + path("")).code, 0);
  EXPECT_NE(slurp(path("cave_calibration.csv")), first);
  const ToolResult dense = runTool(kSimulate + " dense --stations 50 -o " + path(""));
  ASSERT_EQ(dense.code, 0) << dense.err;
  EXPECT_LE(io::readCalibrationTable<double>(path("dense_calibration.csv")).size(), 50u);
  const ToolResult bad = runTool(kSimulate + " moon -o " + path(""));
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.err, "emtc_simulate: error: unknown scenario 'moon' (cave, aurora, random-orientation, dense, random)\n");
}

TEST_F(Tools, BundledDataIsWhatTheDocumentedCommandWrites) {
  // data/README.md: emtc_simulate cave --seed 1 -o data. Compared to 1e-9 rather than byte for
  // byte, as libm may differ in the last bit between CPUs.
  ASSERT_EQ(runTool(kSimulate + " cave --seed 1 -o " + path("")).code, 0);
  for (const char* f : {"cave_calibration.csv", "cave_validation.csv"}) {
    const auto fresh = io::readCalibrationTable<double>(path(f));
    const auto bundled = io::readCalibrationTable<double>(std::string(EMTC_DATA_DIR) + "/" + f);
    EXPECT_EQ(fresh.size(), bundled.size()) << f;
    EXPECT_LT(tableDifference(fresh, bundled), 1e-9) << f;
  }
}

TEST_F(Tools, HelpExitsZero) {
  EXPECT_EQ(runTool(kFit + " --help").code, 0);
  EXPECT_EQ(runTool(kEval + " --help").code, 0);
  EXPECT_EQ(runTool(kSimulate + " --help").code, 0);
  EXPECT_EQ(runTool(std::string(EMTC_COMPARE_EXE) + " --help").code, 0);
}

TEST_F(Tools, FitWithoutModelOrOrderChoosesByCrossValidationAndSaysSo) {
  const std::string cal = std::string(EMTC_DATA_DIR) + "/cave_calibration.csv";
  const ToolResult fit = runTool(kFit + " " + cal + " -o " + path("auto.yaml") + " --length-unit ft");
  ASSERT_EQ(fit.code, 0) << fit.err;
  EXPECT_NE(fit.out.find("cross-validation on the calibration table (5-fold x 2,"), std::string::npos) << fit.out;
  // One starred row, and it is the model the file holds.
  const std::size_t star = fit.out.find("\n* ");
  ASSERT_NE(star, std::string::npos) << fit.out;
  EXPECT_EQ(fit.out.find("\n* ", star + 1), std::string::npos);
  const io::CalibrationFile c = io::readCalibrationFile(path("auto.yaml"));
  ASSERT_TRUE(c.report.has_value());
  const FitReport& f = *c.report;
  ASSERT_GE(f.chosen, 0);
  EXPECT_EQ(fit.out.substr(star + 3, f.candidates[std::size_t(f.chosen)].label.size()), f.candidates[std::size_t(f.chosen)].label);
  // The choice: within one standard error of the best score, and no candidate that also is
  // costs less.
  const auto& chosen = f.candidates[std::size_t(f.chosen)];
  double best = std::numeric_limits<double>::infinity();
  for (const auto& row : f.candidates)
    if (std::isfinite(row.cv_score)) best = std::min(best, row.cv_score);
  EXPECT_LE(chosen.cv_score, best + chosen.cv_se);
  for (const auto& row : f.candidates) {
    if (std::isfinite(row.cv_score) && row.cv_score <= best + row.cv_se) {
      EXPECT_GE(costTier(row.correction_ns), costTier(chosen.correction_ns)) << row.label;
    }
  }
  // An explicit --order N keeps meaning the paper's polynomial, with no model selection.
  ASSERT_EQ(runTool(kFit + " " + cal + " -o " + path("o3.yaml") + " --order 3 --length-unit ft").code, 0);
  const io::CalibrationFile o3_file = io::readCalibrationFile(path("o3.yaml"));
  const Calibrationd& o3 = o3_file.calibration;
  EXPECT_EQ(o3.modelType(), ModelType::Polynomial);
  EXPECT_EQ(o3.order(), 3);
  EXPECT_TRUE(o3_file.report->candidates.empty());
  // --model with settings fixed fits exactly that; a bad setting is refused by name.
  ASSERT_EQ(runTool(kFit + " " + cal + " -o " + path("g.yaml") + " --model grid --grid-nodes 4 --smoothing 0.1 --length-unit ft").code, 0);
  const Calibrationd g = io::readCalibration(path("g.yaml"));
  EXPECT_EQ(g.modelType(), ModelType::Grid);
  EXPECT_EQ(std::get<GridField<double>>(g.field()).nodes()[0], 4);
  const ToolResult bad = runTool(kFit + " " + cal + " -o " + path("b.yaml") + " --model rbf --kernel r5");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.err, "emtc_fit: error: --kernel: unknown kernel 'r5' (r, r3) (see emtc_fit --help)\n");
}

TEST_F(Tools, FitCompilesAModelWorthCompilingAndExactKeepsTheModelOnly) {
  const std::string data = std::string(EMTC_DATA_DIR) + "/";
  const std::string rbf = " --model rbf --kernel r3 --smoothing 0.001 --length-unit ft";
  const ToolResult c = runTool(kFit + " " + data + "cave_calibration.csv -o " + path("compiled.yaml") + rbf);
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("compiled to a tricubic lattice of "), std::string::npos) << c.out;
  const ToolResult e = runTool(kFit + " " + data + "cave_calibration.csv -o " + path("exact.yaml") + rbf + " --exact");
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(e.out.find("compiled"), std::string::npos) << e.out;
  const Calibrationd compiled = io::readCalibration(path("compiled.yaml")), exact = io::readCalibration(path("exact.yaml"));
  ASSERT_NE(compiled.compiled(), nullptr);
  EXPECT_EQ(exact.compiled(), nullptr);
  // Both bounds: 10% of the held-out error the file records, 1% of the largest correction.
  const CompiledDeviation& d = compiled.compiled()->deviation();
  ASSERT_TRUE(compiled.errorModel().has_value());
  EXPECT_LE(d.position_tolerance, 0.1 * compiled.errorModel()->position_rms * (1 + 1e-12));
  EXPECT_LE(d.rotation_tolerance, 0.1 * compiled.errorModel()->rotation_rms * (1 + 1e-12));
  EXPECT_LE(d.max_position, d.position_tolerance);
  EXPECT_LE(d.max_rotation, d.rotation_tolerance);
  // The same model underneath, and on the validation stations the two files' corrections
  // differ by no more than the tolerance.
  const CalibrationTabled val = io::readCalibrationTable<double>(data + "cave_validation.csv", LengthUnit::Foot);
  double worst_p = 0, worst_r = 0;
  for (const Stationd& s : val.stations) {
    EXPECT_EQ(compiled.exactErrorAt(s.measured.position), exact.errorAt(s.measured.position));
    const Posed a = compiled.correct(s.measured, OutOfVolume::Clamp).pose, b = exact.correct(s.measured, OutOfVolume::Clamp).pose;
    worst_p = std::max(worst_p, (a.position - b.position).norm());
    worst_r = std::max(worst_r, a.orientation.angularDistance(b.orientation));
  }
  EXPECT_LE(worst_p, d.position_tolerance * (1 + 1e-9));
  EXPECT_LE(worst_r, d.rotation_tolerance * (1 + 1e-9));  // (exp is 1-Lipschitz: angle <= |w_a - w_b|)
  EXPECT_GT(worst_p, 0);
  // A polynomial has nothing to compile.
  const ToolResult o3 = runTool(kFit + " " + data + "cave_calibration.csv -o " + path("o3.yaml") + " --order 3 --length-unit ft");
  ASSERT_EQ(o3.code, 0);
  EXPECT_EQ(io::readCalibration(path("o3.yaml")).compiled(), nullptr);
}

TEST_F(Tools, RegisterRigidFitsATableRecordedInAnotherFrame) {
  // The CAVE tables with their true positions in a robot's base frame (rotated, shifted). With
  // --register rigid, the fitted order-3 correction gives the same validation errors as the
  // original tables fitted directly: the polynomial space holds every rigid map, and least
  // squares does not care in which orthonormal frame the residuals are measured.
  const Eigen::Quaterniond q = test::angleAxis(Eigen::Vector3d(0.3, -1.1, 0.4));
  const Eigen::Vector3d t(12.5, -3, 40);
  for (const char* f : {"cave_calibration.csv", "cave_validation.csv"}) {
    CalibrationTabled table = io::readCalibrationTable<double>(std::string(EMTC_DATA_DIR) + "/" + f, LengthUnit::Foot);
    for (auto& s : table.stations) s.true_pose.position = q * s.true_pose.position + t;
    io::writeCalibrationTable(path(std::string("robot_") + f), table);
  }
  const std::string data = std::string(EMTC_DATA_DIR) + "/";
  ASSERT_EQ(runTool(kFit + " " + path("robot_cave_calibration.csv") + " -o " + path("r.yaml") +
                    " --order 3 --rotation none --register rigid --length-unit ft").code, 0);
  ASSERT_EQ(runTool(kFit + " " + data + "cave_calibration.csv -o " + path("d.yaml") + " --order 3 --rotation none --length-unit ft").code, 0);
  const ToolResult er = runTool(kEval + " " + path("r.yaml") + " " + path("robot_cave_validation.csv") + " --json --out-of-volume extrapolate");
  const ToolResult ed = runTool(kEval + " " + path("d.yaml") + " " + data + "cave_validation.csv --json --out-of-volume extrapolate");
  ASSERT_EQ(er.code, 0) << er.err;
  ASSERT_EQ(ed.code, 0) << ed.err;
  const YAML::Node jr = YAML::Load(er.out), jd = YAML::Load(ed.out);
  EXPECT_NEAR(jr["after"]["d"]["mean"].as<double>(), jd["after"]["d"]["mean"].as<double>(), 1e-9);
  EXPECT_NEAR(jr["after"]["d"]["max"].as<double>(), jd["after"]["d"]["max"].as<double>(), 1e-9);
  // Without registration the robot-frame table is hopeless; with it, the file carries the frame.
  const Calibrationd r = io::readCalibration(path("r.yaml"));
  ASSERT_TRUE(r.registration().has_value());
  EXPECT_LT(rotationAngle(r.registration()->rotation, q.conjugate()), 0.1);  // tracker_from_robot, up to the distortion
}

TEST_F(Tools, PairThenFitHandEyeFromTwoStreamsAndRefuseBadStreamsWritingNothing) {
  // A short simulated recording against an optical tracker: emtc_pair finds the clock offset,
  // emtc_fit --register hand-eye stores X and Y, emtc_eval applies them.
  const YAML::Node j = simulateAndPair("aurora", "optical", 30, "pairs.csv", "--length-unit mm", 0.001);
  const YAML::Node truth = YAML::LoadFile(path("aurora_reference_truth.yaml"));
  for (const char* key : {"samples", "still", "stations"}) EXPECT_GT(j[key].as<long>(), 0) << key;
  EXPECT_TRUE(j["rejected"].IsMap());
  EXPECT_GT(j["rejected"]["moving"].as<long>(), 0);
  EXPECT_EQ(j["stations"].as<std::size_t>(), io::readCalibrationTable<double>(path("pairs.csv")).size());
  const ToolResult f = runTool(kFit + " " + path("pairs.csv") + " --length-unit mm --order 3 --register hand-eye -o " + path("he.yaml"));
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_NE(f.out.find("lever arm (sensor in the marker frame)"), std::string::npos) << f.out;
  const Calibrationd cal = io::readCalibration(path("he.yaml"));
  ASSERT_TRUE(cal.registration());
  EXPECT_EQ(cal.registration()->type, RegistrationType::HandEye);
  const auto t = truth["marker_from_sensor"]["translation"];
  const Eigen::Vector3d lever(t[0].as<double>(), t[1].as<double>(), t[2].as<double>());
  EXPECT_LT((cal.registration()->sensor_translation - lever).norm(), 2.0) << "mm, of a 50 mm lever arm";
  const ToolResult e = runTool(kEval + " " + path("he.yaml") + " " + path("aurora_reference_validation.csv") + " --length-unit mm");
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("registered hand-eye"), std::string::npos) << e.out;
  // A malformed row: one line naming the file and line, exit 2, no table.
  {
    std::ofstream bad(path("bad_em.csv"));
    bad << "t,x,y,z,qw,qx,qy,qz\n0,1,2,3,1,0,0,0\n0.1,1,2,three,1,0,0,0\n";
  }
  const ToolResult b = runTool(kPair + " " + path("bad_em.csv") + " " + path("aurora_ref.csv") + " -o " + path("bad.csv"));
  EXPECT_EQ(b.code, 2);
  EXPECT_EQ(b.err, "emtc_pair: error: " + path("bad_em.csv") + ":3: column 'z': 'three' is not a number\n");
  EXPECT_FALSE(fs::exists(path("bad.csv")));
  // Streams that do not overlap at the given offset.
  const ToolResult n = runTool(kPair + " " + path("aurora_em.csv") + " " + path("aurora_ref.csv") + " -o " + path("none.csv") +
                               " --time-offset 100000");
  EXPECT_EQ(n.code, 2);
  EXPECT_NE(n.err.find("do not overlap in time"), std::string::npos) << n.err;
  EXPECT_FALSE(fs::exists(path("none.csv")));
  // Hand-eye on a table without orientation is refused by name.
  const ToolResult r = runTool(kFit + " " + std::string(EMTC_DATA_DIR) + "/cave_calibration.csv --length-unit ft --rotation none "
                               "--order 3 --register hand-eye -o " + path("x.yaml"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("hand-eye registration needs"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("x.yaml")));
}

TEST_F(Tools, PairThenFitRigidlyARobotThatHoldsTheToolsOrientation) {
  // A robot stopping at random places with the tool's orientation held: the clocks are placed by
  // the linear speeds, the table says it needs a rigid registration, hand-eye is refused saying
  // so, and the rigid one corrects the validation points (held at that orientation too).
  const YAML::Node j = simulateAndPair("cave", "robot", 60, "robot_pairs.csv", "--length-unit ft --voxel 0.5", 0.002);
  EXPECT_EQ(j["signal"].as<std::string>(), "linear-speed");
  EXPECT_TRUE(j["orientation_held"].as<bool>());
  EXPECT_GE(j["stations"].as<long>(), 40);
  const ToolResult he = runTool(kFit + " " + path("robot_pairs.csv") + " --length-unit ft --order 3 --register hand-eye -o " + path("he.yaml"));
  EXPECT_EQ(he.code, 2);
  EXPECT_NE(he.err.find("the orientation was held: register rigidly, emtc_fit --register rigid"), std::string::npos) << he.err;
  EXPECT_FALSE(fs::exists(path("he.yaml")));
  const ToolResult f = runTool(kFit + " " + path("robot_pairs.csv") + " --length-unit ft --order 3 --register rigid -o " + path("rigid.yaml"));
  ASSERT_EQ(f.code, 0) << f.err;
  const ToolResult e = runTool(kEval + " " + path("rigid.yaml") + " " + path("cave_reference_validation.csv") + " --length-unit ft --json");
  ASSERT_EQ(e.code, 0) << e.err;
  const YAML::Node ev = YAML::Load(e.out);
  const double before = ev["before"]["d"]["mean"].as<double>(), after = ev["after"]["d"]["mean"].as<double>();
  std::printf("robot, orientation held: mean |dd| %.4f -> %.4f ft on %d validation points\n", before, after, ev["points"].as<int>());
  EXPECT_LT(after, 0.5 * before);
}

TEST_F(Tools, PairThenFitByHandEyeARobotThatTurnsTheToolAboutOneAxis) {
  // A SCARA robot turns the tool about one axis only: the clocks are placed by the angular
  // speeds, hand-eye registration is not refused, says which part of the lever arm it cannot
  // tell, and corrects the validation points (turned about that axis too).
  const YAML::Node j = simulateAndPair("cave", "scara", 60, "scara_pairs.csv", "--length-unit ft --voxel 0.5", 0.002);
  EXPECT_FALSE(j["orientation_held"].as<bool>());
  EXPECT_GE(j["stations"].as<long>(), 40);
  const ToolResult f = runTool(kFit + " " + path("scara_pairs.csv") + " --length-unit ft --order 3 --register hand-eye -o " + path("he.yaml"));
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_NE(f.out.find("the marker turned about one axis only"), std::string::npos) << f.out;
  const ToolResult e = runTool(kEval + " " + path("he.yaml") + " " + path("cave_reference_validation.csv") + " --length-unit ft --json");
  ASSERT_EQ(e.code, 0) << e.err;
  const YAML::Node ev = YAML::Load(e.out);
  const double before = ev["before"]["d"]["mean"].as<double>(), after = ev["after"]["d"]["mean"].as<double>();
  std::printf("robot, one axis of rotation: mean |dd| %.4f -> %.4f ft on %d validation points (%s)\n", before, after, ev["points"].as<int>(),
              j["signal"].as<std::string>().c_str());
  EXPECT_LT(after, 0.5 * before);
}

TEST_F(Tools, EvalReportsInsideAndOutsideTheVolumeApart) {
  const std::string data = std::string(EMTC_DATA_DIR) + "/";
  ASSERT_EQ(runTool(kFit + " " + data + "cave_calibration.csv -o " + path("c.yaml") + " --order 3 --length-unit ft").code, 0);
  for (const char* policy : {"clamp", "extrapolate", "passthrough", "drop"}) {
    const ToolResult e = runTool(kEval + " " + path("c.yaml") + " " + data + "cave_calibration.csv --json --out-of-volume " + policy);
    ASSERT_EQ(e.code, 0) << e.err;
    const YAML::Node j = YAML::Load(e.out);
    // The calibration table's own stations are all inside their volume.
    EXPECT_EQ(j["inside"].as<int>(), 88) << policy;
    EXPECT_EQ(j["outside"].as<int>(), 0);
    EXPECT_TRUE(j["outside_points"].IsNull());
  }
  // A table of points well outside: under drop none is kept, under passthrough nothing changes.
  CalibrationTabled far = io::readCalibrationTable<double>(data + "cave_validation.csv", LengthUnit::Foot);
  for (auto& s : far.stations) {
    s.measured.position.y() += 20;
    s.true_pose.position.y() += 20;
  }
  io::writeCalibrationTable(path("far.csv"), far);
  const YAML::Node pass = YAML::Load(runTool(kEval + " " + path("c.yaml") + " " + path("far.csv") + " --json --out-of-volume passthrough").out);
  EXPECT_EQ(pass["outside"].as<int>(), 64);
  EXPECT_EQ(pass["after"]["d"]["mean"].as<double>(), pass["before"]["d"]["mean"].as<double>());
  const ToolResult drop = runTool(kEval + " " + path("c.yaml") + " " + path("far.csv") + " --out-of-volume drop");
  EXPECT_NE(drop.out.find("64 dropped"), std::string::npos) << drop.out;
}

TEST_F(Tools, CompareAndLearningCurvePrintEveryModel) {
  const std::string data = std::string(EMTC_DATA_DIR) + "/";
  const ToolResult c = runTool(std::string(EMTC_COMPARE_EXE) + " " + data + "cave_calibration.csv " + data + "cave_validation.csv --length-unit ft --folds 5");
  ASSERT_EQ(c.code, 0) << c.err;
  for (const char* row : {"uncorrected", "polynomial order 1", "polynomial order 6", "--order auto", "ridge", "rbf", "grid", "lookup", "--model auto"}) {
    EXPECT_NE(c.out.find("\n" + std::string(row)), std::string::npos) << row << "\n" << c.out;
  }
  // Order 7 needs 120 stations: said, not hidden.
  EXPECT_NE(c.out.find("not fitted: a polynomial of order 7 has 120 terms and needs at least 120 stations; the table has 88"), std::string::npos) << c.out;
  const ToolResult lc = runTool(kFit + " " + data + "cave_calibration.csv -o " + path("lc.yaml") + " --model rbf --length-unit ft --learning-curve --folds 5");
  ASSERT_EQ(lc.code, 0) << lc.err;
  EXPECT_NE(lc.out.find("learning curve"), std::string::npos) << lc.out;
  EXPECT_NE(lc.out.find(" 88 "), std::string::npos) << lc.out;  // the whole table is the last point
}

namespace {
// a and b the same text but for numbers, each within rel of the other (relative to the larger, or
// to 1 for numbers under 1): a rounding change of the correction moves the last digits only.
void expectSameButRounding(const std::string& a, const std::string& b, double rel, const std::string& what) {
  static const std::regex number(R"([-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?))");
  std::vector<std::string> ta, tb;
  std::vector<double> na, nb;
  for (auto [text, words, numbers] : {std::tuple{&a, &ta, &na}, std::tuple{&b, &tb, &nb}}) {
    std::sregex_token_iterator it(text->begin(), text->end(), number, {-1, 0}), end;
    for (int k = 0; it != end; ++it, ++k) {
      if (k % 2) numbers->push_back(std::stod(*it));
      else words->push_back(*it);
    }
  }
  ASSERT_EQ(ta, tb) << what << ": the text around the numbers differs";
  ASSERT_EQ(na.size(), nb.size()) << what;
  for (std::size_t i = 0; i < na.size(); ++i) {
    EXPECT_LE(std::abs(na[i] - nb[i]), rel * std::max({1.0, std::abs(na[i]), std::abs(nb[i])})) << what << ": number " << i;
  }
}
}  // namespace

TEST_F(Tools, FormatOneCalibrationsEvaluateAsAtF85cff0) {
  // test/data/v1: files written by the last format-1 emtc and emtc_eval --json of each there;
  // the same to rounding (byte for byte until issue 14 changed the correction's rounding).
  const std::string data = std::string(EMTC_DATA_DIR) + "/";
  for (const char* name : {"cave_order3", "cave_auto", "cave_grid", "cave_lookup", "cave_order_auto_euler", "cave_physics"}) {
    const std::string v1 = std::string("data/v1/") + name;
    const ToolResult e = runTool(kEval + " " + v1 + ".yaml " + data + "cave_validation.csv --json");
    ASSERT_EQ(e.code, 0) << e.err;
    std::ifstream in(v1 + ".eval.json");
    std::stringstream want;
    want << in.rdbuf();
    // A format-1 physics file is tabulated when read: its lattice holds roots the inverse finds
    // to 1e-10 of the volume's diagonal (about 1.3e-9 ft here), so two root-finders (Newton then,
    // Newton-Broyden since session 41) agree to a few times that, not to the correction's rounding.
    const double rel = std::string(name) == "cave_physics" ? 1e-8 : 1e-9;
    expectSameButRounding(e.out, want.str(), rel, name);
  }
}

namespace {

// Starts `argv` (no shell), its output to /dev/null; the child's pid.
pid_t spawnQuiet(const std::vector<std::string>& argv) {
  std::vector<char*> a;
  for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  EXPECT_EQ(posix_spawn(&pid, a[0], &fa, nullptr, a.data(), environ), 0) << argv[0];
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

}  // namespace

// Issue 13: kill -9 at random moments of an emtc_fit writing over an existing calibration, and
// two emtc_fit racing for one path: the path always holds one complete, valid calibration.
TEST_F(Tools, KilledAtRandomMomentsOrRacingWritersNeverLeaveATornCalibration) {
  ASSERT_EQ(runTool(kFit + " " + path("tiny.csv") + " -o " + path("cal.yaml") + " --order 1").code, 0);
  std::string old_text = slurp(path("cal.yaml"));
  // How long a fit takes here, to spread the kills over all of it (and a little after).
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(runTool(kFit + " " + path("tiny.csv") + " -o " + path("timed.yaml") + " --order 2").code, 0);
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> when(0, 1.2 * run_s);
  int old_kept = 0, new_written = 0;
  for (int i = 0; i < 40; ++i) {
    const pid_t pid = spawnQuiet({kFit, path("tiny.csv"), "-o", path("cal.yaml"), "--order", "2"});
    std::this_thread::sleep_for(std::chrono::duration<double>(when(rng)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    const std::string now = slurp(path("cal.yaml"));
    ASSERT_FALSE(now.empty()) << "kill " << i;
    Calibrationd c;
    ASSERT_NO_THROW(c = io::calibrationFromYaml(now, "cal.yaml")) << "kill " << i << " left a torn file";
    if (now == old_text) {
      ++old_kept;
    } else {
      ASSERT_EQ(c.order(), 2);
      ++new_written;
      ASSERT_EQ(runTool(kFit + " " + path("tiny.csv") + " -o " + path("cal.yaml") + " --order 1").code, 0);  // the old one again
      old_text = slurp(path("cal.yaml"));  // (its provenance carries the time of writing)
    }
  }
  std::printf("40 kills over %.3f s fits: %d left the old calibration, %d the new one, none a torn or empty file\n", run_s, old_kept, new_written);
  // Racing writers: each run of the pair leaves one whole file, of one of them.
  for (int i = 0; i < 5; ++i) {
    const pid_t a = spawnQuiet({kFit, path("tiny.csv"), "-o", path("race.yaml"), "--order", "1"});
    const pid_t b = spawnQuiet({kFit, path("tiny.csv"), "-o", path("race.yaml"), "--order", "2"});
    int sa = 0, sb = 0;
    ::waitpid(a, &sa, 0);
    ::waitpid(b, &sb, 0);
    ASSERT_TRUE(WIFEXITED(sa) && WEXITSTATUS(sa) == 0 && WIFEXITED(sb) && WEXITSTATUS(sb) == 0);
    const Calibrationd c = io::readCalibration(path("race.yaml"));
    EXPECT_TRUE(c.order() == 1 || c.order() == 2);
  }
}

// Issue 13: kill -9 at random moments of an emtc_pair writing over an existing table: the path
// holds the old table or the whole new one (byte for byte what an uninterrupted run writes).
TEST_F(Tools, KilledPairNeverLeavesATornTable) {
  ASSERT_EQ(runTool(kSimulate + " aurora --reference optical --places 30 -o " + path("")).code, 0);
  const std::string pair = kPair + " " + path("aurora_em.csv") + " " + path("aurora_ref.csv") + " --length-unit mm -o ";
  ASSERT_EQ(runTool(pair + path("full.csv")).code, 0);
  const std::string full = slurp(path("full.csv"));
  ASSERT_GT(io::readCalibrationTable<double>(path("full.csv")).size(), 10u);
  const std::string old_text = slurp(std::string(EMTC_DATA_DIR) + "/cave_calibration.csv");
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(runTool(pair + path("timed.csv")).code, 0);
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> when(0, 1.2 * run_s);
  int old_kept = 0, new_written = 0;
  for (int i = 0; i < 30; ++i) {
    { std::ofstream(path("table.csv")) << old_text; }
    const pid_t pid = spawnQuiet({kPair, path("aurora_em.csv"), path("aurora_ref.csv"), "--length-unit", "mm", "-o", path("table.csv")});
    std::this_thread::sleep_for(std::chrono::duration<double>(when(rng)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    const std::string now = slurp(path("table.csv"));
    if (now == old_text) {
      ++old_kept;
    } else {
      ASSERT_EQ(now, full) << "kill " << i << " left a torn table";
      ++new_written;
    }
  }
  std::printf("30 kills over %.3f s runs of emtc_pair: %d left the old table, %d the new one, none a torn or empty file\n", run_s, old_kept,
              new_written);
}

