// How many worker threads a study uses: one rule for every command (`--threads`).
#pragma once

#include <algorithm>
#include <iostream>
#include <string>
#include <thread>

namespace tunebench {

// The rule, silently: 0 (or less) means every core, and a request above the core count is the
// core count. Library entry points that take a thread count from a command apply it too, so a
// command that forgot ResolveThreads still never asks TBB for 100000 threads.
inline int CapThreads(int requested) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return requested <= 0 || requested > cores ? cores : requested;
}

// 0 means every core. A request above the core count is capped at it, with a note on stderr
// naming `what`: more threads than cores only add switching, and results do not depend on the
// thread count anyway (same seed, same bits).
inline int ResolveThreads(int requested, const std::string& what) {
  const int cores = CapThreads(0);
  if (requested <= 0) return cores;
  if (requested > cores) {
    std::cerr << "tunebench " << what << ": --threads " << requested << " is more than the " << cores
              << " cores of this machine; using " << cores << "\n";
    return cores;
  }
  return requested;
}

}  // namespace tunebench
