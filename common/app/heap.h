// Process-wide heap settings for the long-running services.
#pragma once

namespace atena::app {

// Fixes glibc's mmap threshold at 256 KiB. By default the threshold rises each time a large
// block served by mmap is freed (up to 32 MiB), after which the 1.8 MB Weights samples,
// snapshots and trajectory batches are carved from the heap, whose fragments glibc never returns:
// measured with deploy/memory-soak.sh (12,000 episodes), the learner's heap grew 7.9 MB in steps
// after the warm-up with the default and 3.9 MB with this setting, then stayed flat. Call once,
// first thing in main.
void BoundHeapGrowth();

}  // namespace atena::app
