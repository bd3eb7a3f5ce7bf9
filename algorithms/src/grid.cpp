#include "bcpo/grid.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/report.hpp"

namespace bcpo {

namespace fs = std::filesystem;

namespace {

ConfigSchema grid_schema() {
  ConfigSchema s;
  s.string("name", "", "the grid's name (default output folder runs/grids/<name>)").make_required();
  s.optional("out", ParamType::string, "output folder (default runs/grids/<name>)");
  s.strings("configs", {}, "base configs, relative to the grid file")
      .make_required()
      .items(1, 1000);
  s.optional("axes", ParamType::mapping, "dotted key -> list of values (cartesian product)");
  s.optional("zip", ParamType::mapping, "group -> {dotted key -> list}: lists that vary together");
  s.integers("seeds", {0}, "the seeds of every cell").items(1, 100000);
  s.optional("overrides", ParamType::mapping, "dotted key -> value, for every run");
  s.integer("max_retries", 0, "times a failed run is retried").at_least(0).at_most(100);
  s.optional("launcher", ParamType::mapping, "{name: local, jobs: N} or {name: slurm, ...}");
  return s;
}

// A value as an override's right-hand side (YAML flow style).
std::string flow(const ConfigNode& n) {
  switch (n.kind()) {
    case ConfigNode::Kind::null:
      return "null";
    case ConfigNode::Kind::scalar: {
      if (!n.quoted())
        return n.text();
      std::string out = "'";
      for (char c : n.text())
        out += c == '\'' ? std::string("''") : std::string(1, c);
      return out + "'";
    }
    case ConfigNode::Kind::sequence: {
      std::string out = "[";
      for (std::size_t i = 0; i < n.items().size(); ++i)
        out += (i ? ", " : "") + flow(n.items()[i]);
      return out + "]";
    }
    case ConfigNode::Kind::map: {
      std::string out = "{";
      for (std::size_t i = 0; i < n.entries().size(); ++i)
        out += (i ? ", " : "") + n.entries()[i].key + ": " + flow(n.entries()[i].value);
      return out + "}";
    }
  }
  return "null";
}

// A value for a folder name: scalars as they are, lists joined by 'x', maps as k-v; characters
// outside [A-Za-z0-9._+-] become '-'.
std::string value_slug(const ConfigNode& n) {
  std::string raw;
  if (n.is_scalar()) {
    raw = n.text();
  } else if (n.is_sequence()) {
    for (std::size_t i = 0; i < n.items().size(); ++i)
      raw += (i ? "x" : "") + value_slug(n.items()[i]);
  } else if (n.is_map()) {
    for (std::size_t i = 0; i < n.entries().size(); ++i)
      raw += (i ? "_" : "") + n.entries()[i].key + "-" + value_slug(n.entries()[i].value);
  } else {
    raw = "null";
  }
  return raw.empty() ? "empty" : file_name_safe(raw);
}

struct Axis {
  std::vector<std::string> keys;                // one, or a zip group's members
  std::vector<std::vector<ConfigNode>> values;  // per key, the list
  std::string zip_name;                         // a zip group's name; "" for an axis
  std::vector<std::string> row_labels;          // a zip group's row names (labels, or values)
  std::size_t size() const { return values.front().size(); }
};

const std::vector<ConfigNode>& list_at(const ConfigNode& value, const std::string& key) {
  if (!value.is_sequence() || value.items().empty()) {
    throw ConfigError(value.location().str() + ": key '" + key +
                      "': expected a non-empty list of values, got " + value.describe());
  }
  return value.items();
}

std::string short_key(const std::string& key) {
  const auto dot = key.rfind('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

ConfigSchema local_launcher_schema() {
  ConfigSchema s;
  s.integer("jobs", 0, "parallel runs (0: the number of cores)").at_least(0).at_most(4096);
  return s;
}

ConfigSchema slurm_launcher_schema() {
  ConfigSchema s;
  s.integer("max_parallel", 0, "tasks of an array running at once (%N; 0: no limit)")
      .at_least(0)
      .at_most(1000000);
  s.string("partition", "", "sbatch --partition (\"\": the cluster's default)");
  s.string("time", "", "sbatch --time per run, e.g. 04:00:00 or 1-12:00:00");
  s.integer("cpus_per_task", 1, "sbatch --cpus-per-task").at_least(1).at_most(4096);
  s.string("mem", "", "sbatch --mem per run, e.g. 4G");
  s.string("account", "", "sbatch --account");
  s.string("qos", "", "sbatch --qos");
  s.integer("signal_grace", 120,
            "seconds before the time limit at which a run is told to checkpoint (SIGTERM)")
      .at_least(1)
      .at_most(86400);
  s.integer("max_array_size", 0, "task ids per array (0: the cluster's MaxArraySize)")
      .at_least(0)
      .at_most(100000000);
  s.strings("sbatch", {}, "extra #SBATCH options, e.g. [--constraint=avx512]");
  s.string("program", "", "the bcpo the tasks run (default: this one)");
  return s;
}

// Slurm's --time formats: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S.
// Seconds of a Slurm time that slurm_time_ok accepted (not UNLIMITED).
long long slurm_time_seconds(const std::string& t) {
  long long days = 0;
  std::string rest = t;
  const auto dash = t.find('-');
  if (dash != std::string::npos) {
    days = std::stoll(t.substr(0, dash));
    rest = t.substr(dash + 1);
  }
  std::vector<long long> parts;
  std::stringstream ss(rest);
  for (std::string p; std::getline(ss, p, ':');)
    parts.push_back(std::stoll(p));
  long long s = 0;
  if (dash != std::string::npos) {  // D-H, D-H:M, D-H:M:S
    const long long h = parts.size() > 0 ? parts[0] : 0, m = parts.size() > 1 ? parts[1] : 0,
                    sec = parts.size() > 2 ? parts[2] : 0;
    s = ((days * 24 + h) * 60 + m) * 60 + sec;
  } else if (parts.size() == 1) {  // M
    s = parts[0] * 60;
  } else if (parts.size() == 2) {  // M:S
    s = parts[0] * 60 + parts[1];
  } else if (parts.size() == 3) {  // H:M:S
    s = (parts[0] * 60 + parts[1]) * 60 + parts[2];
  }
  return s;
}

bool slurm_time_ok(const std::string& t) {
  std::size_t i = 0;
  const auto digits = [&] {
    const std::size_t start = i;
    while (i < t.size() && t[i] >= '0' && t[i] <= '9')
      ++i;
    return i > start && i - start <= 9;  // and within range of stoll
  };
  if (t == "UNLIMITED" || t == "INFINITE")
    return true;
  if (!digits())
    return false;
  int fields = 1;
  const bool days = i < t.size() && t[i] == '-';
  if (days) {
    ++i;
    if (!digits())
      return false;
  }
  while (i < t.size() && t[i] == ':') {
    ++i;
    if (!digits())
      return false;
    ++fields;
  }
  return i == t.size() && fields <= 3;
}

bool slurm_mem_ok(const std::string& m) {
  std::size_t i = 0;
  while (i < m.size() && m[i] >= '0' && m[i] <= '9')
    ++i;
  if (i == 0)
    return false;
  return i == m.size() ||
         (i + 1 == m.size() && std::string("KMGTkmgt").find(m[i]) != std::string::npos);
}

bool has_space_or_control(const std::string& s) {
  return std::any_of(s.begin(), s.end(), [](unsigned char c) {
    return c <= ' ' || c == 0x7f || c == '\'' || c == '"' || c == '\\';
  });
}

GridLauncher read_launcher(ConfigNode& section) {
  if (!section.is_map()) {
    throw ConfigError(section.location().str() + ": key 'launcher': expected a map, got " +
                      section.describe());
  }
  GridLauncher launcher;
  const ConfigNode* name = section.find("name");
  launcher.name = name != nullptr ? name->text() : "local";
  if (launcher.name != "local" && launcher.name != "slurm") {
    throw ConfigError((name ? name->location() : section.location()).str() +
                      ": key 'launcher.name': unknown launcher '" + launcher.name +
                      "'; expected local or slurm");
  }
  if (launcher.name == "local") {
    validate_section(section, "launcher", local_launcher_schema(), "the local launcher", {"name"});
    launcher.jobs = static_cast<int>(ConfigSection(section, "launcher").integer("jobs"));
    return launcher;
  }
  validate_section(section, "launcher", slurm_launcher_schema(), "the slurm launcher", {"name"});
  const ConfigSection c(section, "launcher");
  SlurmOptions& o = launcher.slurm;
  o.max_parallel = c.count("max_parallel");
  o.partition = c.string("partition");
  o.time = c.string("time");
  o.cpus_per_task = c.count("cpus_per_task");
  o.mem = c.string("mem");
  o.account = c.string("account");
  o.qos = c.string("qos");
  o.signal_grace = c.count("signal_grace");
  o.max_array_size = c.count("max_array_size");
  o.sbatch = c.strings("sbatch");
  o.program = c.string("program");
  // The values go into a batch script: nothing that could end a line or a word there.
  for (const char* key : {"partition", "time", "mem", "account", "qos"}) {
    if (has_space_or_control(c.string(key)))
      c.fail(key, "expected one word without spaces or quotes, got '" + c.string(key) + "'");
  }
  if (!o.time.empty() && !slurm_time_ok(o.time)) {
    c.fail("time", "expected a Slurm time (minutes, H:M:S, D-H:M:S), got '" + o.time + "'");
  }
  if (!o.time.empty() && o.time != "UNLIMITED" && o.time != "INFINITE" &&
      o.signal_grace >= slurm_time_seconds(o.time)) {
    c.fail("signal_grace", fmt::format("{} s is not shorter than the time limit '{}': a run "
                                       "would be told to stop as it starts",
                                       o.signal_grace, o.time));
  }
  if (!o.mem.empty() && !slurm_mem_ok(o.mem))
    c.fail("mem", "expected a size such as 4096 or 4G, got '" + o.mem + "'");
  for (const std::string& line : o.sbatch) {
    if (line.empty() || line[0] != '-' || line.find_first_of("\n\r") != std::string::npos) {
      c.fail("sbatch",
             "each item is one sbatch option starting with '-' (e.g. --exclusive), got '" + line +
                 "'");
    }
  }
  if (!o.program.empty() && (o.program.find_first_of("\n\r'") != std::string::npos ||
                             !fs::path(o.program).is_absolute())) {
    c.fail("program", "expected an absolute path to bcpo, got '" + o.program + "'");
  }
  return launcher;
}
}  // namespace

std::string config_fingerprint(const std::string& config_without_seed, std::int64_t seed) {
  return fmt::format("{:016x}", fnv1a(config_without_seed + "\nseed: " + std::to_string(seed)));
}

std::vector<std::string> GridRun::train_overrides() const {
  std::vector<std::string> all = overrides;
  all.push_back("seed=" + std::to_string(seed));
  return all;
}

namespace {

void apply_launcher_overrides(ConfigNode& root, const std::vector<std::string>& overrides) {
  constexpr std::string_view kPrefix = "launcher.";
  for (const std::string& o : overrides) {
    if (o.rfind(kPrefix, 0) != 0 || o.find('=') == std::string::npos) {
      throw ConfigError(fmt::format(
          "bcpo grid: override '{}': only launcher.KEY=VALUE may be given on the command line "
          "(what the runs train with belongs in the grid file, so that the file says what ran)",
          o));
    }
  }
  const ConfigNode* section = root.find("launcher");
  const ConfigNode* name = section != nullptr ? section->find("name") : nullptr;
  const std::string file_name = name != nullptr ? name->text() : "local";
  for (const std::string& o : overrides) {
    const std::string key = o.substr(0, o.find('='));
    const std::string value = o.substr(o.find('=') + 1);
    // Another launcher: the file's launcher keys (of the other kind) do not carry over.
    if (key == "launcher.name" && value != file_name) {
      apply_override(root, "launcher={name: " + value + "}");
      break;
    }
  }
  for (const std::string& o : overrides)
    apply_override(root, o);
}

}  // namespace

Grid load_grid(const fs::path& file, const std::vector<std::string>& launcher_overrides) {
  std::error_code ec;
  const std::optional<std::string> text = read_text_file(file);
  if (!text)
    throw ConfigError(file.string() + ": grid file not found (or not a readable file)");
  ConfigNode root = parse_yaml(*text, file.string());
  apply_launcher_overrides(root, launcher_overrides);
  validate_section(root, "", grid_schema(), "grid file");
  const ConfigSection cfg(root, "");
  Grid grid;
  grid.file = fs::absolute(file);
  grid.name = cfg.string("name");
  if (!is_plain_name(grid.name)) {
    cfg.fail("name", "'" + grid.name +
                         "' is not a plain grid name (letters, digits, '_', '-', '.', '+'; not "
                         "starting with '.'): grids go to runs/grids/<name>/ unless 'out:' says");
  }
  if (cfg.has("out") && cfg.string("out").empty())
    cfg.fail("out", "an empty folder name; give a folder, or leave 'out' out");
  grid.max_retries = cfg.count("max_retries");
  grid.out = fs::absolute(cfg.has("out") ? fs::path(cfg.string("out"))
                                         : fs::path("runs") / "grids" / grid.name);

  if (ConfigNode* launcher = root.find("launcher"))
    grid.launcher = read_launcher(*launcher);

  std::vector<Axis> axes;
  std::set<std::string> varied;
  const auto claim = [&](const std::string& key, const Location& where) {
    if (key == "seed") {
      throw ConfigError(where.str() + ": key 'seed': seeds are given by 'seeds:', not an axis");
    }
    if (!varied.insert(key).second) {
      throw ConfigError(where.str() + ": key '" + key + "' is varied (or set) twice in the grid");
    }
  };
  if (const ConfigNode* section = root.find("axes")) {
    for (const auto& e : section->entries()) {
      claim(e.key, e.key_location);
      Axis axis;
      axis.keys = {e.key};
      axis.values = {list_at(e.value, "axes." + e.key)};
      axes.push_back(std::move(axis));
    }
  }
  if (const ConfigNode* section = root.find("zip")) {
    for (const auto& group : section->entries()) {
      if (!group.value.is_map() || group.value.entries().empty()) {
        throw ConfigError(group.value.location().str() + ": key 'zip." + group.key +
                          "': expected a map of dotted keys to lists, got " +
                          group.value.describe());
      }
      Axis axis;
      axis.zip_name = group.key;
      const ConfigNode* labels = nullptr;
      for (const auto& e : group.value.entries()) {
        if (e.key == "labels") {  // the rows' names for reports, not a config key
          labels = &e.value;
          continue;
        }
        claim(e.key, e.key_location);
        axis.keys.push_back(e.key);
        axis.values.push_back(list_at(e.value, "zip." + group.key + "." + e.key));
        if (axis.values.back().size() != axis.values.front().size()) {
          throw ConfigError(e.value.location().str() + ": key 'zip." + group.key + "." + e.key +
                            "': " + std::to_string(axis.values.back().size()) + " values, but '" +
                            axis.keys.front() + "' has " +
                            std::to_string(axis.values.front().size()) +
                            " (a zip group's lists vary together)");
        }
      }
      if (axis.keys.empty()) {
        throw ConfigError(group.value.location().str() + ": key 'zip." + group.key +
                          "': no dotted keys besides 'labels'");
      }
      for (std::size_t row = 0; row < axis.size(); ++row) {
        std::string values;
        for (const auto& list : axis.values)
          values += (values.empty() ? "" : "/") + flow(list[row]);
        axis.row_labels.push_back(values);
      }
      if (labels != nullptr) {
        const auto& names = list_at(*labels, "zip." + group.key + ".labels");
        if (names.size() != axis.size()) {
          throw ConfigError(labels->location().str() + ": key 'zip." + group.key +
                            ".labels': " + std::to_string(names.size()) + " labels for " +
                            std::to_string(axis.size()) + " rows");
        }
        std::set<std::string> seen;
        for (std::size_t row = 0; row < names.size(); ++row) {
          if (!names[row].is_scalar() || names[row].text().empty()) {
            throw ConfigError(names[row].location().str() + ": key 'zip." + group.key +
                              ".labels': expected a non-empty name, got " + names[row].describe());
          }
          if (!seen.insert(names[row].text()).second) {
            throw ConfigError(names[row].location().str() + ": key 'zip." + group.key +
                              ".labels': '" + names[row].text() + "' names two rows");
          }
          axis.row_labels[row] = names[row].text();
        }
      }
      grid.zip_names.push_back(group.key);
      axes.push_back(std::move(axis));
    }
  }
  std::vector<std::string> common;
  if (const ConfigNode* section = root.find("overrides")) {
    for (const auto& e : section->entries()) {
      claim(e.key, e.key_location);
      common.push_back(e.key + "=" + flow(e.value));
    }
  }
  for (const auto& a : axes)
    grid.axis_keys.insert(grid.axis_keys.end(), a.keys.begin(), a.keys.end());
  // A short name per varied key; the whole key where two would share a last part.
  std::map<std::string, int> short_count;
  for (const auto& k : grid.axis_keys)
    ++short_count[short_key(k)];
  const auto label = [&](const std::string& k) {
    return short_count[short_key(k)] > 1 ? k : short_key(k);
  };

  const fs::path base = grid.file.parent_path();
  std::vector<fs::path> configs;
  const ConfigNode& listed = *root.find("configs");
  for (const auto& item : listed.items()) {
    fs::path p = fs::path(item.text());
    if (p.is_relative())
      p = base / p;
    if (!fs::is_regular_file(p, ec)) {
      throw ConfigError(item.location().str() +
                        ": key 'configs': config file not found: " + p.lexically_normal().string());
    }
    configs.push_back(p.lexically_normal());
  }
  const std::vector<std::int64_t> seeds = cfg.integers("seeds");
  std::size_t cells_per_config = 1;
  for (const auto& a : axes)
    cells_per_config *= a.size();
  constexpr std::size_t kMaxRuns = 10'000'000;
  if (configs.size() * cells_per_config * seeds.size() > kMaxRuns) {
    throw ConfigError(grid.file.string() + ": the grid expands to more than " +
                      std::to_string(kMaxRuns) + " runs");
  }
  std::map<fs::path, std::size_t> folders;
  for (const fs::path& config : configs) {
    for (std::size_t cell = 0; cell < cells_per_config; ++cell) {
      std::vector<std::string> overrides;
      std::string slug = config.stem().string();
      std::size_t rest = cell;
      // The last axis varies fastest.
      std::vector<std::size_t> picks(axes.size());
      for (std::size_t a = axes.size(); a-- > 0;) {
        picks[a] = rest % axes[a].size();
        rest /= axes[a].size();
      }
      std::vector<std::pair<std::string, std::string>> zip_rows;
      for (std::size_t a = 0; a < axes.size(); ++a) {
        if (!axes[a].zip_name.empty())
          zip_rows.emplace_back(axes[a].zip_name, axes[a].row_labels[picks[a]]);
        for (std::size_t k = 0; k < axes[a].keys.size(); ++k) {
          const ConfigNode& v = axes[a].values[k][picks[a]];
          overrides.push_back(axes[a].keys[k] + "=" + flow(v));
          slug += "__" + label(axes[a].keys[k]) + "=" + value_slug(v);
        }
      }
      overrides.insert(overrides.end(), common.begin(), common.end());
      if (slug.size() > 150)  // keep folder names usable; the hash keeps them distinct
        slug = slug.substr(0, 130) + fmt::format("__{:016x}", fnv1a(slug));
      grid.cell_first_run.push_back(grid.runs.size());
      for (std::int64_t seed : seeds) {
        GridRun run;
        run.index = grid.runs.size();
        run.config = config;
        run.overrides = overrides;
        run.zip_rows = zip_rows;
        run.seed = seed;
        run.cell = slug;
        run.folder = grid.out / slug / ("seed" + std::to_string(seed));
        const auto [it, inserted] = folders.emplace(run.folder, run.index);
        if (!inserted) {
          throw ConfigError(grid.file.string() + ": runs " + std::to_string(it->second) + " and " +
                            std::to_string(run.index) + " would share the folder " +
                            run.folder.string() +
                            " (two values with the same folder name, or "
                            "a seed listed twice)");
        }
        grid.runs.push_back(std::move(run));
      }
    }
  }
  return grid;
}

void write_grid_json(const Grid& grid) {
  std::string text = "{\n";
  text += fmt::format("  \"name\": {},\n  \"file\": {},\n  \"out\": {},\n", json_string(grid.name),
                      json_string(grid.file.string()), json_string(grid.out.string()));
  text += fmt::format("  \"max_retries\": {},\n  \"launcher\": {},\n  \"axes\": [",
                      grid.max_retries, json_string(grid.launcher.name));
  for (std::size_t i = 0; i < grid.axis_keys.size(); ++i)
    text += (i ? ", " : "") + json_string(grid.axis_keys[i]);
  text += "],\n  \"zips\": [";
  for (std::size_t i = 0; i < grid.zip_names.size(); ++i)
    text += (i ? ", " : "") + json_string(grid.zip_names[i]);
  text += "],\n  \"runs\": [";
  for (const GridRun& r : grid.runs) {
    text += fmt::format("{}\n    {{\"index\": {}, \"config\": {}, \"overrides\": [",
                        r.index ? "," : "", r.index, json_string(r.config.string()));
    for (std::size_t i = 0; i < r.overrides.size(); ++i)
      text += (i ? ", " : "") + json_string(r.overrides[i]);
    text += "], \"zip_rows\": {";
    for (std::size_t i = 0; i < r.zip_rows.size(); ++i) {
      text += fmt::format("{}{}: {}", i ? ", " : "", json_string(r.zip_rows[i].first),
                          json_string(r.zip_rows[i].second));
    }
    text += fmt::format("}}, \"seed\": {}, \"cell\": {}, \"folder\": {}, \"config_hash\": {}}}",
                        r.seed, json_string(r.cell), json_string(r.folder.string()),
                        json_string(r.config_hash));
  }
  text += "\n  ]\n}\n";
  std::error_code ec;
  fs::create_directories(grid.out, ec);
  if (ec)
    throw Error(grid.out.string() + ": cannot create the grid folder: " + ec.message());
  write_file_atomically(grid.out / "grid.json", text);
}

Grid read_grid_json(const fs::path& dir) {
  const fs::path file = dir / "grid.json";
  const std::optional<std::string> text = read_text_file(file);
  if (!text) {
    throw Error(file.string() + ": missing; is " + dir.string() +
                " the output folder of a `bcpo grid` run?");
  }
  const auto fail = [&](const std::string& why) -> Grid {
    throw Error(file.string() + ": " + why + " (not a grid table written by bcpo grid)");
  };
  ConfigNode root;
  try {
    root = parse_yaml(*text, file.string());
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  const auto text_of = [&](const ConfigNode& map, const char* key) -> std::string {
    const ConfigNode* n = map.find(key);
    if (n == nullptr || !n->is_scalar())
      fail(std::string("no '") + key + "'");
    return n->text();
  };
  if (!root.is_map())
    return fail("not an object");
  Grid grid;
  grid.name = text_of(root, "name");
  grid.file = text_of(root, "file");
  // The table's folders are where they were written; a grid folder that was moved or copied
  // (another machine, a checkout at another path, docs/data) holds them under `dir` instead.
  const fs::path written_out = text_of(root, "out");
  grid.out = fs::absolute(dir);
  // An integer field; a missing or non-integer one is a damaged table.
  const auto integer_of = [&](const ConfigNode& map, const char* key) -> std::int64_t {
    const ConfigNode* n = map.find(key);
    const std::optional<std::int64_t> value =
        n != nullptr && n->is_scalar() ? parse_integer(*n) : std::nullopt;
    if (!value)
      fail(std::string("'") + key + "' is missing or not an integer");
    return *value;
  };
  const std::int64_t max_retries = integer_of(root, "max_retries");
  if (max_retries < 0 || max_retries > 1000)
    return fail("'max_retries' is out of range");
  grid.max_retries = static_cast<int>(max_retries);
  grid.launcher.name = text_of(root, "launcher");
  if (const ConfigNode* axes = root.find("axes"); axes && axes->is_sequence()) {
    for (const auto& a : axes->items())
      grid.axis_keys.push_back(a.text());
  }
  if (const ConfigNode* zips = root.find("zips"); zips && zips->is_sequence()) {
    for (const auto& z : zips->items())
      grid.zip_names.push_back(z.text());
  }
  const ConfigNode* runs = root.find("runs");
  if (runs == nullptr || !runs->is_sequence())
    return fail("no 'runs' list");
  if (runs->items().empty())
    return fail("an empty 'runs' list");
  std::set<fs::path> folders;
  std::string last_cell;
  for (const auto& r : runs->items()) {
    if (!r.is_map())
      return fail("a run is not an object");
    GridRun run;
    run.index = grid.runs.size();
    run.config = text_of(r, "config");
    run.seed = integer_of(r, "seed");
    run.cell = text_of(r, "cell");
    // Every run lives at <out>/<cell>/seed<seed>: a table naming another folder (outside the
    // grid, or two runs in one) was edited or damaged, and is refused rather than written to.
    const fs::path written = written_out / run.cell / ("seed" + std::to_string(run.seed));
    if (run.cell.empty() || run.cell == "." || run.cell == ".." ||
        run.cell.find('/') != std::string::npos ||
        fs::path(text_of(r, "folder")).lexically_normal() != written.lexically_normal()) {
      return fail(fmt::format("run {} has the folder {}, not <out>/<cell>/seed<seed> ({})",
                              run.index, text_of(r, "folder"), written.string()));
    }
    run.folder = grid.out / run.cell / ("seed" + std::to_string(run.seed));
    if (!folders.insert(run.folder).second)
      return fail(fmt::format("two runs share the folder {}", run.folder.string()));
    if (const ConfigNode* h = r.find("config_hash"); h && h->is_scalar())
      run.config_hash = h->text();
    if (const ConfigNode* o = r.find("overrides"); o && o->is_sequence()) {
      for (const auto& item : o->items())
        run.overrides.push_back(item.text());
    }
    if (const ConfigNode* z = r.find("zip_rows"); z && z->is_map()) {
      for (const auto& e : z->entries())
        run.zip_rows.emplace_back(e.key, e.value.text());
    }
    if (grid.runs.empty() || run.cell != last_cell)
      grid.cell_first_run.push_back(run.index);
    last_cell = run.cell;
    grid.runs.push_back(std::move(run));
  }
  return grid;
}

const char* to_string(RunState state) {
  switch (state) {
    case RunState::pending:
      return "pending";
    case RunState::running:
      return "running";
    case RunState::done:
      return "done";
    case RunState::interrupted:
      return "interrupted";
    case RunState::failed:
      return "failed";
  }
  return "unknown";
}

RunStatus run_status(const GridRun& run) {
  RunStatus s;
  std::error_code ec;
  const fs::path record = run.folder / "grid_run.json";
  if (fs::exists(record, ec)) {
    try {
      const ConfigNode root = parse_yaml(read_text_file(record).value_or(""), record.string());
      if (const ConfigNode* n = root.find("attempts"))
        s.attempts = static_cast<int>(parse_integer(*n).value_or(0));
      if (const ConfigNode* n = root.find("exit_code"))
        s.exit_code = static_cast<int>(parse_integer(*n).value_or(0));
      if (const ConfigNode* n = root.find("last_lines"))
        s.last_lines = n->text();
      if (const ConfigNode* n = root.find("job"))
        s.job = n->text();
      if (const ConfigNode* n = root.find("state")) {
        for (RunState st : {RunState::running, RunState::failed, RunState::interrupted}) {
          if (n->text() == to_string(st))
            s.state = st;
        }
      }
    } catch (const std::exception&) {
      s.state = RunState::failed;
      s.last_lines = record.string() + ": unreadable";
    }
  }
  const fs::path summary = run.folder / "summary.json";
  if (fs::exists(summary, ec) && fs::exists(run.folder / "model" / "config.yaml", ec)) {
    // Written last, whole: one damaged afterwards is not a done run a report could read.
    try {
      if (read_run_summary(summary))
        s.state = RunState::done;
    } catch (const Error& e) {
      s.state = RunState::failed;
      s.damaged_summary = true;
      s.last_lines = std::string(e.what()) + "; remove the run's folder to train it again";
    }
  } else if (s.state != RunState::failed && s.state != RunState::running &&
             fs::exists(run.folder / "checkpoint.bcpo", ec)) {
    s.state = RunState::interrupted;
  }
  return s;
}

GridProgress grid_progress(const Grid& grid) {
  GridProgress p;
  for (const GridRun& r : grid.runs) {
    const RunStatus s = run_status(r);
    if (s.state == RunState::done)
      ++p.done;
    else if (s.state == RunState::failed && (s.attempts > grid.max_retries || s.damaged_summary))
      ++p.failed_for_good;
    else
      p.to_run.push_back(r.index);
  }
  return p;
}

void record_attempt(const GridRun& run, RunState state, int attempts, int exit_code,
                    const std::string& last_lines, const std::string& job) {
  std::error_code ec;
  fs::create_directories(run.folder, ec);
  write_file_atomically(
      run.folder / "grid_run.json",
      fmt::format("{{\"state\": {}, \"attempts\": {}, \"exit_code\": {}, \"job\": {}, "
                  "\"last_lines\": {}}}\n",
                  json_string(to_string(state)), attempts, exit_code, json_string(job),
                  json_string(last_lines)));
}

std::string tail_of_file(const fs::path& file, int lines) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    return "";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff start = std::max<std::streamoff>(0, size - 16384);
  in.seekg(start);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> all;
  std::stringstream ss(text);
  for (std::string line; std::getline(ss, line);)
    all.push_back(line);
  std::string out;
  for (std::size_t i = all.size() > static_cast<std::size_t>(lines) ? all.size() - lines : 0;
       i < all.size(); ++i)
    out += all[i] + "\n";
  return out;
}

}  // namespace bcpo
