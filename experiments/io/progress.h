// Progress of a long stage, for people watching a terminal and for people reading a log.
//
// On a terminal (stderr is a tty) a stage keeps one live line ("\r  label: done/total, rate,
// time left"). Anywhere else — piped, redirected, under Slurm — it writes whole lines to stderr:
// one when the stage starts (when its size is known), then at least every 10 % and every 30 s,
// and one when it ends, each with done/total, the elapsed time and an estimate of the time left.
// Results go to stdout and never mix with it.
#pragma once

#include <functional>
#include <string>

namespace tunebench {

// Called with (items done, total items); thread-safe, so workers may call it directly.
using ProgressCallback = std::function<void(int done, int total)>;

// A reporter for the stage `label`. total > 0 announces the stage at once (in logs: "label:
// 0/total started"), so a log is never silent while its first items run. TUNEBENCH_PROGRESS=0
// silences every reporter (an empty callback is returned).
ProgressCallback ReportProgress(const std::string& label, int total = 0);

// "42 s", "3 min 10 s", "2 h 05 min": how long, for people.
std::string HumanDuration(double seconds);

}  // namespace tunebench
