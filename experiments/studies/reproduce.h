// The paper reproduction (SPEC §9): the IFT tuning runs of Figs. 4–6, their checks, the controller
// comparison of Figs. 7–9, and REPORT.md.
#pragma once

#include <string>

#include "experiments/config/config.h"

namespace tunebench {

struct ReproduceOptions {
  std::string out_dir = "notebooks-data/results/reproduce";
  bool calibrate = false;  // rerun the scan that chose the default tuner.ift.step_a
  int grid_points = 40;    // landscape grid per axis for the true optimum
  int threads = 0;         // 0: all cores
  bool figures = true;     // run the matplotlib script
};

// Runs the study and writes every file of out_dir; returns the process exit code.
int RunReproduce(const Config& config, const ReproduceOptions& options);

}  // namespace tunebench
