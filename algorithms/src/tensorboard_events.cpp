// The event files through libprotobuf (only built when it is found; tensorboard_unavailable.cpp
// stands in otherwise).
#include "bcpo/tensorboard_events.hpp"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <system_error>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/tfrecord.hpp"
#include "tensorboard_event.pb.h"
#include "tensorboard_hparams.pb.h"

namespace bcpo::tensorboard {

namespace fs = std::filesystem;
namespace pb = bcpo::tfevents;  // the generated messages

namespace {

constexpr const char* kFileVersion = "brain.Event:2";
constexpr const char* kHParamsPlugin = "hparams";
constexpr const char* kSessionStartTag = "_hparams_/session_start_info";
constexpr const char* kSessionEndTag = "_hparams_/session_end_info";

// The HParams plugin's records carry their message in the metadata; the value itself is an
// empty float vector, the smallest valid tensor.
void set_null_tensor(pb::TensorProto& tensor) {
  tensor.set_dtype(pb::DT_FLOAT);
  tensor.mutable_tensor_shape()->add_dim()->set_size(0);
}

// An HParams record: the plugin's message in the metadata of a value with `tag`.
pb::Event hparams_event(const char* tag, const pb::hparams::HParamsPluginData& data,
                        double wall_time) {
  pb::Event event;
  event.set_wall_time(wall_time);
  pb::Summary::Value* v = event.mutable_summary()->add_value();
  v->set_tag(tag);
  v->mutable_metadata()->mutable_plugin_data()->set_plugin_name(kHParamsPlugin);
  v->mutable_metadata()->mutable_plugin_data()->set_content(data.SerializeAsString());
  set_null_tensor(*v->mutable_tensor());
  return event;
}

std::string describe_errno(int error) {
  return std::error_code(error, std::generic_category()).message();
}

}  // namespace

bool available() {
  return true;
}

std::string event_file_name(double unix_time, const std::string& host) {
  return fmt::format("events.out.tfevents.{}.{}", static_cast<std::int64_t>(unix_time),
                     host.empty() ? "localhost" : host);
}

struct EventFileWriter::Impl {
  fs::path file;
  std::FILE* out = nullptr;
  std::uintmax_t bytes = 0;
  pb::Event scalar_event;  // one value whose tag and number change
  std::string serialized, framed;

  void write(const pb::Event& event) {
    serialized.resize(event.ByteSizeLong());
    event.SerializeWithCachedSizesToArray(reinterpret_cast<std::uint8_t*>(serialized.data()));
    framed.clear();
    tfrecord::append_record(framed, serialized);
    if (std::fwrite(framed.data(), 1, framed.size(), out) != framed.size())
      throw Error(file.string() + ": write failed: " + describe_errno(errno));
    bytes += framed.size();
  }
};

EventFileWriter::EventFileWriter(fs::path file) : impl_(std::make_unique<Impl>()) {
  impl_->file = std::move(file);
  impl_->out = std::fopen(impl_->file.c_str(), "ab");
  if (impl_->out == nullptr)
    throw Error(impl_->file.string() + ": cannot open for writing: " + describe_errno(errno));
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(impl_->file, ec);
  impl_->bytes = ec ? 0 : size;
  impl_->scalar_event.mutable_summary()->add_value()->set_simple_value(0);
  if (impl_->bytes == 0) {
    pb::Event version;
    version.set_wall_time(
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
    version.set_file_version(kFileVersion);
    impl_->write(version);
  }
}

EventFileWriter::~EventFileWriter() {
  if (impl_ && impl_->out)
    std::fclose(impl_->out);
}

void EventFileWriter::scalar(const std::string& tag, std::int64_t step, float value,
                             double wall_time) {
  pb::Event& event = impl_->scalar_event;
  event.set_wall_time(wall_time);
  event.set_step(step);
  pb::Summary::Value* v = event.mutable_summary()->mutable_value(0);
  v->set_tag(tag);
  v->set_simple_value(value);
  impl_->write(event);
}

void EventFileWriter::text(const std::string& tag, std::int64_t step, std::string_view markdown,
                           double wall_time) {
  pb::Event event;
  event.set_wall_time(wall_time);
  event.set_step(step);
  pb::Summary::Value* v = event.mutable_summary()->add_value();
  v->set_tag(tag);
  v->mutable_metadata()->mutable_plugin_data()->set_plugin_name("text");
  v->mutable_metadata()->set_data_class(pb::DATA_CLASS_TENSOR);
  pb::TensorProto* tensor = v->mutable_tensor();
  tensor->set_dtype(pb::DT_STRING);
  tensor->add_string_val(std::string(markdown));
  impl_->write(event);
}

void EventFileWriter::session_start(const std::vector<HParam>& hparams, const std::string& group,
                                    double wall_time) {
  pb::hparams::HParamsPluginData data;
  data.set_version(0);
  pb::hparams::SessionStartInfo* start = data.mutable_session_start_info();
  start->set_group_name(group);
  start->set_start_time_secs(wall_time);
  for (const HParam& h : hparams) {
    google::protobuf::Value& value = (*start->mutable_hparams())[h.name];
    switch (h.kind) {
      case HParam::Kind::number:
        value.set_number_value(h.number);
        break;
      case HParam::Kind::boolean:
        value.set_bool_value(h.boolean);
        break;
      case HParam::Kind::text:
        value.set_string_value(h.text);
        break;
    }
  }
  impl_->write(hparams_event(kSessionStartTag, data, wall_time));
}

void EventFileWriter::session_end(bool success, double wall_time) {
  pb::hparams::HParamsPluginData data;
  data.set_version(0);
  data.mutable_session_end_info()->set_status(success ? pb::hparams::STATUS_SUCCESS
                                                      : pb::hparams::STATUS_FAILURE);
  data.mutable_session_end_info()->set_end_time_secs(wall_time);
  impl_->write(hparams_event(kSessionEndTag, data, wall_time));
}

void EventFileWriter::flush() {
  if (std::fflush(impl_->out) != 0 || std::ferror(impl_->out))
    throw Error(impl_->file.string() + ": write failed: " + describe_errno(errno));
}

std::uintmax_t EventFileWriter::bytes() const {
  return impl_->bytes;
}

const fs::path& EventFileWriter::file() const {
  return impl_->file;
}

namespace {

std::string value_text(const google::protobuf::Value& value) {
  switch (value.kind_case()) {
    case google::protobuf::Value::kNumberValue:
      return fmt::format("{}", value.number_value());
    case google::protobuf::Value::kBoolValue:
      return value.bool_value() ? "true" : "false";
    case google::protobuf::Value::kStringValue:
      return value.string_value();
    default:
      return "";
  }
}

EventValue read_value(const pb::Summary::Value& v) {
  EventValue out;
  out.tag = v.tag();
  if (v.has_metadata())
    out.plugin = v.metadata().plugin_data().plugin_name();
  if (v.value_case() == pb::Summary::Value::kSimpleValue) {
    out.has_scalar = true;
    out.scalar = v.simple_value();
  } else if (v.value_case() == pb::Summary::Value::kTensor && v.tensor().dtype() == pb::DT_STRING &&
             v.tensor().string_val_size() > 0) {
    out.text = v.tensor().string_val(0);
  }
  if (out.plugin == kHParamsPlugin) {
    pb::hparams::HParamsPluginData data;
    if (data.ParseFromString(v.metadata().plugin_data().content())) {
      if (data.has_session_start_info()) {
        out.group = data.session_start_info().group_name();
        for (const auto& [name, value] : data.session_start_info().hparams())
          out.hparams[name] = value_text(value);
      }
      if (data.has_session_end_info())
        out.status = static_cast<int>(data.session_end_info().status());
    }
  }
  return out;
}

}  // namespace

EventFile read_event_file(const fs::path& file) {
  tfrecord::Records records = tfrecord::read_records(file);
  EventFile out;
  out.whole_bytes = records.whole_bytes;
  out.stop = records.stop;
  for (std::size_t i = 0; i < records.records.size(); ++i) {
    pb::Event event;
    if (!event.ParseFromString(records.records[i])) {
      out.stop = fmt::format("record {} is not an Event message", i + 1);
      break;
    }
    Event e;
    e.wall_time = event.wall_time();
    e.step = event.step();
    if (event.what_case() == pb::Event::kFileVersion)
      e.file_version = event.file_version();
    if (event.has_summary()) {
      for (const auto& v : event.summary().value())
        e.values.push_back(read_value(v));
    }
    out.events.push_back(std::move(e));
  }
  return out;
}

}  // namespace bcpo::tensorboard
