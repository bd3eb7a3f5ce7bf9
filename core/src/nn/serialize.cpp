#include "bcpo/nn/serialize.hpp"

#include <bit>
#include <cstring>
#include <fstream>
#include <istream>
#include <iterator>
#include <ostream>
#include <sstream>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"

namespace bcpo::nn {

static_assert(std::endian::native == std::endian::little, "archives are little-endian");

namespace {

constexpr char kMagic[8] = {'B', 'C', 'P', 'O', 'A', 'R', 'C', 'H'};
constexpr std::uint8_t kFloat32 = kFloat32Record, kFloat64 = kFloat64Record, kInt64 = kInt64Record,
                       kBytes = kBytesRecord;

const char* type_name(std::uint8_t t) {
  switch (t) {
    case kFloat32:
      return "float32";
    case kFloat64:
      return "float64";
    case kInt64:
      return "int64";
    case kBytes:
      return "bytes";
  }
  return "unknown";
}

std::size_t type_size(std::uint8_t t) {
  return t == kBytes ? 1 : t == kFloat32 ? 4 : 8;
}

std::uint64_t fnv1a(const char* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}

template <typename V>
void append(std::string& out, const V& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(V));
}

}  // namespace

void ArchiveWriter::put(const std::string& name, Record record) {
  for (const auto& [n, r] : records_) {
    if (n == name)
      throw Error("archive: record '" + name + "' added twice");
  }
  records_.emplace_back(name, std::move(record));
}

void ArchiveWriter::add(const std::string& name, const Matrix<float>& value) {
  Record r{kFloat32,
           static_cast<std::uint64_t>(value.rows()),
           static_cast<std::uint64_t>(value.cols()),
           {}};
  r.bytes.resize(value.size() * sizeof(float));
  if (!r.bytes.empty())  // an empty matrix's data() may be null: memcpy(null, ...) is UB
    std::memcpy(r.bytes.data(), value.data(), r.bytes.size());
  put(name, std::move(r));
}

void ArchiveWriter::add(const std::string& name, const Matrix<double>& value) {
  Record r{kFloat64,
           static_cast<std::uint64_t>(value.rows()),
           static_cast<std::uint64_t>(value.cols()),
           {}};
  r.bytes.resize(value.size() * sizeof(double));
  if (!r.bytes.empty())  // an empty matrix's data() may be null: memcpy(null, ...) is UB
    std::memcpy(r.bytes.data(), value.data(), r.bytes.size());
  put(name, std::move(r));
}

void ArchiveWriter::add_integer(const std::string& name, std::int64_t value) {
  Record r{kInt64, 1, 1, std::vector<char>(8)};
  std::memcpy(r.bytes.data(), &value, 8);
  put(name, std::move(r));
}

void ArchiveWriter::add_bytes(const std::string& name, const std::string& bytes) {
  Record r{kBytes, bytes.size(), 1, std::vector<char>(bytes.begin(), bytes.end())};
  put(name, std::move(r));
}

void ArchiveWriter::add_number(const std::string& name, double value) {
  Record r{kFloat64, 1, 1, std::vector<char>(8)};
  std::memcpy(r.bytes.data(), &value, 8);
  put(name, std::move(r));
}

void ArchiveWriter::write(std::ostream& out) const {
  std::string buffer(kMagic, sizeof kMagic);
  append(buffer, kArchiveFormatVersion);
  append(buffer, static_cast<std::uint32_t>(records_.size()));
  for (const auto& [name, r] : records_) {
    append(buffer, static_cast<std::uint32_t>(name.size()));
    buffer += name;
    append(buffer, r.type);
    append(buffer, r.rows);
    append(buffer, r.cols);
    buffer.append(r.bytes.data(), r.bytes.size());
  }
  append(buffer, fnv1a(buffer.data(), buffer.size()));
  out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  if (!out)
    throw Error("archive: write failed");
}

void ArchiveWriter::write_file(const std::filesystem::path& path) const {
  std::ostringstream buffer;
  write(buffer);
  write_file_atomically(path, buffer.str());
}

ArchiveReader ArchiveReader::read(std::istream& in, const std::string& source) {
  ArchiveReader reader;
  reader.source_ = source;
  reader.data_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  const std::vector<char>& d = reader.data_;
  const auto fail = [&](const std::string& why) { throw Error(source + ": " + why); };
  constexpr std::size_t header = sizeof kMagic + 8;
  if (d.size() < header + 8) {
    fail("not a bcpo archive (only " + std::to_string(d.size()) + " bytes: truncated or empty)");
  }
  if (std::memcmp(d.data(), kMagic, sizeof kMagic) != 0) {
    fail("not a bcpo archive (wrong magic bytes)");
  }
  std::uint32_t version = 0, count = 0;
  std::memcpy(&version, d.data() + 8, 4);
  std::memcpy(&count, d.data() + 12, 4);
  if (version != kArchiveFormatVersion) {
    fail("archive format version " + std::to_string(version) + ", this bcpo reads version " +
         std::to_string(kArchiveFormatVersion));
  }
  const std::size_t end = d.size() - 8;  // the checksum follows the records
  std::size_t pos = header;
  const auto need = [&](std::size_t n, const std::string& what) {
    if (n > end - pos)
      fail("truncated: " + what + " runs past the end of the file");
  };
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::string which = "record " + std::to_string(i + 1) + " of " + std::to_string(count);
    need(4, which);
    std::uint32_t name_len = 0;
    std::memcpy(&name_len, d.data() + pos, 4);
    pos += 4;
    need(name_len, which);
    std::string name(d.data() + pos, name_len);
    pos += name_len;
    need(17, which + " ('" + name + "')");
    Record r{};
    std::memcpy(&r.type, d.data() + pos, 1);
    std::memcpy(&r.rows, d.data() + pos + 1, 8);
    std::memcpy(&r.cols, d.data() + pos + 9, 8);
    pos += 17;
    if (r.type != kFloat32 && r.type != kFloat64 && r.type != kInt64 && r.type != kBytes) {
      fail("corrupted: record '" + name + "' has unknown type " + std::to_string(r.type));
    }
    // At most 2^40 elements (no overflow below), bytes records one column.
    if (r.cols > (1ULL << 32) || (r.cols != 0 && r.rows > (1ULL << 40) / r.cols) ||
        (r.type == kBytes && r.cols != 1)) {
      fail("corrupted: record '" + name + "' has an impossible shape");
    }
    const std::size_t bytes = r.rows * r.cols * type_size(r.type);
    need(bytes, which + " ('" + name + "')");
    r.offset = pos;
    pos += bytes;
    if (!reader.records_.emplace(name, r).second)
      fail("corrupted: record '" + name + "' twice");
  }
  if (pos != end)
    fail("corrupted: " + std::to_string(end - pos) + " unexpected bytes");
  std::uint64_t stored = 0;
  std::memcpy(&stored, d.data() + end, 8);
  if (stored != fnv1a(d.data(), end))
    fail("corrupted: checksum mismatch");
  return reader;
}

ArchiveReader ArchiveReader::read_file(const std::filesystem::path& path) {
  if (const auto why = not_a_regular_file(path))
    throw Error(path.string() + ": cannot read: " + *why);
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw Error(path.string() + ": cannot open");
  return read(in, path.string());
}

std::vector<std::string> ArchiveReader::names() const {
  std::vector<std::string> out;
  for (const auto& [name, r] : records_)
    out.push_back(name);
  return out;
}

std::string ArchiveReader::check(const std::string& name, std::uint8_t type, Eigen::Index rows,
                                 Eigen::Index cols) const {
  auto it = records_.find(name);
  if (it == records_.end())
    return "missing '" + name + "'";
  const Record& r = it->second;
  if (r.type != type) {
    return "'" + name + "' is " + type_name(r.type) + ", expected " + type_name(type);
  }
  if (r.rows != static_cast<std::uint64_t>(rows) || r.cols != static_cast<std::uint64_t>(cols)) {
    return "'" + name + "' is " + std::to_string(r.rows) + "x" + std::to_string(r.cols) +
           ", expected " + std::to_string(rows) + "x" + std::to_string(cols);
  }
  return "";
}

namespace {
template <typename T>
void get_matrix(const ArchiveReader& reader, const std::string& name, Matrix<T>& out,
                std::uint8_t type, const char* data, std::size_t offset) {
  (void)reader;
  (void)name;
  (void)type;
  if (out.size() > 0)  // an empty matrix's data() may be null
    std::memcpy(out.data(), data + offset, static_cast<std::size_t>(out.size()) * sizeof(T));
}
}  // namespace

void ArchiveReader::get(const std::string& name, Matrix<float>& out) const {
  const std::string why = check(name, kFloat32, out.rows(), out.cols());
  if (!why.empty())
    throw Error(source_ + ": " + why);
  get_matrix(*this, name, out, kFloat32, data_.data(), records_.at(name).offset);
}

void ArchiveReader::get(const std::string& name, Matrix<double>& out) const {
  const std::string why = check(name, kFloat64, out.rows(), out.cols());
  if (!why.empty())
    throw Error(source_ + ": " + why);
  get_matrix(*this, name, out, kFloat64, data_.data(), records_.at(name).offset);
}

std::pair<Eigen::Index, Eigen::Index> ArchiveReader::shape(const std::string& name) const {
  auto it = records_.find(name);
  if (it == records_.end())
    throw Error(source_ + ": missing '" + name + "'");
  return {static_cast<Eigen::Index>(it->second.rows), static_cast<Eigen::Index>(it->second.cols)};
}

std::int64_t ArchiveReader::integer(const std::string& name) const {
  const std::string why = check(name, kInt64, 1, 1);
  if (!why.empty())
    throw Error(source_ + ": " + why);
  std::int64_t v = 0;
  std::memcpy(&v, data_.data() + records_.at(name).offset, 8);
  return v;
}

std::string ArchiveReader::bytes(const std::string& name) const {
  const auto it = records_.find(name);
  if (it == records_.end())
    throw Error(source_ + ": missing record '" + name + "'");
  if (it->second.type != kBytes) {
    throw Error(source_ + ": record '" + name + "' is " + type_name(it->second.type) +
                ", expected bytes");
  }
  return std::string(data_.data() + it->second.offset, it->second.rows);
}

double ArchiveReader::number(const std::string& name) const {
  const std::string why = check(name, kFloat64, 1, 1);
  if (!why.empty())
    throw Error(source_ + ": " + why);
  double v = 0;
  std::memcpy(&v, data_.data() + records_.at(name).offset, 8);
  return v;
}

template <typename T>
void save_parameters(ArchiveWriter& out, const ConstParameterList<T>& params,
                     const std::string& prefix) {
  for (const auto* p : params)
    out.add(prefix + "." + p->name, p->value);
}

template <typename T>
void save_parameters(ArchiveWriter& out, const ParameterList<T>& params,
                     const std::string& prefix) {
  save_parameters(out, ConstParameterList<T>(params.begin(), params.end()), prefix);
}

template <typename T>
void load_parameters(const ArchiveReader& in, const ParameterList<T>& params,
                     const std::string& prefix) {
  constexpr std::uint8_t type = std::is_same_v<T, float> ? kFloat32 : kFloat64;
  std::string problems;
  for (const auto* p : params) {
    const std::string why =
        in.check(prefix + "." + p->name, type, p->value.rows(), p->value.cols());
    if (!why.empty())
      problems += "\n  " + why;
  }
  if (!problems.empty()) {
    throw Error(in.source() + ": the saved parameters do not match this model:" + problems);
  }
  for (auto* p : params)
    in.get(prefix + "." + p->name, p->value);
}

template void save_parameters(ArchiveWriter&, const ConstParameterList<float>&, const std::string&);
template void save_parameters(ArchiveWriter&, const ConstParameterList<double>&,
                              const std::string&);
template void save_parameters(ArchiveWriter&, const ParameterList<float>&, const std::string&);
template void save_parameters(ArchiveWriter&, const ParameterList<double>&, const std::string&);
template void load_parameters(const ArchiveReader&, const ParameterList<float>&,
                              const std::string&);
template void load_parameters(const ArchiveReader&, const ParameterList<double>&,
                              const std::string&);

}  // namespace bcpo::nn
