#include "bcpo/slurm.hpp"

#include <algorithm>
#include <sstream>

#include <fmt/format.h>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/io.hpp"

namespace bcpo::slurm {

namespace fs = std::filesystem;

namespace {

// A word for bash, in single quotes.
std::string shell_quote(const std::string& word) {
  std::string out = "'";
  for (char c : word)
    out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::string array_ranges(const std::vector<std::size_t>& ids) {
  std::string out;
  for (std::size_t i = 0; i < ids.size();) {
    std::size_t j = i;
    while (j + 1 < ids.size() && ids[j + 1] == ids[j] + 1)
      ++j;
    if (!out.empty())
      out += ",";
    out += j > i ? fmt::format("{}-{}", ids[i], ids[j]) : std::to_string(ids[i]);
    i = j + 1;
  }
  return out;
}

std::vector<ArrayChunk> split_arrays(const std::vector<std::size_t>& runs,
                                     std::size_t max_array_size, int max_parallel) {
  if (max_array_size == 0)
    throw Error("slurm: MaxArraySize must be at least 1");
  std::vector<ArrayChunk> chunks;
  for (std::size_t i = 0; i < runs.size();) {
    ArrayChunk chunk;
    chunk.offset = runs[i] / max_array_size * max_array_size;
    std::vector<std::size_t> ids;
    for (; i < runs.size() && runs[i] < chunk.offset + max_array_size; ++i)
      ids.push_back(runs[i] - chunk.offset);
    chunk.runs = ids.size();
    chunk.spec = array_ranges(ids);
    if (max_parallel > 0)
      chunk.spec += fmt::format("%{}", max_parallel);
    chunks.push_back(std::move(chunk));
  }
  return chunks;
}

std::string batch_script(const Grid& grid, const fs::path& program) {
  const SlurmOptions& o = grid.launcher.slurm;
  std::string s = "#!/bin/bash\n";
  s += fmt::format(
      "# Written by `bcpo grid` for the grid '{}' ({}).\n"
      "# One array task is one run of grid.json: sbatch --array=IDS grid.sbatch OFFSET runs\n"
      "# the runs OFFSET + IDS. At the time limit (or on `scancel --signal=TERM`) a run writes\n"
      "# its checkpoint and requeues itself; the requeued task resumes it.\n",
      grid.name, grid.file.string());
  s += fmt::format("#SBATCH --job-name=bcpo-{}\n", grid.name);
  s += "#SBATCH --open-mode=append\n#SBATCH --requeue\n";
  s += fmt::format("#SBATCH --signal=B:TERM@{}\n", o.signal_grace);
  s += fmt::format("#SBATCH --cpus-per-task={}\n", o.cpus_per_task);
  const auto line = [&](const char* option, const std::string& value) {
    if (!value.empty())
      s += fmt::format("#SBATCH --{}={}\n", option, value);
  };
  line("partition", o.partition);
  line("time", o.time);
  line("mem", o.mem);
  line("account", o.account);
  line("qos", o.qos);
  for (const auto& extra : o.sbatch)
    s += "#SBATCH " + extra + "\n";
  s += "set -eu\n";
  s += "index=$(( ${1:?the array offset} + SLURM_ARRAY_TASK_ID ))\n";
  // exec: the batch shell becomes the run, so a signal meant for the batch shell (B:) or for the
  // whole job (--full) reaches it once.
  s += fmt::format("exec {} grid run-task {} --index \"$index\" --scheduler slurm\n",
                   shell_quote(program.string()), shell_quote(grid.out.string()));
  return s;
}

fs::path slurm_dir(const Grid& grid) {
  return grid.out / "slurm";
}

std::vector<Submission> read_submissions(const fs::path& grid_out) {
  const fs::path file = grid_out / "slurm" / "jobs.json";
  const std::optional<std::string> text = read_text_file(file);
  std::vector<Submission> all;
  if (!text)
    return all;
  ConfigNode root;
  try {
    root = parse_yaml(*text, file.string());
  } catch (const std::exception& e) {
    throw Error(file.string() + ": unreadable (" + e.what() + ")");
  }
  const ConfigNode* jobs = root.find("jobs");
  if (jobs == nullptr || !jobs->is_sequence())
    throw Error(file.string() + ": no 'jobs' list (not written by bcpo grid)");
  for (const auto& j : jobs->items()) {
    const ConfigNode* id = j.find("job_id");
    const ConfigNode* offset = j.find("offset");
    const ConfigNode* spec = j.find("array");
    if (id == nullptr || offset == nullptr || spec == nullptr)
      throw Error(file.string() + ": a job without job_id, offset or array");
    Submission s;
    s.job_id = id->text();
    s.offset = static_cast<std::size_t>(parse_integer(*offset).value_or(0));
    s.spec = spec->text();
    all.push_back(std::move(s));
  }
  return all;
}

void write_submissions(const fs::path& grid_out, const std::vector<Submission>& all) {
  std::string text = "{\"jobs\": [";
  for (std::size_t i = 0; i < all.size(); ++i) {
    text += fmt::format("{}\n  {{\"job_id\": {}, \"offset\": {}, \"array\": {}}}", i ? "," : "",
                        json_string(all[i].job_id), all[i].offset, json_string(all[i].spec));
  }
  text += "\n]}\n";
  fs::create_directories(grid_out / "slurm");
  write_file_atomically(grid_out / "slurm" / "jobs.json", text);
}

std::vector<QueuedTask> parse_squeue(const std::string& text) {
  std::vector<QueuedTask> out;
  std::stringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::vector<std::string> fields;
    std::stringstream parts(line);
    for (std::string f; std::getline(parts, f, '|');)
      fields.push_back(f);
    if (fields.size() < 3 || fields[1].empty() ||
        !std::all_of(fields[1].begin(), fields[1].end(),
                     [](char c) { return c >= '0' && c <= '9'; }))
      continue;  // not an array task (%K is N/A), or a pending range squeue did not expand
    QueuedTask t;
    t.array_job = fields[0];
    t.task = static_cast<std::size_t>(std::stoull(fields[1]));
    t.state = fields[2];
    t.reason = fields.size() > 3 ? fields[3] : "";
    out.push_back(std::move(t));
  }
  return out;
}

std::map<std::size_t, QueuedTask> grid_tasks(const std::vector<Submission>& submissions,
                                             const std::vector<QueuedTask>& queue) {
  std::map<std::string, std::size_t> offsets;
  for (const auto& s : submissions)
    offsets[s.job_id] = s.offset;
  std::map<std::size_t, QueuedTask> runs;
  for (const auto& t : queue) {
    const auto it = offsets.find(t.array_job);
    if (it != offsets.end())
      runs[it->second + t.task] = t;
  }
  return runs;
}

std::size_t parse_max_array_size(const std::string& show_config) {
  std::stringstream lines(show_config);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("MaxArraySize", 0) != 0)
      continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      return 0;
    try {
      return static_cast<std::size_t>(std::stoull(line.substr(eq + 1)));
    } catch (const std::exception&) {
      return 0;
    }
  }
  return 0;
}

}  // namespace bcpo::slurm
