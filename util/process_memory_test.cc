#include "util/process_memory.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>
#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace superncn {
namespace {

#ifdef __GLIBC__
TEST(ProcessMemory, FreedBuffersStayInTheHeapForReuse) {
  KeepFreedMemoryForReuse();
  constexpr size_t kBytes = 16 << 20;  // an activation-sized buffer (glibc's default would map it separately)
  const size_t free_before = mallinfo2().fordblks;
  const size_t mapped_before = mallinfo2().hblkhd;
  {
    std::vector<char> buffer(kBytes);
    std::memset(buffer.data(), 1, buffer.size());
    EXPECT_EQ(mallinfo2().hblkhd, mapped_before) << "the buffer was mapped separately, not taken from the heap";
  }
  // Freed, it is kept as free heap memory, ready for the next pass, not given back to the kernel.
  EXPECT_GE(mallinfo2().fordblks, free_before + kBytes);
}
#endif

}  // namespace
}  // namespace superncn
