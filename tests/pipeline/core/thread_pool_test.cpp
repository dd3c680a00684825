#include "pipeline/render/thread_pool.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace lenslet {
namespace {

TEST(ThreadPool, EmptyRangeCallsNothing) {
  ThreadPool pool(3);
  int calls = 0;
  pool.parallelFor(0, [&](size_t, size_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

TEST(ThreadPool, CoversEveryIndexExactlyOnce) {
  ThreadPool pool(3);
  EXPECT_EQ(pool.threadCount(), 3);
  for (size_t count : {1u, 7u, 900u, 10007u}) {
    for (size_t chunk : {0u, 1u, 5u, 64u}) {
      std::vector<std::atomic<int>> seen(count);
      pool.parallelFor(
          count,
          [&](size_t b, size_t e) {
            ASSERT_LT(b, e);
            ASSERT_LE(e, count);
            for (size_t k = b; k < e; ++k) {
              seen[k]++;
            }
          },
          chunk);
      for (size_t k = 0; k < count; ++k) {
        ASSERT_EQ(seen[k].load(), 1) << "index " << k << " of " << count << ", chunk " << chunk;
      }
    }
  }
}

TEST(ThreadPool, WorkersAndCallerShareTheWork) {
  ThreadPool pool(2);
  std::mutex m;
  std::set<std::thread::id> threads;
  // Enough slow chunks that the worker must take some.
  pool.parallelFor(
      64,
      [&](size_t, size_t) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        std::lock_guard lock(m);
        threads.insert(std::this_thread::get_id());
      },
      1);
  EXPECT_EQ(threads.size(), 2u);
}

TEST(ThreadPool, RethrowsAnExceptionAfterAllChunksFinish) {
  ThreadPool pool(2);
  std::atomic<int> done{0};
  EXPECT_THROW(pool.parallelFor(
                   100,
                   [&](size_t b, size_t) {
                     if (b == 10) {
                       throw std::runtime_error("boom");
                     }
                     ++done;
                   },
                   1),
               std::runtime_error);
  EXPECT_EQ(done.load(), 99);
  // The pool is still usable.
  std::atomic<int> after{0};
  pool.parallelFor(10, [&](size_t b, size_t e) { after += static_cast<int>(e - b); });
  EXPECT_EQ(after.load(), 10);
}

TEST(ThreadPool, ManySmallJobsInARow) {
  ThreadPool pool(4);
  std::atomic<size_t> sum{0};
  for (int job = 0; job < 500; ++job) {
    pool.parallelFor(
        17,
        [&](size_t b, size_t e) {
          for (size_t k = b; k < e; ++k) {
            sum += k;
          }
        },
        2);
  }
  EXPECT_EQ(sum.load(), 500u * (16u * 17u / 2u));
}

}  // namespace
}  // namespace lenslet
