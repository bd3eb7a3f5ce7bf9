#pragma once
// Writing rendered frames to a file, the format picked by its extension:
//  - .mp4: H.264 (libx264 through libavcodec) or, where that encoder is missing, MPEG-4 part 2;
//    odd sizes are padded by one pixel (4:2:0 needs even sides);
//  - .gif: an animated GIF with one 256-colour palette for the whole video, taken from the
//    first frame (median cut), looping;
//  - .png: a strip of up to 8 frames spread evenly over the video, side by side.
// Every writer writes to a temporary name beside the file and renames it when finish() has
// written the last byte: a failed or interrupted render leaves no half-written video.
#include <filesystem>
#include <memory>
#include <string>

#include "bcpo/renderer.hpp"

namespace bcpo {

class VideoWriter {
 public:
  virtual ~VideoWriter() = default;
  // Every frame has the size given to open_video (bcpo::Error otherwise).
  virtual void add(const Image& frame) = 0;
  // Writes what is buffered, closes and renames the file; a writer not finished removes its
  // temporary file.
  virtual void finish() = 0;
  // "H.264", "MPEG-4", "GIF", "PNG strip"
  virtual std::string format() const = 0;
};

// Throws bcpo::Error naming the file for an unknown extension, an .mp4 in a build without
// libavcodec, a size or frame rate out of range, or a folder that cannot be written.
std::unique_ptr<VideoWriter> open_video(const std::filesystem::path& file, int width, int height,
                                        int fps);

// Whether this build writes .mp4.
bool video_mp4_available();

// One picture as PNG bytes (8-bit RGB).
std::string encode_png(const Image& image);

}  // namespace bcpo
