#pragma once
// The project's MJCF models (envs/mujoco/*.xml), compiled into the plugin as text by
// plugins/mujoco/CMakeLists.txt.
#include <string_view>
#include <vector>

namespace bcpo::mujoco {

struct EmbeddedModel {
  std::string_view task;      // "hopper"
  std::string_view filename;  // "hopper.xml", its name in MuJoCo's virtual file system
  std::string_view xml;
};

const std::vector<EmbeddedModel>& embedded_models();

}  // namespace bcpo::mujoco
