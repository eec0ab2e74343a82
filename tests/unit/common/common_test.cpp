#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "common/bounded_queue.hpp"
#include "common/camera.hpp"
#include "common/config.hpp"
#include "common/tum_io.hpp"

namespace rgbd {
namespace {

namespace fs = std::filesystem;

TEST(TumStamp, ParsesExactlyAndFormatsBack) {
  auto stamp = parse_stamp("1305031102.175304");
  ASSERT_TRUE(stamp.ok());
  EXPECT_EQ(*stamp, 1305031102175304000LL);
  EXPECT_EQ(format_stamp(*stamp), "1305031102.175304");
  EXPECT_EQ(*parse_stamp("12"), 12'000'000'000LL);
  EXPECT_EQ(*parse_stamp("0.5"), 500'000'000LL);
  EXPECT_EQ(format_stamp(1'000'000'000'033'333'333LL), "1000000000.033333");
  for (const char* bad : {"", ".", "1e9", "12a.3", "-1.0", "1.2.3"})
    EXPECT_FALSE(parse_stamp(bad).ok()) << bad;
}

// Found by fuzz_tum: stamps in (-1 s, 0) printed without their sign, the
// int64 ends overflowed in the rounding, and parse_stamp overflowed int64
// for seconds between 9.22e9 and 9e10 (undefined behaviour). Every int64
// stamp >= 0 parses now; larger ones are refused.
TEST(TumStamp, ExtremesNeitherOverflowNorLoseTheSign) {
  EXPECT_EQ(format_stamp(-53'704), "-0.000054");
  EXPECT_EQ(format_stamp(-500'000'000), "-0.500000");
  EXPECT_EQ(format_stamp(-1'500'000'000), "-1.500000");
  EXPECT_EQ(format_stamp(-400), "0.000000");
  EXPECT_EQ(format_stamp(std::numeric_limits<int64_t>::max()), "9223372036.854776");
  EXPECT_EQ(format_stamp(std::numeric_limits<int64_t>::min()), "-9223372036.854776");
  EXPECT_FALSE(parse_stamp("9999999999").ok());
  EXPECT_FALSE(parse_stamp("9223372037").ok());
  EXPECT_FALSE(parse_stamp("9223372036.854775808").ok());
  auto largest = parse_stamp("9223372036.854775807");
  ASSERT_TRUE(largest.ok());
  EXPECT_EQ(*largest, std::numeric_limits<int64_t>::max());
}

// Found by fuzz_tum: write_trajectory printed each line into a 256-byte
// buffer, so a translation beyond about 1e70 m cut the line and the file did
// not read back.
TEST(TumTrajectory, HugeTranslationsRoundTrip) {
  const fs::path path = fs::temp_directory_path() / "tum_io_test_huge.txt";
  Trajectory t(2);
  t[0].stamp_ns = 1'000'000'000;
  t[0].T_world_cam.translation() = Eigen::Vector3d(1.31e190, -1e300, 2.5);
  t[1].stamp_ns = 2'000'000'000;
  t[1].T_world_cam.translation() = Eigen::Vector3d(-1.7976931348623157e308, 0.0, 1e-12);
  ASSERT_TRUE(write_trajectory(path.string(), t).ok());
  auto back = read_trajectory(path.string());
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->size(), 2u);
  EXPECT_EQ((*back)[0].T_world_cam.translation().x(), 1.31e190);
  EXPECT_EQ((*back)[0].T_world_cam.translation().y(), -1e300);
  EXPECT_EQ((*back)[1].T_world_cam.translation().x(), -1.7976931348623157e308);
  fs::remove(path);
}

TEST(TumTrajectory, RoundTripAndErrorsWithLineNumbers) {
  const fs::path path = fs::temp_directory_path() / "tum_io_test_traj.txt";
  Trajectory t;
  for (int i = 0; i < 3; ++i) {
    StampedPose p;
    p.stamp_ns = 1'305'031'102'175'304'000LL + i * 33'000'000LL;
    p.T_world_cam.linear() =
        Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    p.T_world_cam.translation() = Eigen::Vector3d(0.1 * i, -0.2, 1.5);
    t.push_back(p);
  }
  ASSERT_TRUE(write_trajectory(path.string(), t, "test").ok());
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
  auto back = read_trajectory(path.string());
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ((*back)[i].stamp_ns, t[i].stamp_ns);
    EXPECT_TRUE((*back)[i].T_world_cam.isApprox(t[i].T_world_cam, 1e-8));
  }
  std::ofstream(path) << "# comment\n1.0 0 0 0 0 0 0 1\n2.0 0 0 nan 0 0 0 1\n";
  auto bad = read_trajectory(path.string());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find(":3:"), std::string::npos) << bad.error();
  fs::remove(path);
  EXPECT_FALSE(read_trajectory("/nonexistent/trajectory.txt").ok());
}

TEST(Camera, PresetsFilesAndValidation) {
  auto fr1 = camera_preset("freiburg1");
  ASSERT_TRUE(fr1.ok());
  EXPECT_DOUBLE_EQ(fr1->fx, 517.3);
  EXPECT_TRUE(fr1->has_distortion());
  EXPECT_FALSE(camera_preset("freiburg9").ok());

  auto from_file =
      load_camera(std::string(RGBD_SOURCE_DIR) + "/deploy/config/cameras/freiburg1.yaml");
  ASSERT_TRUE(from_file.ok()) << from_file.error();
  EXPECT_EQ(from_file->distortion, fr1->distortion);
  EXPECT_DOUBLE_EQ(from_file->cy, fr1->cy);
  auto xtion = load_camera(std::string(RGBD_SOURCE_DIR) + "/deploy/config/cameras/asus_xtion.yaml");
  ASSERT_TRUE(xtion.ok()) << xtion.error();
  EXPECT_DOUBLE_EQ(xtion->depth_units_per_metre, 1000.0);

  const fs::path path = fs::temp_directory_path() / "camera_test.yaml";
  std::ofstream(path) << "fx: -3\nfocal: 2\n";
  auto bad = load_camera(path.string());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("focal: unknown key"), std::string::npos) << bad.error();
  std::ofstream(path) << "fx: -3\n";
  EXPECT_FALSE(load_camera(path.string()).ok());
  fs::remove(path);

  // Undistortion moves a corner pixel of the fr1 camera and keeps the centre.
  const auto out = undistort_pixels(*fr1, {{318.6f, 255.3f}, {10.0f, 10.0f}});
  EXPECT_NEAR(out[0].x, 318.6f, 1e-3);
  EXPECT_GT(std::abs(out[1].x - 10.0f), 1.0f);
}

TEST(ConfigReader, CollectsEveryProblem) {
  std::vector<std::string> errors;
  YAML::Node node = YAML::Load("a: 1\nb: text\nc: 3\nnested: {x: 1, y: 2}");
  ConfigReader r(node, "root", &errors);
  int a = 0, b = 0;
  r.read("a", a);
  r.read("b", b);
  ConfigReader nested = r.section("nested");
  int x = 0;
  nested.read("x", x);
  nested.reject_unknown_keys();
  r.require(a > 5, "a", "> 5");
  r.reject_unknown_keys();
  EXPECT_EQ(a, 1);
  EXPECT_EQ(x, 1);
  ASSERT_EQ(errors.size(), 4u);
  const std::string all = config_status(errors).error();
  EXPECT_NE(all.find("root.b: cannot read"), std::string::npos) << all;
  EXPECT_NE(all.find("root.nested.y: unknown key"), std::string::npos) << all;
  EXPECT_NE(all.find("root.a: must be > 5"), std::string::npos) << all;
  EXPECT_NE(all.find("root.c: unknown key"), std::string::npos) << all;
}

// Found by fuzz_config: a key that is not a scalar made reject_unknown_keys
// throw YAML::TypedBadConversion out of every config loader.
TEST(ConfigReader, NonScalarKeysAreUnknownKeysNotExceptions) {
  for (const char* text :
       {"? [a, b]\n: 1\n", "a: 1\n? \n: 3\n", "{? : 1}", "&x [1]: 2", "{{k: v}: 1}"}) {
    std::vector<std::string> errors;
    ConfigReader r(YAML::Load(text), "", &errors);
    int a = 0;
    r.read("a", a);
    EXPECT_NO_THROW(r.reject_unknown_keys()) << text;
    ASSERT_EQ(errors.size(), 1u) << text;
    EXPECT_NE(errors[0].find("unknown key"), std::string::npos) << errors[0];
  }
}

TEST(BoundedQueue, BlocksDropsAndDrains) {
  BoundedQueue<int> q(2);
  EXPECT_TRUE(q.push(1));
  EXPECT_TRUE(q.push(2));
  EXPECT_EQ(q.push_drop_oldest(3), 1u);
  EXPECT_EQ(*q.pop(), 2);
  q.close();
  EXPECT_FALSE(q.push(4));
  EXPECT_EQ(*q.pop(), 3);
  EXPECT_FALSE(q.pop().has_value());
}

}  // namespace
}  // namespace rgbd
