#pragma once
// Small file helpers shared by the archives, the trainer and the program.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "bcpo/export.hpp"

namespace bcpo {

// Writes `bytes` to a temporary file beside `path`, flushes it to disk (fsync), then renames it
// over `path`: a crash leaves the old file or the new one, never half of one. Throws bcpo::Error
// naming the file and the reason; the temporary file is removed on failure.
BCPO_API void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

// The whole of a regular file; nullopt when it is missing or cannot be read (a folder, no
// permission).
BCPO_API std::optional<std::string> read_text_file(const std::filesystem::path& path);

// Why `path` cannot be read as a file's bytes: "missing", "a folder" or "not a regular file (a
// device, pipe or socket)"; nullopt for a regular file (a link is followed). Readers check it
// first, since a link to /dev/zero would otherwise be read until memory runs out.
BCPO_API std::optional<std::string> not_a_regular_file(const std::filesystem::path& path);

// Throws bcpo::Error naming `path` unless it is missing or a regular file: a command that writes
// several files checks them all first, so that one it cannot replace (a folder) leaves the
// others as they were.
BCPO_API void check_replaceable(const std::filesystem::path& path);

// Whether `name` can be one folder's name under another: letters, digits, '_', '-', '.', '+',
// not empty and not starting with '.' (so never '..', a path, or a hidden folder).
BCPO_API bool is_plain_name(std::string_view name);

// `text` as a JSON string literal, quotes included.
BCPO_API std::string json_string(std::string_view text);

// `text` with every character other than letters, digits and . _ + - replaced by '-': a part of
// a file or folder name that cannot leave its folder or need quoting in a shell.
BCPO_API std::string file_name_safe(std::string text);

// `x` as a JSON number with `significant_digits` (printf's %g), or the shortest text that reads
// back as the same double when 0; null for NaN and infinities, which JSON cannot hold.
BCPO_API std::string json_number(double x, int significant_digits = 0);

}  // namespace bcpo
