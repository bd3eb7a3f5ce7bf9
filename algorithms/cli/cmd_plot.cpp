// bcpo plot RUN_DIR... [--out DIR] (or --groups FILE): PNG figures from run folders (learning
// curves, OOD return vs context, the embedding of z, the I(C;Z) estimate against the Fano bound),
// drawn by scripts/bcpo_plot.py with Debian's python3-matplotlib. This command finds the script and
// a python3 that imports matplotlib, runs it with the arguments and returns its exit status.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "command.hpp"

extern char** environ;

#ifndef BCPO_SOURCE_DIR
#define BCPO_SOURCE_DIR ""
#endif
#ifndef BCPO_INSTALL_BINDIR
#define BCPO_INSTALL_BINDIR "bin"
#endif
#ifndef BCPO_INSTALL_DATADIR
#define BCPO_INSTALL_DATADIR "share"
#endif

namespace bcpo::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kInstallMessage =
    "bcpo plot needs python3 with matplotlib: sudo apt-get install python3-matplotlib";
constexpr int kMissingDependency = 3;  // the script's own code for a missing matplotlib

// Runs args (args[0] looked up in PATH) without a shell, so paths with spaces pass unchanged.
// Returns the exit status (128 + signal when killed), or nullopt when it cannot start.
std::optional<int> spawn_and_wait(const std::vector<std::string>& args, bool quiet) {
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const auto& arg : args)
    argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (quiet) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  std::fflush(nullptr);
  std::cout.flush();
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0)
    return std::nullopt;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR)
      return std::nullopt;
  }
  if (WIFEXITED(status))
    return WEXITSTATUS(status);
  if (WIFSIGNALED(status))
    return 128 + WTERMSIG(status);
  return std::nullopt;
}

// BCPO_PYTHON when set; else the first of python3 on PATH and Debian's /usr/bin/python3 (where
// apt installs python3-matplotlib, even when PATH leads to another python3 first) that imports
// matplotlib.
std::optional<std::string> find_python() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("BCPO_PYTHON"); env != nullptr && *env != '\0') {
    candidates.emplace_back(env);
  } else {
    candidates = {"python3", "/usr/bin/python3"};
  }
  for (const auto& python : candidates) {
    const auto rc = spawn_and_wait({python, "-c", "import matplotlib"}, true);
    if (rc && *rc == 0)
      return python;
  }
  return std::nullopt;
}

fs::path exe_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

// BCPO_PLOT_SCRIPT; else the installed copy (<prefix>/<datadir>/bcpo/, the prefix found from
// this program's <prefix>/<bindir>); else the source tree this program was built from.
fs::path find_script() {
  if (const char* env = std::getenv("BCPO_PLOT_SCRIPT"); env != nullptr && *env != '\0') {
    if (!fs::is_regular_file(env))
      throw Error(fmt::format("BCPO_PLOT_SCRIPT={}: no such file", env));
    return env;
  }
  std::vector<fs::path> candidates;
  if (const fs::path dir = exe_dir(); !dir.empty()) {
    fs::path prefix = dir;
    const fs::path bindir(BCPO_INSTALL_BINDIR);
    if (bindir.is_relative()) {
      for (auto it = bindir.begin(); it != bindir.end(); ++it)
        prefix = prefix.parent_path();
    } else {
      prefix = dir.parent_path();
    }
    const fs::path datadir(BCPO_INSTALL_DATADIR);
    candidates.push_back((datadir.is_absolute() ? datadir : prefix / datadir) / "bcpo" /
                         "bcpo_plot.py");
  }
  if (const fs::path source(BCPO_SOURCE_DIR); !source.empty())
    candidates.push_back(source / "scripts" / "bcpo_plot.py");
  std::string tried;
  for (const auto& path : candidates) {
    if (fs::is_regular_file(path))
      return path;
    tried += (tried.empty() ? "" : ", ") + path.string();
  }
  throw Error("cannot find bcpo_plot.py (looked in " + tried +
              "); set BCPO_PLOT_SCRIPT to its path");
}

const RegisterCommand command{
    "plot",
    "Write PNG figures from run folders: learning curves, OOD return vs context, the embedding "
    "of z, I(C;Z) vs the Fano bound",
    [](CLI::App& app) -> Action {
      auto runs = std::make_shared<std::vector<std::string>>();
      auto out = std::make_shared<std::string>();
      auto groups = std::make_shared<std::string>();
      auto* runs_option = app.add_option(
          "runs", *runs, "Run folders (or folders whose subfolders are run folders, one per seed)");
      app.add_option("--out", *out, "Output folder (default ./plots)");
      app.add_option("--groups", *groups,
                     "JSON file of labelled groups of run folders (what bcpo report writes), "
                     "instead of run folders grouped by config name")
          ->excludes(runs_option);
      return [=]() -> int {
        const fs::path script = find_script();
        const std::optional<std::string> python = find_python();
        if (!python) {
          fmt::print(stderr, "{}\n", kInstallMessage);
          return kMissingDependency;
        }
        // Checked here, where the message can name the option (the script would raise).
        std::error_code ec;  // an unreadable --out is left to the script's own message
        if (!out->empty() && fs::exists(*out, ec) && !fs::is_directory(*out, ec))
          throw Error("--out " + *out + ": exists and is not a folder; give a folder");
        if (!groups->empty()) {
          if (const auto why = not_a_regular_file(*groups))
            throw Error("--groups " + *groups + ": cannot read: " + *why);
        }
        std::vector<std::string> args = {*python, script.string()};
        if (!out->empty()) {
          args.emplace_back("--out");
          args.push_back(*out);
        }
        if (!groups->empty()) {
          args.emplace_back("--groups");
          args.push_back(*groups);
        } else if (runs->empty()) {
          throw Error("bcpo plot: give run folders, or --groups FILE");
        }
        args.emplace_back("--");  // run folders that start with '-' stay folders
        args.insert(args.end(), runs->begin(), runs->end());
        const auto rc = spawn_and_wait(args, false);
        if (!rc)
          throw Error("cannot run " + *python + " " + script.string());
        return *rc;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
