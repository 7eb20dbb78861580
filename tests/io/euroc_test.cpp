// The EuRoC / ASL folder reader: stamps to the nanosecond, values bit-exact, CRLF / spaces / BOM,
// T_BS and td from every source with their precedence and agreement check, every bad-input error
// (file, line, expectation), a real-EuRoC-like folder without calib/ (its sensor.yaml as the
// camera, checked pixel by pixel against the pinhole-radtan formula), a TUM-VI-like folder (dso/
// camchain, equidistant sensor.yaml), the calib_path override, and a folder written by the real
// generator (`palsim generate`, PALSIM_BIN).
#include "sim/io/euroc.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli/cli_run.h"
#include "tests/test_files.h"

namespace palsim::io {
namespace {

namespace fs = std::filesystem;

const std::string kBuiltInPal = PALSIM_SOURCE_DIR "/config/calib/pal_camodocal.yaml";

fs::path tempDir(const std::string& name) { return palsim::testing::freshTempDir("palsim_euroc", name); }

void writeText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// The message of the error E that f throws ("" and a test failure if it throws none or another).
template <typename E>
std::string errorOf(const std::function<void()>& f, const char* name) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected a " << name << ", got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected a " << name << ", nothing was thrown";
  return "";
}
std::string eurocErrorOf(const std::function<void()>& f) { return errorOf<EurocError>(f, "EurocError"); }
std::string calibrationErrorOf(const std::function<void()>& f) {
  return errorOf<CalibrationError>(f, "CalibrationError");
}

void expectContainsAll(const std::string& msg, const std::vector<std::string>& parts) {
  for (const std::string& p : parts)
    EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

// A minimal sequence folder: cam0/data.csv with (empty) image files, imu0/data.csv.
struct Folder {
  fs::path root;
  fs::path imageCsv() const { return root / "mav0/cam0/data.csv"; }
  fs::path imuCsv() const { return root / "mav0/imu0/data.csv"; }
  fs::path sensorYaml() const { return root / "mav0/cam0/sensor.yaml"; }
  fs::path calib(const std::string& name) const { return root / "calib" / name; }
};

const char* const kImageHeader = "#timestamp [ns],filename\n";
const char* const kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],"
    "a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";

Folder makeFolder(const std::string& name, const std::vector<std::int64_t>& image_stamps = {10, 20, 30},
                  int imu_samples = 5) {
  Folder f{tempDir(name)};
  std::string csv = kImageHeader;
  for (std::int64_t t : image_stamps) {
    csv += std::to_string(t) + "," + std::to_string(t) + ".png\n";
    writeText(f.root / "mav0/cam0/data" / (std::to_string(t) + ".png"), "");
  }
  writeText(f.imageCsv(), csv);
  std::string imu = kImuHeader;
  for (int k = 0; k < imu_samples; ++k) imu += std::to_string(5 + 5 * k) + ",0.1,0.2,0.3,0,0,9.81\n";
  writeText(f.imuCsv(), imu);
  return f;
}

std::string matrixFlow(const Eigen::Matrix4d& T) {
  std::string s = "[";
  for (int i = 0; i < 16; ++i) s += (i ? ", " : "") + shortest(T(i / 4, i % 4));
  return s + "]";
}

std::string sensorYaml(const Eigen::Matrix4d& T_body_cam) {
  return "sensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n  data: " + matrixFlow(T_body_cam) +
         "\nrate_hz: 20\n";
}

std::string kalibrCamchain(const Eigen::Matrix4d& T_cam_imu, const std::string& timeshift) {
  std::string s =
      "cam0:\n  camera_model: pinhole\n  intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
      "  distortion_model: radtan\n  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, "
      "1.76187114e-05]\n"
      "  resolution: [752, 480]\n  T_cam_imu:\n";
  for (int r = 0; r < 4; ++r) {
    s += "  - [";
    for (int c = 0; c < 4; ++c) s += (c ? ", " : "") + shortest(T_cam_imu(r, c));
    s += "]\n";
  }
  if (!timeshift.empty()) s += "  timeshift_cam_imu: " + timeshift + "\n";
  return s + "  rostopic: /cam0/image_raw\n";
}

std::string lfvioConfig(const Eigen::Matrix4d& T_body_cam, const std::string& td,
                        int estimate_extrinsic = 0) {
  const auto mat = [](const std::string& name, const Eigen::MatrixXd& M) {
    std::string s = name + ": !!opencv-matrix\n   rows: " + std::to_string(M.rows()) +
                    "\n   cols: " + std::to_string(M.cols()) + "\n   dt: d\n   data: [";
    for (int r = 0; r < M.rows(); ++r)
      for (int c = 0; c < M.cols(); ++c) s += (r || c ? ", " : "") + shortest(M(r, c));
    return s + "]\n";
  };
  // The camera part: the built-in PAL's camodocal keys (an LF-VIO config holds the lens too).
  std::string s = palsim::testing::readFile(kBuiltInPal);
  s += "\nimu_topic: \"/imu0\"\nestimate_extrinsic: " + std::to_string(estimate_extrinsic) + "\n";
  s += mat("extrinsicRotation", T_body_cam.topLeftCorner<3, 3>());
  s += mat("extrinsicTranslation", T_body_cam.topRightCorner<3, 1>());
  if (!td.empty()) s += "estimate_td: 0\ntd: " + td + "\n";
  return s;
}

// A rotation with no special digits, and a translation.
Eigen::Matrix4d someTransform() {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::Quaterniond(0.7, 0.1, -0.5, 0.3).normalized().toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(0.0123, -0.0456, 0.0789);
  return T;
}

Eigen::Matrix4d rigidInverse(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -(T.topLeftCorner<3, 3>().transpose() * T.topRightCorner<3, 1>());
  return inv;
}

// ----------------------------------------------------------------------------- CSV contents

TEST(EurocImageList, StampsRoundTripToTheNanosecond) {
  // Neighbours 1 ns apart at EuRoC's magnitude: a double (53 bits) cannot tell them apart.
  const std::vector<std::int64_t> stamps = {1403636579763555527, 1403636579763555528, 1403636579813555456};
  const Folder f = makeFolder("stamps", stamps);
  const std::vector<EurocImage> images =
      readEurocImageList(f.imageCsv().string(), (f.root / "mav0/cam0/data").string());
  ASSERT_EQ(images.size(), stamps.size());
  for (size_t i = 0; i < stamps.size(); ++i) {
    EXPECT_EQ(images[i].t_ns, stamps[i]);
    EXPECT_EQ(fs::path(images[i].path), f.root / "mav0/cam0/data" / (std::to_string(stamps[i]) + ".png"));
    EXPECT_TRUE(fs::exists(images[i].path));
  }
}

TEST(EurocImu, ValuesRoundTripBitExactly) {
  const Folder f = makeFolder("imu_values");
  const std::vector<std::vector<double>> rows = {
      {-0.099134701513277898, 0.14032447186034408, 0.02199020360026123, 8.1476917083333333,
       -0.37592158333333331, -2.4026292499999999},
      {1e-300, -2.5e-7, 0.1, 9.80665, -0.0, 123456.789},
  };
  const std::vector<std::int64_t> t = {1403636579758555392, 1403636579763555584};
  std::string csv = kImuHeader;
  for (size_t i = 0; i < rows.size(); ++i) {
    csv += std::to_string(t[i]);
    for (double v : rows[i]) csv.append(",").append(shortest(v));
    csv += "\n";
  }
  writeText(f.imuCsv(), csv);
  const std::vector<ImuSample> imu = readEurocImu(f.imuCsv().string());
  ASSERT_EQ(imu.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(imu[i].t_ns, t[i]);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(imu[i].gyro_radps[k], rows[i][k]) << i << " " << k;
      EXPECT_EQ(imu[i].accel_mps2[k], rows[i][3 + k]) << i << " " << k;
    }
  }
}

TEST(EurocCsv, AcceptsCrlfSpacesTabsBomAndBlankLines) {
  const Folder f = makeFolder("crlf", {100, 200});
  writeText(f.imageCsv(),
            "\xEF\xBB\xBF#timestamp [ns], filename\r\n100, 100.png\r\n  200 ,\t200.png \r\n\r\n");
  writeText(
      f.imuCsv(),
      "#timestamp [ns], w_RS_S_x [rad s^-1], w_RS_S_y [rad s^-1], w_RS_S_z [rad s^-1], a_RS_S_x [m s^-2], "
      "a_RS_S_y [m s^-2], a_RS_S_z [m s^-2]\r\n"
      "90, 0.5, -0.25, +1e-3, 0, 0, 9.81\r\n"
      "95,0.5,-0.25,1E-3, 1 , 2 ,3\r\n");
  const EurocSequence seq = readEurocSequence(f.root.string());
  ASSERT_EQ(seq.images.size(), 2u);
  EXPECT_EQ(seq.images[1].t_ns, 200);
  EXPECT_EQ(fs::path(seq.images[1].path).filename(), "200.png");
  ASSERT_EQ(seq.imu.size(), 2u);
  EXPECT_EQ(seq.imu[0].t_ns, 90);
  EXPECT_EQ(seq.imu[0].gyro_radps, Eigen::Vector3d(0.5, -0.25, 1e-3));
  EXPECT_EQ(seq.imu[1].accel_mps2, Eigen::Vector3d(1, 2, 3));
}

TEST(EurocSequence, OptionsSkipImuAndImageChecks) {
  const Folder f = makeFolder("options");
  fs::remove(f.root / "mav0/cam0/data/20.png");
  EurocReadOptions o;
  o.read_imu = false;
  o.check_image_files = false;
  const EurocSequence seq = readEurocSequence(f.root.string(), o);
  EXPECT_EQ(seq.images.size(), 3u);
  EXPECT_TRUE(seq.imu.empty());
  // No imu0/data.csv at all: no samples, no error.
  fs::remove(f.imuCsv());
  EXPECT_TRUE(readEurocSequence(f.root.string(), o).imu.empty());
  // No cam0 at all (palsim generate --imu-only): an error unless require_images is off.
  fs::remove_all(f.root / "mav0/cam0");
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string(), o); }),
                    {f.imageCsv().string() + ": cannot open", "expected a EuRoC image list"});
  o.require_images = false;
  EXPECT_TRUE(readEurocSequence(f.root.string(), o).images.empty());
}

// ----------------------------------------------------------------------------- errors

struct CsvErrorCase {
  const char* name;
  bool imu;          // which file the bad line is in
  std::string text;  // the whole file
  int line;          // the line the message must name
  std::vector<std::string> expect;
};

TEST(EurocErrors, EveryBadLineNamesFileLineAndExpectation) {
  const std::string H = kImageHeader, I = kImuHeader;
  const std::vector<CsvErrorCase> cases = {
      {"image_columns",
       false,
       H + "10,10.png\n20,20.png,extra\n",
       3,
       {"expected 2 comma-separated columns", "found 3"}},
      {"image_one_column", false, H + "10\n", 2, {"expected 2 comma-separated columns", "found 1"}},
      {"image_float_stamp",
       false,
       H + "1.5e9,10.png\n",
       2,
       {"column 1 (timestamp [ns])", "expected an integer", "'1.5e9'"}},
      {"image_text_stamp",
       false,
       H + "abc,10.png\n",
       2,
       {"expected an integer number of nanoseconds", "'abc'"}},
      {"image_huge_stamp", false, H + "99999999999999999999,10.png\n", 2, {"fits in 64 bits"}},
      {"image_no_header_text",
       false,
       "timestamp,filename\n10,10.png\n",
       1,
       {"expected an integer", "'timestamp'"}},
      {"image_equal",
       false,
       H + "10,10.png\n20,20.png\n20,20.png\n",
       4,
       {"expected a timestamp greater than the previous row's 20 (line 3), found 20"}},
      {"image_decreasing", false, H + "10,10.png\n30,30.png\n20,20.png\n", 4, {"greater than", "found 20"}},
      {"image_missing_file",
       false,
       H + "10,10.png\n20,nope.png\n",
       3,
       {"expected the image file", "nope.png", "does not exist"}},
      {"image_empty_name", false, H + "10, \n", 2, {"column 2 (filename)", "expected an image file name"}},
      {"imu_columns", true, I + "5,0,0,0,0,0\n", 2, {"expected 7 comma-separated columns", "found 6"}},
      {"imu_float_stamp", true, I + "5.0,0,0,0,0,0,0\n", 2, {"expected an integer", "'5.0'"}},
      {"imu_nan",
       true,
       I + "5,0,0,0,0,nan,0\n",
       2,
       {"column 6 (a_y [m/s^2])", "expected a finite number", "'nan'"}},
      {"imu_inf", true, I + "5,0,-inf,0,0,0,0\n", 2, {"column 3 (w_y [rad/s])", "finite", "'-inf'"}},
      {"imu_overflow", true, I + "5,1e400,0,0,0,0,0\n", 2, {"column 2 (w_x [rad/s])", "finite", "'1e400'"}},
      {"imu_text",
       true,
       I + "5,0,0,0,0,0,abc\n",
       2,
       {"column 7 (a_z [m/s^2])", "expected a number", "'abc'"}},
      {"imu_trailing_junk", true, I + "5,0,0,0.5x,0,0,0\n", 2, {"column 4", "expected a number", "'0.5x'"}},
      {"imu_double_sign", true, I + "5,+-1,0,0,0,0,0\n", 2, {"expected a number", "'+-1'"}},
      {"imu_empty_field", true, I + "5,0,,0,0,0,0\n", 2, {"column 3", "expected a number, found nothing"}},
      {"imu_not_increasing",
       true,
       I + "5,0,0,0,0,0,0\r\n\r\n5,0,0,0,0,0,0\r\n",
       4,
       {"greater than the previous row's 5 (line 2), found 5"}},
  };
  for (const CsvErrorCase& c : cases) {
    SCOPED_TRACE(c.name);
    const Folder f = makeFolder(c.name);
    const fs::path file = c.imu ? f.imuCsv() : f.imageCsv();
    writeText(file, c.text);
    const std::string msg = eurocErrorOf([&] { readEurocSequence(f.root.string()); });
    std::vector<std::string> expect = c.expect;
    expect.push_back(file.string() + ": line " + std::to_string(c.line) + ": ");
    expectContainsAll(msg, expect);
  }
}

TEST(EurocErrors, MissingFolderAndFiles) {
  const fs::path nowhere = tempDir("missing") / "nowhere";
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(nowhere.string()); }),
                    {nowhere.string() + ": no such folder", "expected a EuRoC / ASL sequence folder"});
  const Folder f = makeFolder("missing_csv");
  fs::remove(f.imageCsv());
  expectContainsAll(
      eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
      {f.imageCsv().string() + ": cannot open (No such file or directory)", "expected a EuRoC image list"});
  expectContainsAll(eurocErrorOf([&] { readEurocImu((f.root / "no.csv").string()); }),
                    {(f.root / "no.csv").string() + ": cannot open", "expected a EuRoC IMU file"});
  expectContainsAll(eurocErrorOf([&] { readEurocImu(f.root.string()); }),
                    {f.root.string() + ": is a folder"});
}

TEST(EurocErrors, BadSensorYaml) {
  const Folder f = makeFolder("bad_sensor");
  const std::string p = f.sensorYaml().string();
  writeText(f.sensorYaml(), "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]\n");
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {p + ": key 'T_BS.data' (line 4): expected 16 numbers", "a sequence of 12"});
  writeText(f.sensorYaml(), "T_BS:\n  cols: 3\n  rows: 4\n  data: [1]\n");
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {p + ": key 'T_BS.cols' (line 2): expected 4"});
  writeText(f.sensorYaml(), "T_BS:\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, x]\n");
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {p + ": key 'T_BS.data[15]' (line 2): expected a number, found 'x'"});
  writeText(f.sensorYaml(), "T_BS:\n  data: [1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n");
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {p + ": key 'T_BS.data'", "expected a rotation"});
  writeText(f.sensorYaml(), "T_BS:\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1]\n");
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {"expected a rigid transform with the last row [0, 0, 0, 1]"});
  writeText(f.sensorYaml(), "T_BS: [1, 2\n");
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {p + ": line ", "YAML syntax error"});
}

// ----------------------------------------------------------------------------- T_body_cam and td

// EuRoC MH_01_easy's cam0/sensor.yaml and the first lines of its CSV files, CRLF as distributed.
const char* const kEurocSensorYaml =
    "# General sensor definitions.\r\n"
    "sensor_type: camera\r\n"
    "comment: VI-Sensor cam0 (MT9M034)\r\n"
    "\r\n"
    "# Sensor extrinsics wrt. the body-frame.\r\n"
    "T_BS:\r\n"
    "  cols: 4\r\n"
    "  rows: 4\r\n"
    "  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,\r\n"
    "         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,\r\n"
    "        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,\r\n"
    "         0.0, 0.0, 0.0, 1.0]\r\n"
    "\r\n"
    "# Camera specific definitions.\r\n"
    "rate_hz: 20\r\n"
    "resolution: [752, 480]\r\n"
    "camera_model: pinhole\r\n"
    "intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv\r\n"
    "distortion_model: radial-tangential\r\n"
    "distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\r\n";

TEST(EurocSequence, RealEurocLikeFolderWithoutCalib) {
  const Folder f = makeFolder("real_euroc", {1403636579763555584, 1403636579813555456});
  writeText(f.imageCsv(),
            "#timestamp [ns],filename\r\n"
            "1403636579763555584,1403636579763555584.png\r\n"
            "1403636579813555456,1403636579813555456.png\r\n");
  writeText(
      f.imuCsv(),
      "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m "
      "s^-2],a_RS_S_y [m "
      "s^-2],a_RS_S_z [m s^-2]\r\n"
      "1403636579758555392,-0.099134701513277898,0.14032447186034408,0.02199020360026123,8.1476917083333333,-"
      "0.37592158333333331,-2.4026292499999999\r\n"
      "1403636579763555584,-0.099134701513277898,0.13613566613834612,0.019897864050740572,8.033280791666666,-"
      "0.40861358333333329,-2.4026292499999999\r\n");
  writeText(f.sensorYaml(), kEurocSensorYaml);
  const EurocSequence seq = readEurocSequence(f.root.string());
  EXPECT_EQ(seq.root, f.root.string());
  ASSERT_EQ(seq.images.size(), 2u);
  EXPECT_EQ(seq.images[0].t_ns, 1403636579763555584);
  ASSERT_EQ(seq.imu.size(), 2u);
  EXPECT_EQ(seq.imu[0].t_ns, 1403636579758555392);
  EXPECT_EQ(seq.imu[1].gyro_radps.z(), 0.019897864050740572);
  EXPECT_EQ(seq.imu[1].accel_mps2.y(), -0.40861358333333329);
  Eigen::Matrix4d T;
  T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008, 0.0149672133247,
      0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
      0, 0, 0, 1;
  EXPECT_EQ(seq.T_body_cam, T);
  EXPECT_EQ(seq.T_body_cam_source, f.sensorYaml().string() + " (T_BS)");
  EXPECT_EQ(seq.td_s, 0);
  EXPECT_EQ(seq.td_source, "");
  // The camera is sensor.yaml's own (EuRoCSensorYamlCamera checks its pixels).
  ASSERT_TRUE(seq.calibration.has_value());
  EXPECT_EQ(seq.calibration->camera.modelName(), "pinhole");
  EXPECT_EQ(seq.calibration_path, f.sensorYaml().string());
}

TEST(EurocSequence, NothingGivesIdentityAndZero) {
  const Folder f = makeFolder("defaults");
  const EurocSequence seq = readEurocSequence(f.root.string());
  EXPECT_EQ(seq.T_body_cam, Eigen::Matrix4d::Identity());
  EXPECT_EQ(seq.T_body_cam_source, "");
  EXPECT_EQ(seq.td_s, 0);
  EXPECT_FALSE(seq.calibration.has_value());
  // A sensor.yaml without T_BS is not an extrinsic either.
  writeText(f.sensorYaml(), "sensor_type: camera\nrate_hz: 20\n");
  EXPECT_EQ(readEurocSequence(f.root.string()).T_body_cam, Eigen::Matrix4d::Identity());
}

TEST(EurocSequence, OpenCvStyleSensorYamlReads) {
  const Folder f = makeFolder("opencv_sensor");
  const Eigen::Matrix4d T = someTransform();
  writeText(f.sensorYaml(), "%YAML:1.0\n---\n" + sensorYaml(T));
  EXPECT_EQ(readEurocSequence(f.root.string()).T_body_cam, T);
}

TEST(EurocSequence, TBodyCamFromEachSourceInPrecedence) {
  const Eigen::Matrix4d T = someTransform();
  {  // Kalibr alone: T_cam_imu inverted.
    const Folder f = makeFolder("kalibr_T");
    writeText(f.calib("kalibr_camchain_imucam.yaml"), kalibrCamchain(rigidInverse(T), ""));
    const EurocSequence seq = readEurocSequence(f.root.string());
    EXPECT_LE((seq.T_body_cam - T).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_EQ(seq.T_body_cam_source,
              f.calib("kalibr_camchain_imucam.yaml").string() + " (cam0.T_cam_imu, inverted)");
    // The camera too: no camodocal / LF-VIO file, so the camchain is the calibration.
    ASSERT_TRUE(seq.calibration.has_value());
    EXPECT_EQ(seq.calibration->camera.modelName(), "pinhole");
    EXPECT_EQ(seq.calibration_path, f.calib("kalibr_camchain_imucam.yaml").string());
  }
  {  // LF-VIO alone: extrinsicRotation / extrinsicTranslation are T_body_cam as is.
    const Folder f = makeFolder("lfvio_T");
    writeText(f.calib("lfvio_config.yaml"), lfvioConfig(T, ""));
    const EurocSequence seq = readEurocSequence(f.root.string());
    EXPECT_EQ(seq.T_body_cam, T);
    EXPECT_EQ(seq.T_body_cam_source,
              f.calib("lfvio_config.yaml").string() + " (extrinsicRotation, extrinsicTranslation)");
    ASSERT_TRUE(seq.calibration.has_value());
    EXPECT_EQ(seq.calibration_path, f.calib("lfvio_config.yaml").string());
    // estimate_extrinsic: 2 is VINS's "no prior": the matrices are not a calibration.
    writeText(f.calib("lfvio_config.yaml"), lfvioConfig(T, "", 2));
    EXPECT_EQ(readEurocSequence(f.root.string()).T_body_cam, Eigen::Matrix4d::Identity());
  }
  {  // All three agree: sensor.yaml's T_BS wins, bit-exactly.
    const Folder f = makeFolder("all_T");
    writeText(f.sensorYaml(), sensorYaml(T));
    writeText(f.calib("kalibr_camchain_imucam.yaml"), kalibrCamchain(rigidInverse(T), ""));
    writeText(f.calib("lfvio_config.yaml"), lfvioConfig(T, ""));
    const EurocSequence seq = readEurocSequence(f.root.string());
    EXPECT_EQ(seq.T_body_cam, T);
    EXPECT_EQ(seq.T_body_cam_source, f.sensorYaml().string() + " (T_BS)");
  }
}

TEST(EurocSequence, DisagreeingExtrinsicsAreAnError) {
  const Eigen::Matrix4d T = someTransform();
  Eigen::Matrix4d moved = T;
  moved(1, 3) += 1e-3;
  const Folder f = makeFolder("disagree_T");
  writeText(f.sensorYaml(), sensorYaml(T));
  writeText(f.calib("kalibr_camchain_imucam.yaml"), kalibrCamchain(rigidInverse(moved), ""));
  expectContainsAll(
      eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
      {f.calib("kalibr_camchain_imucam.yaml").string() +
           ": key 'cam0.T_cam_imu': expected the same T_body_cam",
       "expected the same T_body_cam as " + f.sensorYaml().string() + " (T_BS)", "differs by up to 0.001"});
  // Within the tolerance (1e-6 per entry) they agree.
  moved = T;
  moved(1, 3) += 1e-8;
  writeText(f.calib("kalibr_camchain_imucam.yaml"), kalibrCamchain(rigidInverse(moved), ""));
  EXPECT_EQ(readEurocSequence(f.root.string()).T_body_cam, T);
  // LF-VIO against sensor.yaml.
  fs::remove(f.calib("kalibr_camchain_imucam.yaml"));
  writeText(f.calib("lfvio_config.yaml"), lfvioConfig(Eigen::Matrix4d::Identity(), ""));
  expectContainsAll(
      eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
      {f.calib("lfvio_config.yaml").string() + ": keys 'extrinsicRotation', 'extrinsicTranslation'",
       "expected the same T_body_cam as"});
}

TEST(EurocSequence, TdFromKalibrOrLfvio) {
  const Eigen::Matrix4d T = someTransform();
  {
    const Folder f = makeFolder("td_kalibr");
    writeText(f.calib("kalibr_camchain_imucam.yaml"), kalibrCamchain(rigidInverse(T), "-0.0123"));
    const EurocSequence seq = readEurocSequence(f.root.string());
    EXPECT_EQ(seq.td_s, -0.0123);
    EXPECT_EQ(seq.td_source, f.calib("kalibr_camchain_imucam.yaml").string() + " (cam0.timeshift_cam_imu)");
  }
  {
    const Folder f = makeFolder("td_lfvio");
    writeText(f.calib("lfvio_config.yaml"), lfvioConfig(T, "0.004"));
    const EurocSequence seq = readEurocSequence(f.root.string());
    EXPECT_EQ(seq.td_s, 0.004);
    EXPECT_EQ(seq.td_source, f.calib("lfvio_config.yaml").string() + " (td)");
  }
  {
    const Folder f = makeFolder("td_both");
    writeText(f.calib("kalibr_camchain_imucam.yaml"), kalibrCamchain(rigidInverse(T), "-0.008"));
    writeText(f.calib("lfvio_config.yaml"), lfvioConfig(T, "-8e-3"));
    const EurocSequence seq = readEurocSequence(f.root.string());
    EXPECT_EQ(seq.td_s, -0.008);
    EXPECT_EQ(seq.td_source, f.calib("kalibr_camchain_imucam.yaml").string() + " (cam0.timeshift_cam_imu)");
    // One says -8 ms, the other +8 ms (a sign slip): an error naming both.
    writeText(f.calib("lfvio_config.yaml"), lfvioConfig(T, "0.008"));
    expectContainsAll(
        eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
        {f.calib("lfvio_config.yaml").string() + ": key 'td': expected the same td as " +
             f.calib("kalibr_camchain_imucam.yaml").string() + " (cam0.timeshift_cam_imu) (-0.008 s",
         "found 0.008 s"});
    writeText(f.calib("lfvio_config.yaml"), lfvioConfig(T, "fast"));
    expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                      {f.calib("lfvio_config.yaml").string() + ": key 'td': expected a number"});
    writeText(f.calib("kalibr_camchain_imucam.yaml"), kalibrCamchain(rigidInverse(T), ".nan"));
    expectContainsAll(
        eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
        {f.calib("kalibr_camchain_imucam.yaml").string() + ": key 'cam0.timeshift_cam_imu' (line ",
         "expected a finite number"});
  }
}

// ----------------------------------------------------------------------------- calibration

TEST(EurocSequence, CalibrationFromCalibFolderAndOverride) {
  const Folder f = makeFolder("calib");
  fs::create_directories(f.root / "calib");
  fs::copy_file(kBuiltInPal, f.calib("cam0_camodocal.yaml"));
  EurocSequence seq = readEurocSequence(f.root.string());
  ASSERT_TRUE(seq.calibration.has_value());
  EXPECT_EQ(seq.calibration->camera.modelName(), "scaramuzza");
  EXPECT_TRUE(seq.calibration->mask.has_value()) << "the LF-VIO mask keys set the band";
  EXPECT_EQ(seq.calibration_path, f.calib("cam0_camodocal.yaml").string());

  // calib_path: that file only; DIR/calib/ (here a broken camodocal file and a disagreeing td) is ignored.
  const fs::path other = tempDir("calib_other") / "chain.yaml";
  writeText(other, kalibrCamchain(rigidInverse(someTransform()), "0.002"));
  writeText(f.calib("cam0_camodocal.yaml"), "%YAML:1.0\nmodel_type: SCARAMUZZA\n");
  writeText(f.calib("lfvio_config.yaml"), lfvioConfig(Eigen::Matrix4d::Identity(), "0.5"));
  seq = readEurocSequence(f.root.string(), {}, other.string());
  ASSERT_TRUE(seq.calibration.has_value());
  EXPECT_EQ(seq.calibration->camera.modelName(), "pinhole");
  EXPECT_EQ(seq.calibration_path, other.string());
  EXPECT_EQ(seq.td_s, 0.002);
  EXPECT_LE((seq.T_body_cam - someTransform()).cwiseAbs().maxCoeff(), 1e-15);

  // calib_path to a camodocal file: a camera, no extrinsic, no td.
  seq = readEurocSequence(f.root.string(), {}, kBuiltInPal);
  EXPECT_EQ(seq.calibration_path, kBuiltInPal);
  EXPECT_EQ(seq.T_body_cam, Eigen::Matrix4d::Identity());
  EXPECT_EQ(seq.td_s, 0);

  // Without the override the broken calib/cam0_camodocal.yaml is read: its CalibrationError comes
  // through as is, naming the file.
  try {
    readEurocSequence(f.root.string());
    ADD_FAILURE() << "expected a CalibrationError";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find(f.calib("cam0_camodocal.yaml").string()), std::string::npos)
        << e.what();
  }
}

// ----------------------------------------------------------------------------- EuRoC / TUM-VI cameras

// Pinhole + radtan written out (OpenCV's / Kalibr's radtan with k1 k2 p1 p2), for the EuRoC camera.
Eigen::Vector2d radtanPixel(const Eigen::Vector3d& p, double fu, double fv, double cu, double cv, double k1,
                            double k2, double p1, double p2) {
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2;
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fu * xd + cu, fv * yd + cv};
}

// Kannala-Brandt (Kalibr's equidistant) written out, for the TUM-VI camera.
Eigen::Vector2d equidistantPixel(const Eigen::Vector3d& p, double fu, double fv, double cu, double cv, double k1,
                                 double k2, double k3, double k4) {
  const double r = std::hypot(p.x(), p.y()), theta = std::atan2(r, p.z()), t2 = theta * theta;
  const double theta_d = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
  return {fu * theta_d * p.x() / r + cu, fv * theta_d * p.y() / r + cv};
}

// Double rounding of the two routes (a few operations on values ~1, then times ~460 px) stays below
// 1e-12 px; 1e-9 px leaves room and still fails at any parameter mixed up (>= 1e-4 px effects).
constexpr double kPixelTolerance = 1e-9;

// Rays across the image: near the axis, off in both directions, towards a corner.
const std::vector<Eigen::Vector3d>& testRays() {
  static const std::vector<Eigen::Vector3d> kRays = {
      {0.01, -0.02, 1.0}, {0.3, -0.2, 1.5}, {-0.45, 0.3, 1.2}, {0.6, 0.35, 1.0}};
  return kRays;
}

TEST(EurocSensorYamlCamera, EurocCam0IsPinholeRadtanProjectingByHand) {
  const Folder f = makeFolder("euroc_cam");
  writeText(f.sensorYaml(), kEurocSensorYaml);
  const EurocSequence seq = readEurocSequence(f.root.string());
  ASSERT_TRUE(seq.calibration.has_value());
  const camera::Camera& cam = seq.calibration->camera;
  EXPECT_EQ(cam.modelName(), "pinhole");
  EXPECT_EQ(cam.width(), 752);
  EXPECT_EQ(cam.height(), 480);
  EXPECT_EQ(cam.params(), (std::vector<double>{458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                                               0.00019359, 1.76187114e-05}));
  EXPECT_EQ(seq.calibration->camera_name, "cam0");
  for (const Eigen::Vector3d& p : testRays()) {
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.project(p, &px)) << p.transpose();
    const Eigen::Vector2d want =
        radtanPixel(p, 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05);
    EXPECT_NEAR(px.x(), want.x(), kPixelTolerance) << p.transpose();
    EXPECT_NEAR(px.y(), want.y(), kPixelTolerance) << p.transpose();
  }
  // The band is the Kalibr reader's for the same camera (one table, one constructor).
  const fs::path chain = f.root / "chain.yaml";
  writeText(chain, kalibrCamchain(Eigen::Matrix4d::Identity(), ""));
  const Calibration kalibr = readKalibrYaml(chain.string());
  EXPECT_EQ(cam.params(), kalibr.camera.params());
  EXPECT_EQ(cam.thetaMinRad(), kalibr.camera.thetaMinRad());
  EXPECT_EQ(cam.thetaMaxRad(), kalibr.camera.thetaMaxRad());

  // calib/ and --calib still come first.
  fs::create_directories(f.root / "calib");
  fs::copy_file(kBuiltInPal, f.calib("cam0_camodocal.yaml"));
  EXPECT_EQ(readEurocSequence(f.root.string()).calibration_path, f.calib("cam0_camodocal.yaml").string());
  fs::remove_all(f.root / "calib");
  EXPECT_EQ(readEurocSequence(f.root.string(), {}, kBuiltInPal).calibration->camera.modelName(), "scaramuzza");
}

// TUM-VI's published cam0 (dso/camchain.yaml of the 512 exports): T_cam_imu, pinhole + equidistant.
const double kTumviIntrinsics[4] = {190.97847715128717, 190.9733070521226, 254.93170605935475, 256.8974428996504};
const double kTumviDistortion[4] = {0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202,
                                    0.00020293673591811182};
Eigen::Matrix4d tumviTCamImu() {
  Eigen::Matrix4d T;
  T << -0.9995250378696743, 0.029615343885863205, -0.008522328211654736, 0.04727988224914392,
      0.0075019185074052044, -0.03439736061393144, -0.9993800792498829, -0.047443232143367084,
      -0.02989013031643309, -0.998969345370175, 0.03415885127385616, -0.0681999605066297, 0, 0, 0, 1;
  return T;
}

std::string flowList(const double* v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + shortest(v[i]);
  return s + "]";
}

// dso/camchain.yaml as TUM-VI ships it (cam0 and cam1; cam1 must not be read).
std::string tumviCamchain() {
  std::string s = "cam0:\n  T_cam_imu:\n";
  const Eigen::Matrix4d T = tumviTCamImu();
  for (int r = 0; r < 4; ++r) {
    s += "  - [";
    for (int c = 0; c < 4; ++c) s += (c ? ", " : "") + shortest(T(r, c));
    s += "]\n";
  }
  s += "  cam_overlaps: [1]\n  camera_model: pinhole\n  distortion_coeffs: " + flowList(kTumviDistortion, 4) +
       "\n  distortion_model: equidistant\n  intrinsics: " + flowList(kTumviIntrinsics, 4) +
       "\n  resolution: [512, 512]\n  rostopic: /cam0/image_raw\n";
  s += "cam1:\n  T_cam_imu:\n  - [-0.9995110484978581, 0.030299116376600627, -0.0077218830287333565, "
       "-0.053697434688869734]\n  - [0.008104079263822521, 0.012511643720192351, -0.9998888851620987, "
       "-0.046131737923635924]\n  - [-0.030199136245891378, -0.9994625667418545, -0.012751072573940885, "
       "-0.07149261284195751]\n  - [0.0, 0.0, 0.0, 1.0]\n  cam_overlaps: [0]\n  camera_model: pinhole\n"
       "  distortion_coeffs: [0.0034003170790442797, 0.001766278153469831, -0.00266312569781606,\n"
       "    0.0003299517423931039]\n  distortion_model: equidistant\n"
       "  intrinsics: [190.44236969414825, 190.4344384721956, 252.59949716835982, 254.91723064636983]\n"
       "  resolution: [512, 512]\n  rostopic: /cam1/image_raw\n";
  return s;
}

// mav0/cam0/sensor.yaml in EuRoC's form with TUM-VI's camera: T_BS = T_cam_imu inverted.
std::string tumviSensorYaml() {
  return "%YAML:1.0\nsensor_type: camera\ncomment: cam0\nT_BS:\n  cols: 4\n  rows: 4\n  data: " +
         matrixFlow(rigidInverse(tumviTCamImu())) +
         "\nrate_hz: 20\nresolution: [512, 512]\ncamera_model: pinhole\nintrinsics: " +
         flowList(kTumviIntrinsics, 4) + " #fu, fv, cu, cv\ndistortion_model: equidistant\n"
         "distortion_coefficients: " + flowList(kTumviDistortion, 4) + "\n";
}

TEST(EurocSensorYamlCamera, TumviFolderReadsDsoCamchainElseSensorYaml) {
  const Folder f = makeFolder("tumvi", {1520530308199447626, 1520530308249448626});
  writeText(f.sensorYaml(), tumviSensorYaml());
  writeText(f.root / "dso/camchain.yaml", tumviCamchain());
  writeText(f.root / "mav0/cam1/data.csv", "#timestamp [ns],filename\n1,missing.png\n");  // never read
  const std::vector<double> cam0 = {kTumviIntrinsics[0], kTumviIntrinsics[1], kTumviIntrinsics[2],
                                    kTumviIntrinsics[3], kTumviDistortion[0], kTumviDistortion[1],
                                    kTumviDistortion[2], kTumviDistortion[3]};
  const auto checkCamera = [&](const camera::Camera& cam) {
    EXPECT_EQ(cam.modelName(), "kannala_brandt");
    EXPECT_EQ(cam.width(), 512);
    EXPECT_EQ(cam.params(), cam0);
    for (const Eigen::Vector3d& p : testRays()) {
      Eigen::Vector2d px;
      ASSERT_TRUE(cam.project(p, &px)) << p.transpose();
      const Eigen::Vector2d want = equidistantPixel(p, cam0[0], cam0[1], cam0[2], cam0[3], cam0[4], cam0[5],
                                                    cam0[6], cam0[7]);
      EXPECT_NEAR(px.x(), want.x(), kPixelTolerance) << p.transpose();
      EXPECT_NEAR(px.y(), want.y(), kPixelTolerance) << p.transpose();
    }
  };

  EurocSequence seq = readEurocSequence(f.root.string());
  ASSERT_TRUE(seq.calibration.has_value());
  EXPECT_EQ(seq.calibration_path, (f.root / "dso/camchain.yaml").string());
  checkCamera(seq.calibration->camera);
  ASSERT_EQ(seq.images.size(), 2u);
  // T_body_cam: sensor.yaml's T_BS first; the camchain's T_cam_imu inverted agrees with it.
  EXPECT_LE((seq.T_body_cam - rigidInverse(tumviTCamImu())).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(seq.T_body_cam_source, f.sensorYaml().string() + " (T_BS)");
  EXPECT_EQ(seq.td_s, 0);  // TUM-VI's camchain has no timeshift_cam_imu

  // Without T_BS in sensor.yaml the camchain gives T_body_cam; a T_BS that disagrees is an error.
  writeText(f.sensorYaml(), "sensor_type: camera\n");
  seq = readEurocSequence(f.root.string());
  EXPECT_LE((seq.T_body_cam - rigidInverse(tumviTCamImu())).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(seq.T_body_cam_source, (f.root / "dso/camchain.yaml").string() + " (cam0.T_cam_imu, inverted)");
  writeText(f.sensorYaml(), sensorYaml(Eigen::Matrix4d::Identity()));
  expectContainsAll(eurocErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {(f.root / "dso/camchain.yaml").string(), "expected the same T_body_cam as"});

  // Without dso/: sensor.yaml's equidistant camera, the same one.
  writeText(f.sensorYaml(), tumviSensorYaml());
  fs::remove_all(f.root / "dso");
  seq = readEurocSequence(f.root.string());
  ASSERT_TRUE(seq.calibration.has_value());
  EXPECT_EQ(seq.calibration_path, f.sensorYaml().string());
  checkCamera(seq.calibration->camera);
}

TEST(EurocSensorYamlCamera, BadCameraBlockNamesFileKeyAndExpectation) {
  const Folder f = makeFolder("bad_sensor_camera");
  const std::string p = f.sensorYaml().string();
  const std::string base =
      "T_BS:\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\nresolution: [752, 480]\n";
  const std::string intrinsics = "intrinsics: [458.654, 457.296, 367.215, 248.375]\n";
  const std::string radtan = "distortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, 0, 0]\n";
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {base + "camera_model: pinhole\n" + radtan, {p + ": key 'intrinsics': missing, expected 4 numbers [fu, fv, pu, pv]"}},
      {base + "camera_model: pinhole\nintrinsics: [458.654, 457.296, 367.215]\n" + radtan,
       {p + ": key 'intrinsics' (line 5): expected 4 numbers [fu, fv, pu, pv] for camera_model pinhole, found 3"}},
      {base + "camera_model: fisheye\n" + intrinsics + radtan,
       {p + ": key 'camera_model' (line 4) and key 'distortion_model'", "unsupported combination fisheye+radial-tangential",
        "pinhole+equidistant"}},
      {base + "camera_model: pinhole\n" + intrinsics + "distortion_model: plumb_bob\ndistortion_coefficients: [0, 0, 0, 0]\n",
       {"unsupported combination pinhole+plumb_bob"}},
      {base + intrinsics + radtan, {p + ": key 'camera_model': missing, expected a string"}},
      {base + "camera_model: pinhole\n" + intrinsics + "distortion_model: equidistant\ndistortion_coefficients: [0.1, 0.2]\n",
       {p + ": key 'distortion_coefficients' (line 7): expected 4 numbers [k1, k2, k3, k4] for distortion_model "
            "equidistant, found 2"}},
      {"camera_model: pinhole\n" + intrinsics + radtan, {p + ": key 'resolution': missing, expected [width, height]"}},
      {base + "camera_model: pinhole\nintrinsics: [-458.654, 457.296, 367.215, 248.375]\n" + radtan,
       {p + ": key 'intrinsics[0]' (fu, line 5): expected fx > 0"}},
  };
  for (const auto& [text, parts] : cases) {
    writeText(f.sensorYaml(), text);
    expectContainsAll(calibrationErrorOf([&] { readEurocSequence(f.root.string()); }), parts);
  }
  // With a calibration in calib/ the block is not read as the camera (palsim's sensor.yaml names
  // palsim's own model there).
  writeText(f.sensorYaml(), base + "camera_model: scaramuzza\nintrinsics: [1, 0, 0, 320, 240, -200]\n");
  expectContainsAll(calibrationErrorOf([&] { readEurocSequence(f.root.string()); }),
                    {p + ": key 'distortion_model': missing, expected a string"});
  fs::create_directories(f.root / "calib");
  fs::copy_file(kBuiltInPal, f.calib("cam0_camodocal.yaml"));
  EXPECT_EQ(readEurocSequence(f.root.string()).calibration->camera.modelName(), "scaramuzza");
}

// ----------------------------------------------------------------------------- the real generator

// 1 s at 10 Hz, 1 spp, small textures: 10 frames in a couple of seconds.
const char* const kGenerateConfig = R"(name: t
seed: 5
scene: {room_texture_size: 256}
trajectory: {type: palvio_motion, duration_s: 1.0, seed: 9}
camera: {rate_hz: 10, spp: 1}
)";

// "key: value" of a flat YAML line in text (first match).
std::string yamlValue(const std::string& text, const std::string& key) {
  const std::regex re("(^|\n) *" + key + ": *([^\n#]*)");
  std::smatch m;
  return std::regex_search(text, m, re) ? m[2].str() : "";
}

Eigen::Matrix4d flowMatrix(const std::string& flow) {
  std::string s = flow;
  for (char& ch : s)
    if (ch == '[' || ch == ']' || ch == ',') ch = ' ';
  std::istringstream in(s);
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i) in >> T(i / 4, i % 4);
  return T;
}

TEST(EurocGenerated, ReadsWhatPalsimGenerateWrites) {
  const fs::path root = tempDir("generated");
  writeText(root / "seq.yaml", kGenerateConfig);
  const auto run = palsim::testing::runPalsim("generate " + (root / "seq.yaml").string() + " --out " +
                                              (root / "seq").string() + " --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.out;
  const EurocSequence seq = readEurocSequence((root / "seq").string());

  // What the generator says it wrote.
  const std::string manifest = palsim::testing::readFile(root / "seq/manifest.yaml");
  const std::string resolved = palsim::testing::readFile(root / "seq/sequence.yaml");
  ASSERT_EQ(seq.images.size(), std::stoul(yamlValue(manifest, "frames")));
  EXPECT_EQ(seq.images.size(), 10u);
  EXPECT_EQ(seq.images.front().t_ns, std::stoll(yamlValue(manifest, "first_frame_ns")));
  EXPECT_EQ(seq.images.back().t_ns, std::stoll(yamlValue(manifest, "last_frame_ns")));
  for (const EurocImage& im : seq.images)
    EXPECT_EQ(fs::path(im.path).filename(), std::to_string(im.t_ns) + ".png");
  for (size_t k = 1; k < seq.images.size(); ++k)
    EXPECT_EQ(seq.images[k].t_ns - seq.images[k - 1].t_ns, 100'000'000);

  ASSERT_EQ(seq.imu.size(), std::stoul(yamlValue(manifest, "imu_samples")));
  EXPECT_EQ(seq.imu.size(), 201u);  // 1 s at 200 Hz, both ends
  for (size_t k = 1; k < seq.imu.size(); ++k)
    ASSERT_EQ(seq.imu[k].t_ns - seq.imu[k - 1].t_ns, 5'000'000) << k;
  EXPECT_NEAR(seq.imu.front().accel_mps2.norm(), 9.81, 1.0);

  // T_body_cam and td: the resolved configuration's, from sensor.yaml and Kalibr (LF-VIO agreeing).
  const Eigen::Matrix4d T_expected = flowMatrix(yamlValue(resolved, "T_body_cam"));
  EXPECT_EQ(seq.T_body_cam, T_expected);
  EXPECT_EQ(seq.T_body_cam_source, (root / "seq/mav0/cam0/sensor.yaml").string() + " (T_BS)");
  EXPECT_EQ(seq.td_s, std::stod(yamlValue(resolved, "td_s")));
  EXPECT_EQ(seq.td_s, -0.008);
  EXPECT_EQ(seq.td_source,
            (root / "seq/calib/kalibr_camchain_imucam.yaml").string() + " (cam0.timeshift_cam_imu)");

  // The calibration: the camodocal file with its band.
  ASSERT_TRUE(seq.calibration.has_value());
  EXPECT_EQ(seq.calibration_path, (root / "seq/calib/cam0_camodocal.yaml").string());
  EXPECT_EQ(seq.calibration->camera.modelName(), "scaramuzza");
  EXPECT_EQ(seq.calibration->camera.width(), 1280);

  // The clocks: every frame's IMU-clock time t_image + td lies within the IMU stream.
  const std::int64_t td_ns = std::llround(seq.td_s * 1e9);
  EXPECT_GE(seq.images.front().t_ns + td_ns, seq.imu.front().t_ns);
  EXPECT_LE(seq.images.back().t_ns + td_ns, seq.imu.back().t_ns);
  fs::remove_all(root);
}

TEST(EurocGenerated, ImuOnlyFolderWithAnOffsetRig) {
  // --imu-only writes no cam0/: T_body_cam then comes from Kalibr (inverted), td from Kalibr, both
  // checked against lfvio_config.yaml.
  const fs::path root = tempDir("generated_imu_only");
  writeText(root / "seq.yaml",
            std::string(kGenerateConfig) +
                "rig: {T_body_cam: [0, -1, 0, 0.05, 0.8, 0, -0.6, -0.01, 0.6, 0, 0.8, 0.02, 0, "
                "0, 0, 1], td_s: -0.0125}\n");
  const auto run = palsim::testing::runPalsim("generate " + (root / "seq.yaml").string() + " --out " +
                                              (root / "seq").string() + " --imu-only --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.out;
  EurocReadOptions o;
  o.require_images = false;
  const EurocSequence seq = readEurocSequence((root / "seq").string(), o);
  EXPECT_TRUE(seq.images.empty());
  EXPECT_EQ(seq.imu.size(), 201u);
  const Eigen::Matrix4d T_expected =
      flowMatrix(yamlValue(palsim::testing::readFile(root / "seq/sequence.yaml"), "T_body_cam"));
  EXPECT_LE((seq.T_body_cam - T_expected).cwiseAbs().maxCoeff(), 1e-15) << seq.T_body_cam;
  EXPECT_EQ(seq.T_body_cam_source,
            (root / "seq/calib/kalibr_camchain_imucam.yaml").string() + " (cam0.T_cam_imu, inverted)");
  EXPECT_EQ(seq.td_s, -0.0125);
  EXPECT_TRUE(seq.calibration.has_value());
  fs::remove_all(root);
}

}  // namespace
}  // namespace palsim::io
