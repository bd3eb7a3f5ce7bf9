#pragma once
// The .mp4 writer of open_video: video_mp4.cpp (libavcodec, libavformat, libswscale) or, in a
// build without them, video_mp4_unavailable.cpp, which refuses with how to get it.
#include <filesystem>
#include <memory>

#include "bcpo/video.hpp"

namespace bcpo {

std::unique_ptr<VideoWriter> open_mp4(const std::filesystem::path& file, int width, int height,
                                      int fps);

}  // namespace bcpo
