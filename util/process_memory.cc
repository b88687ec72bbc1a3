#include "util/process_memory.h"

#include <climits>
#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace superncn {

void KeepFreedMemoryForReuse() {
#ifdef __GLIBC__
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum; below it, buffers come from the reusable heap
  mallopt(M_TRIM_THRESHOLD, INT_MAX);   // never shrink the heap
  mallopt(M_TOP_PAD, 1 << 30);          // grow it in large steps (address space, not resident memory)
#endif
}

}  // namespace superncn
