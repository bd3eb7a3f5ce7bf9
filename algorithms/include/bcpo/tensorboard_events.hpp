#pragma once
// TensorBoard event files (events.out.tfevents.<unix time>.<host>): TensorBoard's Event messages
// (algorithms/proto/tensorboard_event.proto) in TFRecord framing (tfrecord.hpp), written and read
// through Debian's libprotobuf. A build without protobuf has the same interface: available() is
// false there and a writer refuses to open, naming how to build with it.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace bcpo::tensorboard {

// Whether this build writes event files (libprotobuf-dev and protobuf-compiler were found).
bool available();
// What to do on a build where available() is false.
inline constexpr const char* kBuildHint =
    "this bcpo was built without TensorBoard support: install libprotobuf-dev and "
    "protobuf-compiler (scripts/install-deps.sh does) and rebuild (scripts/build.sh)";

// events.out.tfevents.<unix seconds>.<host>, the name TensorBoard looks for.
std::string event_file_name(double unix_time, const std::string& host);

// One hyperparameter of the HParams dashboard: a number, a boolean or a string.
struct HParam {
  enum class Kind { number, boolean, text };
  std::string name;
  Kind kind = Kind::text;
  double number = 0;
  bool boolean = false;
  std::string text;
};

class EventFileWriter {
 public:
  // Opens `file` for appending; a new or empty file starts with the file-version record. Throws
  // bcpo::Error naming the file when it cannot be opened (or on a build without protobuf).
  explicit EventFileWriter(std::filesystem::path file);
  ~EventFileWriter();
  EventFileWriter(const EventFileWriter&) = delete;
  EventFileWriter& operator=(const EventFileWriter&) = delete;

  // A point of the Scalars dashboard. Reuses one message and one buffer: no allocation once a
  // tag as long has been written.
  void scalar(const std::string& tag, std::int64_t step, float value, double wall_time);
  // Markdown for the Text dashboard.
  void text(const std::string& tag, std::int64_t step, std::string_view markdown, double wall_time);
  // The HParams dashboard's session: its hyperparameters at the start (`group`: the sessions
  // that share them, e.g. a grid cell's seeds), its status at the end.
  void session_start(const std::vector<HParam>& hparams, const std::string& group,
                     double wall_time);
  void session_end(bool success, double wall_time);

  // Writes what is buffered; throws bcpo::Error naming the file when the write fails (a full
  // disk).
  void flush();
  // The file's size with everything written so far (buffered or not).
  std::uintmax_t bytes() const;
  const std::filesystem::path& file() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// What an event file holds, as a reader sees it.
struct EventValue {
  std::string tag;
  std::string plugin;  // the summary's plugin ("text", "hparams"); empty for a plain scalar
  bool has_scalar = false;
  float scalar = 0;
  std::string text;                            // a string tensor's first element
  std::map<std::string, std::string> hparams;  // session start: each value as text
  std::string group;                           // session start: its group
  int status = -1;                             // session end: TensorBoard's Status number
};
struct Event {
  double wall_time = 0;
  std::int64_t step = 0;
  std::string file_version;  // the first record's
  std::vector<EventValue> values;
};
struct EventFile {
  std::vector<Event> events;
  std::uintmax_t whole_bytes = 0;  // the bytes of its whole records
  std::string stop;                // empty, or why reading stopped before the file's end
};
// Reads every whole record (both CRCs checked) up to the first damaged or cut one. Throws
// bcpo::Error naming the file when it cannot be opened (or on a build without protobuf).
EventFile read_event_file(const std::filesystem::path& file);

}  // namespace bcpo::tensorboard
