#include "bcpo/metrics_log.hpp"

#include <cmath>
#include <fstream>

#include <fmt/core.h>

#include "bcpo/error.hpp"

namespace bcpo {

namespace fs = std::filesystem;

std::string format_metric(double v) {
  if (!std::isfinite(v))
    return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  return fmt::format("{:.6g}", v);
}

MetricsLog::MetricsLog(fs::path file) : file_(std::move(file)) {}

double MetricsLog::row_rate(double now, std::int64_t step) {
  const double interval = now - last_row_time_;
  const double rate = interval > 0 ? static_cast<double>(step - last_row_step_) / interval : 0.0;
  last_row_time_ = now;
  last_row_step_ = step;
  return rate;
}

void MetricsLog::add(MetricsRow row) {
  pending_.push_back(std::move(row));
}

void MetricsLog::flush(const MetricsHeader& header, bool header_ready) {
  if (!header_written_ && !header_ready)
    return;
  std::ofstream out(file_, header_written_ ? std::ios::app : std::ios::trunc);
  if (!header_written_) {
    out << "step,episode,return,length";
    for (const auto& name : header.context_features)
      out << ",context_" << name;
    out << ",steps_per_second,updates";
    for (const auto& name : header.agent_metrics)
      out << ',' << name;
    for (const auto& name : header.encoder_columns)
      out << ',' << name;
    out << '\n';
    header_written_ = true;
    header_encoder_columns_ = header.encoder_columns.size();
  }
  for (const auto& r : pending_) {
    bool first = true;
    const auto cell = [&](const std::string& v) {
      out << (first ? "" : ",") << v;
      first = false;
    };
    for (const auto& v : r.base)
      cell(v);
    // Rows from before the first update have no metrics: pad them.
    for (std::size_t i = 0; i < header.agent_metrics.size(); ++i)
      cell(i < r.agent.size() ? r.agent[i] : std::string());
    for (std::size_t i = 0; i < header_encoder_columns_; ++i)
      cell(i < r.encoder.size() ? r.encoder[i] : std::string());
    out << '\n';
    if (listener_)
      listener_(header, r);
  }
  pending_.clear();
  if (!out)
    throw Error(file_.string() + ": write failed");
}

void MetricsLog::truncate_to_checkpoint() const {
  // Rows written after the checkpoint are replayed by the resumed run: cut them off. A checkpoint
  // taken before the first row (the header waits for the first update's metrics) may find no
  // file, and there is nothing to cut.
  std::error_code ec;
  if (checkpoint_bytes_ > 0 || fs::exists(file_, ec))
    fs::resize_file(file_, checkpoint_bytes_, ec);
  if (ec)
    throw Error(file_.string() + ": cannot truncate: " + ec.message());
}

namespace {

// Rows still waiting for their header (a stop during the warm-up): cells joined by \x1f, the
// row's three parts by \x1e, rows by newlines.
std::string pack_rows(const std::vector<MetricsRow>& rows) {
  std::string out;
  for (const MetricsRow& row : rows) {
    for (const auto* part : {&row.base, &row.agent, &row.encoder}) {
      for (std::size_t i = 0; i < part->size(); ++i)
        out += (i ? "\x1f" : "") + (*part)[i];
      out += '\x1e';
    }
    out += '\n';
  }
  return out;
}

std::vector<std::string> split_on(const std::string& text, char separator) {
  std::vector<std::string> out;
  std::string item;
  for (char c : text) {
    if (c == separator) {
      out.push_back(item);
      item.clear();
    } else {
      item += c;
    }
  }
  if (!item.empty())
    out.push_back(item);
  return out;
}

}  // namespace

void MetricsLog::save(nn::ArchiveWriter& out) const {
  out.add_integer("header_written", header_written_ ? 1 : 0);
  out.add_integer("header_encoder_columns", static_cast<std::int64_t>(header_encoder_columns_));
  out.add_integer("last_row_step", last_row_step_);
  out.add_number("last_row_time", last_row_time_);
  out.add_bytes("pending_rows", pack_rows(pending_));
  std::error_code ec;
  const auto bytes = fs::file_size(file_, ec);
  out.add_integer("metrics_bytes", ec ? 0 : static_cast<std::int64_t>(bytes));
}

void MetricsLog::load(const nn::ArchiveReader& in) {
  header_written_ = in.integer("header_written") != 0;
  header_encoder_columns_ = static_cast<std::size_t>(in.integer("header_encoder_columns"));
  last_row_step_ = in.integer("last_row_step");
  last_row_time_ = in.number("last_row_time");
  pending_.clear();
  for (const std::string& line : split_on(in.bytes("pending_rows"), '\n')) {
    const std::vector<std::string> parts = split_on(line, '\x1e');
    MetricsRow row;
    std::vector<std::string>* targets[] = {&row.base, &row.agent, &row.encoder};
    for (std::size_t p = 0; p < parts.size() && p < 3; ++p)
      *targets[p] = split_on(parts[p], '\x1f');
    pending_.push_back(std::move(row));
  }
  checkpoint_bytes_ = static_cast<std::uintmax_t>(in.integer("metrics_bytes"));
}

}  // namespace bcpo
