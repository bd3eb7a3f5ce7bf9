#pragma once
// Runs `bcpo` in the background and interrupts it, for the checkpoint/resume tests: start it,
// wait for a file it writes, signal it, wait for its exit; and compare two runs' outputs with
// the wall-clock column left out.
#include <catch2/catch.hpp>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "csv.hpp"
#include "run_command.hpp"

extern char** environ;

namespace bcpo::test {

// Starts `shell_command` with /bin/sh (output to `log`); returns its pid.
inline pid_t start_background(const std::string& shell_command, const std::filesystem::path& log) {
  const std::string command = "exec " + shell_command + " >'" + log.string() + "' 2>&1";
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  pid_t pid = -1;
  REQUIRE(::posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) == 0);
  return pid;
}

// The exit code (128 + signal when killed); `signaled` tells which.
inline int wait_exit(pid_t pid, bool* signaled = nullptr) {
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  if (signaled)
    *signaled = WIFSIGNALED(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Waits until `file` exists, or the process ended, or 60 s passed.
inline bool wait_for_file(const std::filesystem::path& file, pid_t pid) {
  for (int i = 0; i < 6000; ++i) {
    if (std::filesystem::exists(file))
      return true;
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid)
      return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// metrics.csv without the wall-clock column (steps_per_second).
inline std::string metrics_without_timing(const std::filesystem::path& path) {
  const auto rows = read_csv_rows(path);
  std::size_t timing = std::string::npos;
  if (!rows.empty()) {
    for (std::size_t i = 0; i < rows.front().size(); ++i) {
      if (rows.front()[i] == "steps_per_second")
        timing = i;
    }
  }
  std::string out;
  for (const auto& cells : rows) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i != timing)
        out += cells[i] + ",";
    }
    out += "\n";
  }
  return out;
}

}  // namespace bcpo::test
