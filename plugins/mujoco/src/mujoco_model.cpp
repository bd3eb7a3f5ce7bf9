// Loading the embedded models, and MuJoCo's process-wide handlers.
#include "mujoco_model.hpp"

#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>

#include "bcpo/envs/task_model.hpp"
#include "bcpo/error.hpp"

namespace bcpo::mujoco {

namespace {

// MuJoCo calls this instead of exit(1). Its callers are C code of libmujoco, built with unwind
// tables (the x86-64 and AArch64 ABIs' default), so the exception reaches the caller of the
// MuJoCo function. The mjData involved may be half-updated: the Env marks its episode over.
[[noreturn]] void throw_mujoco_error(const char* message) {
  throw Error(std::string("MuJoCo error: ") + (message ? message : "(no message)"));
}

void print_mujoco_warning(const char* message) {
  std::fprintf(stderr, "MuJoCo warning: %s\n", message ? message : "(no message)");
}

// The handlers live in this library: when it is unloaded (the registry closes a plugin nobody
// uses any more) while libmujoco stays loaded, MuJoCo must not call into unmapped code.
struct HandlerReset {
  ~HandlerReset() {
    if (mju_user_error == &throw_mujoco_error)
      mju_user_error = nullptr;
    if (mju_user_warning == &print_mujoco_warning)
      mju_user_warning = nullptr;
  }
};
const HandlerReset handler_reset;

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = &throw_mujoco_error;
    mju_user_warning = &print_mujoco_warning;
  });
}

std::string_view model_xml(std::string_view task) {
  return envs::task_mjcf(task);
}

ModelPtr load_model_from_text(std::string_view filename, std::string_view xml) {
  install_mujoco_handlers();
  // mjVFS holds 2000 file names of 1000 bytes: far too big for the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const std::string name(filename);
  const int size = static_cast<int>(xml.size());
  if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), size) != 0)
    throw Error("mujoco: cannot add " + name + " to the virtual file system");
  const int index = mj_findFileVFS(vfs.get(), name.c_str());
  if (index < 0)
    throw Error("mujoco: " + name + " missing from the virtual file system");
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());

  char error[1000] = "";
  mjModel* m = nullptr;
  try {
    // MuJoCo 2.2's XML loader keeps the last parsed model in a global (mj_saveLastXML,
    // mj_freeLastXML): Envs made on several threads must not load at the same time.
    static std::mutex loader;
    const std::lock_guard<std::mutex> lock(loader);
    m = mj_loadXML(name.c_str(), vfs.get(), error, sizeof(error));
  } catch (...) {
    mj_deleteVFS(vfs.get());
    throw;
  }
  mj_deleteVFS(vfs.get());
  if (!m)
    throw Error("mujoco: cannot load model " + name + ": " + error);
  return ModelPtr(m);
}

ModelPtr load_task_model(std::string_view task) {
  for (const auto& m : envs::embedded_mjcf()) {
    if (m.task == task)
      return load_model_from_text(m.file, m.xml);
  }
  throw Error("mujoco: no embedded model for task '" + std::string(task) + "'");
}

}  // namespace bcpo::mujoco
