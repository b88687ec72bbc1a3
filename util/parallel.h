// Independent items on a few threads, for the loops that libtorch's own threading does not cover (the per-match
// fits of the local-consistency filter, the per-keypoint refinement problems, the sparse convolutions' gathers).
#pragma once

#include <cstdint>
#include <functional>

namespace superncn {

// Calls body(begin, end) on contiguous chunks of at most `grain` items covering [0, n), on up to num_threads threads
// (the calling thread is one of them). Chunks are handed out in order as threads free up, so uneven items balance;
// the result must not depend on which thread ran a chunk. The first exception a chunk throws is rethrown here once
// every thread has stopped; no chunk starts after it. Throws std::invalid_argument if num_threads or grain is < 1.
void ParallelFor(int64_t n, int num_threads, int64_t grain,
                 const std::function<void(int64_t begin, int64_t end)>& body);

// A thread-count option's meaning: kAllCores (as COLMAP's -1) is every core this process may run on (its CPU
// affinity: a Slurm task's or taskset's cores), any other value itself.
inline constexpr int kAllCores = -1;
int ResolveThreads(int num_threads);

}  // namespace superncn
