// A trainable encoder that reports a loss but no I(C;Z) estimate (EncoderUpdate::mi_estimate
// left NaN), as a third-party encoder might: the trainer must warn, and refuse auto_window.
// z is the mean of the window's first observation coordinate (a function of the window only);
// update() changes nothing, which the contract allows.
#include <istream>
#include <memory>
#include <ostream>
#include <string>

#include "bcpo/error.hpp"
#include "bcpo/plugin.hpp"

namespace {

class SilentEncoder final : public bcpo::Encoder {
 public:
  explicit SilentEncoder(int window) : window_(window) {}
  int latent_dim() const override { return 1; }
  int window_length() const override { return window_; }
  bool trainable() const override { return true; }
  void encode(const bcpo::WindowBatch& windows, const Eigen::MatrixXf&, Eigen::MatrixXf& mean,
              Eigen::MatrixXf& log_std) override {
    const Eigen::Index n = windows.size();
    const Eigen::Index step_rows = windows.steps.rows() / window_;
    mean.setZero(1, n);
    log_std.setZero(1, n);
    for (Eigen::Index b = 0; b < n; ++b) {
      float count = 0;
      for (int t = 0; t < window_; ++t) {
        if (windows.mask(t, b) > 0) {
          mean(0, b) += windows.steps(t * step_rows, b);
          count += 1;
        }
      }
      if (count > 0)
        mean(0, b) /= count;
    }
  }
  bcpo::EncoderUpdate update(const bcpo::EncoderBatch&, double, bcpo::Rng&) override {
    bcpo::EncoderUpdate result;
    result.loss = 0.0;
    return result;
  }
  void save(std::ostream& out) const override { out << "silent " << window_ << '\n'; }
  void load(std::istream& in) override {
    std::string tag;
    in >> tag >> window_;
    if (tag != "silent")
      throw bcpo::Error("silent encoder: not its state");
  }

 private:
  int window_;
};

bcpo::PluginManifest manifest() {
  bcpo::ConfigSchema schema;
  schema.integer("window", 4, "k");
  schema.boolean("auto_window", false, "grow k (needs an I(C;Z) estimate)");
  schema.integer("max_window", 8, "largest k");
  return {{bcpo::encoder_plugin(
      "silent", "0.0.1", "a trainable encoder without an I(C;Z) estimate", schema,
      [](const bcpo::ConfigSection& section, const bcpo::EncoderArgs&) {
        return std::make_unique<SilentEncoder>(static_cast<int>(section.integer("window")));
      })}};
}

}  // namespace

BCPO_PLUGIN(manifest)
