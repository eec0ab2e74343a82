// Preloaded (LD_PRELOAD) by tests/run_sanitized.sh thread into every process
// of the TSan run; built there without sanitizers, since it is loaded into
// uninstrumented programs too (sh, ip). Debian's OpenCV 4.6 runs
// cv::parallel_for_ on oneTBB and reads OPENCV_FOR_THREADS_NUM only in
// cv::setNumThreads(-1) and in its pthreads backend, so with TBB the variable
// alone does nothing: loop bodies run on TBB workers whose hand-off and join
// TSan cannot see. This applies it before main; with 1, parallel_for_ runs
// the body in the calling thread.
#include <opencv2/core/utility.hpp>

#include <cstdlib>

__attribute__((constructor)) static void rgbd_apply_opencv_for_threads_num() {
  const char* n = std::getenv("OPENCV_FOR_THREADS_NUM");
  if (n != nullptr && *n != '\0') cv::setNumThreads(std::atoi(n));
}
