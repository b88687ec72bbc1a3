// Process-wide allocator setting for the executables (call once, first thing in main()).
#pragma once

namespace superncn {

// Makes glibc keep freed memory for reuse instead of handing it back to the kernel. libtorch frees and reallocates
// the same multi-megabyte activation buffers at every forward pass; by default glibc unmaps or trims them and the
// next pass faults them in again page by page. Measured on the 2-core machine, same results bit for bit: matching at
// 640 px 5.6 -> 1.0 s per pair (4 courbevoie pairs; system time 17.1 -> 1.4 s), a stage-1 training step 0.96 -> 0.70 s.
// The cost: the process keeps its peak memory resident. Buffers above 32 MiB (glibc's limit) are still mapped
// separately; the torch executables are linked with jemalloc, configured (process_memory.cc) to keep those too
// (bench/results/2026-12-23-collection). A no-op where the C library is not glibc.
void KeepFreedMemoryForReuse();

}  // namespace superncn
