#pragma once
// MuJoCo's own compilation of the project's embedded MJCF models, for tests that compare another
// engine or the engine-neutral reader with MuJoCo. Include only where the test links MuJoCo.
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include <mujoco/mujoco.h>
#include <catch2/catch.hpp>

#include "bcpo/envs/task_model.hpp"

namespace bcpo::test {

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

// Compiles a task's embedded MJCF text through a virtual file system.
inline MjModelPtr mujoco_compile(std::string_view task) {
  for (const auto& e : bcpo::envs::embedded_mjcf()) {
    if (e.task != task)
      continue;
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const std::string name(e.file);
    REQUIRE(mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(e.xml.size())) == 0);
    const int index = mj_findFileVFS(vfs.get(), name.c_str());
    std::memcpy(vfs->filedata[index], e.xml.data(), e.xml.size());
    char error[1000] = "";
    mjModel* m = mj_loadXML(name.c_str(), vfs.get(), error, sizeof(error));
    mj_deleteVFS(vfs.get());
    INFO(error);
    REQUIRE(m != nullptr);
    return MjModelPtr(m);
  }
  FAIL("no embedded model for " << task);
  return nullptr;
}

}  // namespace bcpo::test
