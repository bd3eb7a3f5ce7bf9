// The MJCF reader of the engine-neutral task model (what Bullet and Box2D build their worlds
// from): any XML must be read or refused with a bcpo::Error naming the file.
#include "bcpo/envs/task_model.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  bcpo::fuzz::expect_clean(
      [&] { (void)bcpo::envs::read_mjcf(bcpo::fuzz::as_text(data, size), "fuzz.xml"); });
  return 0;
}
