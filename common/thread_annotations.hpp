#pragma once

// Clang's thread-safety analysis (-Wthread-safety): which mutex guards which
// member, which functions need it held. The annotations are checked by the
// clang build (cmake/ProjectOptions.cmake adds -Wthread-safety for clang);
// under GCC they compile to nothing. std::mutex carries no annotations in
// libstdc++, so guarded state uses rgbd::Mutex and rgbd::MutexLock.
#include <condition_variable>
#include <mutex>

#if defined(__clang__)
#define RGBD_THREAD_ANNOTATION(x) __attribute__((x))
#else
#define RGBD_THREAD_ANNOTATION(x)
#endif

#define CAPABILITY(x) RGBD_THREAD_ANNOTATION(capability(x))
#define SCOPED_CAPABILITY RGBD_THREAD_ANNOTATION(scoped_lockable)
#define GUARDED_BY(x) RGBD_THREAD_ANNOTATION(guarded_by(x))
#define PT_GUARDED_BY(x) RGBD_THREAD_ANNOTATION(pt_guarded_by(x))
#define REQUIRES(...) RGBD_THREAD_ANNOTATION(requires_capability(__VA_ARGS__))
#define ACQUIRE(...) RGBD_THREAD_ANNOTATION(acquire_capability(__VA_ARGS__))
#define RELEASE(...) RGBD_THREAD_ANNOTATION(release_capability(__VA_ARGS__))
#define TRY_ACQUIRE(...) RGBD_THREAD_ANNOTATION(try_acquire_capability(__VA_ARGS__))
#define EXCLUDES(...) RGBD_THREAD_ANNOTATION(locks_excluded(__VA_ARGS__))
#define RETURN_CAPABILITY(x) RGBD_THREAD_ANNOTATION(lock_returned(x))
#define NO_THREAD_SAFETY_ANALYSIS RGBD_THREAD_ANNOTATION(no_thread_safety_analysis)

namespace rgbd {

// A std::mutex the analysis knows.
class CAPABILITY("mutex") Mutex {
 public:
  void lock() ACQUIRE() { mutex_.lock(); }
  void unlock() RELEASE() { mutex_.unlock(); }
  bool try_lock() TRY_ACQUIRE(true) { return mutex_.try_lock(); }

 private:
  std::mutex mutex_;
};

// Holds a Mutex for its scope.
class SCOPED_CAPABILITY MutexLock {
 public:
  explicit MutexLock(Mutex& mutex) ACQUIRE(mutex) : mutex_(mutex) { mutex_.lock(); }
  ~MutexLock() RELEASE() { mutex_.unlock(); }
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

 private:
  Mutex& mutex_;
};

// A condition variable for rgbd::Mutex. Wait in a loop whose condition reads
// the guarded state in the caller (where the analysis sees the lock held):
//   while (!ready_) cv_.wait(mutex_);
class ConditionVariable {
 public:
  void wait(Mutex& mutex) REQUIRES(mutex) { cv_.wait(mutex); }
  template <typename Clock, typename Duration>
  std::cv_status wait_until(Mutex& mutex, const std::chrono::time_point<Clock, Duration>& deadline)
      REQUIRES(mutex) {
    return cv_.wait_until(mutex, deadline);
  }
  template <typename Rep, typename Period>
  std::cv_status wait_for(Mutex& mutex, const std::chrono::duration<Rep, Period>& timeout)
      REQUIRES(mutex) {
    return cv_.wait_for(mutex, timeout);
  }
  void notify_one() { cv_.notify_one(); }
  void notify_all() { cv_.notify_all(); }

 private:
  std::condition_variable_any cv_;
};

}  // namespace rgbd
