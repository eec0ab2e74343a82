#include "common/sharpness.hpp"

#include <opencv2/imgproc.hpp>

namespace rgbd {

float sharpness_score(const cv::Mat& image) {
  if (image.empty()) return 0.0f;
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  // Half resolution: motion blur of a few pixels still shows, sensor noise
  // (which would look "sharp") is averaged away, and it is four times cheaper.
  cv::Mat half;
  cv::pyrDown(gray, half);
  cv::Mat laplacian;
  cv::Laplacian(half, laplacian, CV_16S, 3);
  cv::Scalar mean, stddev;
  cv::meanStdDev(laplacian, mean, stddev);
  return static_cast<float>(stddev[0] * stddev[0]);
}

}  // namespace rgbd
