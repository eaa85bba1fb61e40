#include "experiments/io/gzip.h"

#include <stdexcept>

#include <fmt/format.h>
#include <zlib.h>

namespace tunebench {

std::string Gzip(const std::string& data) {
  z_stream z{};
  // windowBits 15 + 16: a gzip header; deflateSetHeader is not called, so the header holds no
  // name and a zero time stamp, and equal data give equal bytes.
  if (deflateInit2(&z, Z_BEST_COMPRESSION, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY) != Z_OK) {
    throw std::runtime_error("gzip: zlib could not start");
  }
  std::string out(deflateBound(&z, static_cast<uLong>(data.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&z, Z_FINISH);
  const std::size_t written = z.total_out;
  deflateEnd(&z);
  if (rc != Z_STREAM_END) throw std::runtime_error("gzip: zlib could not compress the data");
  out.resize(written);
  return out;
}

std::string Gunzip(const std::string& stream, std::size_t max_bytes) {
  z_stream z{};
  if (inflateInit2(&z, 15 + 16) != Z_OK) throw std::runtime_error("gunzip: zlib could not start");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(stream.data()));
  z.avail_in = static_cast<uInt>(stream.size());
  std::string out;
  char buffer[1 << 16];
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    z.next_out = reinterpret_cast<Bytef*>(buffer);
    z.avail_out = sizeof buffer;
    rc = inflate(&z, Z_NO_FLUSH);
    if (rc != Z_OK && rc != Z_STREAM_END) {
      inflateEnd(&z);
      throw std::runtime_error(fmt::format("not a whole gzip stream (zlib: {})", z.msg ? z.msg : "damaged"));
    }
    const std::size_t n = sizeof buffer - z.avail_out;
    if (out.size() + n > max_bytes) {
      inflateEnd(&z);
      throw std::runtime_error(fmt::format("it inflates to more than {} bytes", max_bytes));
    }
    out.append(buffer, n);
    if (rc == Z_OK && n == 0 && z.avail_in == 0) {
      inflateEnd(&z);
      throw std::runtime_error("a truncated gzip stream");
    }
  }
  inflateEnd(&z);
  return out;
}

}  // namespace tunebench
