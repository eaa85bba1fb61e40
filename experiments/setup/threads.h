// How many worker threads a study uses: one rule for every command (`--threads`).
#pragma once

#include <algorithm>
#include <iostream>
#include <string>
#include <thread>

namespace tunebench {

// 0 means every core. A request above the core count is capped at it, with a note on stderr
// naming `what`: more threads than cores only add switching, and results do not depend on the
// thread count anyway (same seed, same bits).
inline int ResolveThreads(int requested, const std::string& what) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (requested <= 0) return cores;
  if (requested > cores) {
    std::cerr << "tunebench " << what << ": --threads " << requested << " is more than the " << cores
              << " cores of this machine; using " << cores << "\n";
    return cores;
  }
  return requested;
}

}  // namespace tunebench
