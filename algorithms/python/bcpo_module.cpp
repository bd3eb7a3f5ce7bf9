// The `bcpo._bcpo` extension module: the C++ objects behind the Python package (bcpo/*.py), no
// second implementation of anything. An Env is the registry's env plugin itself; its reset and
// step run with the GIL released. C++ errors become the package's exceptions with the same
// message (ConfigError with file, line and key attributes where the message names them).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/context_config.hpp"
#include "bcpo/context_sampler.hpp"
#include "bcpo/engine_transfer.hpp"
#include "bcpo/env.hpp"
#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/parallel.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/rng.hpp"
#include "bcpo/run_config.hpp"
#include "bcpo/run_folder.hpp"
#include "bcpo/run_model.hpp"
#include "bcpo/train_session.hpp"
#include "bcpo/trainer.hpp"
#include "bcpo/version.hpp"
#include "bcpo/window_plan.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace bcpo::python {
namespace {

std::shared_ptr<const Registry> shared_registry() {
  // One registry per process: plugin libraries stay loaded while any object made from them
  // lives (each Env holds this pointer).
  static std::shared_ptr<const Registry> registry =
      std::make_shared<const Registry>(Registry::default_search_path());
  return registry;
}

std::string scalar_text(const py::handle& value, const std::string& key) {
  if (py::isinstance<py::bool_>(value))
    return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(value) || py::isinstance<py::float_>(value) ||
      py::isinstance<py::str>(value))
    return py::str(value).cast<std::string>();
  throw ConfigError("python: env key '" + key + "': expected a number, a string or a bool, got " +
                    py::str(py::type::of(value)).cast<std::string>());
}

py::dict context_dict(const ContextSpace& space, const Context& context) {
  py::dict out;
  for (std::size_t i = 0; i < space.size(); ++i)
    out[py::str(space[i].name)] = context.values[i];
  return out;
}

py::tuple range_tuple(const Range& r) {
  return py::make_tuple(r.low, r.high);
}

py::array_t<float> float_array(const float* data, std::size_t n) {
  py::array_t<float> out(static_cast<py::ssize_t>(n));
  std::copy(data, data + n, out.mutable_data());
  return out;
}

// An env section (backend, task and further keys) as a config gives it.
ConfigNode env_section(const std::string& task, const std::string& backend,
                       const py::dict& env_keys) {
  const Location where{"python", 0, 0};
  ConfigNode node = ConfigNode::map(where);
  node.set("backend", ConfigNode::scalar(backend, where), where);
  node.set("task", ConfigNode::scalar(task, where), where);
  for (const auto& [key, value] : env_keys) {
    const std::string name = py::str(key).cast<std::string>();
    node.set(name, ConfigNode::scalar(scalar_text(value, name), where), where);
  }
  return node;
}

// What Env.info() and VectorEnv.info() tell Python: the spaces, the time step and limit, and
// each context feature of `space` with its ranges.
py::dict env_info_dict(const EnvInfo& i, const ContextSpace& space) {
  py::list features;
  for (const ContextFeature& f : space.features()) {
    py::dict d;
    d["name"] = f.name;
    d["unit"] = f.unit;
    d["description"] = f.description;
    d["default"] = f.default_value;
    d["valid"] = range_tuple(f.valid);
    d["train"] = range_tuple(f.train);
    d["ood"] = range_tuple(f.ood);
    d["extreme"] = range_tuple(f.extreme);
    d["categories"] = f.categories;
    features.append(d);
  }
  py::dict out;
  out["backend"] = i.backend;
  out["task"] = i.task;
  out["observation_low"] = float_array(i.observation_space.low.data(), i.observation_space.dim());
  out["observation_high"] = float_array(i.observation_space.high.data(), i.observation_space.dim());
  out["action_low"] = float_array(i.action_space.low.data(), i.action_space.dim());
  out["action_high"] = float_array(i.action_space.high.data(), i.action_space.dim());
  out["context_features"] = features;
  out["dt"] = i.dt;
  out["frame_skip"] = i.frame_skip;
  out["max_steps"] = i.max_steps;
  return out;
}

class PyEnv {
 public:
  PyEnv(const std::string& task, const std::string& backend, const py::dict& env_keys)
      : registry_(shared_registry()) {
    ConfigNode node = env_section(task, backend, env_keys);
    env_ = registry_->make_env(node);
    observation_.resize(static_cast<Eigen::Index>(info().observation_space.dim()));
  }

  const EnvInfo& info() const {
    check_open();
    return env_->info();
  }

  py::dict info_dict() const {
    const EnvInfo& i = info();
    return env_info_dict(i, i.context_space);
  }

  void set_context(const std::map<std::string, double>& values) {
    const ContextSpace& space = info().context_space;
    std::vector<std::pair<std::string, double>> named(values.begin(), values.end());
    env_->set_context(space.make(named));  // ContextError names an unknown or invalid feature
  }

  py::dict context() const { return context_dict(info().context_space, env_->context()); }

  py::array_t<float> normalized_context() const {
    const ContextSpace& space = info().context_space;
    py::array_t<float> out(static_cast<py::ssize_t>(space.size()));
    space.normalize_into(env_->context(), out.mutable_data());
    return out;
  }

  void seed(std::uint64_t seed) {
    check_open();
    env_->seed(seed);
  }

  py::array_t<float> reset() {
    check_open();
    {
      py::gil_scoped_release release;
      env_->reset(observation_);
    }
    started_ = true;
    return float_array(observation_.data(), static_cast<std::size_t>(observation_.size()));
  }

  py::tuple step(const py::array_t<float, py::array::c_style | py::array::forcecast>& action) {
    check_open();
    const std::size_t dim = info().action_space.dim();
    if (action.ndim() != 1 || static_cast<std::size_t>(action.shape(0)) != dim) {
      std::string shape = "(";
      for (py::ssize_t d = 0; d < action.ndim(); ++d)
        shape += (d ? ", " : "") + std::to_string(action.shape(d));
      shape += action.ndim() == 1 ? ",)" : ")";
      throw py::value_error(info().task + ": an action of shape " + shape + ", expected (" +
                            std::to_string(dim) + ",)");
    }
    const float* a = action.data();
    for (std::size_t k = 0; k < dim; ++k) {
      if (std::isnan(a[k])) {
        throw py::value_error(info().task + ": the action holds NaN at index " + std::to_string(k));
      }
    }
    if (!started_)
      throw Error(info().task + ": step() before reset()");
    {
      py::gil_scoped_release release;
      env_->step(std::span<const float>(a, dim), result_);
    }
    return py::make_tuple(float_array(result_.observation.data(),
                                      static_cast<std::size_t>(result_.observation.size())),
                          result_.reward, result_.terminated, result_.truncated);
  }

  double total_mass() const { return info().context_space.empty() ? NAN : env_->total_mass(); }

  // The current state drawn by the renderer plugin `renderer` as an H x W x 3 uint8 array (the
  // renderer is made at the first call and again when the size changes).
  py::array_t<std::uint8_t> render(int width, int height, const std::string& renderer) {
    check_open();
    if (!started_)
      throw Error(info().task + ": render() before reset()");
    if (!renderer_ || width != render_args_.width || height != render_args_.height) {
      const Location where{"render", 0, 0};
      ConfigNode section = ConfigNode::map(where);
      section.set("name", ConfigNode::scalar(renderer, where), where);
      render_args_ = RendererArgs{info().task, width, height};
      renderer_ = registry_->make_renderer(section, render_args_, "render");
    }
    {
      py::gil_scoped_release release;
      renderer_->draw(env_->context(), env_->generalized_coordinates(), {}, image_);
    }
    py::array_t<std::uint8_t> out({image_.height, image_.width, 3});
    std::copy(image_.rgb.begin(), image_.rgb.end(), out.mutable_data());
    return out;
  }

  void close() {
    renderer_.reset();
    env_.reset();
    closed_ = true;
  }
  bool closed() const { return closed_; }

 private:
  void check_open() const {
    if (closed_)
      throw Error("the env is closed: make a new one with bcpo.make(...)");
  }

  std::shared_ptr<const Registry> registry_;
  std::shared_ptr<Env> env_;  // declared after the registry: destroyed before it
  std::shared_ptr<Renderer> renderer_;
  RendererArgs render_args_;
  Image image_;
  Eigen::VectorXf observation_;
  StepResult result_;
  bool started_ = false;
  bool closed_ = false;
};

// A Python value as a config node: dicts as maps, lists and tuples as sequences, the rest as
// scalars (`context={"sampler": "uniform", "train": {"kappa": [0.5, 1.0]}}`).
ConfigNode config_node(const py::handle& value, const std::string& key) {
  const Location where{"python", 0, 0};
  if (py::isinstance<py::dict>(value)) {
    ConfigNode node = ConfigNode::map(where);
    for (const auto& [k, v] : value.cast<py::dict>()) {
      const std::string name = py::str(k).cast<std::string>();
      node.set(name, config_node(v, key + "." + name), where);
    }
    return node;
  }
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    ConfigNode node = ConfigNode::sequence(where);
    for (const auto& item : value)
      node.push_back(config_node(item, key));
    return node;
  }
  return ConfigNode::scalar(scalar_text(value, key), where);
}

// N envs of one task stepped together in C++, on 1 or 2 threads (the first half of the envs on
// the caller, the second on a worker). Each env draws its own context from the sampler at
// each of its resets, or takes the one given for its next reset. Autoreset in Gymnasium 1.0's
// next-step mode: the step after an episode ends resets that env (its action is ignored, its
// reward 0, neither flag set) and returns the new episode's first observation.
class PyVectorEnv {
 public:
  PyVectorEnv(const std::string& task, int num_envs, const std::string& backend,
              const py::dict& env_keys, const py::dict& context_section, int threads)
      : registry_(shared_registry()), pool_(threads) {
    if (num_envs < 1)
      throw py::value_error("VectorEnv: num_envs must be >= 1, got " + std::to_string(num_envs));
    const Location where{"python", 0, 0};
    for (int i = 0; i < num_envs; ++i) {
      ConfigNode node = env_section(task, backend, env_keys);
      envs_.push_back(registry_->make_env(node));
    }
    const EnvInfo& info = envs_[0]->info();
    ConfigNode context = config_node(context_section, "context");
    if (context.find("sampler") == nullptr)
      context.set("sampler", ConfigNode::scalar("uniform", where), where);
    space_ = configure_context_space(info.context_space, context, "context");
    sampler_ = registry_->make_context_sampler(context, SamplerArgs{space_}, "context");
    obs_dim_ = static_cast<int>(info.observation_space.dim());
    act_dim_ = static_cast<int>(info.action_space.dim());
    observations_.resize(num_envs);
    results_.resize(num_envs);
    next_context_.resize(num_envs);
    needs_reset_.assign(num_envs, true);
    episode_seeds_.resize(num_envs);
  }

  int num_envs() const { return static_cast<int>(envs_.size()); }
  const ContextSpace& context_space() const { return space_; }
  const EnvInfo& info() const {
    check_open();
    return envs_[0]->info();
  }

  // The contexts of the next resets: N x features (a row per env), or None for the sampler.
  void set_contexts(
      const std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>>&
          contexts) {
    check_open();
    if (!contexts) {
      for (auto& c : next_context_)
        c.reset();
      return;
    }
    if (contexts->ndim() != 2 || contexts->shape(0) != num_envs() ||
        contexts->shape(1) != static_cast<py::ssize_t>(space_.size()))
      throw py::value_error("set_contexts: an array of shape (" + std::to_string(num_envs()) +
                            ", " + std::to_string(space_.size()) + ") expected (a row per env)");
    for (int i = 0; i < num_envs(); ++i) {
      Context c;
      c.values.assign(contexts->data() + i * space_.size(),
                      contexts->data() + (i + 1) * space_.size());
      envs_[i]->info().context_space.validate(c);  // ContextError naming the feature
      next_context_[i] = c;
    }
  }

  py::tuple reset(std::uint64_t seed) {
    check_open();
    rng_ = Rng(seed);
    for (int i = 0; i < num_envs(); ++i)
      episode_seeds_[i] = Rng::derive(Rng::derive(seed, "vector-env").next_u64() + i, "episodes");
    for (int i = 0; i < num_envs(); ++i)
      prepare_reset(i);
    {
      py::gil_scoped_release release;
      run_split([&](int i) { envs_[i]->reset(observations_[i]); });
    }
    for (int i = 0; i < num_envs(); ++i)
      needs_reset_[i] = false;
    started_ = true;
    return py::make_tuple(observation_array(), contexts_array());
  }

  py::tuple step(const py::array_t<float, py::array::c_style | py::array::forcecast>& actions) {
    check_open();
    if (!started_)
      throw Error(info().task + ": step() before reset()");
    if (actions.ndim() != 2 || actions.shape(0) != num_envs() || actions.shape(1) != act_dim_)
      throw py::value_error(info().task + ": actions of shape (" + std::to_string(num_envs()) +
                            ", " + std::to_string(act_dim_) + ") expected");
    const float* a = actions.data();
    for (py::ssize_t k = 0; k < actions.size(); ++k) {
      if (std::isnan(a[k]))
        throw py::value_error(info().task + ": the actions hold NaN (env " +
                              std::to_string(k / act_dim_) + ")");
    }
    // Contexts and seeds of the envs that reset now, drawn in env order on this thread: the
    // same draws whatever the thread count.
    std::vector<char> resetting(num_envs(), 0);
    for (int i = 0; i < num_envs(); ++i) {
      if (needs_reset_[i]) {
        resetting[i] = 1;
        prepare_reset(i);
      }
    }
    {
      py::gil_scoped_release release;
      run_split([&](int i) {
        if (resetting[i]) {
          envs_[i]->reset(observations_[i]);
          results_[i].reward = 0;
          results_[i].terminated = results_[i].truncated = false;
        } else {
          envs_[i]->step(std::span<const float>(a + i * act_dim_, act_dim_), results_[i]);
          observations_[i] = results_[i].observation;
        }
      });
    }
    py::array_t<double> rewards(num_envs());
    py::array_t<bool> terminated(num_envs()), truncated(num_envs());
    for (int i = 0; i < num_envs(); ++i) {
      rewards.mutable_at(i) = results_[i].reward;
      terminated.mutable_at(i) = results_[i].terminated;
      truncated.mutable_at(i) = results_[i].truncated;
      needs_reset_[i] = results_[i].terminated || results_[i].truncated;
    }
    return py::make_tuple(observation_array(), rewards, terminated, truncated, contexts_array());
  }

  // The contexts in force, normalized to [-1, 1] over this VectorEnv's train ranges (what the
  // oracle sees): num_envs x features.
  py::array_t<float> normalized_contexts() const {
    check_open();
    py::array_t<float> out(
        {static_cast<py::ssize_t>(num_envs()), static_cast<py::ssize_t>(space_.size())});
    for (int i = 0; i < num_envs(); ++i)
      space_.normalize_into(envs_[i]->context(), out.mutable_data() + i * space_.size());
    return out;
  }

  void close() {
    envs_.clear();
    closed_ = true;
  }
  bool closed() const { return closed_; }
  int threads() const { return pool_.threads(); }

 private:
  void check_open() const {
    if (closed_)
      throw Error("the VectorEnv is closed: make a new one");
  }

  void prepare_reset(int i) {
    const Context c = next_context_[i] ? *next_context_[i] : sampler_->sample(rng_);
    next_context_[i].reset();
    envs_[i]->set_context(c);
    envs_[i]->seed(episode_seeds_[i].next_u64());
  }

  template <typename F>
  void run_split(F&& f) {
    const int n = num_envs(), half = (n + 1) / 2;
    pool_.run(
        [&] {
          for (int i = 0; i < half; ++i)
            f(i);
        },
        [&] {
          for (int i = half; i < n; ++i)
            f(i);
        });
  }

  py::array_t<float> observation_array() const {
    py::array_t<float> out(
        {static_cast<py::ssize_t>(num_envs()), static_cast<py::ssize_t>(obs_dim_)});
    for (int i = 0; i < num_envs(); ++i)
      std::copy(observations_[i].data(), observations_[i].data() + obs_dim_,
                out.mutable_data() + i * obs_dim_);
    return out;
  }

  py::array_t<double> contexts_array() const {
    py::array_t<double> out(
        {static_cast<py::ssize_t>(num_envs()), static_cast<py::ssize_t>(space_.size())});
    for (int i = 0; i < num_envs(); ++i) {
      const Context& c = envs_[i]->context();
      std::copy(c.values.begin(), c.values.end(), out.mutable_data() + i * space_.size());
    }
    return out;
  }

  std::shared_ptr<const Registry> registry_;
  std::vector<std::shared_ptr<Env>> envs_;
  std::shared_ptr<ContextSampler> sampler_;
  ContextSpace space_;
  WorkerPool pool_;
  Rng rng_;
  std::vector<Rng> episode_seeds_;
  std::vector<Eigen::VectorXf> observations_;
  std::vector<StepResult> results_;
  std::vector<std::optional<Context>> next_context_;
  std::vector<bool> needs_reset_;
  int obs_dim_ = 0, act_dim_ = 0;
  bool started_ = false, closed_ = false;
};

// A trained run's policy (its model/ folder, or a snapshot's): the agent acting on [s, z], the
// encoder giving q(z | window), and the grid evaluation of `bcpo eval`.
class PyRun {
 public:
  PyRun(const std::string& run_dir, std::optional<std::int64_t> snapshot)
      : model_(load_run_model(run_dir, snapshot)) {
    const EnvInfo& info = model_.run.eval_env->info();
    observation_dim_ = static_cast<int>(info.observation_space.dim());
    action_dim_ = static_cast<int>(info.action_space.dim());
    Encoder* encoder = model_.run.encoder.get();
    latent_dim_ = encoder ? encoder->latent_dim() : 0;
    window_ = encoder ? encoder->window_length() : 0;
  }

  py::dict info() const {
    const EnvInfo& i = model_.run.eval_env->info();
    py::dict out;
    out["task"] = i.task;
    out["backend"] = i.backend;
    out["observation_dim"] = observation_dim_;
    out["action_dim"] = action_dim_;
    out["latent_dim"] = latent_dim_;
    out["window"] = window_;
    out["window_start"] = model_.run.window.start;
    out["window_actions"] = bcpo::to_string(model_.run.window.actions);
    out["env_keys"] = env_keys();
    out["uses_true_context"] = model_.run.encoder ? model_.run.encoder->uses_true_context() : false;
    py::list names;
    for (const auto& f : model_.run.context_space.features())
      names.append(f.name);
    out["context_features"] = names;
    return out;
  }

  // The run's env section without backend and task, as bcpo.make's **env_keys: numbers, bools
  // and strings; None where a key holds a list or map (bcpo.make takes scalars only).
  py::object env_keys() const {
    py::dict out;
    const ConfigNode* env = model_.config.find("env");
    if (env == nullptr)
      return out;
    for (const auto& e : env->entries()) {
      if (e.key == "backend" || e.key == "task")
        continue;
      if (!e.value.is_scalar())
        return py::none();
      const std::string& text = e.value.text();
      if (text == "true" || text == "false")
        out[py::str(e.key)] = text == "true";
      else if (const auto i = parse_integer(e.value))
        out[py::str(e.key)] = *i;
      else if (const auto x = parse_number(e.value))
        out[py::str(e.key)] = *x;
      else
        out[py::str(e.key)] = text;
    }
    return out;
  }

  // The k actions train.window_actions: probe plays in O_k (k x action_dim); empty (0 rows)
  // where the policy fills the window.
  py::array_t<float> probe_actions() const {
    const bool probe = model_.run.window.actions == WindowActions::probe;
    const py::ssize_t rows = probe ? window_ : 0;
    py::array_t<float> out({rows, static_cast<py::ssize_t>(action_dim_)});
    if (probe) {
      ProbeActions sequence(model_.run.window.probe_seed, model_.run.window.action_bounds,
                            model_.run.window.probe_scale);
      for (py::ssize_t t = 0; t < rows; ++t) {
        const std::span<const float> a = sequence.at(static_cast<int>(t));
        std::copy(a.begin(), a.end(), out.mutable_data(t, 0));
      }
    }
    return out;
  }

  // observations: B x obs_dim; latents: B x latent_dim (ignored without a latent).
  py::array_t<float> act(
      const py::array_t<float, py::array::c_style | py::array::forcecast>& obs,
      const std::optional<py::array_t<float, py::array::c_style | py::array::forcecast>>& z,
      bool deterministic, std::uint64_t seed) {
    if (obs.ndim() != 2 || obs.shape(1) != observation_dim_)
      throw py::value_error("act: observations of shape (B, " + std::to_string(observation_dim_) +
                            ") expected");
    const py::ssize_t batch = obs.shape(0);
    if (latent_dim_ > 0) {
      if (!z)
        throw py::value_error("act: this run's agent acts on z: give z of shape (B, " +
                              std::to_string(latent_dim_) + ") (encode() gives it)");
      if (z->ndim() != 2 || z->shape(0) != batch || z->shape(1) != latent_dim_)
        throw py::value_error("act: z of shape (" + std::to_string(batch) + ", " +
                              std::to_string(latent_dim_) + ") expected");
    }
    py::array_t<float> out({batch, static_cast<py::ssize_t>(action_dim_)});
    Rng rng = Rng::derive(seed, "python-act");
    const float* o = obs.data();
    const float* zz = latent_dim_ > 0 ? z->data() : nullptr;
    float* a = out.mutable_data();
    {
      py::gil_scoped_release release;
      for (py::ssize_t b = 0; b < batch; ++b) {
        model_.run.agent->act(
            std::span<const float>(o + b * observation_dim_, observation_dim_),
            std::span<const float>(zz ? zz + b * latent_dim_ : nullptr, latent_dim_), deterministic,
            rng, std::span<float>(a + b * action_dim_, action_dim_));
      }
    }
    return out;
  }

  // Windows of B episodes, n <= k steps each (a shorter window is masked as in training):
  // observations and next observations B x n x obs_dim, actions B x n x act_dim; contexts
  // (B x features, normalized) only for an encoder that reads the true context (the oracle).
  py::tuple encode(
      const py::array_t<float, py::array::c_style | py::array::forcecast>& observations,
      const py::array_t<float, py::array::c_style | py::array::forcecast>& actions,
      const py::array_t<float, py::array::c_style | py::array::forcecast>& next_observations,
      const std::optional<py::array_t<float, py::array::c_style | py::array::forcecast>>&
          contexts) {
    Encoder* encoder = model_.run.encoder.get();
    if (encoder == nullptr || latent_dim_ == 0)
      throw Error("encode: this run's policy has no encoder (a DR run acts on s alone)");
    const auto check = [&](const auto& a, int dim, const char* what) {
      if (a.ndim() != 3 || a.shape(2) != dim || a.shape(0) != observations.shape(0) ||
          a.shape(1) != observations.shape(1))
        throw py::value_error(std::string("encode: ") + what + " of shape (B, n, " +
                              std::to_string(dim) + ") expected, with B and n shared");
    };
    check(observations, observation_dim_, "observations");
    check(actions, action_dim_, "actions");
    check(next_observations, observation_dim_, "next_observations");
    const py::ssize_t batch = observations.shape(0), n = observations.shape(1);
    // n = 0: the empty window, the z a policy acts on before its first step.
    if (window_ > 0 && n > window_)
      throw py::value_error("encode: windows of 0 to " + std::to_string(window_) +
                            " steps (this encoder's k), got " + std::to_string(n));
    const ContextSpace& space = model_.run.context_space;
    Eigen::MatrixXf context_matrix =
        Eigen::MatrixXf::Zero(static_cast<Eigen::Index>(space.size()), batch);
    if (encoder->uses_true_context()) {
      if (!contexts || contexts->ndim() != 2 || contexts->shape(0) != batch ||
          contexts->shape(1) != static_cast<py::ssize_t>(space.size()))
        throw py::value_error(
            "encode: this encoder reads the true context: give contexts of "
            "shape (B, features), normalized to [-1, 1] over the train range");
      std::copy(contexts->data(), contexts->data() + batch * space.size(), context_matrix.data());
    }
    const int step_size = 2 * observation_dim_ + action_dim_;
    WindowBatch windows;
    const int k = window_ > 0 ? window_ : static_cast<int>(n);
    windows.steps = Eigen::MatrixXf::Zero(k * step_size, batch);
    windows.mask = Eigen::MatrixXf::Zero(k, batch);
    for (py::ssize_t b = 0; b < batch; ++b) {
      for (py::ssize_t t = 0; t < n; ++t) {
        float* slot = windows.steps.col(b).data() + t * step_size;
        const py::ssize_t at = (b * n + t);
        std::copy(observations.data() + at * observation_dim_,
                  observations.data() + (at + 1) * observation_dim_, slot);
        std::copy(actions.data() + at * action_dim_, actions.data() + (at + 1) * action_dim_,
                  slot + observation_dim_);
        std::copy(next_observations.data() + at * observation_dim_,
                  next_observations.data() + (at + 1) * observation_dim_,
                  slot + observation_dim_ + action_dim_);
        windows.mask(t, b) = 1.0f;
      }
    }
    Eigen::MatrixXf mean, log_std;
    {
      py::gil_scoped_release release;
      encoder->encode(windows, context_matrix, mean, log_std);
    }
    py::array_t<float> m({batch, static_cast<py::ssize_t>(latent_dim_)});
    py::array_t<float> s({batch, static_cast<py::ssize_t>(latent_dim_)});
    for (py::ssize_t b = 0; b < batch; ++b) {
      for (int d = 0; d < latent_dim_; ++d) {
        m.mutable_at(b, d) = mean(d, b);
        s.mutable_at(b, d) = log_std(d, b);
      }
    }
    return py::make_tuple(m, s);
  }

  // `bcpo eval RUN --grid G --episodes N --seed S [--backend B]` (backend "": the run's own).
  py::dict evaluate(const std::string& grid_text, int episodes, std::uint64_t seed,
                    const std::string& backend) {
    if (episodes < 1)
      throw py::value_error("evaluate: episodes must be >= 1, got " + std::to_string(episodes));
    const ContextSpace& space = model_.run.context_space;
    const TransferEnv transfer = env_on_backend(model_, backend);
    std::vector<GridPoint> grid = make_context_grid(transfer.grid_space, grid_text);
    for (GridPoint& p : grid)
      p.in_train = in_train_range(space, p.context);
    GridSummary summary;
    {
      py::gil_scoped_release release;
      summary = evaluate_grid(*transfer.env, *model_.run.agent, model_.run.encoder.get(), space,
                              grid, episodes, seed, {}, model_.run.window);
    }
    py::list points;
    for (const GridResult& r : summary.points) {
      py::dict p;
      p["context"] = context_dict(space, r.point.context);
      p["in_train"] = r.point.in_train;
      p["returns"] = r.returns;
      p["return_mean"] = r.mean();
      p["return_std"] = r.stddev();
      points.append(p);
    }
    py::dict out;
    out["backend"] = transfer.backend;
    out["dropped_keys"] = transfer.dropped_keys;
    out["grid"] = grid_text;
    out["episodes"] = episodes;
    out["seed"] = seed;
    out["points"] = points;
    out["in_dist_return"] = summary.in_dist_return;
    out["ood_return"] = summary.ood_return;
    return out;
  }

 private:
  RunModel model_;
  int observation_dim_ = 0, action_dim_ = 0, latent_dim_ = 0, window_ = 0;
};

// `bcpo config check`: the resolved config after every check `bcpo train` makes, nothing
// written.
std::string config_check(const std::string& file, std::vector<std::string> overrides) {
  const auto path = split_config_argument(file, overrides);
  return to_yaml(check_run_config(path, overrides).root);
}

std::atomic<int> train_stop{0};

extern "C" void on_train_interrupt(int signal) {
  train_stop.store(signal);
}

// `bcpo train` in this process: the run folder, once the trainer returns. Ctrl-C (SIGINT) or
// SIGTERM during the run: the episode finishes, the checkpoint is written, KeyboardInterrupt is
// raised naming the folder to resume.
std::string train(const std::string& file, const std::vector<std::string>& overrides,
                  const std::string& out, bool overwrite, const std::string& resume, bool quiet) {
  TrainSession session = open_train_session(TrainRequest{file, overrides, out, resume, overwrite});
  for (const std::string& warning : session.shadow_warnings)
    std::fprintf(stderr, "warning: %s\n", warning.c_str());
  const RunDirLock lock(session.dir);
  std::function<void(const std::string&)> log;
  if (!quiet)
    log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  Trainer trainer(session.root, session.run, session.dir, log, session.registry.get());
  if (session.resuming)
    trainer.resume(checkpoint_path(session.dir));
  train_stop.store(0);
  trainer.set_stop_flag(&train_stop);
  TrainSummary summary;
  {
    // Python's own handlers only set a flag that is read with the GIL held: while the trainer
    // runs without it, these stop it at the next episode end instead.
    auto previous_int = std::signal(SIGINT, on_train_interrupt);
    auto previous_term = std::signal(SIGTERM, on_train_interrupt);
    try {
      py::gil_scoped_release release;
      summary = trainer.run();
    } catch (...) {
      std::signal(SIGINT, previous_int);
      std::signal(SIGTERM, previous_term);
      rethrow_as_core_error();
    }
    std::signal(SIGINT, previous_int);
    std::signal(SIGTERM, previous_term);
  }
  if (summary.interrupted) {
    PyErr_SetString(PyExc_KeyboardInterrupt,
                    ("training interrupted at step " + std::to_string(summary.total_steps) +
                     "; the checkpoint is written: bcpo.train(resume=\"" + session.dir.string() +
                     "\") continues it")
                        .c_str());
    throw py::error_already_set();
  }
  return session.dir.string();
}

// "file:12:3: key 'train.batch_size': ..." -> file, line, key; the key also from "... unknown
// key 'env.x' ..." without a location, or from a dotted name and a colon after it.
void set_config_attributes(py::object& error, const std::string& message) {
  static const std::regex located(R"(^(.+?):(\d+)(?::\d+)?: )");
  static const std::regex named_key(R"(key '([^']+)')");
  static const std::regex leading_key(R"(^([A-Za-z_][\w.\[\]-]*):)");
  py::object none = py::none();
  error.attr("file") = none;
  error.attr("line") = none;
  error.attr("key") = none;
  std::smatch m;
  std::string rest = message;
  if (std::regex_search(message, m, located)) {
    error.attr("file") = m[1].str();
    error.attr("line") = std::stoi(m[2].str());
    rest = m.suffix().str();
  }
  if (std::regex_search(rest, m, named_key))
    error.attr("key") = m[1].str();  // "key 'train.batch_size': ..."
  else if (std::regex_search(rest, m, leading_key))
    error.attr("key") = m[1].str();  // "train.batch_size: ..."
}

}  // namespace
}  // namespace bcpo::python

PYBIND11_MODULE(_bcpo, m) {
  using namespace bcpo::python;
  m.doc() = "C++ core of the bcpo package (use `import bcpo`)";
  m.attr("version") = bcpo::kVersion;
  m.attr("plugin_api_version") = bcpo::kPluginApiVersion;

  static py::exception<bcpo::Error> error(m, "Error", PyExc_RuntimeError);
  static py::object config_error = py::reinterpret_steal<py::object>(PyErr_NewException(
      "bcpo.ConfigError", py::make_tuple(error, py::handle(PyExc_ValueError)).ptr(), nullptr));
  static py::object context_error = py::reinterpret_steal<py::object>(PyErr_NewException(
      "bcpo.ContextError", py::make_tuple(error, py::handle(PyExc_ValueError)).ptr(), nullptr));
  static py::object plugin_error = py::reinterpret_steal<py::object>(PyErr_NewException(
      "bcpo.PluginError", py::make_tuple(error, py::handle(PyExc_LookupError)).ptr(), nullptr));
  m.attr("ConfigError") = config_error;
  m.attr("ContextError") = context_error;
  m.attr("PluginError") = plugin_error;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p)
        std::rethrow_exception(p);
    } catch (const bcpo::ConfigError& e) {
      py::object instance = config_error(e.what());
      set_config_attributes(instance, e.what());
      PyErr_SetObject(config_error.ptr(), instance.ptr());
    } catch (const bcpo::ContextError& e) {
      PyErr_SetString(context_error.ptr(), e.what());
    } catch (const bcpo::PluginError& e) {
      PyErr_SetString(plugin_error.ptr(), e.what());
    } catch (const bcpo::Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });

  py::class_<PyEnv>(m, "Env")
      .def(py::init<const std::string&, const std::string&, const py::dict&>(), py::arg("task"),
           py::arg("backend"), py::arg("env_keys"))
      .def("info", &PyEnv::info_dict)
      .def("set_context", &PyEnv::set_context)
      .def("context", &PyEnv::context)
      .def("normalized_context", &PyEnv::normalized_context)
      .def("seed", &PyEnv::seed)
      .def("reset", &PyEnv::reset)
      .def("step", &PyEnv::step)
      .def("total_mass", &PyEnv::total_mass)
      .def("render", &PyEnv::render, py::arg("width"), py::arg("height"), py::arg("renderer"))
      .def("close", &PyEnv::close)
      .def_property_readonly("closed", &PyEnv::closed);

  py::class_<PyVectorEnv>(m, "VectorEnv")
      .def(py::init<const std::string&, int, const std::string&, const py::dict&, const py::dict&,
                    int>(),
           py::arg("task"), py::arg("num_envs"), py::arg("backend"), py::arg("env_keys"),
           py::arg("context"), py::arg("threads"))
      .def("info",
           [](const PyVectorEnv& v) {
             // The features with this VectorEnv's train ranges (its `train=`), not the task's.
             return env_info_dict(v.info(), v.context_space());
           })
      .def("set_contexts", &PyVectorEnv::set_contexts)
      .def("normalized_contexts", &PyVectorEnv::normalized_contexts)
      .def("reset", &PyVectorEnv::reset)
      .def("step", &PyVectorEnv::step)
      .def("close", &PyVectorEnv::close)
      .def_property_readonly("num_envs", &PyVectorEnv::num_envs)
      .def_property_readonly("threads", &PyVectorEnv::threads)
      .def_property_readonly("closed", &PyVectorEnv::closed);

  py::class_<PyRun>(m, "Run")
      .def(py::init<const std::string&, std::optional<std::int64_t>>(), py::arg("run_dir"),
           py::arg("snapshot") = py::none())
      .def("info", &PyRun::info)
      .def("probe_actions", &PyRun::probe_actions)
      .def("act", &PyRun::act, py::arg("observations"), py::arg("z"), py::arg("deterministic"),
           py::arg("seed"))
      .def("encode", &PyRun::encode, py::arg("observations"), py::arg("actions"),
           py::arg("next_observations"), py::arg("contexts"))
      .def("evaluate", &PyRun::evaluate, py::arg("grid"), py::arg("episodes"), py::arg("seed"),
           py::arg("backend"));

  m.def("config_check", &config_check, py::arg("config"), py::arg("overrides"));
  m.def("evaluation_seeds", &bcpo::evaluation_episode_seeds, py::arg("seed"), py::arg("episodes"));
  m.def("train", &train, py::arg("config"), py::arg("overrides"), py::arg("out"),
        py::arg("overwrite"), py::arg("resume"), py::arg("quiet"));

  m.def(
      "plugins",
      [] {
        py::list out;
        for (const auto& r : shared_registry()->plugins()) {
          py::dict d;
          d["name"] = r.entry.name;
          d["kind"] = bcpo::to_string(r.entry.kind);
          d["version"] = r.entry.version;
          d["description"] = r.entry.description;
          d["library"] = r.library_path.string();
          out.append(d);
        }
        return out;
      },
      "The plugins the registry finds: name, kind, version, description, library");
}
