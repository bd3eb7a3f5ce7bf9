#pragma once
// Runs another program: to the end, collecting what it prints (the slurm launcher's sbatch,
// squeue, scontrol and scancel calls), or in the background (the local launcher's workers).
#include <sys/types.h>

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

// Starts `program` (a path, not looked up) with `argv` (argv[0] its name) in the background,
// stdin, stdout and stderr on /dev/null; with `own_process_group`, in a process group of its
// own (a Ctrl-C at the terminal then reaches only the caller). Returns its pid, for waitpid;
// throws Error naming `what` when it cannot start.
pid_t start_process(const std::filesystem::path& program, const std::vector<std::string>& argv,
                    bool own_process_group, const std::string& what);

// The running program's own path (/proc/self/exe), to start `bcpo` subcommands as processes.
std::filesystem::path this_program();

}  // namespace bcpo
