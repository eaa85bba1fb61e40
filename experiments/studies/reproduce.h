// The paper reproduction (docs/reproduction.md): the IFT tuning runs of Figs. 4–6, their checks, the controller
// comparison of Figs. 7–9, and REPORT.md.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/compare_controllers.h"
#include "experiments/suite/landscape.h"
#include "experiments/suite/truth.h"

namespace tunebench {

struct ReproduceOptions {
  std::string out_dir = "notebooks-data/results/reproduce";
  bool calibrate = false;  // rerun the scan that chose the default tuner.ift.step_a
  int grid_points = 40;    // landscape grid per axis for the true optimum
  int threads = 0;         // 0: all cores
  bool figures = true;     // run the matplotlib script
  std::string truth_dir = kDefaultTruthDir;  // the ground-truth cache (experiments/suite/truth.h)
};

struct IftRun {
  TuneSummary summary;
  double a = 0;
  int p = 0;
};

// Everything the report and the files are made of; ComputeReproduction runs every experiment.
struct ReproductionResult {
  std::shared_ptr<const StudySetup> setup;
  double a = 0;
  std::string a_how, calibration_csv;  // calibration_csv: set when --calibrate ran the scan
  std::vector<IftRun> runs;            // p = 2, 1, 0; 50 iterations each
  GainVector rho8, rho50, rho_end;     // of the p = 2 run
  ComparisonResult comparison;         // Figs. 7–9
  Landscape landscape;                 // ground truth
  int grid_points = 0, threads = 0;
  GainVector ift_0, fd_0, ift_end, fd_end;  // gradient checks at ρ0 and at ρ_end
  double ratio = 0, ratio_tracking = 0, ratio_effort = 0;  // J(paper's ρ8)/J(ρ0) and parts
};

ReproductionResult ComputeReproduction(const Config& config, const ReproduceOptions& options);
std::string ReproductionReport(const ReproductionResult& result);  // REPORT.md
void WriteReproduction(const ReproductionResult& result, const ReproduceOptions& options);
// Computes, writes every file of out_dir; returns the process exit code.
int RunReproduce(const Config& config, const ReproduceOptions& options);

}  // namespace tunebench
