#pragma once
// What the agent plugins' tests (sac, td3) share: an agent built straight from a YAML section
// validated against its schema (to reach its networks), random transition batches, acting
// helpers, a metric by name and a network's parameter values. The encoders' (kl, infonce) build
// through plugin_from_yaml too and draw synthetic windows from synthetic_windows.hpp.
#include <string>
#include <string_view>
#include <vector>

#include <catch2/catch.hpp>

#include "bcpo/agent.hpp"
#include "bcpo/batch.hpp"
#include "bcpo/config.hpp"
#include "bcpo/metrics.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::test {

// make(section) on the section `name: <name>` + `yaml` of `kind` (agent, encoder), validated
// against `schema` with its defaults filled in, as the registry hands it to the plugin.
template <class Make>
auto plugin_from_yaml(const std::string& kind, const std::string& name, const ConfigSchema& schema,
                      const std::string& yaml, Make&& make) {
  ConfigNode node = parse_yaml("name: " + name + "\n" + yaml, "test.yaml");
  validate_section(node, kind, schema, kind + " plugin '" + name + "'", {"name"});
  const ConfigSection section(node, kind);
  return make(section);
}

// n random transitions: observations N(0, 1), actions U(-high, high), latents N(0, 1), rewards
// N(0, 1), a share `terminated_share` of them terminal.
inline TransitionBatch random_batch(int obs, int latent, int act, int n, Rng& rng, float high,
                                    double terminated_share) {
  TransitionBatch b;
  b.observations.resize(obs, n);
  b.next_observations.resize(obs, n);
  b.actions.resize(act, n);
  b.rewards.resize(n);
  b.terminated.resize(n);
  b.latents.resize(latent, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < obs; ++i) {
      b.observations(i, j) = static_cast<float>(rng.normal());
      b.next_observations(i, j) = static_cast<float>(rng.normal());
    }
    for (int i = 0; i < act; ++i)
      b.actions(i, j) = static_cast<float>(rng.uniform(-high, high));
    for (int i = 0; i < latent; ++i)
      b.latents(i, j) = static_cast<float>(rng.normal());
    b.rewards[j] = static_cast<float>(rng.normal());
    b.terminated[j] = rng.uniform() < terminated_share ? 1.0f : 0.0f;
  }
  return b;
}

inline std::vector<float> act(Agent& agent, const std::vector<float>& obs,
                              const std::vector<float>& z, int act_dim, bool deterministic,
                              Rng& rng) {
  std::vector<float> a(static_cast<std::size_t>(act_dim));
  agent.act(obs, z, deterministic, rng, a);
  return a;
}

inline std::vector<float> act_det(Agent& agent, const std::vector<float>& obs,
                                  const std::vector<float>& z, int act_dim) {
  Rng rng(0);
  return act(agent, obs, z, act_dim, true, rng);
}

inline double metric(MetricsView m, std::string_view name) {
  for (const auto& x : m) {
    if (x.name == name)
      return x.value;
  }
  FAIL("no metric " << name);
  return 0;
}

inline double number_at(const ConfigNode& n, const char* key) {
  const ConfigNode* v = n.find(key);
  REQUIRE(v != nullptr);
  const auto x = parse_number(*v);
  REQUIRE(x.has_value());
  return *x;
}

inline std::vector<nn::Matrix<float>> parameter_values(nn::Mlp<float>& net) {
  std::vector<nn::Matrix<float>> out;
  for (auto* p : net.parameters())
    out.push_back(p->value);
  return out;
}

inline bool same_values(nn::Mlp<float>& net, const std::vector<nn::Matrix<float>>& values) {
  const auto p = net.parameters();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i]->value != values[i])
      return false;
  }
  return true;
}

}  // namespace bcpo::test
