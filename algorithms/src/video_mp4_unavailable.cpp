// open_mp4 in a build without libavcodec: refused, naming what to install.
#include "bcpo/error.hpp"
#include "video_mp4.hpp"

namespace bcpo {

bool video_mp4_available() {
  return false;
}

std::unique_ptr<VideoWriter> open_mp4(const std::filesystem::path& file, int, int, int) {
  throw Error(file.string() +
              ": this build writes no .mp4 (it was built without libavcodec: install "
              "libavcodec-dev libavformat-dev libswscale-dev, e.g. with scripts/install-deps.sh, "
              "and rebuild); .gif and .png need nothing more");
}

}  // namespace bcpo
