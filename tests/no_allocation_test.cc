// No heap allocation inside the experiment's sample loop (types.h: bounded-size Eigen types keep
// every vector and matrix of the hot path on the stack).
//
// This file replaces the global operator new / delete with versions that count, but only on a
// thread that has switched counting on (AllocationCounter below) and only while it is on, so the
// other tests in the same executable are undisturbed. Each test warms an Experiment and a Trace
// up, then counts the allocations of one Run() for periods giving N and 2N samples: a count that
// grew with N would be an allocation in the sample loop. The loop allocates nothing; the whole
// Run() allocates at most one small block before the loop (ValidateGains() builds no names
// for valid gains), which the test checks too.
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <new>
#include <ostream>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/model/two_link_constraints.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "lib/sim/trace.h"

namespace {

// Per thread, so a test running experiments on other threads elsewhere in the executable (or
// gtest's own bookkeeping on another thread) never counts here.
thread_local bool g_counting = false;
thread_local long g_allocations = 0;

void* CountedAllocate(std::size_t size) {
  if (g_counting) ++g_allocations;
  if (size == 0) size = 1;
  if (void* p = std::malloc(size)) return p;
  throw std::bad_alloc();
}

void* CountedAllocateAligned(std::size_t size, std::align_val_t alignment) {
  if (g_counting) ++g_allocations;
  const std::size_t a = static_cast<std::size_t>(alignment);
  // aligned_alloc wants a size that is a multiple of the alignment.
  const std::size_t rounded = (size + a - 1) / a * a;
  if (void* p = std::aligned_alloc(a, rounded == 0 ? a : rounded)) return p;
  throw std::bad_alloc();
}

}  // namespace

// The replaceable global allocation functions ([new.delete]); the nothrow and array forms fall
// back to these by default, but are replaced too so that none escapes the count.
void* operator new(std::size_t size) { return CountedAllocate(size); }
void* operator new[](std::size_t size) { return CountedAllocate(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return CountedAllocate(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return CountedAllocate(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t alignment) {
  return CountedAllocateAligned(size, alignment);
}
void* operator new[](std::size_t size, std::align_val_t alignment) {
  return CountedAllocateAligned(size, alignment);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace tunebench {
namespace {

// Counts the allocations made on this thread between construction and Stop().
class AllocationCounter {
 public:
  AllocationCounter() {
    g_allocations = 0;
    g_counting = true;
  }
  ~AllocationCounter() { g_counting = false; }
  long Stop() {
    g_counting = false;
    return g_allocations;
  }
};

struct Case {
  std::string name;
  SimulationOptions options;
  bool swinging_constraint = false;  // h = 2, with a reference signal r
  bool nominal_controller = false;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

struct RunAllocations {
  long run = 0;             // during one Run()
  long validate_gains = 0;  // during the controller's ValidateGains() alone, same gains
  int samples = 0;          // N
};

// Allocations during one Run() of a warmed-up Experiment into a pre-sized Trace, for a scenario
// whose period is `period` seconds.
RunAllocations AllocationsOfOneRun(const Case& c, double period) {
  RunAllocations result;
  Scenario scenario = PaperScenario();
  scenario.period = period;
  if (c.swinging_constraint) scenario.constraint = std::make_shared<SwingingLinkConstraint>();
  std::shared_ptr<const Controller> controller;
  if (c.nominal_controller) {
    controller = std::make_shared<NominalController>(scenario.system);
  } else {
    controller = std::make_shared<RobustController>(scenario.system);
  }
  const Experiment experiment(scenario, controller, c.options);
  result.samples = experiment.num_samples();

  ExperimentInput input;
  input.gains = GainVector(controller->num_gains());
  if (!c.nominal_controller) input.gains << 40.0, 0.1;
  Eigen::MatrixXd reference;
  if (c.swinging_constraint) {
    reference = Eigen::MatrixXd::Constant(experiment.num_samples(), 2, 0.01);
    input.reference = &reference;
  }

  Trace trace;
  experiment.Run(input, &trace);  // warm-up: sizes the trace's buffers
  EXPECT_TRUE(trace.status.ok()) << c.name << ": " << trace.status.message;

  {
    AllocationCounter counter;
    experiment.Run(input, &trace);
    result.run = counter.Stop();
  }
  EXPECT_TRUE(trace.status.ok()) << c.name << ": " << trace.status.message;
  {
    std::string error;
    AllocationCounter counter;
    const bool valid = controller->ValidateGains(input.gains, &error);
    result.validate_gains = counter.Stop();
    EXPECT_TRUE(valid) << error;
  }
  return result;
}

class NoAllocationTest : public ::testing::TestWithParam<Case> {};

TEST_P(NoAllocationTest, NothingAllocatedPerSample) {
  const Case& c = GetParam();
  // Periods of 1 s and 2 s give N and 2N samples at the default T = 1e-3 s.
  const RunAllocations short_run = AllocationsOfOneRun(c, 1.0);
  const RunAllocations long_run = AllocationsOfOneRun(c, 2.0);
  ASSERT_EQ(long_run.samples, 2 * short_run.samples);
  // The loop itself: the count must not grow with N.
  EXPECT_EQ(long_run.run, short_run.run)
      << c.name << ": " << short_run.run << " allocations for N = " << short_run.samples << ", "
      << long_run.run << " for N = " << long_run.samples;
  // And outside the loop Run() allocates nothing of its own: only what ValidateGains() does.
  EXPECT_EQ(short_run.run, short_run.validate_gains) << c.name;
  EXPECT_LE(short_run.run, 1) << c.name;
}

// The allocation counter itself works (a test that never counts proves nothing).
TEST(NoAllocationCounterTest, CountsAllocationsOnlyWhileOn) {
  AllocationCounter counter;
  auto p = std::make_unique<double>(1.0);
  const long counted = counter.Stop();
  auto q = std::make_unique<double>(2.0);
  EXPECT_EQ(counted, 1);
  EXPECT_EQ(g_allocations, 1);
}

SimulationOptions Rk4Digital() { return SimulationOptions{}; }
SimulationOptions Dopri5Digital() {
  SimulationOptions o;
  o.integrator = IntegratorKind::kDopri5;
  return o;
}
SimulationOptions Rk4Continuous() {
  SimulationOptions o;
  o.mode = ControlMode::kContinuous;
  return o;
}
SimulationOptions Noisy() {
  SimulationOptions o;
  o.noise.sigma_y = 1e-3;
  o.noise.sigma_ydot = 1e-2;
  o.noise.seed = 11;
  return o;
}

INSTANTIATE_TEST_SUITE_P(
    AllModes, NoAllocationTest,
    ::testing::Values(Case{"canonical_rk4_zoh", Rk4Digital()},
                      Case{"dopri5_zoh", Dopri5Digital()},
                      Case{"rk4_continuous", Rk4Continuous()},
                      Case{"noisy", Noisy()},
                      Case{"swinging_constraint_with_reference", Rk4Digital(), true},
                      Case{"nominal_controller", Rk4Digital(), false, true}),
    [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

}  // namespace
}  // namespace tunebench
