#include "bcpo/context.hpp"

#include <cmath>
#include <sstream>

#include "bcpo/error.hpp"

namespace bcpo {

ContextSpace::ContextSpace(std::vector<ContextFeature> features) : features_(std::move(features)) {
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const auto& f = features_[i];
    for (std::size_t j = 0; j < i; ++j) {
      if (features_[j].name == f.name)
        throw Error("context feature '" + f.name + "' declared twice");
    }
    const auto ordered = [](const Range& r) { return r.low <= r.high; };
    if (!ordered(f.valid) || !ordered(f.train) || !ordered(f.ood) || !ordered(f.extreme) ||
        !f.valid.contains(f.default_value) || !f.train.inside(f.valid) || !f.ood.inside(f.valid) ||
        !f.extreme.inside(f.valid)) {
      throw Error("context feature '" + f.name +
                  "': the default and the train, ood and extreme ranges must be ordered and lie "
                  "inside the validity bounds");
    }
  }
}

std::optional<std::size_t> ContextSpace::find(std::string_view name) const {
  for (std::size_t i = 0; i < features_.size(); ++i) {
    if (features_[i].name == name)
      return i;
  }
  return std::nullopt;
}

std::size_t ContextSpace::index_of(std::string_view name) const {
  if (auto i = find(name))
    return *i;
  std::string known;
  for (const auto& f : features_)
    known += (known.empty() ? "" : ", ") + f.name;
  throw ContextError("unknown context feature '" + std::string(name) +
                     "'; known features: " + (known.empty() ? "(none)" : known));
}

Context ContextSpace::defaults() const {
  Context c;
  c.values.reserve(features_.size());
  for (const auto& f : features_)
    c.values.push_back(f.default_value);
  return c;
}

Context ContextSpace::make(const std::vector<std::pair<std::string, double>>& named) const {
  Context c = defaults();
  for (const auto& [name, value] : named)
    c.values[index_of(name)] = value;
  validate(c);
  return c;
}

void ContextSpace::validate(const Context& context) const {
  if (context.values.size() != features_.size()) {
    throw ContextError("context has " + std::to_string(context.values.size()) +
                       " values, the environment has " + std::to_string(features_.size()) +
                       " context features");
  }
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const auto& f = features_[i];
    const double v = context.values[i];
    if (!std::isfinite(v) || !f.valid.contains(v)) {
      std::ostringstream msg;
      msg << "context feature '" << f.name << "' = " << v << " is outside its validity bounds ["
          << f.valid.low << ", " << f.valid.high << "]";
      throw ContextError(msg.str());
    }
  }
}

std::vector<double> ContextSpace::normalize(const Context& context) const {
  std::vector<double> out(features_.size(), 0.0);
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const Range& r = features_[i].train;
    // A fixed feature carries no information: map it to 0.
    out[i] = r.width() > 0 ? 2.0 * (context.values[i] - r.low) / r.width() - 1.0 : 0.0;
  }
  return out;
}

void ContextSpace::normalize_into(const Context& context, float* out) const {
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const Range& r = features_[i].train;
    out[i] = static_cast<float>(r.width() > 0 ? 2.0 * (context.values[i] - r.low) / r.width() - 1.0
                                              : 0.0);
  }
}

std::string ContextSpace::format(const Context& context) const {
  std::ostringstream out;
  for (std::size_t i = 0; i < features_.size() && i < context.values.size(); ++i) {
    if (i > 0)
      out << ' ';
    out << features_[i].name << '=' << context.values[i];
  }
  return out.str();
}

}  // namespace bcpo
