#include "util/parallel.h"

#include <sched.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace superncn {

int ResolveThreads(int num_threads) {
  if (num_threads != kAllCores) return num_threads;
  // The cores this process may run on (a Slurm task's or taskset's share of the machine), else the machine's.
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) == 0 && CPU_COUNT(&allowed) > 0) return CPU_COUNT(&allowed);
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

void ParallelFor(int64_t n, int num_threads, int64_t grain, const std::function<void(int64_t, int64_t)>& body) {
  if (num_threads < 1) throw std::invalid_argument("ParallelFor: num_threads must be >= 1");
  if (grain < 1) throw std::invalid_argument("ParallelFor: grain must be >= 1");
  if (n <= 0) return;
  const int64_t chunks = (n + grain - 1) / grain;
  const int threads = static_cast<int>(std::min<int64_t>(num_threads, chunks));
  if (threads == 1) {
    for (int64_t begin = 0; begin < n; begin += grain) body(begin, std::min(n, begin + grain));
    return;
  }
  std::atomic<int64_t> next_chunk{0};
  std::atomic<bool> failed{false};
  std::exception_ptr first_error;
  std::mutex error_mutex;
  auto work = [&] {
    for (int64_t c = next_chunk++; c < chunks && !failed; c = next_chunk++) {
      try {
        body(c * grain, std::min(n, (c + 1) * grain));
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!first_error) first_error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < threads; ++t) workers.emplace_back(work);
  work();
  for (std::thread& w : workers) w.join();
  if (first_error) std::rethrow_exception(first_error);
}

BackgroundQueue::BackgroundQueue(int max_pending) : max_pending_(max_pending) {
  if (max_pending < 1) throw std::invalid_argument("BackgroundQueue: max_pending must be >= 1");
  thread_ = std::thread([this] { Run(); });
}

BackgroundQueue::~BackgroundQueue() {
  if (thread_.joinable()) Close();
}

void BackgroundQueue::Submit(std::function<void()> task) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (closing_) throw std::logic_error("BackgroundQueue::Submit after Finish");
  changed_.wait(lock, [&] { return error_ || static_cast<int>(waiting_.size()) + running_ < max_pending_; });
  if (error_) std::rethrow_exception(error_);
  waiting_.push_back(std::move(task));
  changed_.notify_all();
}

void BackgroundQueue::Finish() {
  if (!thread_.joinable()) throw std::logic_error("BackgroundQueue::Finish twice");
  if (const std::exception_ptr error = Close()) std::rethrow_exception(error);
}

std::exception_ptr BackgroundQueue::Close() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
  }
  changed_.notify_all();
  thread_.join();
  return error_;
}

void BackgroundQueue::Run() {
  while (true) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      running_ = false;
      changed_.notify_all();
      changed_.wait(lock, [&] { return closing_ || !waiting_.empty(); });
      if (waiting_.empty()) return;  // closing, and nothing left
      task = std::move(waiting_.front());
      waiting_.pop_front();
      running_ = true;
    }
    try {
      task();
    } catch (...) {
      const std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      running_ = false;
      waiting_.clear();
      changed_.notify_all();
      return;
    }
  }
}

}  // namespace superncn
