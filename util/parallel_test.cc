#include "util/parallel.h"

#include <gtest/gtest.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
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

// Items finish out of order on several workers (later ones faster); the writer still sees 0, 1, 2, ... once each,
// and no worker runs more than max_ahead items past the writer.
TEST(ProduceInOrder, ConsumesEveryItemOnceInIndexOrderAndBoundsTheItemsAhead) {
  for (const int workers : {1, 2, 4}) {
    for (const int64_t count : {0, 1, 40}) {
      std::atomic<int64_t> consumed{0};
      std::atomic<bool> too_far_ahead{false};
      std::vector<int64_t> order;
      ProduceInOrder<int64_t>(
          count, workers, /*max_ahead=*/3,
          [&](int) {
            return [&](int64_t i) {
              // Beside the item the writer holds (taken, `consumed` not yet counting it), at most 3.
              if (i > consumed + 3) too_far_ahead = true;
              std::this_thread::sleep_for(std::chrono::microseconds(100 * ((40 - i) % 7)));
              return i * i;
            };
          },
          [&](int64_t i, int64_t&& square) {
            EXPECT_EQ(square, i * i);
            order.push_back(i);
            ++consumed;
          });
      ASSERT_EQ(static_cast<int64_t>(order.size()), count) << workers << " workers";
      for (int64_t i = 0; i < count; ++i) EXPECT_EQ(order[i], i);
      EXPECT_FALSE(too_far_ahead) << workers << " workers";
    }
  }
}

// Each worker's setup runs on its own thread (what it builds there, e.g. a network's thread count, is that
// thread's), and items run on those threads, not on the writer's.
TEST(ProduceInOrder, SetsEachWorkerUpOnItsOwnThread) {
  std::set<std::thread::id> setup_threads, item_threads;
  std::mutex mutex;
  std::atomic<int> waiting{0};
  ProduceInOrder<int>(
      8, 2, 8,
      [&](int) {
        {
          const std::lock_guard<std::mutex> lock(mutex);
          setup_threads.insert(std::this_thread::get_id());
        }
        // Both workers set up before either produces (bounded), so both take items.
        ++waiting;
        for (int spin = 0; spin < 2000 && waiting < 2; ++spin)
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        return [&](int64_t) {
          const std::lock_guard<std::mutex> lock(mutex);
          item_threads.insert(std::this_thread::get_id());
          return 0;
        };
      },
      [](int64_t, int&&) {});
  EXPECT_EQ(setup_threads.size(), 2u);
  EXPECT_FALSE(setup_threads.count(std::this_thread::get_id()));
  EXPECT_FALSE(item_threads.count(std::this_thread::get_id()));
  for (const auto& id : item_threads) EXPECT_TRUE(setup_threads.count(id));
}

// A producer's error is rethrown when the writer reaches its item: the items before it are consumed, none after.
TEST(ProduceInOrder, RethrowsAnErrorInIndexOrderAndConsumesNothingAfterIt) {
  for (const int workers : {1, 3}) {
    std::vector<int64_t> consumed;
    EXPECT_THROW(ProduceInOrder<int64_t>(
                     100, workers, 4,
                     [](int) {
                       return [](int64_t i) -> int64_t {
                         if (i == 5) throw std::runtime_error("item 5");
                         return i;
                       };
                     },
                     [&](int64_t i, int64_t&&) { consumed.push_back(i); }),
                 std::runtime_error);
    EXPECT_EQ(consumed, (std::vector<int64_t>{0, 1, 2, 3, 4})) << workers << " workers";
  }
  // The writer's own error stops the workers too.
  std::atomic<int64_t> produced{0};
  EXPECT_THROW(ProduceInOrder<int>(
                   1000, 2, 2,
                   [&](int) {
                     return [&](int64_t) {
                       ++produced;
                       return 0;
                     };
                   },
                   [](int64_t i, int&&) {
                     if (i == 2) throw std::runtime_error("write 2");
                   }),
               std::runtime_error);
  EXPECT_LE(produced.load(), 2 + 2 + 2);  // 0 .. 2 consumed, at most max_ahead past it, one in each worker's hands
  // A worker that cannot be set up (a model that does not load) fails the run.
  EXPECT_THROW(ProduceInOrder<int>(
                   10, 2, 2,
                   [](int worker) -> std::function<int(int64_t)> {
                     if (worker == 1) throw std::invalid_argument("no model");
                     return [](int64_t) { return 0; };
                   },
                   [](int64_t, int&&) {}),
               std::invalid_argument);
  EXPECT_THROW(ProduceInOrder<int>(
                   1, 0, 1, [](int) { return [](int64_t) { return 0; }; }, [](int64_t, int&&) {}),
               std::invalid_argument);
}

TEST(BackgroundQueue, RunsTasksInOrderOnAnotherThreadAndFinishWaitsForThem) {
  std::vector<int> ran;
  std::set<std::thread::id> threads;
  BackgroundQueue queue(2);
  for (int i = 0; i < 20; ++i) {
    queue.Submit([&, i] {
      std::this_thread::sleep_for(std::chrono::milliseconds(i % 3));
      ran.push_back(i);  // one task at a time: no lock
      threads.insert(std::this_thread::get_id());
    });
  }
  queue.Finish();
  std::vector<int> expected(20);
  for (int i = 0; i < 20; ++i) expected[i] = i;
  EXPECT_EQ(ran, expected);
  ASSERT_EQ(threads.size(), 1u);
  EXPECT_NE(*threads.begin(), std::this_thread::get_id());
  EXPECT_THROW(queue.Submit([] {}), std::logic_error);
  EXPECT_THROW(queue.Finish(), std::logic_error);
  EXPECT_THROW(BackgroundQueue(0), std::invalid_argument);
}

TEST(BackgroundQueue, SubmitBlocksWhileMaxPendingTasksRunOrWait) {
  std::mutex mutex;
  std::condition_variable changed;
  bool release = false, first_started = false;
  std::atomic<bool> third_submitted{false};
  BackgroundQueue queue(2);
  queue.Submit([&] {
    std::unique_lock<std::mutex> lock(mutex);
    first_started = true;
    changed.notify_all();
    changed.wait(lock, [&] { return release; });
  });
  {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait(lock, [&] { return first_started; });
  }
  queue.Submit([] {});  // waits: the first runs, so two are pending
  std::thread submitter([&] {
    queue.Submit([] {});
    third_submitted = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(third_submitted);  // blocked until the first task ends
  {
    const std::lock_guard<std::mutex> lock(mutex);
    release = true;
  }
  changed.notify_all();
  submitter.join();
  EXPECT_TRUE(third_submitted);
  queue.Finish();
}

TEST(BackgroundQueue, AnErrorDropsTheTasksAfterItAndIsRethrown) {
  std::vector<int> ran;
  {
    BackgroundQueue queue(4);
    std::mutex mutex;
    std::condition_variable changed;
    bool release = false;
    queue.Submit([&] {
      std::unique_lock<std::mutex> lock(mutex);
      changed.wait(lock, [&] { return release; });
      ran.push_back(0);
    });
    queue.Submit([] { throw std::runtime_error("disk full"); });
    queue.Submit([&] { ran.push_back(2); });  // queued behind the error: never runs
    {
      const std::lock_guard<std::mutex> lock(mutex);
      release = true;
    }
    changed.notify_all();
    try {
      queue.Finish();
      ADD_FAILURE() << "Finish did not rethrow";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "disk full");
    }
  }
  EXPECT_EQ(ran, std::vector<int>{0});
  BackgroundQueue queue(1);
  queue.Submit([] { throw std::runtime_error("first"); });
  // The next Submit (once the error is seen) rethrows it instead of queuing.
  bool threw = false;
  for (int i = 0; i < 1000 && !threw; ++i) {
    try {
      queue.Submit([] {});
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "first");
      threw = true;
    }
  }
  EXPECT_TRUE(threw);
}

TEST(BackgroundQueue, DestroyedWithoutFinishItRunsTheSubmittedTasks) {
  std::vector<int> ran;
  {
    BackgroundQueue queue(3);
    for (int i = 0; i < 3; ++i) {
      queue.Submit([&, i] {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        ran.push_back(i);
      });
    }
    queue.Submit([] { throw std::runtime_error("dropped"); });  // no Finish: its error goes nowhere
  }
  EXPECT_EQ(ran, (std::vector<int>{0, 1, 2}));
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
