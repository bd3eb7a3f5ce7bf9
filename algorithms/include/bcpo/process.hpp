#pragma once
// Runs another program and collects what it prints (the slurm launcher's sbatch, squeue,
// scontrol and scancel calls).
#include <filesystem>
#include <string>
#include <vector>

namespace bcpo {

struct ProcessResult {
  int exit_code = 0;   // 128 + signal when it was killed; 127 when it could not be started
  std::string output;  // stdout
  std::string errors;  // stderr
  bool started = true;
};

// Looks `argv[0]` up in PATH; stdin is /dev/null.
ProcessResult run_process(const std::vector<std::string>& argv);

// The running program's own path (/proc/self/exe), to start `bcpo` subcommands as processes.
std::filesystem::path this_program();

}  // namespace bcpo
