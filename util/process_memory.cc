#include "util/process_memory.h"

#include <climits>
#ifdef __GLIBC__
#include <malloc.h>
#endif

// jemalloc's settings, read at its start in the executables linked with it (the torch ones): freed extents are kept
// for reuse, never purged (dirty and muzzy decay off), so the encoder's buffers above glibc's 32 MiB limit are not
// faulted in again at every pass. Elsewhere an unused symbol.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "dirty_decay_ms:-1,muzzy_decay_ms:-1,retain:true";
}

namespace superncn {

void KeepFreedMemoryForReuse() {
#ifdef __GLIBC__
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum; below it, buffers come from the reusable heap
  mallopt(M_TRIM_THRESHOLD, INT_MAX);   // never shrink the heap
  mallopt(M_TOP_PAD, 1 << 30);          // grow it in large steps (address space, not resident memory)
#endif
}

}  // namespace superncn
