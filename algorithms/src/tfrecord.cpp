#include "bcpo/tfrecord.hpp"

#include <array>
#include <cstring>
#include <fstream>
#include <iterator>

#include <fmt/core.h>
#include <boost/crc.hpp>

#include "bcpo/error.hpp"

namespace bcpo::tfrecord {

namespace {

// CRC-32C: polynomial 0x1EDC6F41, initial and final XOR all ones, reflected in and out.
using Crc32c = boost::crc_optimal<32, 0x1EDC6F41, 0xFFFFFFFF, 0xFFFFFFFF, true, true>;

constexpr std::uint32_t kMaskDelta = 0xa282ead8u;

std::uint32_t mask(std::uint32_t crc) {
  return ((crc >> 15) | (crc << 17)) + kMaskDelta;
}

void put_le(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i)
    out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}

std::uint64_t get_le(const char* data, int bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i)
    value |= static_cast<std::uint64_t>(static_cast<unsigned char>(data[i])) << (8 * i);
  return value;
}

}  // namespace

std::uint32_t crc32c(std::string_view data) {
  Crc32c crc;
  crc.process_bytes(data.data(), data.size());
  return crc.checksum();
}

std::uint32_t masked_crc32c(std::string_view data) {
  return mask(crc32c(data));
}

void append_record(std::string& out, std::string_view data) {
  const std::size_t header_at = out.size();
  put_le(out, data.size(), 8);
  put_le(out, masked_crc32c(std::string_view(out).substr(header_at, 8)), 4);
  out.append(data);
  put_le(out, masked_crc32c(data), 4);
}

Records read_records(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw Error(file.string() + ": cannot open the event file");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Records result;
  std::size_t at = 0;
  while (at < bytes.size()) {
    if (bytes.size() - at < 12) {
      result.stop = fmt::format("a record header cut short at byte {}", at);
      break;
    }
    const std::string_view header(bytes.data() + at, 8);
    if (get_le(bytes.data() + at + 8, 4) != masked_crc32c(header)) {
      result.stop = fmt::format("the length's CRC does not match at byte {}", at);
      break;
    }
    const std::uint64_t length = get_le(bytes.data() + at, 8);
    if (length > bytes.size() - at - 12 || bytes.size() - at - 12 - length < 4) {
      result.stop = fmt::format("a record of {} bytes cut short at byte {}", length, at);
      break;
    }
    const std::string_view data(bytes.data() + at + 12, length);
    if (get_le(bytes.data() + at + 12 + length, 4) != masked_crc32c(data)) {
      result.stop = fmt::format("the data's CRC does not match at byte {}", at);
      break;
    }
    result.records.emplace_back(data);
    at += 16 + length;
    result.whole_bytes = at;
  }
  return result;
}

}  // namespace bcpo::tfrecord
