// BoundHeapGrowth keeps glibc from raising its mmap threshold: a 1 MiB block (the size class of
// Weights samples and snapshots) stays mmapped, so freeing it returns the memory, even after a
// larger mmapped block was freed — which by default raises the threshold past 1 MiB and sends
// later blocks of that size to the heap, where their fragments stay (deploy/memory-soak.sh).
#include "common/app/heap.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>
#include <cstring>

#include "tests/support/sanitizer.h"

namespace atena {
namespace {

void* volatile g_keep = nullptr;  // the allocations must happen

size_t MappedBlocks() { return mallinfo2().hblks; }

TEST(Heap, MegabyteBlocksStayMappedAfterALargerOneIsFreed) {
#ifdef ATENA_SANITIZER_ALLOCATOR
  GTEST_SKIP() << "built with a sanitizer, whose allocator replaces glibc's malloc: mallopt's "
                  "M_MMAP_THRESHOLD and mallinfo2's mapped-block count, which this test is about, "
                  "do not apply to it";
#endif
  app::BoundHeapGrowth();
  g_keep = std::malloc(8u << 20);
  ASSERT_NE(g_keep, nullptr);
  std::memset(g_keep, 1, 8u << 20);
  std::free(g_keep);  // by default: the threshold becomes 8 MiB here
  const size_t before = MappedBlocks();
  g_keep = std::malloc(1u << 20);
  ASSERT_NE(g_keep, nullptr);
  std::memset(g_keep, 1, 1u << 20);
  EXPECT_EQ(MappedBlocks(), before + 1) << "a 1 MiB block came from the heap";
  std::free(g_keep);
  EXPECT_EQ(MappedBlocks(), before);
}

}  // namespace
}  // namespace atena
