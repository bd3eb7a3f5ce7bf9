// TaskModel's lookups, the embedded models and the rotation helpers.
#include <mutex>
#include <string>

#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/error.hpp"

namespace bcpo::envs {

double TaskModel::total_mass() const {
  double m = 0;
  for (const ModelBody& b : bodies)
    m += b.mass;
  return m;
}

namespace {
template <typename T>
int index_by_name(const std::vector<T>& items, std::string_view name) {
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (!name.empty() && items[i].name == name)
      return static_cast<int>(i);
  }
  return -1;
}
}  // namespace

int TaskModel::body_index(std::string_view name) const {
  return index_by_name(bodies, name);
}
int TaskModel::joint_index(std::string_view name) const {
  return index_by_name(joints, name);
}
int TaskModel::geom_index(std::string_view name) const {
  return index_by_name(geoms, name);
}

std::string_view task_mjcf(std::string_view task) {
  for (const auto& m : embedded_mjcf()) {
    if (m.task == task)
      return m.xml;
  }
  task_spec(task);  // throws naming the known tasks
  throw Error("no embedded model for task '" + std::string(task) + "'");
}

const TaskModel& task_model(std::string_view task) {
  // Read once per process: every Env of a task shares the (immutable) model.
  static std::mutex mutex;
  static std::vector<std::pair<std::string, TaskModel>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  for (const auto& [name, model] : cache) {
    if (name == task)
      return model;
  }
  for (const auto& m : embedded_mjcf()) {
    if (m.task == task) {
      cache.reserve(embedded_mjcf().size());  // references stay valid
      cache.emplace_back(std::string(task), read_mjcf(m.xml, std::string(m.file)));
      return cache.back().second;
    }
  }
  task_spec(task);
  throw Error("no embedded model for task '" + std::string(task) + "'");
}

Mat3 quat_to_matrix(const Quat& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

Quat quat_multiply(const Quat& a, const Quat& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

Vec3 rotate(const Quat& q, const Vec3& v) {
  const Mat3 r = quat_to_matrix(q);
  return {r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
          r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
          r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2]};
}

}  // namespace bcpo::envs
