#include "util/parallel.h"

#include <gtest/gtest.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

namespace superncn {
namespace {

TEST(ParallelFor, CoversEveryItemOnceInChunksOfAtMostTheGrain) {
  for (const int threads : {1, 2, 5}) {
    for (const int64_t n : {0, 1, 7, 100, 1001}) {
      std::vector<int> visits(n, 0);
      std::mutex mutex;
      ParallelFor(n, threads, 16, [&](int64_t begin, int64_t end) {
        EXPECT_LT(begin, end);
        EXPECT_LE(end - begin, 16);
        const std::lock_guard<std::mutex> lock(mutex);
        for (int64_t i = begin; i < end; ++i) ++visits[i];
      });
      for (int64_t i = 0; i < n; ++i) ASSERT_EQ(visits[i], 1) << "item " << i << ", n " << n << ", threads " << threads;
    }
  }
}

TEST(ParallelFor, RunsOnSeveralThreadsWhenAsked) {
  std::set<std::thread::id> ids;
  std::mutex mutex;
  std::atomic<int> running{0};
  std::atomic<bool> overlapped{false};
  ParallelFor(2, 2, 1, [&](int64_t, int64_t) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      ids.insert(std::this_thread::get_id());
    }
    // Each chunk waits (bounded) for the other to start: two threads overlap, one thread would not.
    ++running;
    for (int spin = 0; spin < 2000 && running < 2; ++spin) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (running == 2) overlapped = true;
  });
  EXPECT_EQ(ids.size(), 2u);
  EXPECT_TRUE(overlapped);
}

TEST(ParallelFor, RethrowsTheFirstErrorAndStopsHandingOutChunks) {
  // Every other chunk takes 1 ms, so the 997 after the throwing one would need about a second on the other thread;
  // a trivial body let that thread finish them all while the first throw of the process was still unwinding.
  std::atomic<int> started{0};
  EXPECT_THROW(ParallelFor(1000, 2, 1,
                           [&](int64_t begin, int64_t) {
                             ++started;
                             if (begin == 3) throw std::runtime_error("item 3");
                             std::this_thread::sleep_for(std::chrono::milliseconds(1));
                           }),
               std::runtime_error);
  EXPECT_LT(started.load(), 500);
  EXPECT_THROW(ParallelFor(10, 0, 1, [](int64_t, int64_t) {}), std::invalid_argument);
  EXPECT_THROW(ParallelFor(10, 2, 0, [](int64_t, int64_t) {}), std::invalid_argument);
}

TEST(ResolveThreads, AllCoresIsTheCoresThisProcessMayRunOnAndAnyOtherValueItself) {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
  EXPECT_EQ(ResolveThreads(kAllCores), CPU_COUNT(&allowed));
  EXPECT_LE(ResolveThreads(kAllCores), std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
  // Pinned to one core (as taskset or a one-CPU Slurm task would), all cores is one.
  cpu_set_t one;
  CPU_ZERO(&one);
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &allowed)) {
      CPU_SET(cpu, &one);
      break;
    }
  }
  ASSERT_EQ(sched_setaffinity(0, sizeof(one), &one), 0);
  EXPECT_EQ(ResolveThreads(kAllCores), 1);
  ASSERT_EQ(sched_setaffinity(0, sizeof(allowed), &allowed), 0);
  EXPECT_EQ(ResolveThreads(1), 1);
  EXPECT_EQ(ResolveThreads(7), 7);
}

}  // namespace
}  // namespace superncn
