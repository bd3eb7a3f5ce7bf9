#pragma once
// Owning handles for MuJoCo models and data, loading an embedded model through MuJoCo's virtual
// file system, and the process-wide error and warning handlers.
#include <memory>
#include <string_view>

#include <mujoco/mujoco.h>

namespace bcpo::mujoco {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Makes MuJoCo's fatal errors throw bcpo::Error instead of exiting the process, and sends its
// warnings to stderr (MuJoCo's default prints them on stdout, where `bcpo env` writes JSON, and
// appends them to MUJOCO_LOG.TXT in the working directory). Idempotent; called by every Env.
void install_mujoco_handlers();

// The text of a task's embedded model; throws bcpo::Error for an unknown task.
std::string_view model_xml(std::string_view task);

// Compiles MJCF text from memory through a virtual file system holding only `filename`.
// Throws bcpo::Error with MuJoCo's message on a parse or compile error.
ModelPtr load_model_from_text(std::string_view filename, std::string_view xml);
// load_model_from_text of the task's embedded model.
ModelPtr load_task_model(std::string_view task);

}  // namespace bcpo::mujoco
