#include "pipeline/render/thread_pool.h"

#include <algorithm>

namespace lenslet {

ThreadPool::ThreadPool(int threads) {
  int n = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  n = std::max(n, 1);
  workers_.reserve(static_cast<size_t>(n - 1));
  for (int k = 1; k < n; ++k) {
    workers_.emplace_back([this] { workerLoop(); });
  }
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) {
    t.join();
  }
}

bool ThreadPool::runChunks() {
  bool ran = false;
  std::unique_lock lock(mutex_);
  while (body_ != nullptr && next_ < count_) {
    const size_t begin = next_;
    const size_t end = std::min(count_, begin + chunk_);
    next_ = end;
    const auto* body = body_;
    lock.unlock();
    std::exception_ptr failure;
    try {
      (*body)(begin, end);
    } catch (...) {
      failure = std::current_exception();
    }
    lock.lock();
    if (failure && !error_) {
      error_ = failure;
    }
    ran = true;
    if (--outstanding_ == 0) {
      done_.notify_all();
    }
  }
  return ran;
}

void ThreadPool::workerLoop() {
  size_t seen = 0;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || (generation_ != seen && body_ != nullptr); });
      if (stopping_) {
        return;
      }
      seen = generation_;
    }
    runChunks();
  }
}

void ThreadPool::parallelFor(size_t count, const std::function<void(size_t, size_t)>& body,
                             size_t chunk) {
  if (count == 0) {
    return;
  }
  const size_t threads = static_cast<size_t>(threadCount());
  if (chunk == 0) {
    chunk = std::max<size_t>(1, count / (8 * threads));
  }
  if (threads == 1 || count <= chunk) {
    body(0, count);
    return;
  }
  {
    std::lock_guard lock(mutex_);
    body_ = &body;
    count_ = count;
    chunk_ = chunk;
    next_ = 0;
    outstanding_ = (count + chunk - 1) / chunk;
    error_ = nullptr;
    ++generation_;
  }
  wake_.notify_all();
  runChunks();
  std::exception_ptr failure;
  {
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return outstanding_ == 0; });
    body_ = nullptr;
    failure = error_;
    error_ = nullptr;
  }
  if (failure) {
    std::rethrow_exception(failure);
  }
}

}  // namespace lenslet
