// bcpo tb RUN|GRID...: what TensorBoard will show of runs (their tb/ event files, written with
// train.tensorboard), and the command that shows it.
#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bcpo/error.hpp"
#include "bcpo/tensorboard_events.hpp"
#include "bcpo/tensorboard_log.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

namespace fs = std::filesystem;

struct RunLog {
  std::string name;  // the run folder, relative to the folder given
  std::size_t files = 0, events = 0;
  std::int64_t last_step = 0;
  std::set<std::string> scalar_tags, text_tags;
  bool hparams = false, ended = false;
  std::string damage;  // a file read only up to a damaged or cut record
};

bool is_event_file(const fs::path& p) {
  return p.filename().string().rfind("events.out.tfevents.", 0) == 0;
}

RunLog read_run(const fs::path& tb_folder, const fs::path& root) {
  RunLog log;
  const fs::path run = tb_folder.parent_path();
  log.name = fs::relative(run, root).string();
  if (log.name.empty())
    log.name = ".";
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(tb_folder)) {
    if (entry.is_regular_file() && is_event_file(entry.path()))
      files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    const tensorboard::EventFile contents = tensorboard::read_event_file(file);
    ++log.files;
    if (!contents.stop.empty())
      log.damage = file.filename().string() + ": " + contents.stop;
    for (const auto& event : contents.events) {
      ++log.events;
      log.last_step = std::max(log.last_step, event.step);
      for (const auto& v : event.values) {
        if (v.has_scalar)
          log.scalar_tags.insert(v.tag);
        else if (v.plugin == "text")
          log.text_tags.insert(v.tag);
        else if (v.plugin == "hparams")
          (v.status >= 0 ? log.ended : log.hparams) = true;
      }
    }
  }
  return log;
}

// The tb/ folders at or below `root`.
std::vector<fs::path> find_logs(const fs::path& root) {
  std::vector<fs::path> folders;
  for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator();
       ++it) {
    if (it->is_directory() && it->path().filename() == "tb") {
      folders.push_back(it->path());
      it.disable_recursion_pending();  // a run's tb/ holds no runs
    }
  }
  std::sort(folders.begin(), folders.end());
  return folders;
}

std::string groups_of(const std::set<std::string>& tags) {
  std::map<std::string, int> groups;
  for (const auto& tag : tags)
    ++groups[tag.substr(0, tag.find('/'))];
  std::string out;
  for (const auto& [group, count] : groups)
    out += fmt::format("{}{}/ ({})", out.empty() ? "" : ", ", group, count);
  return out;
}

const RegisterCommand tb_command{
    "tb", "What TensorBoard shows of runs or grids (their tb/ logs), and the command to view them",
    [](CLI::App& app) -> Action {
      auto paths = std::make_shared<std::vector<std::string>>();
      app.add_option("PATH", *paths, "Run folders, grid folders, or folders holding them")
          ->required();
      return [=] {
        if (!tensorboard::available())
          throw Error(tensorboard::kBuildHint);
        for (const std::string& path : *paths) {
          if (!fs::is_directory(path))
            throw Error(path + ": not a folder (give a run folder or a grid folder)");
          const std::vector<fs::path> folders = find_logs(path);
          if (folders.empty()) {
            throw Error(path +
                        ": no TensorBoard log below it (runs write tb/ with train.tensorboard: "
                        "true, the default on a build with libprotobuf)");
          }
          std::vector<RunLog> runs;
          std::set<std::string> scalars, texts;
          for (const fs::path& folder : folders) {
            runs.push_back(read_run(folder, path));
            scalars.insert(runs.back().scalar_tags.begin(), runs.back().scalar_tags.end());
            texts.insert(runs.back().text_tags.begin(), runs.back().text_tags.end());
          }
          fmt::print("{}: {} run{} with a TensorBoard log\n", path, runs.size(),
                     runs.size() == 1 ? "" : "s");
          for (const RunLog& r : runs) {
            fmt::print("  {}/tb  {} events to step {}, {} scalar tags{}{}\n", r.name, r.events,
                       r.last_step, r.scalar_tags.size(), r.ended ? ", finished" : ", unfinished",
                       r.damage.empty() ? "" : " (read up to " + r.damage + ")");
          }
          fmt::print("Scalars: {}\n", groups_of(scalars));
          if (!texts.empty())
            fmt::print("Text: {}\n", fmt::format("{}", fmt::join(texts, ", ")));
          fmt::print(
              "HParams: a row per run (its config's scalars and final eval/ metrics), seeds of "
              "one config grouped\n");
          fmt::print("View:  tensorboard --logdir {}   (then http://localhost:6006)\n", path);
          fmt::print("W&B:   wandb sync {}   (docs/plots.md: MLflow and others)\n", path);
        }
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
