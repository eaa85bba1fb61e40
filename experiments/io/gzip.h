// gzip (RFC 1952) in memory through zlib, for the compact files tunebench writes and reads
// back: compare's per-experiment table (experiments.csv.gz) and the archive of run records.
#pragma once

#include <cstddef>
#include <string>

namespace tunebench {

// The gzip stream of `data` (deterministic: no name, no time stamp).
std::string Gzip(const std::string& data);
// The data of a gzip stream, refused (std::runtime_error) when it is not one, is damaged, or
// would inflate to more than `max_bytes` (checked as it inflates: nothing larger is allocated).
std::string Gunzip(const std::string& stream, std::size_t max_bytes);

}  // namespace tunebench
