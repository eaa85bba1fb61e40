// Tuners by name (Nevergrad's registry): configs and the CLI pick a tuner with a string, its
// options come from its table [tuner.<table>], and a new tuner plugs in with one Add call —
// in registry.cc for the built-in ones, or anywhere before the registry is read:
//
//   Tuners().Add<MyTuner::Options>("my-tuner", "what it does", "my_tuner",
//       [](const MyTuner::Options& o) { return std::make_unique<MyTuner>(o); });
//
// Names that share a table (the six NLopt algorithms share [tuner.nlopt]) differ only in what
// the factory fixes (the algorithm). The registry name is each tuner's name(), so tables and
// summaries line up.
#pragma once

#include <memory>

#include "lib/core/registry.h"
#include "tuners/tuner.h"

namespace tunebench {

using TunerRegistry = Registry<std::unique_ptr<Tuner>>;

// The registry with every built-in tuner (registered on first use).
TunerRegistry& Tuners();

}  // namespace tunebench
