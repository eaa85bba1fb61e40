// The record of one experiment: every per-sample signal of docs/simulation.md, and how the run ended.
#pragma once

#include <string>

#include <Eigen/Core>

#include "lib/core/types.h"

namespace tunebench {

enum class ExperimentOutcome {
  kCompleted,   // all N samples recorded
  kDiverged,    // state became non-finite or |q̇| exceeded the bound
  kModelError,  // the controller's model broke down (rank loss, Assumption 2)
};
std::string ToString(ExperimentOutcome outcome);

// Which signals a run records (ExperimentInput::recording).
enum class TraceRecording {
  kFull,    // every signal of the trace below
  kTuning,  // y, w and τ only: what J, its residuals, IFT and compare's grading read. t, q, q̇,
            // μ1, μ2, ẏ and r keep 0 rows (their columns), so nothing can mistake them for data
};
std::string ToString(TraceRecording recording);  // "full" | "tuning"

struct ExperimentStatus {
  ExperimentOutcome outcome = ExperimentOutcome::kCompleted;
  double time = 0.0;       // [s] end of the run: Tp when completed, else when it failed
  PositionVector q;        // state at `time`
  PositionVector qdot;
  std::string message;     // empty when completed; otherwise says what, when and where
  bool ok() const { return outcome == ExperimentOutcome::kCompleted; }
};

// Signals at the samples t_k = k T, k = 0 … N−1; row k of each matrix is sample k. τ_k is the
// torque held over [t_k, t_{k+1}). A failed run keeps the rows it recorded
// (num_recorded < num_samples); the rest are NaN. A kTuning trace has only y, w and τ.
struct Trace {
  double sample_time = 0.0;  // T [s]
  int num_samples = 0;       // N
  int num_recorded = 0;      // rows filled
  Eigen::VectorXd t;         // N
  Eigen::MatrixXd q, qdot;   // N × n
  Eigen::MatrixXd tau, mu1, mu2;  // N × m
  Eigen::MatrixXd y, ydot;   // N × h: measured β1 and β2
  Eigen::MatrixXd r, w;      // N × h: reference and the feedback signal (u of J)
  ExperimentStatus status;
  TraceRecording recording = TraceRecording::kFull;  // which of the signals above were recorded

  // Sizes every buffer (those `recording` leaves out to 0 rows); reuses existing storage when
  // the sizes already match.
  void Resize(int N, int n, int m, int h, TraceRecording recording = TraceRecording::kFull);
};

}  // namespace tunebench
