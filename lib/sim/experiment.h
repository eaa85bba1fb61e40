// The closed-loop experiment: one period of the task from a fixed initial state (docs/simulation.md).
// This is the unit of cost of every tuner.
//
//   Experiment e(PaperScenario(), controller, SimulationOptions{});
//   Trace trace;
//   e.Run({.gains = rho}, &trace);            // trace.status says how it ended
//
// An Experiment is immutable and thread-safe: Run() may be called concurrently. All odeint
// details live in experiment.cc (the general loop); the fused two-link loop is in
// fused_two_link.cc.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "lib/control/controller.h"
#include "lib/sim/scenario.h"
#include "lib/sim/trace.h"

namespace tunebench {

enum class ControlMode {
  kDigital,     // τ_k computed at t_k from sampled measurements, held over [t_k, t_{k+1}) (ZOH)
  kContinuous,  // the law evaluated inside the integrator's right-hand side
};
enum class IntegratorKind {
  kRk4,    // classic Runge–Kutta 4, one step per sample
  kDopri5, // Dormand–Prince 5(4) with error control, restarted at every sample
};
std::string ToString(ControlMode mode);
std::string ToString(IntegratorKind kind);

struct NoiseOptions {
  double sigma_y = 0.0;     // σ1: standard deviation of v_k added to β1 [rad]
  double sigma_ydot = 0.0;  // σ2: standard deviation of v'_k added to β2 [rad/s]
  std::uint64_t seed = 0;   // experiment i draws stream StreamSeed(seed, i)
  bool enabled() const { return sigma_y > 0 || sigma_ydot > 0; }
};

struct SimulationOptions {
  double sample_time = 1e-3;                       // T [s]; N = floor(Tp / T)
  ControlMode mode = ControlMode::kDigital;
  IntegratorKind integrator = IntegratorKind::kRk4;
  double absolute_tolerance = 1e-10;               // dopri5 only
  double relative_tolerance = 1e-10;               // dopri5 only
  double velocity_bound = 1e3;                     // |q̇_i| > bound ends the run as diverged
  NoiseOptions noise;
  // Digital RK4 runs of a system that declares a planar two-link arm (the shipped manipulator)
  // take a fused loop (one set of trigonometric values per stage shared by plant and controller,
  // the robust, nominal and ARC laws for θ1 + θ2 = 0 written out) whose results are
  // bit-identical to the general loop (tests/performance_paths_test.cc). false forces the general
  // loop (tests, benchmarks).
  bool fused_loop = true;
  // Returns false and sets *error naming the field, the value and what was expected.
  bool IsValid(std::string* error) const;
};

// N = floor(Tp / T), guarded against Tp/T landing a rounding error below an integer.
int NumSamples(double period, double sample_time);

// The per-experiment inputs (Drake's "context"): what changes from one experiment to the next.
struct ExperimentInput {
  GainVector gains;                            // ρ, controller.num_gains() entries
  const Eigen::MatrixXd* reference = nullptr;  // N × h samples r_k; null means r = 0. Not owned.
  std::uint64_t experiment_index = 0;          // selects the noise stream
  // Which signals the trace keeps (trace.h): every one (trace CSVs, tests of the loop), or only
  // y, w and τ — what J, IFT and the graders read — which is what tuners should ask for.
  TraceRecording recording = TraceRecording::kFull;
};

class TrueParameterTable;  // experiment_internal.h
class FusedTwoLinkLoop;    // fused_two_link.h

class Experiment {
 public:
  // Throws std::invalid_argument when the scenario, controller or options are invalid (a
  // controller with more than kMaxGains gains or kMaxControllerStates states is).
  Experiment(Scenario scenario, std::shared_ptr<const Controller> controller,
             SimulationOptions options);

  // Runs one experiment into `trace` (buffers reused when sizes match). Invalid gains or a
  // reference of the wrong size throw std::invalid_argument; a numerical failure never throws:
  // it ends the run and is reported in trace->status.
  void Run(const ExperimentInput& input, Trace* trace) const;
  Trace Run(const ExperimentInput& input) const;

  const Scenario& scenario() const { return scenario_; }
  const Controller& controller() const { return *controller_; }
  const SimulationOptions& options() const { return options_; }
  int num_samples() const { return num_samples_; }
  int num_constraints() const { return scenario_.constraint->num_constraints(); }

 private:
  Scenario scenario_;
  std::shared_ptr<const Controller> controller_;
  SimulationOptions options_;
  int num_samples_ = 0;
  std::shared_ptr<const TrueParameterTable> parameter_table_;  // RK4's stage times, or null
  // Chosen once from what the components declare; null runs the general loop.
  std::shared_ptr<const FusedTwoLinkLoop> fused_loop_;
};

}  // namespace tunebench
