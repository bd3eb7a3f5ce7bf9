#include "bcpo/tensorboard_log.hpp"

#include <unistd.h>

#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <sstream>

#include <fmt/core.h>

#include "bcpo/context.hpp"
#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"

namespace bcpo {

namespace fs = std::filesystem;

namespace {

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string host_name() {
  std::array<char, 256> name{};
  if (::gethostname(name.data(), name.size() - 1) != 0)
    return "localhost";
  return name.data();
}

bool starts_with(const std::string& text, const char* prefix) {
  return text.rfind(prefix, 0) == 0;
}

// A metrics.csv cell as a number; false for an empty (padded) cell or a non-finite value,
// which TensorBoard's charts cannot draw.
bool cell_value(const std::string& cell, double& value) {
  if (cell.empty())
    return false;
  const auto [end, error] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
  return error == std::errc() && end == cell.data() + cell.size() && std::isfinite(value);
}

void flatten(const ConfigNode& node, const std::string& path,
             std::vector<tensorboard::HParam>& out) {
  if (node.is_map()) {
    for (const auto& entry : node.entries())
      flatten(entry.value, path.empty() ? entry.key : path + "." + entry.key, out);
    return;
  }
  if (node.is_null())
    return;
  tensorboard::HParam h;
  h.name = path;
  if (node.is_sequence()) {
    h.text = to_yaml(node);
    while (!h.text.empty() && (h.text.back() == '\n' || h.text.back() == ' '))
      h.text.pop_back();
  } else if (!node.quoted() && (node.text() == "true" || node.text() == "false")) {
    h.kind = tensorboard::HParam::Kind::boolean;
    h.boolean = node.text() == "true";
  } else if (const auto number = node.quoted() ? std::nullopt : parse_number(node)) {
    h.kind = tensorboard::HParam::Kind::number;
    h.number = *number;
  } else {
    h.text = node.text();
  }
  out.push_back(std::move(h));
}

// The sessions that share every hyperparameter but the seed (and the thread count, which
// changes no result): FNV-1a of the config's other lines.
std::string session_group(const std::string& config_yaml) {
  std::uint64_t hash = 1469598103934665603ull;
  std::istringstream lines(config_yaml);
  for (std::string line; std::getline(lines, line);) {
    if (starts_with(line, "seed:") || starts_with(line, "  threads:"))
      continue;
    for (char c : line + "\n") {
      hash ^= static_cast<unsigned char>(c);
      hash *= 1099511628211ull;
    }
  }
  return fmt::format("config-{:016x}", hash);
}

std::string grid_table(const GridSummary& grid, const ContextSpace& space) {
  std::string table = "|";
  for (const auto& f : space.features())
    table += " " + f.name + " |";
  table += " in train range | mean return | std | episodes |\n|";
  for (std::size_t i = 0; i < space.features().size() + 4; ++i)
    table += " --- |";
  table += "\n";
  for (const GridResult& r : grid.points) {
    table += "|";
    for (double v : r.point.context.values)
      table += fmt::format(" {:.4g} |", v);
    table += fmt::format(" {} | {:.1f} | {:.1f} | {} |\n", r.point.in_train ? "yes" : "no",
                         r.mean(), r.stddev(), r.returns.size());
  }
  return table;
}

}  // namespace

std::string tensorboard_tag(const std::string& column, bool agent_metric) {
  if (agent_metric)
    return "agent/" + column;
  if (column == "step")
    return "";
  if (column == "episode" || column == "return" || column == "length")
    return "train/" + column;
  if (starts_with(column, "context_"))
    return "context/" + column.substr(8);
  if (column == "steps_per_second")
    return "perf/steps_per_second";
  if (column == "updates")
    return "agent/updates";
  if (column == "beta" || column == "window")
    return "bcpo/" + column;
  if (starts_with(column, "encoder_"))
    return "encoder_update/" + column.substr(8);
  return "encoder/" + column;
}

fs::path tensorboard_folder(const fs::path& run_dir) {
  return run_dir / "tb";
}

std::vector<tensorboard::HParam> config_hparams(const ConfigNode& resolved) {
  std::vector<tensorboard::HParam> out;
  flatten(resolved, "", out);
  return out;
}

TensorBoardLog::TensorBoardLog(fs::path run_dir, bool enabled, double flush_every_seconds,
                               std::function<void(const std::string&)> warn)
    : run_dir_(std::move(run_dir)),
      enabled_(enabled),
      flush_every_seconds_(flush_every_seconds),
      warn_(std::move(warn)) {}

TensorBoardLog::~TensorBoardLog() {
  if (!writer_)
    return;
  try {
    writer_->flush();
  } catch (const Error&) {
    // Nothing to tell at this point: the run's own outputs are written.
  }
}

void TensorBoardLog::fail(const std::string& what) {
  writer_.reset();
  enabled_ = false;
  if (warn_)
    warn_("TensorBoard log off for the rest of the run: " + what + " (training goes on)");
}

void TensorBoardLog::open(const fs::path& file) {
  try {
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
    if (ec)
      throw Error(file.parent_path().string() + ": cannot create: " + ec.message());
    writer_ = std::make_unique<tensorboard::EventFileWriter>(file);
  } catch (const Error& e) {
    fail(e.what());
  }
}

void TensorBoardLog::start(const ConfigNode& resolved) {
  if (!enabled_)
    return;
  // An --overwrite run's events are its own, not appended to the run it replaces.
  std::error_code ec;
  fs::remove_all(tensorboard_folder(run_dir_), ec);
  const double now = unix_now();
  open(tensorboard_folder(run_dir_) / tensorboard::event_file_name(now, host_name()));
  if (!writer_)
    return;
  try {
    writer_->session_start(config_hparams(resolved), session_group(to_yaml(resolved)), now);
  } catch (const Error& e) {
    fail(e.what());
  }
}

void TensorBoardLog::resume() {
  if (!enabled_)
    return;
  if (!checkpoint_file_.empty()) {
    const fs::path file = tensorboard_folder(run_dir_) / checkpoint_file_;
    std::error_code ec;
    if (fs::exists(file, ec)) {
      // Events after the checkpoint are written again by the resumed run: cut them off.
      fs::resize_file(file, checkpoint_bytes_, ec);
      if (ec) {
        fail(file.string() + ": cannot cut back to the checkpoint: " + ec.message());
        return;
      }
      open(file);
      return;
    }
  }
  open(tensorboard_folder(run_dir_) / tensorboard::event_file_name(unix_now(), host_name()));
}

void TensorBoardLog::scalar(const std::string& tag, std::int64_t step, double value) {
  if (!writer_ || tag.empty() || !std::isfinite(value))
    return;
  try {
    writer_->scalar(tag, step, static_cast<float>(value), unix_now());
  } catch (const Error& e) {
    fail(e.what());
  }
}

void TensorBoardLog::add_row(const MetricsHeader& header, const MetricsRow& row) {
  if (!writer_)
    return;
  if (!tags_ready_) {
    for (const char* c : {"step", "episode", "return", "length"})
      base_tags_.push_back(tensorboard_tag(c, false));
    for (const auto& f : header.context_features)
      base_tags_.push_back(tensorboard_tag("context_" + f, false));
    base_tags_.push_back(tensorboard_tag("steps_per_second", false));
    base_tags_.push_back(tensorboard_tag("updates", false));
    for (const auto& name : header.agent_metrics)
      agent_tags_.push_back(tensorboard_tag(name, true));
    for (const auto& name : header.encoder_columns)
      encoder_tags_.push_back(tensorboard_tag(name, false));
    tags_ready_ = true;
  }
  double step = 0;
  if (row.base.empty() || !cell_value(row.base[0], step))
    return;
  const auto s = static_cast<std::int64_t>(step);
  const auto write = [&](const std::vector<std::string>& tags,
                         const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < tags.size() && i < cells.size(); ++i) {
      double value = 0;
      if (cell_value(cells[i], value))
        scalar(tags[i], s, value);
    }
  };
  write(base_tags_, row.base);
  write(agent_tags_, row.agent);
  write(encoder_tags_, row.encoder);
}

void TensorBoardLog::add_evaluation(std::int64_t step, double mean_return) {
  scalar("eval/return", step, mean_return);
}

void TensorBoardLog::finish(std::int64_t step, double final_return, const GridSummary* grid,
                            const ContextSpace& space, const std::string& config_yaml) {
  scalar("eval/final_return", step, final_return);
  if (grid != nullptr && !grid->points.empty()) {
    scalar("eval/in_dist_return", step, grid->in_dist_return);
    scalar("eval/ood_return", step, grid->ood_return);
  }
  if (!writer_)
    return;
  try {
    const double now = unix_now();
    if (grid != nullptr && !grid->points.empty())
      writer_->text("eval/grid", step, grid_table(*grid, space), now);
    // Indented four spaces: a code block in the Text dashboard's markdown.
    std::string block;
    std::istringstream lines(config_yaml);
    for (std::string line; std::getline(lines, line);)
      block += "    " + line + "\n";
    writer_->text("config", step, block, now);
    writer_->session_end(true, now);
    writer_->flush();
  } catch (const Error& e) {
    fail(e.what());
  }
}

void TensorBoardLog::flush() {
  if (!writer_)
    return;
  try {
    writer_->flush();
  } catch (const Error& e) {
    fail(e.what());
  }
}

void TensorBoardLog::maybe_flush(double now) {
  if (writer_ && now - last_flush_ >= flush_every_seconds_) {
    last_flush_ = now;
    flush();
  }
}

void TensorBoardLog::save(nn::ArchiveWriter& out) {
  flush();
  out.add_bytes("tensorboard.file", writer_ ? writer_->file().filename().string() : "");
  out.add_integer("tensorboard.bytes", writer_ ? static_cast<std::int64_t>(writer_->bytes()) : 0);
}

void TensorBoardLog::load(const nn::ArchiveReader& in) {
  // A checkpoint from before train.tensorboard has neither record: the resumed run starts a file.
  checkpoint_file_ = in.has("tensorboard.file") ? in.bytes("tensorboard.file") : "";
  checkpoint_bytes_ = in.has("tensorboard.bytes")
                          ? static_cast<std::uintmax_t>(in.integer("tensorboard.bytes"))
                          : 0;
}

}  // namespace bcpo
