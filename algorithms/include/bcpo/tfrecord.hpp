#pragma once
// TFRecord framing, the container of TensorBoard's event files. Each record is
//   uint64 length (little-endian) | uint32 masked CRC-32C of those 8 bytes | data |
//   uint32 masked CRC-32C of the data,
// CRC-32C being the Castagnoli polynomial (Boost.CRC) and its mask a right rotation by 15 bits
// plus 0xa282ead8 (so that the CRC of data that holds CRCs stays well spread).
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace bcpo::tfrecord {

std::uint32_t crc32c(std::string_view data);
std::uint32_t masked_crc32c(std::string_view data);

// Frames `data` as one record at the end of `out`. No allocation once out's capacity suffices.
void append_record(std::string& out, std::string_view data);

struct Records {
  std::vector<std::string> records;  // the data of each whole record, in order
  std::uintmax_t whole_bytes = 0;    // the file's bytes up to the end of its last whole record
  // Empty when the file ends where a record ends; else why reading stopped early and at which
  // byte (a record cut short by a killed run, a CRC that does not match). What came before
  // is still read.
  std::string stop;
};
// Throws bcpo::Error naming the file when it cannot be opened.
Records read_records(const std::filesystem::path& file);

}  // namespace bcpo::tfrecord
