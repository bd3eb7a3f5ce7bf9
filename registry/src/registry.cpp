#include "bcpo/registry.hpp"
#include <dlfcn.h>

#include <elf.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <boost/dll/runtime_symbol_info.hpp>
#include <boost/dll/shared_library.hpp>

#include "bcpo/error.hpp"

namespace bcpo {

namespace fs = std::filesystem;

class PluginLibrary {
 public:
  explicit PluginLibrary(boost::dll::shared_library library) : library_(std::move(library)) {}
  const boost::dll::shared_library& library() const { return library_; }

 private:
  boost::dll::shared_library library_;
};

namespace {

using AbiFunction = const BcpoPluginAbi*() noexcept;
using ManifestFunction = const PluginManifest*();

bool valid_plugin_name(const std::string& name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

bool factory_matches(const PluginEntry& e) {
  switch (e.kind) {
    case PluginKind::env_backend:
      return std::holds_alternative<EnvFactory>(e.factory) && std::get<EnvFactory>(e.factory);
    case PluginKind::agent:
      return std::holds_alternative<AgentFactory>(e.factory) && std::get<AgentFactory>(e.factory);
    case PluginKind::encoder:
      return std::holds_alternative<EncoderFactory>(e.factory) &&
             std::get<EncoderFactory>(e.factory);
    case PluginKind::context_sampler:
      return std::holds_alternative<SamplerFactory>(e.factory) &&
             std::get<SamplerFactory>(e.factory);
    case PluginKind::renderer:
      return std::holds_alternative<RendererFactory>(e.factory) &&
             std::get<RendererFactory>(e.factory);
  }
  return false;
}

// dlopen maps a library's segments as they are declared: a file cut short (a copy that did
// not finish, a full disk) maps pages past its end, and touching them kills the process with
// SIGBUS. So the ELF header, the program headers and every loaded segment must lie inside the
// file before it is loaded. A problem is thrown as a string, like load_library's.
void check_elf_file(const fs::path& file) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec)
    throw std::string("cannot be read: ") + ec.message();
  std::ifstream in(file, std::ios::binary);
  Elf64_Ehdr header{};
  if (!in || size < sizeof(header) || !in.read(reinterpret_cast<char*>(&header), sizeof(header))) {
    throw std::string("is not a shared library (") + std::to_string(size) +
        " bytes: too short for an ELF header)";
  }
  if (std::memcmp(header.e_ident, ELFMAG, SELFMAG) != 0)
    throw std::string("is not a shared library (no ELF header)");
  if (header.e_ident[EI_CLASS] != ELFCLASS64)
    throw std::string("is not a 64-bit ELF library");
  const auto inside = [size](std::uint64_t offset, std::uint64_t bytes) {
    return offset <= size && bytes <= size - offset;
  };
  const std::uint64_t ph_bytes = std::uint64_t{header.e_phnum} * header.e_phentsize;
  const std::uint64_t sh_bytes = std::uint64_t{header.e_shnum} * header.e_shentsize;
  if (!inside(header.e_phoff, ph_bytes) || !inside(header.e_shoff, sh_bytes) ||
      (header.e_phnum > 0 && header.e_phentsize != sizeof(Elf64_Phdr))) {
    throw "is truncated or damaged: its ELF tables end past the file's " + std::to_string(size) +
        " bytes (an interrupted copy?)";
  }
  std::vector<Elf64_Phdr> segments(header.e_phnum);
  in.seekg(static_cast<std::streamoff>(header.e_phoff));
  if (header.e_phnum > 0 &&
      !in.read(reinterpret_cast<char*>(segments.data()),
               static_cast<std::streamsize>(segments.size() * sizeof(Elf64_Phdr)))) {
    throw std::string("is truncated or damaged: its program headers cannot be read");
  }
  for (const Elf64_Phdr& segment : segments) {
    if (segment.p_type == PT_LOAD && !inside(segment.p_offset, segment.p_filesz)) {
      throw "is truncated: a loadable segment ends at byte " +
          std::to_string(segment.p_offset + segment.p_filesz) + ", the file has " +
          std::to_string(size) + " (an interrupted copy?)";
    }
  }

  // The entry symbol, looked up in the file's dynamic symbol table: dlopen runs a library's
  // initializers, so a library that is not a plugin (some other .so on the search path) must be
  // turned away before it is loaded. A file without section headers is left to the check after
  // loading.
  if (header.e_shnum == 0)
    return;
  if (header.e_shentsize != sizeof(Elf64_Shdr))
    throw std::string("is damaged: its section headers have an unexpected size");
  std::vector<Elf64_Shdr> sections(header.e_shnum);
  in.seekg(static_cast<std::streamoff>(header.e_shoff));
  if (!in.read(reinterpret_cast<char*>(sections.data()),
               static_cast<std::streamsize>(sections.size() * sizeof(Elf64_Shdr)))) {
    throw std::string("is truncated or damaged: its section headers cannot be read");
  }
  constexpr std::uint64_t kMaxTableBytes = 256u << 20;
  const auto read_section = [&](const Elf64_Shdr& section) {
    if (!inside(section.sh_offset, section.sh_size) || section.sh_size > kMaxTableBytes)
      throw std::string("is truncated or damaged: its dynamic symbol table lies past its end");
    std::vector<char> bytes(section.sh_size);
    in.seekg(static_cast<std::streamoff>(section.sh_offset));
    if (!bytes.empty() && !in.read(bytes.data(), static_cast<std::streamsize>(bytes.size())))
      throw std::string("is truncated or damaged: its dynamic symbol table cannot be read");
    return bytes;
  };
  const std::string_view wanted = kPluginAbiSymbol;
  for (const Elf64_Shdr& table : sections) {
    if (table.sh_type != SHT_DYNSYM)
      continue;
    if (table.sh_link >= sections.size())
      throw std::string("is damaged: its dynamic symbol table names no string table");
    const std::vector<char> names = read_section(sections[table.sh_link]);
    const std::vector<char> raw = read_section(table);
    for (std::size_t at = 0; at + sizeof(Elf64_Sym) <= raw.size(); at += sizeof(Elf64_Sym)) {
      Elf64_Sym symbol{};
      std::memcpy(&symbol, raw.data() + at, sizeof symbol);
      if (symbol.st_shndx == SHN_UNDEF || symbol.st_name >= names.size())
        continue;
      const char* name = names.data() + symbol.st_name;
      const std::size_t room = names.size() - symbol.st_name;
      if (strnlen(name, room) == wanted.size() &&
          std::memcmp(name, wanted.data(), wanted.size()) == 0)
        return;
    }
  }
  throw std::string("has no entry symbol '") + kPluginAbiSymbol +
      "': not a bcpo plugin (a plugin exports it through BCPO_PLUGIN(...)); not loaded";
}

// Loads one library and returns its records; a problem is thrown as a string naming the file.
std::vector<PluginRecord> load_library(const fs::path& file, const fs::path& dir) {
  check_elf_file(file);
  boost::dll::shared_library library;
  try {
    // rtld_local keeps each plugin's symbols to itself; rtld_now reports missing symbols now
    // rather than as a crash at first use.
    library.load(boost::dll::fs::path(file.string()),
                 boost::dll::load_mode::rtld_local | boost::dll::load_mode::rtld_now);
  } catch (const std::exception& e) {
    throw std::string("cannot be loaded: ") + e.what();
  }
  if (!library.has(kPluginAbiSymbol)) {
    throw std::string("has no entry symbol '") + kPluginAbiSymbol +
        "': not a bcpo plugin (a plugin exports it through BCPO_PLUGIN(...))";
  }
  if (!library.has(kPluginManifestSymbol)) {
    throw std::string("has no entry symbol '") + kPluginManifestSymbol +
        "': not a complete bcpo plugin (a plugin exports it through BCPO_PLUGIN(...))";
  }
  // The ABI record is plain data: it is safe to read from a plugin of any SDK version.
  const BcpoPluginAbi* abi = library.get<AbiFunction>(kPluginAbiSymbol)();
  const BcpoPluginAbi expected = current_plugin_abi();
  if (abi == nullptr)
    throw std::string("returned no ABI record");
  if (abi->api_version != expected.api_version) {
    throw "was built against plugin API version " + std::to_string(abi->api_version) +
        ", this bcpo needs version " + std::to_string(expected.api_version) +
        ": rebuild the plugin against this SDK";
  }
  if (abi->manifest_size != expected.manifest_size || abi->entry_size != expected.entry_size ||
      abi->schema_size != expected.schema_size || abi->cxx11_abi != expected.cxx11_abi) {
    throw std::string("has the right API version but another binary layout (built by ") +
        (abi->compiler ? abi->compiler : "an unknown compiler") + ", this bcpo by " +
        expected.compiler + "): rebuild it with the same compiler and SDK";
  }
  const PluginManifest* manifest = nullptr;
  try {
    manifest = library.get<ManifestFunction>(kPluginManifestSymbol)();
  } catch (const std::exception& e) {
    throw std::string("failed while building its plugin table: ") + e.what();
  } catch (...) {
    throw std::string("failed while building its plugin table (unknown exception)");
  }
  if (manifest == nullptr || manifest->entries.empty()) {
    throw std::string("provides no plugins");
  }
  auto shared = std::make_shared<const PluginLibrary>(std::move(library));
  std::vector<PluginRecord> records;
  for (const PluginEntry& entry : manifest->entries) {
    if (!valid_plugin_name(entry.name)) {
      throw "declares the invalid plugin name '" + entry.name +
          "' (use lower-case letters, digits, '_' and '-')";
    }
    if (!factory_matches(entry)) {
      throw "declares " + std::string(to_string(entry.kind)) + " '" + entry.name +
          "' without a factory of that kind";
    }
    if (const auto problem = entry.schema.problem(Registry::reserved_keys(entry.kind)))
      throw std::string(to_string(entry.kind)) + " '" + entry.name + "' " + *problem;
    for (const auto& r : records) {
      if (r.entry.kind == entry.kind && r.entry.name == entry.name) {
        throw "declares " + std::string(to_string(entry.kind)) + " '" + entry.name + "' twice";
      }
    }
    records.push_back(PluginRecord{shared, entry, file, dir});
  }
  return records;
}

std::string join_dirs(const std::vector<SearchDir>& dirs) {
  std::string out;
  for (const auto& d : dirs) {
    out += "\n  " + d.path.string() + " (" + d.origin +
           (fs::is_directory(d.path) ? "" : ", missing") + ")";
  }
  return out.empty() ? " (none)" : out;
}

std::string with_library(const PluginRecord& r) {
  return std::string(to_string(r.entry.kind)) + " plugin '" + r.entry.name + "' (" +
         r.library_path.string() + ")";
}

// A deleter that keeps the plugin's library loaded until the object is gone: the object's
// destructor is code of that library.
template <typename T>
std::shared_ptr<T> keep_library_alive(std::unique_ptr<T> object,
                                      std::shared_ptr<const PluginLibrary> library) {
  T* raw = object.release();
  return std::shared_ptr<T>(raw, [library = std::move(library)](T* p) { delete p; });
}

template <typename T, typename Call>
std::shared_ptr<T> instantiate(const PluginRecord& record, Call&& call) {
  std::unique_ptr<T> object;
  try {
    object = call();
  } catch (const ConfigError& e) {
    throw ConfigError(std::string(e.what()) + " [" + with_library(record) + "]");
  } catch (const std::exception& e) {
    throw PluginError(with_library(record) + " failed to create its object: " + e.what());
  } catch (...) {
    throw PluginError(with_library(record) + " failed to create its object (unknown exception)");
  }
  if (!object)
    throw PluginError(with_library(record) + " returned no object");
  return keep_library_alive(std::move(object), record.library);
}

}  // namespace

std::optional<std::string> plugin_file_problem(const fs::path& file) {
  try {
    check_elf_file(file);
  } catch (const std::string& why) {
    return why;
  }
  return std::nullopt;
}

Registry::Registry(std::vector<SearchDir> search_path) : search_path_(std::move(search_path)) {
  std::vector<std::string> problems;
  for (const SearchDir& dir : search_path_) {
    std::error_code ec;
    if (!fs::is_directory(dir.path, ec)) {
      // A folder the user named (the default ones may legitimately be absent) that is not
      // there: said, since a plugin expected from it will be reported unknown.
      if (dir.origin != "build tree" && dir.origin != "installed") {
        std::fprintf(stderr, "warning: plugin folder %s (%s) %s; no plugins loaded from it\n",
                     dir.path.string().c_str(), dir.origin.c_str(),
                     fs::exists(dir.path, ec) ? "is not a folder" : "does not exist");
      }
      continue;
    }
    std::vector<fs::path> files;
    fs::directory_iterator items(dir.path, ec);
    if (ec) {
      problems.push_back(dir.path.string() + " (" + dir.origin +
                         "): cannot read the plugin folder: " + ec.message());
      continue;
    }
    for (const auto& item : items) {
      const std::string name = item.path().filename().string();
      if (name.rfind("bcpo_", 0) == 0 && item.path().extension() == ".so")
        files.push_back(item.path());
    }
    std::sort(files.begin(), files.end());
    std::vector<PluginRecord> in_this_dir;
    for (const fs::path& file : files) {
      std::vector<PluginRecord> records;
      try {
        records = load_library(file, dir.path);
      } catch (const std::string& problem) {
        problems.push_back(file.string() + " " + problem);
        continue;
      }
      for (auto& record : records) {
        auto same = [&](const PluginRecord& r) {
          return r.entry.kind == record.entry.kind && r.entry.name == record.entry.name;
        };
        if (auto it = std::find_if(in_this_dir.begin(), in_this_dir.end(), same);
            it != in_this_dir.end()) {
          problems.push_back(file.string() + " declares " + to_string(record.entry.kind) + " '" +
                             record.entry.name + "', which " + it->library_path.string() +
                             " in the same folder declares too: remove one of them");
          continue;
        }
        if (std::find_if(plugins_.begin(), plugins_.end(), same) != plugins_.end()) {
          shadowed_.push_back(std::move(record));
        } else {
          in_this_dir.push_back(std::move(record));
        }
      }
    }
    for (auto& r : in_this_dir)
      plugins_.push_back(std::move(r));
  }
  if (!problems.empty()) {
    std::string message = "cannot load plugins:";
    for (const auto& p : problems)
      message += "\n  " + p;
    throw PluginError(message);
  }
}

namespace {
// A function of this library: dladdr of its address names the file the library was loaded from.
void registry_library_anchor() {}
}  // namespace

std::vector<SearchDir> Registry::default_search_path(
    const std::vector<fs::path>& config_plugin_path) {
  std::vector<SearchDir> dirs;
  if (const char* env = std::getenv("BCPO_PLUGIN_PATH"); env != nullptr) {
    std::stringstream parts(env);
    for (std::string dir; std::getline(parts, dir, ':');) {
      if (!dir.empty())
        dirs.push_back({fs::path(dir), "BCPO_PLUGIN_PATH"});
    }
  }
  for (const auto& dir : config_plugin_path)
    dirs.push_back({dir, "plugin_path of the config"});
  // <prefix>/bin/bcpo -> <prefix>/lib/bcpo/plugins. A bcpo that is not installed uses the build
  // tree instead, so an installed bcpo never picks up a stale build folder.
  boost::dll::fs::error_code ec;
  const fs::path exe(boost::dll::program_location(ec).string());
  const fs::path installed = exe.parent_path().parent_path() / BCPO_INSTALL_PLUGIN_DIR;
  // A host program outside the prefix (python3 with the installed bcpo package, a
  // third-party program) finds the plugins beside this library instead: <prefix>/lib/ holds
  // both. The loader names the library as its rpath found it (bcpo/../../../libbcpo_registry.so
  // for the Python package): normalized before its folder is taken.
  Dl_info self{};
  const bool located =
      ::dladdr(reinterpret_cast<void*>(&registry_library_anchor), &self) != 0 && self.dli_fname;
  const fs::path beside_library =
      located ? fs::path(self.dli_fname).lexically_normal().parent_path().parent_path() /
                    BCPO_INSTALL_PLUGIN_DIR
              : fs::path();
  if (!ec && fs::is_directory(installed)) {
    dirs.push_back({installed, "installed"});
  } else if (located && fs::is_directory(beside_library)) {
    dirs.push_back({beside_library, "installed beside libbcpo_registry"});
  } else {
    dirs.push_back({fs::path(BCPO_BUILD_PLUGIN_DIR), "build tree"});
  }
  return dirs;
}

std::vector<const PluginRecord*> Registry::plugins(PluginKind kind) const {
  std::vector<const PluginRecord*> out;
  for (const auto& r : plugins_) {
    if (r.entry.kind == kind)
      out.push_back(&r);
  }
  std::sort(out.begin(), out.end(), [](const PluginRecord* a, const PluginRecord* b) {
    return a->entry.name < b->entry.name;
  });
  return out;
}

const PluginRecord* Registry::try_find(PluginKind kind, std::string_view name) const {
  for (const auto& r : plugins_) {
    if (r.entry.kind == kind && r.entry.name == name)
      return &r;
  }
  return nullptr;
}

const PluginRecord& Registry::find(PluginKind kind, std::string_view name) const {
  if (const PluginRecord* r = try_find(kind, name))
    return *r;
  std::vector<std::string> names;
  for (const auto* r : plugins(kind))
    names.push_back(r->entry.name);
  std::string available;
  for (const auto& n : names)
    available += (available.empty() ? "" : ", ") + n;
  const std::string close = closest_match(name, names);
  std::string message =
      "no " + std::string(to_string(kind)) + " plugin named '" + std::string(name) + "'";
  if (!close.empty())
    message += "; did you mean '" + close + "'?";
  message += "\navailable " + std::string(plural(kind)) + ": " +
             (available.empty() ? "(none)" : available);
  // Say where a plugin of that name exists under another kind: a common mix-up.
  for (const auto& r : plugins_) {
    if (r.entry.name == name)
      message += "\n('" + r.entry.name + "' is a " + to_string(r.entry.kind) + ")";
  }
  message += "\nsearched:" + join_dirs(search_path_);
  throw PluginError(message);
}

const char* Registry::name_key(PluginKind kind) {
  switch (kind) {
    case PluginKind::env_backend:
      return "backend";
    case PluginKind::context_sampler:
      return "sampler";
    case PluginKind::agent:
    case PluginKind::encoder:
    case PluginKind::renderer:
      return "name";
  }
  return "name";
}

std::vector<std::string> Registry::reserved_keys(PluginKind kind) {
  if (kind == PluginKind::context_sampler)
    return {"sampler", "train", "eval"};
  return {name_key(kind)};
}

const PluginRecord& Registry::resolve(PluginKind kind, ConfigNode& section,
                                      const std::string& path) const {
  const std::string key = name_key(kind);
  if (!section.is_map()) {
    throw ConfigError(section.location().str() + ": '" + path + "' must be a map with a '" + key +
                      "' key naming the " + to_string(kind) + ", got " + section.describe());
  }
  const ConfigNode* name = section.find(key);
  if (name == nullptr || !name->is_scalar()) {
    std::string available;
    for (const auto* r : plugins(kind))
      available += (available.empty() ? "" : ", ") + r->entry.name;
    throw ConfigError(section.location().str() + ": missing required key '" + path + "." + key +
                      "', the " + to_string(kind) +
                      " to use (available: " + (available.empty() ? "none" : available) + ")");
  }
  const PluginRecord* record = nullptr;
  try {
    record = &find(kind, name->text());
  } catch (const PluginError& e) {
    throw PluginError(name->location().str() + ": key '" + path + "." + key + "': " + e.what());
  }
  validate_section(section, path, record->entry.schema,
                   std::string(to_string(kind)) + " plugin '" + record->entry.name + "'",
                   reserved_keys(kind));
  return *record;
}

std::shared_ptr<Env> Registry::make_env(ConfigNode& section, const std::string& path) const {
  const PluginRecord& r = resolve(PluginKind::env_backend, section, path);
  EnvArgs args;
  args.make_env = [this](ConfigNode& part, const std::string& part_path) {
    return make_env(part, part_path);
  };
  return instantiate<Env>(
      r, [&] { return std::get<EnvFactory>(r.entry.factory)(ConfigSection(section, path), args); });
}

std::shared_ptr<Agent> Registry::make_agent(ConfigNode& section, const AgentArgs& args,
                                            const std::string& path) const {
  const PluginRecord& r = resolve(PluginKind::agent, section, path);
  return instantiate<Agent>(r, [&] {
    return std::get<AgentFactory>(r.entry.factory)(ConfigSection(section, path), args);
  });
}

std::shared_ptr<Encoder> Registry::make_encoder(ConfigNode& section, const EncoderArgs& args,
                                                const std::string& path) const {
  const PluginRecord& r = resolve(PluginKind::encoder, section, path);
  return instantiate<Encoder>(r, [&] {
    return std::get<EncoderFactory>(r.entry.factory)(ConfigSection(section, path), args);
  });
}

std::shared_ptr<ContextSampler> Registry::make_context_sampler(ConfigNode& section,
                                                               const SamplerArgs& args,
                                                               const std::string& path) const {
  const PluginRecord& r = resolve(PluginKind::context_sampler, section, path);
  return instantiate<ContextSampler>(r, [&] {
    return std::get<SamplerFactory>(r.entry.factory)(ConfigSection(section, path), args);
  });
}

std::shared_ptr<Renderer> Registry::make_renderer(ConfigNode& section, const RendererArgs& args,
                                                  const std::string& path) const {
  const PluginRecord& r = resolve(PluginKind::renderer, section, path);
  return instantiate<Renderer>(r, [&] {
    return std::get<RendererFactory>(r.entry.factory)(ConfigSection(section, path), args);
  });
}

}  // namespace bcpo
