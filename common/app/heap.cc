#include "common/app/heap.h"

#include <malloc.h>

namespace atena::app {

void BoundHeapGrowth() {
  // Setting the threshold explicitly is also what turns glibc's dynamic adjustment off.
  mallopt(M_MMAP_THRESHOLD, 128 * 1024);
}

}  // namespace atena::app
