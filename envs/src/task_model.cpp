// TaskModel's lookups, the embedded models and the rotation helpers.
#include <map>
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

void TaskModel::scale_masses(double factor) {
  for (std::size_t b = 1; b < bodies.size(); ++b) {
    bodies[b].mass *= factor;
    for (auto& row : bodies[b].inertia)
      for (double& x : row)
        x *= factor;
  }
  for (ModelGeom& g : geoms)
    g.mass *= factor;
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
  // Read once per process: every Env of a task shares the (immutable) model. A map's nodes never
  // move, so the references handed out stay valid.
  static std::mutex mutex;
  static std::map<std::string, TaskModel, std::less<>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  if (const auto it = cache.find(task); it != cache.end())
    return it->second;
  for (const auto& m : embedded_mjcf()) {
    if (m.task == task)
      return cache.emplace(std::string(task), read_mjcf(m.xml, std::string(m.file))).first->second;
  }
  task_spec(task);
  throw Error("no embedded model for task '" + std::string(task) + "'");
}

TaskModel model_with_context(const TaskModel& defaults, const TaskSpec& spec,
                             const Context& context) {
  TaskModel m = defaults;
  if (spec.task != Task::cartpole) {
    m.scale_masses(context.values[kKappa]);
    return m;
  }
  const int cart = m.body_index("cart");
  const int pole = m.body_index("pole");
  const int pole_geom = m.geom_index("pole_geom");
  if (cart < 0 || pole < 0 || pole_geom < 0)
    throw Error(m.file + ": the cartpole model needs bodies cart, pole and geom pole_geom");
  const auto& f = spec.context_features;
  ModelBody& c = m.bodies[static_cast<std::size_t>(cart)];
  const double cart_ratio = context.values[kCartMass] / c.mass;
  c.mass = context.values[kCartMass];
  for (auto& row : c.inertia)
    for (double& x : row)
      x *= cart_ratio;
  ModelBody& p = m.bodies[static_cast<std::size_t>(pole)];
  ModelGeom& g = m.geoms[static_cast<std::size_t>(pole_geom)];
  const double l = context.values[kPoleLength];
  const double l_ratio = l / f[kPoleLength].default_value;
  const double pm = context.values[kPoleMass];
  p.mass = pm;
  for (double& x : p.com)
    x *= l_ratio;
  // A thin rod of length 2l about its centre of mass, its axis along the pole (z).
  const double across = pm * (2 * l) * (2 * l) / 12.0;
  p.inertia = Mat3{};
  p.inertia[0][0] = p.inertia[1][1] = across;
  p.inertia[2][2] = pm * g.radius * g.radius / 2.0;
  g.half_length = l;
  for (double& x : g.pos)
    x *= l_ratio;
  g.mass = pm;
  return m;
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
