#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "bcpo/error.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/nn/serialize.hpp"

using Catch::Matchers::Contains;
using MatrixF = bcpo::nn::Matrix<float>;

namespace {

bcpo::nn::MlpSpec small_spec() {
  return {.input_dim = 3,
          .hidden = {8, 8},
          .output_dim = 2,
          .norm = bcpo::nn::Norm::layernorm,
          .activation = bcpo::nn::Activation::gelu};
}

std::string saved_model(bcpo::nn::Mlp<float>& mlp, bcpo::nn::Adam<float>* adam = nullptr) {
  bcpo::nn::ArchiveWriter writer;
  bcpo::nn::save_parameters(writer, mlp.parameters(), "net");
  if (adam != nullptr)
    adam->save(writer, "net.adam");
  std::ostringstream out;
  writer.write(out);
  return out.str();
}

bcpo::nn::ArchiveReader read(const std::string& bytes) {
  std::istringstream in(bytes);
  return bcpo::nn::ArchiveReader::read(in, "model.bin");
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const bcpo::Error& e) {
    return e.what();
  }
  FAIL("expected an error");
  return "";
}

}  // namespace

TEST_CASE("a save/load round trip gives bit-identical outputs and optimizer state") {
  bcpo::Rng rng(1), other_rng(2);
  bcpo::nn::Mlp<float> mlp(small_spec(), rng);
  bcpo::nn::Adam<float> adam(mlp.parameters(), {});
  const MatrixF x = MatrixF::Random(3, 5);
  // A few steps so the moments are not zero.
  for (int i = 0; i < 3; ++i) {
    adam.zero_grad();
    mlp.forward(x);
    mlp.backward(MatrixF::Ones(2, 5));
    adam.step();
  }
  const std::string bytes = saved_model(mlp, &adam);

  bcpo::nn::Mlp<float> copy(small_spec(), other_rng);
  bcpo::nn::Adam<float> copy_adam(copy.parameters(), {});
  const auto reader = read(bytes);
  bcpo::nn::load_parameters(reader, copy.parameters(), "net");
  copy_adam.load(reader, "net.adam");
  const MatrixF y1 = mlp.forward(x);
  const MatrixF y2 = copy.forward(x);
  CHECK(std::memcmp(y1.data(), y2.data(), sizeof(float) * y1.size()) == 0);
  CHECK(copy_adam.steps() == 3);
  // The next step is identical too: the moments came back exactly.
  for (auto* m : {&mlp, &copy}) {
    bcpo::nn::zero_grad(m->parameters());
    m->forward(x);
    m->backward(MatrixF::Ones(2, 5));
  }
  adam.step();
  copy_adam.step();
  const MatrixF z1 = mlp.forward(x);
  const MatrixF z2 = copy.forward(x);
  CHECK(std::memcmp(z1.data(), z2.data(), sizeof(float) * z1.size()) == 0);
}

TEST_CASE("a const network saves the same archive through its read-only parameters") {
  bcpo::Rng rng(5);
  bcpo::nn::Mlp<float> mlp(small_spec(), rng);
  const bcpo::nn::Mlp<float>& view = mlp;
  const bcpo::nn::ConstParameterList<float> read_only = view.parameters();
  const bcpo::nn::ParameterList<float> writable = mlp.parameters();
  REQUIRE(read_only.size() == writable.size());
  for (std::size_t i = 0; i < read_only.size(); ++i)
    CHECK(read_only[i] == writable[i]);
  CHECK(view.num_parameters() == 3 * 8 + 8 + 2 * 8 + 8 * 8 + 8 + 2 * 8 + 8 * 2 + 2);
  bcpo::nn::ArchiveWriter writer;
  bcpo::nn::save_parameters(writer, read_only, "net");
  std::ostringstream out;
  writer.write(out);
  CHECK(out.str() == saved_model(mlp));
}

TEST_CASE("a file with other shapes is refused, naming every mismatch, and changes nothing") {
  bcpo::Rng rng(1);
  bcpo::nn::Mlp<float> mlp(small_spec(), rng);
  const std::string bytes = saved_model(mlp);
  auto spec = small_spec();
  spec.hidden = {8, 16};
  bcpo::nn::Mlp<float> wider(spec, rng);
  const MatrixF before = wider.parameters()[0]->value;
  const std::string msg =
      error_of([&] { bcpo::nn::load_parameters(read(bytes), wider.parameters(), "net"); });
  CHECK_THAT(msg, Contains("model.bin") && Contains("do not match"));
  CHECK_THAT(msg, Contains("'net.mlp.hidden1.weight' is 8x8, expected 16x8"));
  CHECK_THAT(msg, Contains("'net.mlp.head.weight' is 2x8, expected 2x16"));
  CHECK(wider.parameters()[0]->value == before);  // not even the matching first layer
}

TEST_CASE("missing records and wrong prefixes are refused") {
  bcpo::Rng rng(1);
  bcpo::nn::Mlp<float> mlp(small_spec(), rng);
  const std::string bytes = saved_model(mlp);
  CHECK_THAT(error_of([&] { bcpo::nn::load_parameters(read(bytes), mlp.parameters(), "actor"); }),
             Contains("missing 'actor.mlp.hidden0.weight'"));
  bcpo::nn::Adam<float> adam(mlp.parameters(), {});
  CHECK_THAT(error_of([&] { adam.load(read(bytes), "net.adam"); }),
             Contains("optimizer state does not match") && Contains("missing 'net.adam.steps'"));
}

TEST_CASE("truncated, corrupted and foreign files are refused with the reason") {
  bcpo::Rng rng(1);
  bcpo::nn::Mlp<float> mlp(small_spec(), rng);
  const std::string bytes = saved_model(mlp);
  CHECK_THAT(error_of([&] { read(bytes.substr(0, bytes.size() / 2)); }),
             Contains("model.bin") && Contains("truncated"));
  CHECK_THAT(error_of([&] { read(bytes.substr(0, 10)); }), Contains("truncated or empty"));
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  CHECK_THAT(error_of([&] { read(flipped); }), Contains("corrupted"));
  std::string version = bytes;
  version[8] = 9;
  CHECK_THAT(error_of([&] { read(version); }), Contains("format version 9"));
  CHECK_THAT(error_of([&] { read("PK\x03\x04 not an archive at all, clearly"); }),
             Contains("wrong magic"));
  CHECK_THAT(error_of([&] { read(bytes + "extra"); }), Contains("corrupted"));
}

TEST_CASE("write_file replaces a file atomically and leaves no temporary behind") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("bcpo_archive_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "model.bin";
  bcpo::nn::ArchiveWriter first;
  first.add_integer("version", 1);
  first.write_file(path);
  bcpo::nn::ArchiveWriter second;
  second.add_integer("version", 2);
  second.add_number("pi", 3.25);
  second.write_file(path);
  const auto reader = bcpo::nn::ArchiveReader::read_file(path);
  CHECK(reader.integer("version") == 2);
  CHECK(reader.number("pi") == 3.25);
  for (const auto& entry : std::filesystem::directory_iterator(path.parent_path()))  // no temporary
    CHECK(entry.path().filename().string().rfind(path.filename().string() + ".tmp", 0) != 0);
  CHECK_THAT(error_of([&] { reader.integer("pi"); }), Contains("'pi' is float64, expected int64"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("bytes records round trip any content, and a wrong type is refused by name") {
  std::string blob(
      "state\0with\xff"
      "bytes",
      16);
  bcpo::nn::ArchiveWriter writer;
  writer.add_bytes("agent", blob);
  writer.add_bytes("empty", "");
  writer.add_integer("count", 3);
  std::stringstream stream;
  writer.write(stream);
  const auto reader = bcpo::nn::ArchiveReader::read(stream, "test");
  CHECK(reader.bytes("agent") == blob);
  CHECK(reader.bytes("empty").empty());
  CHECK_THROWS_WITH(reader.bytes("count"), Contains("'count' is int64, expected bytes"));
  CHECK_THROWS_WITH(reader.bytes("missing"), Contains("missing record 'missing'"));
}
