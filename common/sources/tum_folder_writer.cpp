#include "common/sources/tum_folder_writer.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "common/file_io.hpp"

namespace rgbd {

namespace fs = std::filesystem;

Result<std::unique_ptr<TumFolderWriter>> TumFolderWriter::create(const std::string& folder,
                                                                 const Options& options) {
  using R = Result<std::unique_ptr<TumFolderWriter>>;
  if (folder.empty()) return R::failure("output folder name is empty");
  if (options.png_compression < 0 || options.png_compression > 9)
    return R::failure("PNG compression must be 0..9");
  for (const char* sub : {"rgb", "depth"}) {
    std::error_code ec;
    fs::create_directories(fs::path(folder) / sub, ec);
    if (ec)
      return R::failure("cannot create folder '" + (fs::path(folder) / sub).string() +
                        "': " + ec.message());
  }
  // Creating a folder can succeed where writing into it fails (read-only
  // mounts, permissions): probe now rather than after rendering frames.
  const fs::path probe = fs::path(folder) / ".write_probe";
  {
    std::ofstream out(probe);
    if (!out || !(out << "probe") || !out.flush())
      return R::failure("cannot write into folder '" + folder + "'");
  }
  std::error_code ec;
  fs::remove(probe, ec);

  std::unique_ptr<TumFolderWriter> writer(new TumFolderWriter());
  writer->folder_ = folder;
  writer->options_ = options;
  return writer;
}

Status TumFolderWriter::write(const RgbdFrame& frame) {
  if (frame.color.empty() || frame.color.type() != CV_8UC3)
    return Status::failure("frame " + format_stamp(frame.stamp_ns) + ": colour is not CV_8UC3");
  if (frame.depth.empty() || frame.depth.type() != CV_16UC1)
    return Status::failure("frame " + format_stamp(frame.stamp_ns) + ": depth is not CV_16UC1");
  if (frame.depth.size() != frame.color.size())
    return Status::failure("frame " + format_stamp(frame.stamp_ns) +
                           ": colour and depth sizes differ");
  const StampedFile color{frame.stamp_ns, "rgb/" + format_stamp(frame.stamp_ns) + ".png"};
  const StampedFile depth{frame.depth_stamp_ns,
                          "depth/" + format_stamp(frame.depth_stamp_ns) + ".png"};
  const std::vector<int> params{cv::IMWRITE_PNG_COMPRESSION, options_.png_compression};
  const auto save = [&](const StampedFile& file, const cv::Mat& image) {
    const std::string path = (fs::path(folder_) / file.path).string();
    try {
      if (!cv::imwrite(path, image, params)) return Status::failure("cannot write '" + path + "'");
    } catch (const cv::Exception& e) {
      return Status::failure("cannot write '" + path + "': " + e.what());
    }
    return Status::success();
  };
  Status s = save(color, frame.color);
  if (s) s = save(depth, frame.depth);
  if (!s) return s;
  colors_.push_back(color);
  depths_.push_back(depth);
  return Status::success();
}

Status TumFolderWriter::write_list(const std::string& name, const std::string& title,
                                   const std::vector<StampedFile>& files) const {
  std::ostringstream out;
  out << "# " << title << "\n# file: '" << options_.description << "'\n# timestamp filename\n";
  for (const StampedFile& f : files) out << format_stamp(f.stamp_ns) << " " << f.path << "\n";
  return write_file_atomically((fs::path(folder_) / name).string(), out.str());
}

Status TumFolderWriter::finish(const Trajectory& groundtruth) {
  Status s = write_list("rgb.txt", "color images", colors_);
  if (!s) return s;
  s = write_list("depth.txt", "depth maps", depths_);
  if (!s) return s;
  if (groundtruth.empty()) return Status::success();
  // TUM's ground truth also opens with three comment lines.
  return write_trajectory((fs::path(folder_) / "groundtruth.txt").string(), groundtruth,
                          "ground truth trajectory\n# file: '" + options_.description + "'");
}

}  // namespace rgbd
