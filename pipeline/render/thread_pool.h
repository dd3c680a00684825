#pragma once
// A fixed pool of worker threads, created once. parallelFor splits a range
// into chunks that the workers and the calling thread take in turn, so a pool
// of N threads has N - 1 workers plus the caller.

#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace lenslet {

class ThreadPool {
 public:
  // threads = 0: one per online core. At least one (the caller).
  explicit ThreadPool(int threads = 0);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threadCount() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls body(begin, end) over disjoint chunks covering [0, count) exactly
  // once, and returns when all are done. chunk = 0 picks about
  // count / (8 * threads). Not reentrant: one parallelFor at a time per pool.
  // An exception thrown by body is rethrown here after all chunks finish.
  void parallelFor(size_t count, const std::function<void(size_t, size_t)>& body, size_t chunk = 0);

 private:
  void workerLoop();
  bool runChunks();  // true if this thread ran at least one chunk

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  // The current job, guarded by mutex_.
  const std::function<void(size_t, size_t)>* body_ = nullptr;
  size_t count_ = 0;
  size_t chunk_ = 1;
  size_t next_ = 0;
  size_t outstanding_ = 0;  // chunks not yet finished
  size_t generation_ = 0;
  std::exception_ptr error_;
  bool stopping_ = false;
};

}  // namespace lenslet
