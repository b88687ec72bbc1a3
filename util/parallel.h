// Independent items on a few threads, for the loops that libtorch's own threading does not cover (the per-match
// fits of the local-consistency filter, the per-keypoint refinement problems, the sparse convolutions' gathers), and
// a stage's images or pairs on workers with one writer in their order.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

namespace superncn {

// Calls body(begin, end) on contiguous chunks of at most `grain` items covering [0, n), on up to num_threads threads
// (the calling thread is one of them). Chunks are handed out in order as threads free up, so uneven items balance;
// the result must not depend on which thread ran a chunk. The first exception a chunk throws is rethrown here once
// every thread has stopped; no chunk starts after it. Throws std::invalid_argument if num_threads or grain is < 1.
void ParallelFor(int64_t n, int num_threads, int64_t grain,
                 const std::function<void(int64_t begin, int64_t end)>& body);

// Items 0 .. count - 1 produced on num_workers threads and consumed on the calling thread in index order: a stage's
// images or pairs computed in parallel and written by one writer, in the order one thread would write them.
// make_producer(worker) runs on worker thread `worker` before its first item (it builds what the worker keeps,
// e.g. its own network, whose thread settings are then that thread's) and returns produce(index). At most
// `max_ahead` items wait for the writer, which bounds memory. With num_workers 1 everything runs on the calling
// thread. The first error (of a producer, in index order, or of consume) stops the workers and is rethrown here once
// they have stopped; no item is consumed after it. A make_producer's error is rethrown too, once seen. Throws
// std::invalid_argument if num_workers or max_ahead is < 1.
template <typename Result>
void ProduceInOrder(int64_t count, int num_workers, int64_t max_ahead,
                    const std::function<std::function<Result(int64_t index)>(int worker)>& make_producer,
                    const std::function<void(int64_t index, Result&& result)>& consume) {
  if (num_workers < 1) throw std::invalid_argument("ProduceInOrder: num_workers must be >= 1");
  if (max_ahead < 1) throw std::invalid_argument("ProduceInOrder: max_ahead must be >= 1");
  if (count <= 0) return;
  if (num_workers == 1) {
    const auto produce = make_producer(0);
    for (int64_t i = 0; i < count; ++i) consume(i, produce(i));
    return;
  }
  std::mutex mutex;
  std::condition_variable changed;
  std::map<int64_t, Result> ready;               // produced, not yet consumed
  std::map<int64_t, std::exception_ptr> failed;  // by index
  std::exception_ptr setup_error;                // a make_producer's
  int64_t next_to_produce = 0, next_to_consume = 0;
  bool stop = false;
  const auto work = [&](int worker) {
    std::function<Result(int64_t)> produce;
    try {
      produce = make_producer(worker);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(mutex);
      if (!setup_error) setup_error = std::current_exception();
      changed.notify_all();
      return;
    }
    while (true) {
      int64_t i = 0;
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock,
                     [&] { return stop || next_to_produce >= count || next_to_produce < next_to_consume + max_ahead; });
        if (stop || next_to_produce >= count) return;
        i = next_to_produce++;
      }
      std::optional<Result> result;
      std::exception_ptr error;
      try {
        result.emplace(produce(i));
      } catch (...) {
        error = std::current_exception();
      }
      const std::lock_guard<std::mutex> lock(mutex);
      if (error) {
        failed[i] = error;
      } else {
        ready.emplace(i, std::move(*result));
      }
      changed.notify_all();
    }
  };
  std::vector<std::thread> workers;
  for (int w = 0; w < num_workers; ++w) workers.emplace_back(work, w);
  const auto stop_workers = [&] {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    changed.notify_all();
    for (std::thread& t : workers) t.join();
  };
  try {
    for (int64_t i = 0; i < count; ++i) {
      typename std::map<int64_t, Result>::node_type item;
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return ready.count(i) || failed.count(i) || setup_error; });
        if (setup_error) std::rethrow_exception(setup_error);
        if (failed.count(i)) std::rethrow_exception(failed[i]);
        item = ready.extract(i);
        next_to_consume = i + 1;
      }
      changed.notify_all();
      consume(i, std::move(item.mapped()));
    }
  } catch (...) {
    stop_workers();
    throw;
  }
  stop_workers();
  if (setup_error) std::rethrow_exception(setup_error);  // a worker that could not start fails the run too
}

// Tasks run one at a time in submission order on one thread beside the caller's: a stage's file writes (whose
// syncs wait on the disk) while the caller computes the next item. At most max_pending submitted tasks are
// running or waiting; Submit blocks beyond that, which bounds memory. The first error a task throws discards the tasks
// after it and is rethrown by the next Submit or by Finish. Destroyed without Finish (the caller is unwinding from its
// own error), it runs the tasks already submitted (whole items, written) and drops any error of theirs.
class BackgroundQueue {
 public:
  // Throws std::invalid_argument if max_pending is < 1.
  explicit BackgroundQueue(int max_pending);
  ~BackgroundQueue();
  BackgroundQueue(const BackgroundQueue&) = delete;
  BackgroundQueue& operator=(const BackgroundQueue&) = delete;
  // Queues `task`; rethrows an earlier task's error instead. Throws std::logic_error after Finish.
  void Submit(std::function<void()> task);
  // Waits for every submitted task to finish and rethrows the first error; the queue takes no task after it.
  void Finish();

 private:
  void Run();
  // Stops the thread once the submitted tasks have run; returns the first error.
  std::exception_ptr Close();

  const int max_pending_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::function<void()>> waiting_;
  std::exception_ptr error_;
  bool running_ = false;  // a task
  bool closing_ = false;
  std::thread thread_;
};

// A thread-count option's meaning: kAllCores (as COLMAP's -1) is every core this process may run on (its CPU
// affinity: a Slurm task's or taskset's cores), any other value itself.
inline constexpr int kAllCores = -1;
int ResolveThreads(int num_threads);

}  // namespace superncn
