#include "bcpo/run_folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string_view>

#include <fmt/core.h>
#include <fmt/format.h>

#include "bcpo/error.hpp"

namespace bcpo {

namespace fs = std::filesystem;

fs::path prepare_run_dir(const ConfigNode& resolved, const std::optional<fs::path>& out,
                         bool overwrite) {
  fs::path dir;
  if (out) {
    dir = *out;
  } else {
    dir =
        fs::path("runs") / resolved.find("name")->text() / ("seed" + resolved.find("seed")->text());
  }
  std::error_code ec;
  if (!overwrite) {
    for (const char* file : {"metrics.csv", "config.yaml", "summary.json", "checkpoint.bcpo"}) {
      if (fs::exists(dir / file, ec)) {
        throw Error(fmt::format(
            "{}: already holds a run ({}); {}choose another --out or pass --overwrite",
            dir.string(), file,
            std::string(file) == "checkpoint.bcpo" && !fs::exists(dir / "summary.json", ec)
                ? fmt::format("continue it with `bcpo train --resume {}`, ", dir.string())
                : ""));
      }
    }
  }
  if (!overwrite && fs::is_directory(dir, ec)) {
    // A folder that holds other things than a run's files and logs (a config folder, the
    // working directory): the run's files would be mixed into it. A log the shell opened in
    // the folder before the run started (`> DIR/train.log`) is the run's.
    const auto a_runs_own = [](const std::string& name) {
      static const char* const kOwn[] = {"grid_run.json", ".bcpo.lock", "model", "snapshots",
                                         "log.txt"};
      for (const char* own : kOwn) {
        if (name == own)
          return true;
      }
      const auto ends_with = [&](std::string_view tail) {
        return name.size() > tail.size() &&
               name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
      };
      return name.rfind("eval", 0) == 0 || name.rfind("embedding", 0) == 0 || ends_with(".tmp") ||
             name.find(".tmp.") != std::string::npos || ends_with(".log") || ends_with(".out") ||
             ends_with(".err");
    };
    std::vector<std::string> foreign;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (!a_runs_own(name))
        foreign.push_back(name);
    }
    if (!foreign.empty()) {
      std::sort(foreign.begin(), foreign.end());
      const std::size_t shown = std::min<std::size_t>(foreign.size(), 3);
      throw Error(fmt::format(
          "{}: holds files that are not a run's ({}{}); train into a new or empty folder, or "
          "pass --overwrite to write the run beside them",
          dir.string(),
          fmt::join(foreign.begin(), foreign.begin() + static_cast<std::ptrdiff_t>(shown), ", "),
          foreign.size() > shown ? fmt::format(" and {} more", foreign.size() - shown) : ""));
    }
  }
  fs::create_directories(dir, ec);
  if (ec)
    throw Error(dir.string() + ": cannot create the run folder: " + ec.message());
  return dir;
}

RunDirLock::RunDirLock(const fs::path& dir) {
  const fs::path file = dir / ".bcpo.lock";
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw Error(file.string() + ": cannot open the run folder's lock: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    char holder[32] = {0};
    const ssize_t n = ::pread(fd_, holder, sizeof holder - 1, 0);
    ::close(fd_);
    fd_ = -1;
    std::string pid = n > 0 ? std::string(holder, static_cast<std::size_t>(n)) : "";
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' '))
      pid.pop_back();
    throw Error(
        fmt::format("{}: another bcpo{} is writing this run folder; wait for it to end, "
                    "or use another --out",
                    dir.string(), pid.empty() ? "" : " (pid " + pid + ")"));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
    // The pid is only for the message above: a lock without it still excludes.
  }
}

RunDirLock::~RunDirLock() {
  if (fd_ >= 0)
    ::close(fd_);  // releases the lock
}

}  // namespace bcpo
