#include "experiments/io/progress.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <mutex>

#include <fmt/format.h>

namespace tunebench {
namespace {

using Clock = std::chrono::steady_clock;

// In logs: a line at every tenth of the stage and at least every 30 s of it.
constexpr int kLogSteps = 10;
constexpr double kLogSeconds = 30.0;

struct StageState {
  std::string label;
  bool terminal = false;
  Clock::time_point start = Clock::now();
  Clock::time_point last_line = start;
  std::mutex mutex;
  int last_step = 0;   // the last tenth a line was written for
  int highest = 0;     // done never goes back in what is shown (workers may report out of order)
  bool ended = false;
};

bool Silenced() {
  const char* v = std::getenv("TUNEBENCH_PROGRESS");
  return v != nullptr && std::strcmp(v, "0") == 0;
}

std::string Rest(int done, int total, double elapsed) {
  if (done <= 0 || done >= total) return "";
  const double left = elapsed / done * (total - done);
  return fmt::format(", about {} left", HumanDuration(left));
}

void Update(StageState& s, int done, int total) {
  std::lock_guard<std::mutex> lock(s.mutex);
  if (s.ended || total <= 0) return;
  done = std::clamp(done, 0, total);
  if (done < s.highest) return;
  s.highest = done;
  const Clock::time_point now = Clock::now();
  const double elapsed = std::chrono::duration<double>(now - s.start).count();
  if (s.terminal) {
    const double rate = done / std::max(elapsed, 1e-9);
    std::cerr << fmt::format("\r  {}: {}/{}, {:.3g}/s{}   ", s.label, done, total, rate,
                             Rest(done, total, elapsed))
              << (done == total ? "\n" : "") << std::flush;
  } else {
    const int step = static_cast<int>(static_cast<long long>(done) * kLogSteps / total);
    const double since = std::chrono::duration<double>(now - s.last_line).count();
    if (done == total || step > s.last_step || since >= kLogSeconds) {
      s.last_step = step;
      s.last_line = now;
      std::cerr << fmt::format("  {}: {}/{} ({:.0f} %) after {}{}\n", s.label, done, total,
                               100.0 * done / total, HumanDuration(elapsed),
                               Rest(done, total, elapsed))
                << std::flush;
    }
  }
  if (done == total) s.ended = true;
}

}  // namespace

std::string HumanDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 10) return fmt::format("{:.1f} s", seconds);
  const long long s = std::llround(seconds);
  if (s < 60) return fmt::format("{} s", s);
  if (s < 3600) return fmt::format("{} min {:02d} s", s / 60, static_cast<int>(s % 60));
  return fmt::format("{} h {:02d} min", s / 3600, static_cast<int>((s % 3600) / 60));
}

ProgressCallback ReportProgress(const std::string& label, int total) {
  if (Silenced()) return {};
  auto state = std::make_shared<StageState>();
  state->label = label;
  state->terminal = ::isatty(STDERR_FILENO) == 1;
  if (total > 0 && !state->terminal) {
    std::cerr << fmt::format("  {}: 0/{} started\n", label, total) << std::flush;
  }
  return [state](int done, int total_now) { Update(*state, done, total_now); };
}

}  // namespace tunebench
