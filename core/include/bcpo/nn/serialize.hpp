#pragma once
// A versioned binary archive of named tensors and scalars, for parameters, optimizer states and
// checkpoints. Layout (little-endian):
//   "BCPOARCH" | u32 format version | u32 record count |
//   records: u32 name length, name, u8 type (1 f32, 2 f64, 3 i64, 4 bytes), u64 rows, u64 cols,
//   data |
//   u64 FNV-1a checksum of every byte before it.
// Reading checks the magic, the version, every record's bounds and the checksum before anything
// is used; loading into parameters checks every name and shape before the first copy, so a bad
// file changes nothing. Every failure is a bcpo::Error naming the source and the reason.
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include "bcpo/export.hpp"
#include "bcpo/nn/tensor.hpp"

namespace bcpo::nn {

inline constexpr std::uint32_t kArchiveFormatVersion = 1;
// Record types, as ArchiveReader::check takes them.
inline constexpr std::uint8_t kFloat32Record = 1;
inline constexpr std::uint8_t kFloat64Record = 2;
inline constexpr std::uint8_t kInt64Record = 3;
// Opaque bytes (rows = the byte count, cols = 1): a component's own saved state in a checkpoint.
inline constexpr std::uint8_t kBytesRecord = 4;

class BCPO_API ArchiveWriter {
 public:
  void add(const std::string& name, const Matrix<float>& value);
  void add(const std::string& name, const Matrix<double>& value);
  void add_integer(const std::string& name, std::int64_t value);
  void add_number(const std::string& name, double value);
  void add_bytes(const std::string& name, const std::string& bytes);
  void write(std::ostream& out) const;
  // Writes to a temporary file beside `path`, flushes it to disk, then renames it over `path`:
  // a crash leaves the old file or the new one, never half of one.
  void write_file(const std::filesystem::path& path) const;

 private:
  struct Record {
    std::uint8_t type;
    std::uint64_t rows, cols;
    std::vector<char> bytes;
  };
  void put(const std::string& name, Record record);
  std::vector<std::pair<std::string, Record>> records_;
};

class BCPO_API ArchiveReader {
 public:
  static ArchiveReader read(std::istream& in, const std::string& source);
  static ArchiveReader read_file(const std::filesystem::path& path);

  const std::string& source() const { return source_; }
  bool has(const std::string& name) const { return records_.count(name) != 0; }
  std::vector<std::string> names() const;

  // Throws when the record is missing, of another type, or of another shape than `out`'s
  // current shape (resize `out` to the expected shape first).
  void get(const std::string& name, Matrix<float>& out) const;
  void get(const std::string& name, Matrix<double>& out) const;
  // Checks without copying; returns "" when fine, else the reason.
  std::string check(const std::string& name, std::uint8_t type, Eigen::Index rows,
                    Eigen::Index cols) const;
  std::int64_t integer(const std::string& name) const;
  double number(const std::string& name) const;
  std::string bytes(const std::string& name) const;
  // Rows and columns of a stored tensor (for records whose size the reader does not know in
  // advance, such as replay episodes); throws when it is missing.
  std::pair<Eigen::Index, Eigen::Index> shape(const std::string& name) const;

 private:
  struct Record {
    std::uint8_t type;
    std::uint64_t rows, cols;
    std::size_t offset;  // into data_
  };
  std::string source_;
  std::vector<char> data_;
  std::map<std::string, Record> records_;
};

// Parameters under "<prefix>.<parameter name>".
template <typename T>
void save_parameters(ArchiveWriter& out, const ConstParameterList<T>& params,
                     const std::string& prefix);
template <typename T>
void save_parameters(ArchiveWriter& out, const ParameterList<T>& params, const std::string& prefix);
// All-or-nothing: every name and shape is checked first; the error lists every mismatch.
template <typename T>
void load_parameters(const ArchiveReader& in, const ParameterList<T>& params,
                     const std::string& prefix);

}  // namespace bcpo::nn
