// Files: calibration tables (CSV) and calibrations (YAML), their errors, round trips, atomic writes.
#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "emtc/fitting.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/online/live_table.hpp"
#include "test_support.hpp"

using namespace emtc;
namespace fs = std::filesystem;

namespace {

CalibrationTabled parse(const std::string& text, LengthUnit unit = LengthUnit::Metre) {
  std::istringstream in(text);
  return io::parseCalibrationTable<double>(in, "t.csv", unit);
}

// The error message a table produces, or "" if it parses.
std::string csvError(const std::string& text) {
  try {
    parse(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

fs::path tempDir() {
  const fs::path d = fs::temp_directory_path() /
                     ("emtc_test_" + std::to_string(::getpid()) + "_" +
                      ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

FitResult<double> fittedCalibration(RotationMode mode = RotationMode::RotVec, int order = 3) {
  std::mt19937 rng(1);
  CalibrationTabled t;
  t.source = "synthetic";
  t.length_unit = LengthUnit::Foot;
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 80; ++i) {
    Stationd s;
    s.measured.position = test::randomPoint(rng, {-4, 2, -4}, {4, 8, 4});
    s.true_pose.position = s.measured.position + 0.1 * Eigen::Vector3d(std::sin(s.measured.position.x()), 0.3, std::cos(s.measured.position.z()));
    s.measured.orientation = test::angleAxis(0.05 * s.measured.position.normalized());
    t.stations.push_back(s);
  }
  FitResult<double> fit = fitPolynomial(t, {order}, {mode});
  fit.calibration = fit.calibration.withProvenance("unit test\nsecond line: with: colons # and hash");
  return fit;
}

}  // namespace

TEST(CsvTable, ColumnsByNameInAnyOrderWithCommentsAndBlankLines) {
  const auto t = parse(
      "# a comment\n\n"
      "station, meas_z,meas_y,meas_x,true_z,true_y,true_x\n"
      "a,3,2,1,6,5,4\n"
      "   \n# another\n"
      "b,-3,-2,-1e-1,0,0,0\n",
      LengthUnit::Millimetre);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.length_unit, LengthUnit::Millimetre);
  EXPECT_EQ(t.orientation, OrientationColumns::None);
  EXPECT_EQ(t.stations[0].measured.position, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(t.stations[0].true_pose.position, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(t.stations[1].measured.position, Eigen::Vector3d(-0.1, -2, -3));
  EXPECT_EQ(t.stations[1].line, 7);
  // Windows line ends and a byte order mark, as spreadsheets write them.
  const auto w = parse("\xEF\xBB\xBFtrue_x,true_y,true_z,meas_x,meas_y,meas_z\r\n1,2,3,4,5,6\r\n");
  EXPECT_EQ(w.stations.at(0).measured.position, Eigen::Vector3d(4, 5, 6));
}

TEST(CsvTable, SeedAnglesInDegreesWithTrueOrientationDefaultingToZero) {
  const auto t = parse(
      "true_x,true_y,true_z,meas_x,meas_y,meas_z,meas_azimuth,meas_elevation,meas_roll\n"
      "0,0,0,0,0,0,30,-10,5\n");
  EXPECT_EQ(t.orientation, OrientationColumns::PaperAngles);
  EXPECT_EQ(t.stations[0].true_pose.orientation.angularDistance(Eigen::Quaterniond::Identity()), 0.0);
  const Eigen::Vector3d a = paperAnglesFromRotation(t.stations[0].measured.orientation) * 180 / EIGEN_PI;
  EXPECT_NEAR(a.x(), 30, 1e-12);
  EXPECT_NEAR(a.y(), -10, 1e-12);
  EXPECT_NEAR(a.z(), 5, 1e-12);
  // M = R^T with R = Rz Ry Rx.
  const Eigen::Matrix3d r = test::rotationZYX(30 * EIGEN_PI / 180, -10 * EIGEN_PI / 180, 5 * EIGEN_PI / 180);
  EXPECT_TRUE(t.stations[0].measured.orientation.toRotationMatrix().isApprox(r, 1e-14));
}

TEST(CsvTable, QuaternionsAreTheSensorRotationInTheTrackerFrame) {
  const double s = std::sqrt(0.5);
  const auto t = parse(
      "true_x,true_y,true_z,meas_x,meas_y,meas_z,true_qw,true_qx,true_qy,true_qz,meas_qw,meas_qx,meas_qy,meas_qz\n"
      "0,0,0,0,0,0,1,0,0,0,0.7071068,0,0,0.7071068\n");
  EXPECT_EQ(t.orientation, OrientationColumns::Quaternion);
  const Eigen::Quaterniond q = t.stations[0].measured.orientation;
  EXPECT_NEAR(q.w(), s, 1e-15);  // normalised on read
  EXPECT_TRUE((q * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
}

TEST(CsvTable, ErrorsNameFileLineAndColumn) {
  const std::string head = "true_x,true_y,true_z,meas_x,meas_y,meas_z\n";
  EXPECT_EQ(csvError(""), "t.csv: no header row (need columns true_x,true_y,true_z,meas_x,meas_y,meas_z)");
  EXPECT_EQ(csvError("true_x,true_y,meas_x,meas_y,meas_z\n1,2,3,4,5\n"), "t.csv:1: missing required column 'true_z'");
  EXPECT_EQ(csvError(head + "1,2,3,4,5,6\n1,2,x3,4,5,6\n"), "t.csv:3: column 3 'true_z': 'x3' is not a finite number");
  EXPECT_EQ(csvError(head + "1,2,3,4,nan,6\n"), "t.csv:2: column 5 'meas_y': 'nan' is not a finite number");
  EXPECT_EQ(csvError(head + "1,2,3,4,,6\n"), "t.csv:2: column 5 'meas_y': '' is not a finite number");
  EXPECT_EQ(csvError(head + "1,2,3,4,5\n"), "t.csv:2: expected 6 fields as in the header, found 5");
  EXPECT_EQ(csvError(head), "t.csv:1: the table has a header but no stations");
  EXPECT_EQ(csvError("true_x,true_y,true_z,meas_x,meas_y,meas_z,meas_azimth\n"), "t.csv:1: unknown column 'meas_azimth'");
  EXPECT_EQ(csvError("true_x,true_y,true_z,meas_x,meas_y,meas_z,true_x\n"), "t.csv:1: column 'true_x' appears twice in the header");
  EXPECT_EQ(csvError("true_x,true_y,true_z,meas_x,meas_y,meas_z,meas_qw,meas_qx,meas_qy,meas_qz\n"),
            "t.csv:1: missing column 'true_qw' (quaternion orientation needs all eight)");
  EXPECT_EQ(csvError("true_x,true_y,true_z,meas_x,meas_y,meas_z,meas_azimuth,meas_roll\n"), "t.csv:1: missing column 'meas_elevation'");
  EXPECT_EQ(csvError("true_x,true_y,true_z,meas_x,meas_y,meas_z,true_azimuth,meas_azimuth,meas_elevation,meas_roll\n"),
            "t.csv:1: missing column 'true_elevation' (give all three true angles or none)");
  EXPECT_EQ(csvError("true_x,true_y,true_z,meas_x,meas_y,meas_z,true_qw,true_qx,true_qy,true_qz,meas_qw,meas_qx,meas_qy,"
                     "meas_qz\n0,0,0,0,0,0,1,0,0,0,0.5,0,0,0\n"),
            "t.csv:2: columns meas_qw..meas_qz: quaternion norm 0.5 is not 1");
}

// The self-calibration's live table: rows with t and kind, change lines between them, written
// exactly and read back in order; a bad t, kind or change line is refused naming its line.
TEST(LiveTable, RowsAndChangesRoundTripInOrderAndBadLinesAreNamed) {
  LiveStation a, b;
  a.station.true_pose.position = {1.0 / 3, 2, 3};
  a.station.measured.position = {1, 2.5, 3};
  a.station.true_pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  a.t = 1734567890.123456789;
  b = a;
  b.t += 0.5;
  b.moving = true;
  EnvironmentChange c;
  c.t = a.t + 0.25;
  c.region = Eigen::AlignedBox3d(Eigen::Vector3d(-1.5, 0, 1.0 / 7), Eigen::Vector3d(0, 1.5, 1.5 + 1.0 / 7));
  c.residual = 0.1;
  c.threshold = 0.05;
  c.retired = 12;
  const std::string text = "# a comment\n" + io::liveTableHeader() + io::liveTableRecords({}, {a}) + io::liveTableRecords({c}, {b});
  std::istringstream in(text);
  const LiveTable t = io::parseLiveTable(in, "live.csv", LengthUnit::Foot);
  EXPECT_TRUE(t.stamped);
  ASSERT_EQ(t.records.size(), 3u);
  EXPECT_EQ(t.stationRows(), 2u);
  EXPECT_FALSE(t.records[0].is_change);
  EXPECT_EQ(t.records[0].station.t, a.t);
  EXPECT_FALSE(t.records[0].station.moving);
  EXPECT_EQ(t.records[0].station.station.true_pose.position, a.station.true_pose.position);
  EXPECT_EQ(t.records[0].line, 3);
  ASSERT_TRUE(t.records[1].is_change);
  EXPECT_EQ(t.records[1].change.t, c.t);
  EXPECT_EQ(t.records[1].change.region.min(), c.region.min());
  EXPECT_EQ(t.records[1].change.region.max(), c.region.max());
  EXPECT_EQ(t.records[1].change.retired, 12u);
  EXPECT_TRUE(t.records[2].station.moving);
  EXPECT_EQ(t.records[2].station.t, b.t);
  // A plain table reader takes it as a table of two stations.
  EXPECT_EQ(parse(text).size(), 2u);
  // Empty, header only: no records; a plain table: unstamped rows at t = 0.
  std::istringstream empty(""), header_only(io::liveTableHeader());
  EXPECT_TRUE(io::parseLiveTable(empty, "e.csv").records.empty());
  const LiveTable h = io::parseLiveTable(header_only, "h.csv");
  EXPECT_TRUE(h.records.empty() && h.has_header && h.stamped);
  std::istringstream plain("true_x,true_y,true_z,meas_x,meas_y,meas_z\n1,2,3,4,5,6\n");
  const LiveTable p = io::parseLiveTable(plain, "p.csv");
  ASSERT_EQ(p.records.size(), 1u);
  EXPECT_FALSE(p.stamped);
  EXPECT_EQ(p.records[0].station.t, 0);
  auto error = [](const std::string& body) -> std::string {
    std::istringstream in(body);
    try {
      io::parseLiveTable(in, "live.csv");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const std::string head = "true_x,true_y,true_z,meas_x,meas_y,meas_z,t,kind\n";
  EXPECT_EQ(error(head + "1,2,3,4,5,6,7,still\n1,2,3,4,5,6,8,walking\n"), "live.csv:3: column 8 'kind': 'walking' is neither still nor moving");
  EXPECT_EQ(error(head + "1,2,3,4,5,6,inf,still\n"), "live.csv:2: column 7 't': 'inf' is not a finite number");
  EXPECT_EQ(error("true_x,true_y,true_z,meas_x,meas_y,meas_z,t\n1,2,3,4,5,6,7\n"), "live.csv:1: a live table has both columns 't' and 'kind' or neither");
  EXPECT_EQ(error(head + "1,2,3,4,5,6,7,still\n# emtc change: t=8 region=0,0,0,1,1 residual=1 threshold=1 retired=0\n"),
            "live.csv:3: change line: region needs 6 numbers (min x,y,z, max x,y,z), has 5");
  EXPECT_EQ(error(head + "# emtc change: t=8 region=0,0,0,1,1,1 residual=1 threshold=1\n1,2,3,4,5,6,7,still\n"),
            "live.csv:2: change line: missing retired");
  EXPECT_EQ(error(head + "# emtc change: t=8 region=0,0,0,1,1,1 residual=1 threshold=1 retired=-2\n"), "live.csv:2: change line: retired '-2' is not a count");
  EXPECT_EQ(error(head + "1,2,3,4,5,6,7\n"), "live.csv:2: expected 8 fields as in the header, found 7");  // the table reader's
}

TEST(CsvTable, MissingFileIsNamed) {
  try {
    io::readCalibrationTable<double>("/nonexistent/table.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/table.csv: cannot open file");
  }
}

TEST(CsvTable, WriteThenReadIsExact) {
  const fs::path dir = tempDir();
  std::mt19937 rng(3);
  CalibrationTabled t;
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 30; ++i) {
    Stationd s;
    s.true_pose.position = test::randomPoint(rng, {-1, -1, -1}, {1, 1, 1});
    s.measured.position = test::randomPoint(rng, {-1, -1, -1}, {1, 1, 1});
    s.true_pose.orientation = test::randomRotation(rng);
    s.measured.orientation = test::randomRotation(rng);
    t.stations.push_back(s);
  }
  io::writeCalibrationTable((dir / "t.csv").string(), t, "written by a test");
  const auto back = io::readCalibrationTable<double>((dir / "t.csv").string());
  ASSERT_EQ(back.size(), t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(back.stations[i].measured.position, t.stations[i].measured.position);
    EXPECT_EQ(back.stations[i].true_pose.position, t.stations[i].true_pose.position);
    // Unit quaternions written exactly come back within one renormalisation rounding.
    EXPECT_LT(back.stations[i].measured.orientation.angularDistance(t.stations[i].measured.orientation), 1e-15);
  }
}

TEST(CalibrationYaml, LegendreRoundTrip) {
  std::mt19937 rng(10);
  CalibrationTabled t;
  for (int i = 0; i < 100; ++i) {
    Stationd s;
    s.measured.position = test::randomPoint(rng, {-4, 2, -4}, {4, 8, 4});
    s.true_pose.position = s.measured.position + 0.05 * Eigen::Vector3d(std::cos(s.measured.position.x()), 1, 0);
    t.stations.push_back(s);
  }
  PolynomialSpec o{4};
  o.basis = BasisType::Legendre;
  const Calibrationd cal = fitPolynomial(t, o, {RotationMode::None}).calibration;
  const std::string y = io::calibrationToYaml(cal);
  EXPECT_NE(y.find("type: legendre"), std::string::npos);
  const Calibrationd back = io::calibrationFromYaml(y, "leg.yaml");
  EXPECT_EQ(back.basis().type(), BasisType::Legendre);
  EXPECT_EQ(back.coefficients(), cal.coefficients());
  EXPECT_EQ(back.correctPosition({1, 5, 2}), cal.correctPosition({1, 5, 2}));
  std::string bad = y;
  bad.replace(bad.find("type: legendre"), 14, "type: chebyshev");
  try {
    io::calibrationFromYaml(bad, "leg.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'basis.type': unknown basis 'chebyshev' (monomial, legendre)"), std::string::npos) << e.what();
  }
}

TEST(CalibrationYaml, AutoOrderRoundTrip) {
  std::mt19937 rng(9);
  CalibrationTabled t;
  for (int i = 0; i < 200; ++i) {
    Stationd s;
    s.measured.position = test::randomPoint(rng, {-4, 2, -4}, {4, 8, 4});
    s.true_pose.position = s.measured.position + 0.05 * Eigen::Vector3d(s.measured.position.x(), std::sin(s.measured.position.y()), 1);
    t.stations.push_back(s);
  }
  PolynomialSpec o;
  o.auto_order = true;
  o.max_order = 4;
  const FitResult<double> cal_fit = fitPolynomial(t, o, {RotationMode::None});
  const Calibrationd& cal = cal_fit.calibration;
  const io::CalibrationFile back_file = io::calibrationFileFromYaml(io::calibrationToYaml(cal, &cal_fit.report), "auto.yaml");
  const Calibrationd& back = back_file.calibration;
  const FitReport& back_report = *back_file.report;
  EXPECT_EQ(back_report.output_orders, cal_fit.report.output_orders);
  ASSERT_EQ(back_report.cv_rms.size(), cal_fit.report.cv_rms.size());
  EXPECT_EQ(back_report.cv_rms[2][1], cal_fit.report.cv_rms[2][1]);
  EXPECT_EQ(back.coefficients(), cal.coefficients());
  // An output order that does not fit its coefficients is refused.
  std::string y = io::calibrationToYaml(cal, &cal_fit.report);
  const auto at = y.find("output_orders: {x: ");
  ASSERT_NE(at, std::string::npos);
  y.replace(at + 19, 1, "0");
  try {
    io::calibrationFromYaml(y, "auto.yaml");
    if (cal_fit.report.output_orders[0] != 0) FAIL() << "expected a refusal";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'fit.output_orders.x'"), std::string::npos) << e.what();
  }
}

TEST(CalibrationYaml, RoundTripIsBitExact) {
  const fs::path dir = tempDir();
  for (RotationMode mode : {RotationMode::RotVec, RotationMode::Euler, RotationMode::None}) {
    const FitResult<double> cal_fit = fittedCalibration(mode == RotationMode::Euler ? RotationMode::RotVec : mode);
    const Calibrationd& cal = cal_fit.calibration;
    const std::string path = (dir / "cal.yaml").string();
    io::writeCalibration(path, cal, &cal_fit.report);
    const io::CalibrationFile back_file = io::readCalibrationFile(path);
    const Calibrationd& back = back_file.calibration;
    const FitReport& back_report = *back_file.report;
    EXPECT_EQ(back.order(), cal.order());
    EXPECT_EQ(back.rotationMode(), cal.rotationMode());
    EXPECT_EQ(back.lengthUnit(), LengthUnit::Foot);
    EXPECT_EQ(back.normalization().center, cal.normalization().center);
    EXPECT_EQ(back.normalization().half_extent, cal.normalization().half_extent);
    EXPECT_EQ(back.volume().box.min(), cal.volume().box.min());
    EXPECT_EQ(back.volume().box.max(), cal.volume().box.max());
    EXPECT_EQ(back_report.design.condition, cal_fit.report.design.condition);
    EXPECT_EQ(back_report.residuals_after.d.p95, cal_fit.report.residuals_after.d.p95);
    EXPECT_EQ(back.provenance(), cal.provenance());
    // Bit-exact coefficients, hence bit-exact corrections.
    EXPECT_EQ(back.coefficients(), cal.coefficients());
    Posed p;
    p.position = {0.3, 4.1, -2.2};
    p.orientation = Eigen::Quaterniond(0.9, 0.1, -0.2, 0.3).normalized();
    EXPECT_EQ(back.correct(p).position, cal.correct(p).position);
    EXPECT_EQ(back.correct(p).orientation.coeffs(), cal.correct(p).orientation.coeffs());
    // Emitting what was read gives the same text.
    EXPECT_EQ(io::calibrationToYaml(back, &back_report), slurp(path));
  }
}

// Numbers go through the emitter's streamable path (io/yaml/emit.hpp, ExactNumber), which skips
// its plain-scalar check: the text must be what the string path wrote, in block and flow context,
// for ordinary, extreme and special values, and read back bit for bit.
TEST(CalibrationYaml, NumbersAreWrittenAsTheStringPathWroteThemAndReadBackBitForBit) {
  std::vector<double> v{0.0, -0.0, 1.0, -3.0, 0.1, 1e21, 1e-7, 123456789012345678.0, 1e300, -1e-300, 5e-324,
                        2.2250738585072014e-308, std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                        std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 0.05);
  std::uniform_int_distribution<int> e(-320, 300);
  for (int i = 0; i < 2000; ++i) v.push_back(n(rng) * std::pow(10.0, e(rng)));
  YAML::Emitter by_number, by_string;
  by_number << YAML::BeginMap << YAML::Key << "flow" << YAML::Value;
  by_string << YAML::BeginMap << YAML::Key << "flow" << YAML::Value;
  io::yaml::emitNumbers(by_number, v.data(), int(v.size()));
  by_string << YAML::Flow << YAML::BeginSeq;
  for (double x : v) by_string << io::formatExact(x);
  by_string << YAML::EndSeq;
  by_number << YAML::Key << "block" << YAML::Value << YAML::BeginSeq;
  by_string << YAML::Key << "block" << YAML::Value << YAML::BeginSeq;
  for (double x : v) {
    by_number << io::yaml::ExactNumber{x};
    by_string << io::formatExact(x);
  }
  by_number << YAML::EndSeq << YAML::EndMap;
  by_string << YAML::EndSeq << YAML::EndMap;
  ASSERT_TRUE(by_number.good());
  EXPECT_EQ(std::string(by_number.c_str()), std::string(by_string.c_str()));
  const YAML::Node back = YAML::Load(by_number.c_str());
  for (const char* key : {"flow", "block"}) {
    ASSERT_EQ(back[key].size(), v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string& t = back[key][i].Scalar();
      double r = 0;
      ASSERT_EQ(std::from_chars(t.data(), t.data() + t.size(), r).ptr, t.data() + t.size()) << t;
      if (std::isnan(v[i])) EXPECT_TRUE(std::isnan(r));
      else EXPECT_EQ(std::memcmp(&r, &v[i], sizeof(double)), 0) << key << " " << i << ": " << t;
    }
  }
}

namespace {
std::string yamlError(const std::string& text) {
  try {
    io::calibrationFromYaml(text, "cal.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
// Replaces the first occurrence of `from` in the YAML of a good calibration.
std::string edited(const std::string& from, const std::string& to) {
  std::string y = io::calibrationToYaml(fittedCalibration(RotationMode::RotVec, 1).calibration);
  const auto at = y.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return y.replace(at, from.size(), to);
}
}  // namespace

TEST(CalibrationYaml, MalformedOrIncompleteFilesNameTheKey) {
  EXPECT_EQ(yamlError(edited("format_version: 2", "format_version: 7")),
            "cal.yaml:1: key 'format_version': version 7 is not supported (this emtc reads 1..2)");
  EXPECT_EQ(yamlError(edited("format_version: 2\n", "")), "cal.yaml:1: key 'format_version': missing");
  EXPECT_EQ(yamlError(edited("length_unit: ft", "length_unit: furlong")),
            "cal.yaml:3: key 'length_unit': unknown unit 'furlong' (m, mm, cm, ft, in)");
  EXPECT_EQ(yamlError(edited("rotation: rotvec", "rotation: quaternion")),
            "cal.yaml:5: key 'rotation': unknown rotation mode 'quaternion' (rotvec, euler, none)");
  EXPECT_EQ(yamlError(edited("order: 1", "order: 1.5")), "cal.yaml:4: key 'order': '1.5' is not an integer");
  EXPECT_EQ(yamlError(edited("order: 1", "order: 2")),
            "cal.yaml:11: key 'basis.exponents': expected 10 exponent triples for order 2");
  const std::string no_wy = yamlError(edited("  wy:", "  wq:"));
  EXPECT_NE(no_wy.find("key 'coefficients.wy': missing"), std::string::npos) << no_wy;
  const std::string short_x = yamlError(edited("  x: [", "  x: [1, "));
  EXPECT_NE(short_x.find("key 'coefficients.x': expected 4 numbers, found 5"), std::string::npos) << short_x;
  std::string y = io::calibrationToYaml(fittedCalibration(RotationMode::RotVec, 1).calibration);
  const auto at = y.find("  y: [");
  y.replace(at, y.find(',', at) - at, "  y: [abc");  // first y coefficient no longer a number
  const std::string bad_num = yamlError(y);
  EXPECT_NE(bad_num.find("key 'coefficients.y[0]': 'abc' is not a finite number"), std::string::npos) << bad_num;
  const std::string bad_yaml = yamlError("format_version: 1\nmodel: [unclosed\n");
  EXPECT_NE(bad_yaml.find("cal.yaml:"), std::string::npos);
  EXPECT_NE(bad_yaml.find("not valid YAML"), std::string::npos) << bad_yaml;
  EXPECT_EQ(yamlError("- 1\n- 2\n"), "cal.yaml: not a calibration file (expected a YAML mapping)");
  const std::string no_vol = yamlError(edited("volume:", "volumes:"));
  EXPECT_NE(no_vol.find("key 'volume': missing"), std::string::npos) << no_vol;
  const std::string zero_half = yamlError(edited("half_extent: [", "half_extent: [0, "));
  EXPECT_NE(zero_half.find("'basis.normalization.half_extent'"), std::string::npos) << zero_half;
}

TEST(AtomicWrite, FollowsASymlinkToItsTargetAndRefusesADevice) {
  const fs::path dir = tempDir();
  fs::create_directories(dir / "store");
  const fs::path target = dir / "store" / "cal.yaml";
  io::writeFileAtomically(target.string(), "old\n");
  // A relative link, as `ln -s store/cal.yaml active.yaml` makes, and a link to that link.
  fs::create_symlink("store/cal.yaml", dir / "active.yaml");
  fs::create_symlink("active.yaml", dir / "current.yaml");
  io::writeFileAtomically((dir / "current.yaml").string(), "new\n");
  EXPECT_TRUE(fs::is_symlink(dir / "active.yaml"));
  EXPECT_TRUE(fs::is_symlink(dir / "current.yaml"));
  EXPECT_EQ(slurp(target), "new\n");
  // A dangling link: its target is created, the link kept.
  fs::create_symlink("store/next.yaml", dir / "next.yaml");
  io::writeFileAtomically((dir / "next.yaml").string(), "n\n");
  EXPECT_TRUE(fs::is_symlink(dir / "next.yaml"));
  EXPECT_EQ(slurp(dir / "store" / "next.yaml"), "n\n");
  // A device is refused before anything is created, naming the path (as root, renaming onto
  // /dev/null would replace the device node with a regular file).
  try {
    io::writeFileAtomically("/dev/null", "x");
    ADD_FAILURE() << "no error for /dev/null";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/null: not a regular file"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::is_regular_file("/dev/null"));
  fs::create_symlink("/dev/null", dir / "sink");
  EXPECT_THROW(io::writeFileAtomically((dir / "sink").string(), "x"), InputError);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "store"), fs::directory_iterator()), 2);  // no temporaries
}

TEST(AtomicWrite, FailureLeavesTheOldFileAndNoTemporary) {
  const fs::path dir = tempDir();
  const fs::path target = dir / "cal.yaml";
  io::writeFileAtomically(target.string(), "old\n");
  EXPECT_EQ(slurp(target), "old\n");
  io::writeFileAtomically(target.string(), "new\n");
  EXPECT_EQ(slurp(target), "new\n");
  // Renaming a file over a non-empty directory fails: the directory and its content stay.
  const fs::path blocker = dir / "blocker";
  fs::create_directories(blocker / "inside");
  EXPECT_THROW(io::writeFileAtomically(blocker.string(), "x"), InputError);
  EXPECT_TRUE(fs::is_directory(blocker / "inside"));
  EXPECT_THROW(io::writeFileAtomically((dir / "missing" / "f").string(), "x"), InputError);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 2);  // cal.yaml and blocker: no temporaries left behind
}
TEST(Io, ABrokenModelSectionIsRefusedNamingTheKey) {
  std::mt19937 rng(14);
  const test::Affine dp(0.3, rng), w(0.05, rng);
  const auto table = test::poseTable(dp, w, 60, rng);
  const RbfSpec spec;
  std::string yaml = io::calibrationToYaml(fitModel(table, spec, FitOptions{}).calibration);
  // Drop one weight of x.
  const std::size_t at = yaml.find("weights:");
  ASSERT_NE(at, std::string::npos);
  const std::size_t x = yaml.find("x: [", at), comma = yaml.find(", ", x);
  yaml.erase(x + 4, comma + 2 - (x + 4));
  try {
    io::calibrationFromYaml(yaml, "broken.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rbf.weights.x"), std::string::npos) << e.what();
  }
  std::string unknown = io::calibrationToYaml(fitModel(table, spec, FitOptions{}).calibration);
  unknown.replace(unknown.find("model: rbf"), 10, "model: spline");
  EXPECT_THROW(io::calibrationFromYaml(unknown, "u.yaml"), InputError);
}

namespace {
std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream b;
  b << in.rdbuf();
  return b.str();
}
}  // namespace

TEST(CalibrationYaml, FormatOneFilesWrittenAtF85cff0StillReadAndCorrectTheSame) {
  // test/data/v1: files of every model written by emtc's last format-1 writer, with emtc_eval
  // --json on the bundled validation table beside each; the tool test compares the JSON, this
  // one the calibration: format 2 writes the same polynomial, field, volume and report.
  for (const char* name : {"cave_order3", "cave_auto", "cave_grid", "cave_lookup", "cave_order_auto_euler", "cave_physics"}) {
    const std::string path = std::string("data/v1/") + name + ".yaml";
    const io::CalibrationFile v1 = io::readCalibrationFile(path);
    ASSERT_TRUE(v1.report.has_value()) << name;
    const std::string v2 = io::calibrationToYaml(v1.calibration, &*v1.report);
    EXPECT_NE(v2.find("format_version: 2"), std::string::npos);
    const Calibrationd back = io::calibrationFromYaml(v2, "v2.yaml");
    EXPECT_EQ(back.modelType(), v1.calibration.modelType()) << name;
    const CalibrationTabled val = io::readCalibrationTable<double>("../data/cave_validation.csv", LengthUnit::Foot);
    for (const auto& s : val.stations) {
      EXPECT_EQ(back.correct(s.measured, OutOfVolume::Clamp).pose.position, v1.calibration.correct(s.measured, OutOfVolume::Clamp).pose.position) << name;
    }
  }
}

TEST(CalibrationYaml, AnUnknownVersionIsRefusedNamingIt) {
  std::string text = readFile("data/v1/cave_order3.yaml");
  text.replace(text.find("format_version: 1"), 17, "format_version: 7");
  try {
    io::calibrationFromYaml(text, "future.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("future.yaml:1: key 'format_version': version 7 is not supported"), std::string::npos) << e.what();
  }
}

TEST(CalibrationYaml, APhysicsFileStoresItsInverseAndAMissingInverseIsNamed) {
  const io::CalibrationFile v1 = io::readCalibrationFile("data/v1/cave_physics.yaml");  // tabulated once, here
  std::string v2 = io::calibrationToYaml(v1.calibration, &*v1.report);
  ASSERT_NE(v2.find("inverse:"), std::string::npos);
  const auto& a = std::get<PhysicsField<double>>(v1.calibration.field());
  const Calibrationd read_back = io::calibrationFromYaml(v2, "p.yaml");  // (a named object: field() refers into it)
  const auto& b = std::get<PhysicsField<double>>(read_back.field());
  EXPECT_EQ(a.inverse().values(), b.inverse().values());  // read back, not recomputed: bit for bit
  v2.replace(v2.find("inverse:"), 8, "inverted:");
  try {
    io::calibrationFromYaml(v2, "p.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("physics.inverse"), std::string::npos) << e.what();
  }
}

TEST(CalibrationYaml, ACandidateWithoutACrossValidatedAngleIsAnInputErrorNamingIt) {
  // Found by fuzzing at f85cff0: yaml-cpp's InvalidNode escaped the reader.
  std::string text = readFile("data/v1/cave_auto.yaml");
  const std::size_t at = text.find(", cv_mean_angle:");
  ASSERT_NE(at, std::string::npos);
  text.erase(at, text.find('}', at) - at);
  try {
    io::calibrationFromYaml(text, "cand.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fit.model_selection.candidates[0].cv_mean_angle"), std::string::npos) << e.what();
  }
}

TEST(CalibrationYaml, AnIntegerBeyondWhatADoubleHoldsExactlyIsAnInputErrorNamingIt) {
  // Found by fuzzing in session 31 (UBSan): a 105-digit format_version was cast to long.
  const std::string text = "format_version: " + std::string(105, '2') + "\nmodel: polynomial\n";
  try {
    io::calibrationFromYaml(text, "big.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("format_version"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("is not an integer within +-2^53"), std::string::npos) << e.what();
  }
}

TEST(CalibrationYaml, ACalibrationNormalisedFarFromItsVolumeStillCorrectsToAUnitQuaternion) {
  // Found by fuzzing in session 34: normalisation centre z = 5.6e102, so inside the volume the
  // order-2 terms reach 1e204 and the rotation vector's square overflowed (a NaN quaternion).
  // Reading it is allowed (nothing is out of range on its own); the correction must stay valid.
  const Calibrationd cal = io::calibrationFromYaml(readFile("fuzz/corpus/calibration_yaml/polynomial_normalised_far_away.yaml"), "far.yaml");
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(cal.volume().box.center()), Eigen::Vector3d(cal.volume().hull_center)}) {
    const Correction<double> c = cal.correct(Posed(q, p), OutOfVolume::Clamp);
    ASSERT_TRUE(c.kept);
    EXPECT_TRUE(c.pose.position.allFinite()) << c.pose.position.transpose();
    ASSERT_TRUE(c.pose.orientation.coeffs().allFinite()) << c.pose.orientation.coeffs().transpose();
    EXPECT_NEAR(c.pose.orientation.norm(), 1.0, 1e-12);
  }
}

// Found by fuzzing in session 39: a Gaussian-process centre at 2.85e164 (normalised coordinates)
// made r^2 inf, and the Matern correlation (1 + s + 5 r^2 / 3) e^-s inf * 0 = NaN, so the file read
// and corrected every reading to NaN. The correlation's limit there is 0: the file still reads
// and corrects to finite poses. The same centre in an RBF makes r^3 inf, which is the kernel's
// true value: that file is refused, naming the key and the line, and so is an absurd weight.
TEST(CalibrationYaml, AFarCentreCorrectsFinitelyOrIsRefusedNamingTheKey) {
  const double inf = std::numeric_limits<double>::infinity();
  for (GpKernel k : {GpKernel::Matern52, GpKernel::SquaredExponential}) {
    EXPECT_EQ(gpCorrelation(k, inf), 0.0);
    EXPECT_EQ(gpCorrelation(k, 1e300), 0.0);
    EXPECT_EQ(gpCorrelation(k, 0.0), 1.0);
  }
  for (double r2 : {1e-8, 0.3, 2.0, 40.0, 3e5}) {  // elsewhere the formula as it was, bit for bit
    const double s = std::sqrt(5 * r2);
    EXPECT_EQ(gpCorrelation(GpKernel::Matern52, r2), (1 + s + 5.0 / 3.0 * r2) * std::exp(-s)) << r2;
  }
  const Calibrationd gp = io::calibrationFromYaml(readFile("fuzz/corpus/calibration_yaml/gp_centre_far_away.yaml"), "gp.yaml");
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  std::vector<Eigen::Vector3d> at{gp.volume().box.center(), gp.volume().hull_center};
  for (int k = 0; k < 8; ++k) at.push_back(gp.volume().box.corner(Eigen::AlignedBox3d::CornerType(k)));
  for (const Eigen::Vector3d& p : at) {
    const Correction<double> c = gp.correct(Posed(q, p), OutOfVolume::Clamp);
    ASSERT_TRUE(c.kept);
    EXPECT_TRUE(c.pose.position.allFinite()) << c.pose.position.transpose();
    ASSERT_TRUE(c.pose.orientation.coeffs().allFinite()) << c.pose.orientation.coeffs().transpose();
    EXPECT_NEAR(c.pose.orientation.norm(), 1.0, 1e-12);
  }
  const std::string rbf = readFile("fuzz/corpus/calibration_yaml/small_rbf.yaml");
  EXPECT_NO_THROW(io::calibrationFromYaml(rbf, "rbf.yaml"));
  EXPECT_EQ(yamlError(readFile("fuzz/corpus/calibration_yaml/rbf_centre_far_away.yaml")),
            "cal.yaml:22: key 'rbf.centers': centre 0 lies more than 1000 half-extents from the calibration box (centres are "
            "normalised coordinates, within [-1, 1] when fitted)");
  std::string heavy = rbf;
  const auto w = heavy.find("    x: [0.0862136,");
  ASSERT_NE(w, std::string::npos);
  heavy.replace(w, 18, "    x: [1e101,");
  const std::string e = yamlError(heavy);
  EXPECT_EQ(e, "cal.yaml:24: key 'rbf.weights.x[0]': 1e+101 is beyond the 1e+100 a weight may be");
  std::string gp_heavy = readFile("fuzz/corpus/calibration_yaml/small_gp.yaml");
  EXPECT_NO_THROW(io::calibrationFromYaml(gp_heavy, "gp.yaml"));
  const std::string first_weight = "weights:\n    x: [0.601783,";
  const auto gw = gp_heavy.find(first_weight);
  ASSERT_NE(gw, std::string::npos);
  gp_heavy.replace(gw, first_weight.size(), "weights:\n    x: [-1e101,");
  const std::string ge = yamlError(gp_heavy);
  EXPECT_EQ(ge, "cal.yaml:30: key 'gp.weights.x[0]': -1e+101 is beyond the 1e+100 a weight may be");
}

// Found by hand in session 39: every value of a file in range, yet together they overflow (a
// polynomial's coefficients near 1e308; a normalisation box 1e-300 wide), so the file read and
// corrected readings at its volume's corners to NaN. Such a file is refused, naming the point.
TEST(CalibrationYaml, ACalibrationWhoseCorrectionIsNotFiniteInsideItsVolumeIsRefusedNamingThePoint) {
  const std::string good = readFile("fuzz/corpus/calibration_yaml/small_cave_order3.yaml");
  EXPECT_NO_THROW(io::calibrationFromYaml(good, "cal.yaml"));
  std::string huge = good;
  const auto x = huge.find("coefficients:\n  x: [");
  ASSERT_NE(x, std::string::npos);
  const auto from = x + std::string("coefficients:\n  x: [").size(), to = huge.find(']', from);
  const long terms = long(std::count(huge.begin() + long(from), huge.begin() + long(to), ',')) + 1;
  std::string row;
  for (long i = 0; i < terms; ++i) row += (i ? ", " : "") + std::string("1.7e308");
  huge.replace(from, to - from, row);
  const std::string e = yamlError(huge);
  EXPECT_EQ(e.rfind("cal.yaml: model 'polynomial': its correction at (", 0), 0u) << e;
  EXPECT_NE(e.find("), inside the calibrated volume, is not finite"), std::string::npos) << e;
  std::string thin = good;
  const auto h = thin.find("half_extent: [3.90971,");
  ASSERT_NE(h, std::string::npos);
  thin.replace(h, std::string("half_extent: [3.90971,").size(), "half_extent: [1e-300,");
  const std::string t = yamlError(thin);
  EXPECT_NE(t.find("is not finite"), std::string::npos) << t;
}

// Issue 13: a calibration file cannot make a reader (or the node) compute or allocate without
// bound: a format-1 physics file is tabulated when read (grid_nodes^3 Newton solves), a GP's
// correlation matrix is factorised (O(n^3)), and centres and facets are capped.
TEST(CalibrationYaml, SizesThatWouldCostWithoutBoundAreRefusedNamingTheKey) {
  const auto error = [](const std::string& text) {
    try {
      io::calibrationFromYaml(text, "big.yaml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string physics = readFile("data/v1/cave_physics.yaml");
  const std::size_t g = physics.find("grid_nodes: ");
  ASSERT_NE(g, std::string::npos);
  physics.replace(g, physics.find('\n', g) - g, "grid_nodes: 1000");
  EXPECT_NE(error(physics).find("big.yaml:"), std::string::npos);
  EXPECT_NE(error(physics).find("key 'physics.grid_nodes'"), std::string::npos) << error(physics);
  physics.replace(physics.find("grid_nodes: 1000"), 16, "grid_nodes: 33");
  EXPECT_NE(error(physics).find("at most 32 nodes"), std::string::npos) << error(physics);

  std::mt19937 rng(3);
  const test::Affine dp(0.3, rng), w(0.05, rng);
  const auto table = test::poseTable(dp, w, 30, rng);
  std::string gp = io::calibrationToYaml(fitModel(table, GpSpec{}, FitOptions{}).calibration);
  const std::size_t c = gp.find("centers: [");
  ASSERT_NE(c, std::string::npos);
  std::string many = "centers: [";
  for (int i = 0; i <= 5000; ++i) many += std::string(i ? ", " : "") + "[0.1, 0.2, 0.3]";
  gp.replace(c, gp.find("]]", c) + 2 - c, many + "]");
  EXPECT_NE(error(gp).find("key 'gp.centers': 5001 entries, more than the 5000 emtc reads"), std::string::npos) << error(gp).substr(0, 300);

  std::string hull = readFile("../data/cave_order3.yaml");
  const std::size_t h = hull.find("hull: [");
  ASSERT_NE(h, std::string::npos);
  std::string facets = "hull: [";
  for (int i = 0; i <= 100000; ++i) facets += std::string(i ? ", " : "") + "[1, 0, 0, 9]";
  hull.replace(h, hull.find("]]", h) + 2 - h, facets + "]");
  EXPECT_NE(error(hull).find("key 'volume.hull': 100001 facets, more than the 100000 emtc reads"), std::string::npos) << error(hull).substr(0, 300);
}

