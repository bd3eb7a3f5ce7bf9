#include "bcpo/nn/optim.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "bcpo/error.hpp"

namespace bcpo::nn {

namespace {
void check_options(const AdamOptions& o) {
  const auto bad = [](const std::string& what) { throw Error("Adam: " + what); };
  if (!(o.lr > 0) || !std::isfinite(o.lr))
    bad("lr must be > 0, got " + std::to_string(o.lr));
  if (!(o.beta1 >= 0 && o.beta1 < 1))
    bad("beta1 must be in [0, 1), got " + std::to_string(o.beta1));
  if (!(o.beta2 >= 0 && o.beta2 < 1))
    bad("beta2 must be in [0, 1), got " + std::to_string(o.beta2));
  if (!(o.eps > 0))
    bad("eps must be > 0, got " + std::to_string(o.eps));
  if (!(o.max_grad_norm >= 0)) {
    bad("max_grad_norm must be >= 0 (0 disables clipping), got " + std::to_string(o.max_grad_norm));
  }
}
}  // namespace

template <typename T>
Adam<T>::Adam(ParameterList<T> params, AdamOptions options)
    : params_(std::move(params)), options_(options) {
  check_options(options_);
  for (auto* p : params_) {
    m_.push_back(Matrix<T>::Zero(p->value.rows(), p->value.cols()));
    v_.push_back(Matrix<T>::Zero(p->value.rows(), p->value.cols()));
  }
  // Where the two threads' halves meet, in values over the parameters in order: at a tensor's
  // boundary near the middle when there is one (SAC's twin critics: each thread keeps its own
  // critic), else inside the tensor that spans the middle (an actor whose hidden layer holds
  // most of its values), a multiple of 16 values from that tensor's start. Eigen's vector path
  // (whose square root is not the scalar one's, bit for bit) then takes every value in either
  // half that it takes in the whole tensor, so the split changes no bit.
  Eigen::Index total = 0;
  for (const auto* p : params_)
    total += p->value.size();
  Eigen::Index first = 0, nearest_boundary = 0, inside = 0;
  for (const auto* p : params_) {
    if (std::abs(2 * first - total) < std::abs(2 * nearest_boundary - total))
      nearest_boundary = first;
    if (2 * first <= total && 2 * (first + p->value.size()) > total)
      inside = first + (total / 2 - first) / 16 * 16;
    first += p->value.size();
  }
  split_value_ = std::abs(2 * nearest_boundary - total) <= total / 8 ? nearest_boundary : inside;
  total_values_ = total;
}

template <typename T>
void Adam<T>::set_lr(double lr) {
  AdamOptions o = options_;
  o.lr = lr;
  check_options(o);
  options_ = o;
}

template <typename T>
T Adam<T>::step(WorkerPool* pool) {
  // The norm costs a pass over every gradient: computed only when clipping needs it.
  const T norm = options_.max_grad_norm > 0
                     ? clip_grad_norm(params_, static_cast<T>(options_.max_grad_norm))
                     : T(0);
  ++steps_;
  const double t = static_cast<double>(steps_);
  // PyTorch's form: p -= lr / bc1 * m / (sqrt(v) / sqrt(bc2) + eps).
  const T step_size = static_cast<T>(options_.lr / (1.0 - std::pow(options_.beta1, t)));
  const T inv_sqrt_bc2 = static_cast<T>(1.0 / std::sqrt(1.0 - std::pow(options_.beta2, t)));
  if (pool != nullptr && pool->threads() > 1) {
    pool->run([&] { update(0, split_value_, step_size, inv_sqrt_bc2); },
              [&] { update(split_value_, total_values_, step_size, inv_sqrt_bc2); });
  } else {
    update(0, total_values_, step_size, inv_sqrt_bc2);
  }
  return norm;
}

template <typename T>
void Adam<T>::prefetch_values(WorkerPool* pool) const {
  if (pool == nullptr || pool->threads() < 2)
    return;
  pool->run([&] { nn::prefetch_values(params_); }, [&] { nn::prefetch_values(params_); });
}

template <typename T>
void Adam<T>::update(Eigen::Index begin, Eigen::Index end, T step_size, T inv_sqrt_bc2) {
  const T b1 = static_cast<T>(options_.beta1);
  const T b2 = static_cast<T>(options_.beta2);
  const T eps = static_cast<T>(options_.eps);
  using Values = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;
  Eigen::Index first = 0;  // the flat index of params_[i]'s first value
  for (std::size_t i = 0; i < params_.size() && first < end; ++i) {
    const Eigen::Index size = params_[i]->value.size();
    const Eigen::Index lo = std::max(begin, first) - first,
                       hi = std::min(end, first + size) - first;
    first += size;
    if (lo >= hi)
      continue;
    Values g(params_[i]->grad.data() + lo, hi - lo);
    Values m(m_[i].data() + lo, hi - lo);
    Values v(v_[i].data() + lo, hi - lo);
    Values value(params_[i]->value.data() + lo, hi - lo);
    m = b1 * m + (T(1) - b1) * g;
    v = b2 * v + (T(1) - b2) * g.square();
    value -= step_size * m / (v.sqrt() * inv_sqrt_bc2 + eps);
  }
}

template <typename T>
void Adam<T>::save(ArchiveWriter& out, const std::string& prefix) const {
  out.add_integer(prefix + ".steps", steps_);
  for (std::size_t i = 0; i < params_.size(); ++i) {
    out.add(prefix + ".m." + params_[i]->name, m_[i]);
    out.add(prefix + ".v." + params_[i]->name, v_[i]);
  }
}

template <typename T>
std::string Adam<T>::check(const ArchiveReader& in, const std::string& prefix) const {
  constexpr std::uint8_t type = std::is_same_v<T, float> ? kFloat32Record : kFloat64Record;
  std::string problems;
  const std::string steps = in.check(prefix + ".steps", kInt64Record, 1, 1);
  if (!steps.empty()) {
    problems += "\n  " + steps;
  } else if (in.integer(prefix + ".steps") < 0) {
    problems += "\n  negative step count in '" + prefix + ".steps'";
  }
  for (std::size_t i = 0; i < params_.size(); ++i) {
    for (const char* which : {".m.", ".v."}) {
      const std::string why =
          in.check(prefix + which + params_[i]->name, type, m_[i].rows(), m_[i].cols());
      if (!why.empty())
        problems += "\n  " + why;
    }
  }
  return problems;
}

template <typename T>
void Adam<T>::load(const ArchiveReader& in, const std::string& prefix) {
  const std::string problems = check(in, prefix);
  if (!problems.empty()) {
    throw Error(in.source() + ": the optimizer state does not match this model:" + problems);
  }
  const std::int64_t steps = in.integer(prefix + ".steps");
  if (steps < 0)
    throw Error(in.source() + ": negative step count in '" + prefix + ".steps'");
  for (std::size_t i = 0; i < params_.size(); ++i) {
    in.get(prefix + ".m." + params_[i]->name, m_[i]);
    in.get(prefix + ".v." + params_[i]->name, v_[i]);
  }
  steps_ = steps;
}

template <typename T>
T global_grad_norm(const ParameterList<T>& params) {
  T sum = 0;
  for (const auto* p : params)
    sum += p->grad.squaredNorm();
  return std::sqrt(sum);
}

template <typename T>
T clip_grad_norm(const ParameterList<T>& params, T max_norm) {
  const T norm = global_grad_norm(params);
  const T scale = max_norm / (norm + T(1e-6));
  if (scale < T(1)) {
    for (auto* p : params)
      p->grad *= scale;
  }
  return norm;
}

template <typename T>
void polyak_update(const ParameterList<T>& source, const ParameterList<T>& target, T tau) {
  if (source.size() != target.size()) {
    throw Error("polyak_update: " + std::to_string(source.size()) + " source and " +
                std::to_string(target.size()) + " target parameters");
  }
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (source[i]->value.rows() != target[i]->value.rows() ||
        source[i]->value.cols() != target[i]->value.cols()) {
      throw Error("polyak_update: shapes of '" + source[i]->name + "' and '" + target[i]->name +
                  "' differ");
    }
    target[i]->value = (T(1) - tau) * target[i]->value + tau * source[i]->value;
  }
}

template <typename T>
void copy_parameters(const ParameterList<T>& source, const ParameterList<T>& target) {
  polyak_update(source, target, T(1));
}

double LrSchedule::scale(std::int64_t updates) const {
  if (!linear || horizon <= 0)
    return 1.0;
  const double done = std::min(1.0, static_cast<double>(updates) / static_cast<double>(horizon));
  return 1.0 - (1.0 - final_fraction) * done;
}

void declare_lr_schedule_keys(ConfigSchema& schema) {
  schema
      .string("lr_schedule", "constant",
              "learning rates: constant, or linear down to lr_final of them at the run's last "
              "planned update")
      .one_of({"constant", "linear"});
  schema.number("lr_final", 0.1, "with lr_schedule linear: the rates' fraction at the end")
      .greater_than(0)
      .at_most(1);
}

LrSchedule lr_schedule_from_config(const ConfigSection& section, std::int64_t planned_updates) {
  LrSchedule schedule;
  schedule.linear = section.string("lr_schedule") == "linear";
  schedule.final_fraction = section.number("lr_final");
  schedule.horizon = planned_updates;
  if (schedule.linear && planned_updates <= 0) {
    section.fail("lr_schedule",
                 "'linear' needs the updates the run plans ((train.total_steps - "
                 "train.warmup_steps) x train.updates_per_step), and there are none here "
                 "(train.total_steps is at most train.warmup_steps, or a benchmark or a test "
                 "plans none): use 'constant'");
  }
  return schedule;
}

template class Adam<float>;
template class Adam<double>;
template float global_grad_norm(const ParameterList<float>&);
template double global_grad_norm(const ParameterList<double>&);
template float clip_grad_norm(const ParameterList<float>&, float);
template double clip_grad_norm(const ParameterList<double>&, double);
template void polyak_update(const ParameterList<float>&, const ParameterList<float>&, float);
template void polyak_update(const ParameterList<double>&, const ParameterList<double>&, double);
template void copy_parameters(const ParameterList<float>&, const ParameterList<float>&);
template void copy_parameters(const ParameterList<double>&, const ParameterList<double>&);

}  // namespace bcpo::nn
