#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/sim/synthetic_source.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "common/sources/tum_folder_writer.hpp"
#include "tests/test_data.hpp"

namespace rgbd {
namespace {

namespace fs = std::filesystem;

// A fresh folder under the system's temporary folder, removed at the end.
class TempFolder {
 public:
  TempFolder() {
    const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = fs::temp_directory_path() /
            ("rgbd_tum_test_" + std::to_string(now) + "_" + std::to_string(std::rand()));
    fs::create_directories(path_);
  }
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string str() const { return path_.string(); }
  fs::path path() const { return path_; }

 private:
  fs::path path_;
};

// Renders frames of the desk scene into folder; returns the source for comparison.
std::unique_ptr<SyntheticSource> write_synthetic(const std::string& folder, size_t frames) {
  SyntheticSource::Options options;
  options.scene = "desk";
  options.frames = frames;
  options.seed = 11;
  options.noise = 0.001;
  auto source = SyntheticSource::open(options);
  EXPECT_TRUE(source.ok());
  auto writer = TumFolderWriter::create(folder);
  EXPECT_TRUE(writer.ok()) << writer.error();
  for (size_t i = 0; i < frames; ++i) {
    auto frame = (*source)->render_frame(i);
    EXPECT_TRUE(frame.ok());
    Status s = (*writer)->write(*frame);
    EXPECT_TRUE(s.ok()) << s.error();
  }
  Status s = (*writer)->finish((*source)->groundtruth());
  EXPECT_TRUE(s.ok()) << s.error();
  return std::move(*source);
}

std::vector<std::string> first_lines(const fs::path& file, int count) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; lines.size() < static_cast<size_t>(count) && std::getline(in, line);)
    lines.push_back(line);
  return lines;
}

TEST(TumFolderWriter, RoundTripThroughTumFolderSourceIsExact) {
  TempFolder folder;
  const auto source = write_synthetic(folder.str(), 4);
  for (const char* list : {"rgb.txt", "depth.txt", "groundtruth.txt"}) {
    const auto lines = first_lines(folder.path() / list, 4);
    ASSERT_EQ(lines.size(), 4u) << list;
    for (int i = 0; i < 3; ++i) EXPECT_EQ(lines[i][0], '#') << list << " line " << i;
    EXPECT_NE(lines[3][0], '#') << list;
  }
  EXPECT_EQ(first_lines(folder.path() / "rgb.txt", 1)[0], "# color images");
  EXPECT_EQ(first_lines(folder.path() / "depth.txt", 1)[0], "# depth maps");
  EXPECT_EQ(first_lines(folder.path() / "groundtruth.txt", 1)[0], "# ground truth trajectory");

  auto reader = TumFolderSource::open(folder.str());
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ((*reader)->size_hint(), 4u);
  EXPECT_EQ((*reader)->camera().fx, source->camera().fx);
  for (size_t i = 0; i < 4; ++i) {
    SourceItem item = (*reader)->next();
    ASSERT_EQ(item.kind, SourceItem::Kind::kFrame) << item.error;
    auto expected = source->render_frame(i);
    ASSERT_TRUE(expected.ok());
    EXPECT_EQ(item.frame.stamp_ns, expected->stamp_ns);
    EXPECT_EQ(item.frame.depth_stamp_ns, expected->depth_stamp_ns);
    ASSERT_EQ(item.frame.color.size(), expected->color.size());
    ASSERT_EQ(item.frame.depth.type(), CV_16UC1);
    EXPECT_EQ(cv::norm(item.frame.color, expected->color, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(item.frame.depth, expected->depth, cv::NORM_INF), 0.0);
  }
  EXPECT_EQ((*reader)->next().kind, SourceItem::Kind::kEnd);

  auto gt = read_trajectory((folder.path() / "groundtruth.txt").string());
  ASSERT_TRUE(gt.ok()) << gt.error();
  ASSERT_EQ(gt->size(), source->groundtruth().size());
  for (size_t i = 0; i < gt->size(); ++i) {
    const StampedPose& a = (*gt)[i];
    const StampedPose& b = source->groundtruth()[i];
    EXPECT_EQ(a.stamp_ns, b.stamp_ns);
    EXPECT_LT((a.T_world_cam.translation() - b.T_world_cam.translation()).norm(), 1e-8);
    EXPECT_LT((a.T_world_cam.linear() - b.T_world_cam.linear()).norm(), 1e-8);
  }
}

TEST(TumFolderWriter, FailsOnAnUnwritableFolder) {
  TempFolder folder;
  const fs::path file = folder.path() / "plain_file";
  std::ofstream(file) << "not a folder";
  auto writer = TumFolderWriter::create((file / "out").string());
  ASSERT_FALSE(writer.ok());
  EXPECT_NE(writer.error().find("cannot create folder"), std::string::npos) << writer.error();
  EXPECT_FALSE(TumFolderWriter::create("").ok());
}

TEST(TumFolderWriter, RejectsMalformedFrames) {
  TempFolder folder;
  auto writer = TumFolderWriter::create(folder.str());
  ASSERT_TRUE(writer.ok());
  RgbdFrame frame;
  frame.color = cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(1));
  frame.depth = cv::Mat(4, 4, CV_32FC1, cv::Scalar::all(1));
  EXPECT_FALSE((*writer)->write(frame).ok());
  frame.depth = cv::Mat(5, 4, CV_16UC1, cv::Scalar::all(1));
  EXPECT_FALSE((*writer)->write(frame).ok());
  EXPECT_EQ((*writer)->frames_written(), 0u);
}

TEST(TumFolderSource, ReadsTheFr1XyzWindow) {
  RGBD_REQUIRE_DATA("rgbd_dataset_freiburg1_xyz");
  auto source = TumFolderSource::open(test::data_path("rgbd_dataset_freiburg1_xyz"));
  ASSERT_TRUE(source.ok()) << source.error();
  EXPECT_EQ(camera_preset_for_folder(test::data_path("rgbd_dataset_freiburg1_xyz")), "freiburg1");
  const CameraIntrinsics& camera = (*source)->camera();
  EXPECT_DOUBLE_EQ(camera.fx, 517.3);
  EXPECT_TRUE(camera.has_distortion());
  const auto& pairs = (*source)->pairs();
  ASSERT_EQ(pairs.size(), 200u);
  for (const auto& pair : pairs) {
    EXPECT_TRUE(pair.has_depth) << format_stamp(pair.color.stamp_ns);
    EXPECT_LE(std::llabs(pair.depth.stamp_ns - pair.color.stamp_ns), 20'000'000);
  }
  int frames = 0;
  for (SourceItem item = (*source)->next(); item.kind != SourceItem::Kind::kEnd;
       item = (*source)->next()) {
    ASSERT_EQ(item.kind, SourceItem::Kind::kFrame) << item.error;
    EXPECT_EQ(item.frame.sequence, static_cast<uint64_t>(frames));
    EXPECT_EQ(item.frame.color.type(), CV_8UC3);
    EXPECT_EQ(item.frame.depth.type(), CV_16UC1);
    ++frames;
  }
  EXPECT_EQ(frames, 200);
}

TEST(TumFolderSource, MissingFolderOrListFailsWithReason) {
  auto missing = TumFolderSource::open("/nonexistent/rgbd_folder");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("not found"), std::string::npos) << missing.error();

  TempFolder folder;
  std::ofstream(folder.path() / "rgb.txt") << "# color images\n";
  auto no_depth = TumFolderSource::open(folder.str());
  ASSERT_FALSE(no_depth.ok());
  EXPECT_NE(no_depth.error().find("depth.txt"), std::string::npos) << no_depth.error();
}

TEST(TumFolderSource, CorruptImageIsOneBadFrameAndTheRestStillCome) {
  TempFolder folder;
  write_synthetic(folder.str(), 4);
  auto lists = read_file_list((folder.path() / "rgb.txt").string());
  ASSERT_TRUE(lists.ok());
  ASSERT_EQ(lists->size(), 4u);
  std::ofstream(folder.path() / (*lists)[2].path, std::ios::trunc) << "\x89PNG garbage";

  auto source = TumFolderSource::open(folder.str());
  ASSERT_TRUE(source.ok()) << source.error();
  std::vector<SourceItem::Kind> kinds;
  for (SourceItem item = (*source)->next(); item.kind != SourceItem::Kind::kEnd;
       item = (*source)->next()) {
    kinds.push_back(item.kind);
    if (item.kind == SourceItem::Kind::kBadFrame) {
      EXPECT_FALSE(item.error.empty());
    }
  }
  using K = SourceItem::Kind;
  EXPECT_EQ(kinds, (std::vector<K>{K::kFrame, K::kFrame, K::kBadFrame, K::kFrame}));
}

}  // namespace
}  // namespace rgbd
