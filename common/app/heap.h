// Process-wide heap settings for the long-running services.
#pragma once

namespace atena::app {

// Fixes glibc's mmap threshold at 128 KiB (its initial value). By default the threshold rises each
// time a large block served by mmap is freed (up to 32 MiB), after which the Weights parts
// (~230 KB), snapshots and trajectory batches are carved from the heap, whose fragments glibc
// never returns. Measured with deploy/memory-soak.sh (12,000 episodes, learner heap after the
// 1,000-episode warm-up): 7.9 MB growth in steps with the default, 3.9 MB with a fixed threshold
// (when Weights were one 1.8 MB sample). Call once, first thing in main.
void BoundHeapGrowth();

}  // namespace atena::app
