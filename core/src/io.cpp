#include "bcpo/io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

#include "bcpo/error.hpp"

namespace bcpo {

std::optional<std::string> read_text_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return std::nullopt;
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::optional<std::string> not_a_regular_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status))
    return "missing";
  if (std::filesystem::is_directory(status))
    return "a folder";
  if (!std::filesystem::is_regular_file(status))
    return "not a regular file (a device, pipe or socket)";
  return std::nullopt;
}

bool is_plain_name(std::string_view name) {
  return !name.empty() && name[0] != '.' && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
           c == '+';
  });
}

void check_replaceable(const std::filesystem::path& path) {
  if (const auto why = not_a_regular_file(path); why && *why != "missing")
    throw Error(path.string() + ": cannot replace it: " + *why);
}

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  // Named for this process and call: two writers of one file (two `bcpo grid` processes on one
  // grid folder, threads) would otherwise rename each other's temporary away.
  static std::atomic<std::uint64_t> calls{0};
  const std::filesystem::path temporary =
      path.string() + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(calls++);
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0)
    throw Error(temporary.string() + ": cannot create: " + std::strerror(errno));
  // Removes the partial file without letting a second error hide the first.
  const auto fail = [&](const std::filesystem::path& what, const std::string& why) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw Error(what.string() + ": " + why);
  };
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0) {
      const std::string why = n < 0 ? std::strerror(errno) : "the disk took no bytes";
      ::close(fd);
      fail(temporary, "write failed: " + why);
    }
    written += static_cast<std::size_t>(n);
  }
  // Durable before it replaces the old file: a crash leaves one complete file or the other.
  // errno is read before close() can change it, and close() runs whatever fsync() says.
  const bool synced = ::fsync(fd) == 0;
  const std::string sync_error = synced ? "" : std::strerror(errno);
  const bool closed = ::close(fd) == 0;
  if (!synced || !closed)
    fail(temporary,
         "cannot flush to disk: " + (synced ? std::string(std::strerror(errno)) : sync_error));
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec)
    fail(path, "cannot replace: " + ec.message());
}

std::string json_string(std::string_view text) {
  std::string out = "\"";
  for (char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string json_number(double x, int significant_digits) {
  if (!std::isfinite(x))
    return "null";
  char text[64];
  const std::to_chars_result written =
      significant_digits > 0 ? std::to_chars(text, text + sizeof text, x,
                                             std::chars_format::general, significant_digits)
                             : std::to_chars(text, text + sizeof text, x);
  return std::string(text, written.ptr);
}

std::string file_name_safe(std::string text) {
  for (char& c : text) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '+' || c == '-';
    if (!ok)
      c = '-';
  }
  return text;
}

}  // namespace bcpo
