// The archive reader behind every checkpoint, agent.state and encoder.state: a file is read,
// every record is fetched by its type, and the records are loaded into a small network and
// its Adam state as a plugin's load() does (names and shapes checked before any copy).
#include <cstdlib>
#include <sstream>
#include <string>

#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/nn/serialize.hpp"
#include "fuzz_support.hpp"

namespace {

bcpo::nn::Mlp<float> small_net() {
  bcpo::Rng rng(1);
  return bcpo::nn::Mlp<float>({.input_dim = 3, .hidden = {4}, .output_dim = 2}, rng);
}

}  // namespace

// BCPO_FUZZ_WRITE_SEED=FILE writes a valid archive of what the target loads (the seed that
// lets the fuzzer reach past the header checks, regenerated when the format changes) and exits.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* out = std::getenv("BCPO_FUZZ_WRITE_SEED");
  if (out == nullptr)
    return 0;
  bcpo::nn::Mlp<float> net = small_net();
  bcpo::nn::Adam<float> adam(net.parameters(), {.lr = 1e-3});
  bcpo::nn::ArchiveWriter writer;
  bcpo::nn::save_parameters(writer, net.parameters(), "net");
  adam.save(writer, "net.adam");
  writer.add_integer("step", 42);
  writer.add_number("beta", 0.5);
  writer.add_bytes("config", "name: run\n");
  writer.write_file(out);
  std::exit(0);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace nn = bcpo::nn;
  bcpo::fuzz::expect_clean([&] {
    std::istringstream in(std::string(bcpo::fuzz::as_text(data, size)));
    const nn::ArchiveReader archive = nn::ArchiveReader::read(in, "fuzz.state");
    for (const std::string& name : archive.names()) {
      // Each accessor refuses a record of another type with a bcpo::Error.
      bcpo::fuzz::expect_clean([&] { (void)archive.integer(name); });
      bcpo::fuzz::expect_clean([&] { (void)archive.number(name); });
      bcpo::fuzz::expect_clean([&] { (void)archive.bytes(name); });
      bcpo::fuzz::expect_clean([&] {
        const auto [rows, cols] = archive.shape(name);
        if (rows * cols <= (1 << 20)) {
          nn::Matrix<float> m(rows, cols);
          archive.get(name, m);
        }
      });
    }
    nn::Mlp<float> net = small_net();
    nn::Adam<float> adam(net.parameters(), {.lr = 1e-3});
    nn::load_parameters(archive, net.parameters(), "net");
    adam.load(archive, "net.adam");
  });
  return 0;
}
