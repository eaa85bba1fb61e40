#include "experiments/io/trace_csv.h"

#include <fmt/format.h>

namespace tunebench {

void WriteTraceCsv(const Trace& trace, const std::vector<std::string>& position_names,
                   std::ostream& out) {
  const auto n = trace.q.cols(), m = trace.tau.cols(), h = trace.y.cols();
  std::string header = "k,t";
  for (const auto& name : position_names) header += "," + name;
  for (const auto& name : position_names) header += ",d" + name;
  for (Eigen::Index j = 0; j < m; ++j) header += fmt::format(",tau{}", j + 1);
  auto channel = [&](const char* base) {
    if (h == 1) {
      header += fmt::format(",{}", base);
    } else {
      for (Eigen::Index j = 0; j < h; ++j) header += fmt::format(",{}{}", base, j + 1);
    }
  };
  channel("y");
  channel("dy");
  channel("r");
  channel("w");
  for (Eigen::Index j = 0; j < m; ++j) header += fmt::format(",mu1_{}", j + 1);
  for (Eigen::Index j = 0; j < m; ++j) header += fmt::format(",mu2_{}", j + 1);
  out << header << "\n";

  fmt::memory_buffer row;
  auto put = [&](double v) { fmt::format_to(std::back_inserter(row), ",{}", v); };
  for (int k = 0; k < trace.num_recorded; ++k) {
    row.clear();
    fmt::format_to(std::back_inserter(row), "{},{}", k, trace.t[k]);
    for (Eigen::Index j = 0; j < n; ++j) put(trace.q(k, j));
    for (Eigen::Index j = 0; j < n; ++j) put(trace.qdot(k, j));
    for (Eigen::Index j = 0; j < m; ++j) put(trace.tau(k, j));
    for (Eigen::Index j = 0; j < h; ++j) put(trace.y(k, j));
    for (Eigen::Index j = 0; j < h; ++j) put(trace.ydot(k, j));
    for (Eigen::Index j = 0; j < h; ++j) put(trace.r(k, j));
    for (Eigen::Index j = 0; j < h; ++j) put(trace.w(k, j));
    for (Eigen::Index j = 0; j < m; ++j) put(trace.mu1(k, j));
    for (Eigen::Index j = 0; j < m; ++j) put(trace.mu2(k, j));
    row.push_back('\n');
    out.write(row.data(), static_cast<std::streamsize>(row.size()));
  }
}

}  // namespace tunebench
