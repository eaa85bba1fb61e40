// Per-sample traces as CSV: one row per sample, header
//   k,t,<q names>,d<q names>,tau1..m,y,dy,r,w,mu1_1..m,mu2_1..m
// (y, dy, r, w are suffixed 1..h when h > 1). Numbers in shortest round-trip form.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "lib/sim/trace.h"

namespace tunebench {

void WriteTraceCsv(const Trace& trace, const std::vector<std::string>& position_names,
                   std::ostream& out);

}  // namespace tunebench
