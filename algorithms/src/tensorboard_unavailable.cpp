// Built in place of tensorboard_events.cpp when libprotobuf is not found: the same interface,
// refusing with what to install (train.tensorboard: true is refused earlier, as a config error).
#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/tensorboard_events.hpp"

namespace bcpo::tensorboard {

bool available() {
  return false;
}

std::string event_file_name(double unix_time, const std::string& host) {
  return fmt::format("events.out.tfevents.{}.{}", static_cast<std::int64_t>(unix_time), host);
}

struct EventFileWriter::Impl {};

EventFileWriter::EventFileWriter(std::filesystem::path file) {
  throw Error(file.string() + ": " + kBuildHint);
}
EventFileWriter::~EventFileWriter() = default;
void EventFileWriter::scalar(const std::string&, std::int64_t, float, double) {}
void EventFileWriter::text(const std::string&, std::int64_t, std::string_view, double) {}
void EventFileWriter::session_start(const std::vector<HParam>&, const std::string&, double) {}
void EventFileWriter::session_end(bool, double) {}
void EventFileWriter::flush() {}
std::uintmax_t EventFileWriter::bytes() const {
  return 0;
}
const std::filesystem::path& EventFileWriter::file() const {
  static const std::filesystem::path none;
  return none;
}

EventFile read_event_file(const std::filesystem::path& file) {
  throw Error(file.string() + ": " + kBuildHint);
}

}  // namespace bcpo::tensorboard
