// The GIF and PNG-strip writers, and open_video's choice by extension (video.hpp). The .mp4
// writer is in video_mp4.cpp (libavcodec) or video_mp4_unavailable.cpp.
#include "bcpo/video.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "video_mp4.hpp"

namespace bcpo {
namespace {

void check_frame(const Image& frame, int width, int height, const std::filesystem::path& file) {
  if (frame.width != width || frame.height != height ||
      frame.rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
    throw Error(file.string() + ": a frame of " + std::to_string(frame.width) + "x" +
                std::to_string(frame.height) + " in a video of " + std::to_string(width) + "x" +
                std::to_string(height));
  }
}

void put16(std::string& out, int v) {
  out += static_cast<char>(v & 0xff);
  out += static_cast<char>((v >> 8) & 0xff);
}

void put32be(std::string& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out += static_cast<char>((v >> shift) & 0xff);
}

// --- PNG -------------------------------------------------------------------------------------

void png_chunk(std::string& out, const char* type, const std::string& data) {
  put32be(out, static_cast<std::uint32_t>(data.size()));
  std::string body = std::string(type, 4) + data;
  out += body;
  const auto crc =
      crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()));
  put32be(out, static_cast<std::uint32_t>(crc));
}

}  // namespace

std::string encode_png(const Image& image) {
  std::string header;
  put32be(header, static_cast<std::uint32_t>(image.width));
  put32be(header, static_cast<std::uint32_t>(image.height));
  header += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB, no interlace
  const std::size_t row = static_cast<std::size_t>(image.width) * 3;
  std::string raw;
  raw.reserve((row + 1) * static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) {
    raw += '\0';  // filter type none
    raw.append(reinterpret_cast<const char*>(image.pixel(0, y)), row);
  }
  uLongf size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &size,
                reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size()),
                6) != Z_OK) {
    throw Error("png: zlib compress2 failed");
  }
  packed.resize(size);
  std::string out("\x89PNG\r\n\x1a\n", 8);
  png_chunk(out, "IHDR", header);
  png_chunk(out, "IDAT", packed);
  png_chunk(out, "IEND", "");
  return out;
}

namespace {

// Keeps at most 2 * kept frames by doubling its stride, then lays `kept` of them side by side.
class PngStripWriter final : public VideoWriter {
 public:
  static constexpr std::size_t kShown = 8;

  PngStripWriter(std::filesystem::path file, int width, int height)
      : file_(std::move(file)), width_(width), height_(height) {}

  void add(const Image& frame) override {
    check_frame(frame, width_, height_, file_);
    if (seen_++ % stride_ != 0)
      return;
    frames_.push_back(frame);
    if (frames_.size() == 2 * kShown) {
      // Every other frame kept: the kept ones stay evenly spread.
      std::vector<Image> halved;
      for (std::size_t i = 0; i < frames_.size(); i += 2)
        halved.push_back(std::move(frames_[i]));
      frames_ = std::move(halved);
      stride_ *= 2;
    }
  }

  void finish() override {
    if (frames_.empty())
      throw Error(file_.string() + ": no frame to write");
    const std::size_t shown = std::min(kShown, frames_.size());
    const int gap = 4;
    Image strip;
    strip.resize(static_cast<int>(shown) * width_ + (static_cast<int>(shown) - 1) * gap, height_);
    std::fill(strip.rgb.begin(), strip.rgb.end(), std::uint8_t{255});
    for (std::size_t k = 0; k < shown; ++k) {
      // The first and the last frame, and the others evenly between.
      const std::size_t i = shown == 1 ? 0 : k * (frames_.size() - 1) / (shown - 1);
      const int x0 = static_cast<int>(k) * (width_ + gap);
      for (int y = 0; y < height_; ++y)
        std::copy_n(frames_[i].pixel(0, y), width_ * 3, strip.pixel(x0, y));
    }
    write_file_atomically(file_, encode_png(strip));
  }

  std::string format() const override { return "PNG strip"; }

 private:
  std::filesystem::path file_;
  int width_, height_;
  std::vector<Image> frames_;
  std::size_t seen_ = 0;
  std::size_t stride_ = 1;
};

// --- GIF -------------------------------------------------------------------------------------

using Color = std::array<std::uint8_t, 3>;

// A 256-colour palette by median cut of the first frame's distinct colours (weighted by their
// pixel counts; a colour is never split between two boxes, so a frame of at most 253 colours
// keeps them exactly), with black, white and a red (the overlay's text and the "ended" mark)
// kept for frames that bring new colours.
std::vector<Color> median_cut_palette(const Image& frame) {
  std::vector<std::uint32_t> packed(frame.rgb.size() / 3);
  for (std::size_t i = 0; i < packed.size(); ++i) {
    packed[i] = static_cast<std::uint32_t>(frame.rgb[3 * i]) << 16 |
                static_cast<std::uint32_t>(frame.rgb[3 * i + 1]) << 8 | frame.rgb[3 * i + 2];
  }
  std::sort(packed.begin(), packed.end());
  struct Weighted {
    Color colour;
    std::uint64_t count;
  };
  std::vector<Weighted> colours;
  for (std::size_t i = 0; i < packed.size();) {
    std::size_t j = i;
    while (j < packed.size() && packed[j] == packed[i])
      ++j;
    colours.push_back(
        {{static_cast<std::uint8_t>(packed[i] >> 16), static_cast<std::uint8_t>(packed[i] >> 8),
          static_cast<std::uint8_t>(packed[i])},
         j - i});
    i = j;
  }
  struct Box {
    std::size_t begin, end;
  };
  std::vector<Box> boxes{{0, colours.size()}};
  const std::size_t wanted = 253;
  auto range = [&](const Box& b, int c) {
    int lo = 255, hi = 0;
    for (std::size_t i = b.begin; i < b.end; ++i) {
      lo = std::min<int>(lo, colours[i].colour[c]);
      hi = std::max<int>(hi, colours[i].colour[c]);
    }
    return hi - lo;
  };
  while (boxes.size() < wanted) {
    // The box with the widest channel range, split at its pixel-weighted median.
    std::size_t best = boxes.size();
    int best_range = 0, channel = 0;
    for (std::size_t b = 0; b < boxes.size(); ++b) {
      if (boxes[b].end - boxes[b].begin < 2)
        continue;
      for (int c = 0; c < 3; ++c) {
        const int r = range(boxes[b], c);
        if (r > best_range) {
          best_range = r;
          best = b;
          channel = c;
        }
      }
    }
    if (best == boxes.size())
      break;  // every box holds one colour
    const Box box = boxes[best];
    const auto first = colours.begin() + static_cast<std::ptrdiff_t>(box.begin);
    const auto last = colours.begin() + static_cast<std::ptrdiff_t>(box.end);
    std::sort(first, last, [channel](const Weighted& x, const Weighted& y) {
      return x.colour[channel] < y.colour[channel];
    });
    std::uint64_t total = 0;
    for (auto it = first; it != last; ++it)
      total += it->count;
    std::size_t mid = box.begin + 1;
    for (std::uint64_t seen = first->count; mid + 1 < box.end && 2 * seen < total; ++mid)
      seen += colours[mid].count;
    boxes[best] = {box.begin, mid};
    boxes.push_back({mid, box.end});
  }
  std::vector<Color> palette{{0, 0, 0}, {255, 255, 255}, {220, 40, 40}};
  for (const Box& b : boxes) {
    std::array<std::uint64_t, 3> sum{};
    std::uint64_t n = 0;
    for (std::size_t i = b.begin; i < b.end; ++i) {
      for (int c = 0; c < 3; ++c)
        sum[c] += colours[i].colour[c] * colours[i].count;
      n += colours[i].count;
    }
    n = std::max<std::uint64_t>(n, 1);
    palette.push_back({static_cast<std::uint8_t>((sum[0] + n / 2) / n),
                       static_cast<std::uint8_t>((sum[1] + n / 2) / n),
                       static_cast<std::uint8_t>((sum[2] + n / 2) / n)});
  }
  palette.resize(256, Color{0, 0, 0});
  return palette;
}

// GIF's variable-length LZW (8-bit pixels: codes of 9 to 12 bits, least significant bit first,
// in sub-blocks of at most 255 bytes). One encoder per video: its table is cleared by a new
// generation, not reallocated, for each frame.
class LzwEncoder {
 public:
  void encode(const std::vector<std::uint8_t>& indices, std::string& out) {
    out_ = &out;
    reset();
    out += static_cast<char>(8);  // minimum code size
    emit(kClear);
    int prefix = indices.empty() ? 0 : indices[0];
    for (std::size_t i = 1; i < indices.size(); ++i) {
      const int k = indices[i];
      const int found = lookup(prefix, k);
      if (found >= 0) {
        prefix = found;
        continue;
      }
      emit(prefix);
      insert(prefix, k, ++max_code_);
      if (max_code_ >= (1 << code_size_) && code_size_ < 12)
        ++code_size_;
      if (max_code_ == 4095) {
        emit(kClear);
        reset();
      }
      prefix = k;
    }
    emit(prefix);
    emit(kEnd);
    flush_bits();
    flush_block();
    out += '\0';  // block terminator
  }

 private:
  static constexpr int kClear = 256, kEnd = 257;
  static constexpr std::size_t kSlots = 8192;  // > 4096 codes: open addressing stays short

  void reset() {
    ++generation_;
    code_size_ = 9;
    max_code_ = kEnd;
  }
  std::size_t slot(int prefix, int k) const {
    return (static_cast<std::size_t>(prefix) * 256 + static_cast<std::size_t>(k)) * 2654435761u %
           kSlots;
  }
  int lookup(int prefix, int k) const {
    const std::uint32_t key =
        static_cast<std::uint32_t>(prefix) << 8 | static_cast<std::uint32_t>(k);
    for (std::size_t s = slot(prefix, k);; s = (s + 1) % kSlots) {
      if (stamp_[s] != generation_)
        return -1;
      if (keys_[s] == key)
        return codes_[s];
    }
  }
  void insert(int prefix, int k, int code) {
    std::size_t s = slot(prefix, k);
    while (stamp_[s] == generation_)
      s = (s + 1) % kSlots;
    stamp_[s] = generation_;
    keys_[s] = static_cast<std::uint32_t>(prefix) << 8 | static_cast<std::uint32_t>(k);
    codes_[s] = static_cast<std::int16_t>(code);
  }
  void emit(int code) {
    bits_ |= static_cast<std::uint32_t>(code) << bit_count_;
    bit_count_ += code_size_;
    while (bit_count_ >= 8) {
      byte(static_cast<std::uint8_t>(bits_ & 0xff));
      bits_ >>= 8;
      bit_count_ -= 8;
    }
  }
  void flush_bits() {
    if (bit_count_ > 0)
      byte(static_cast<std::uint8_t>(bits_ & 0xff));
    bits_ = 0;
    bit_count_ = 0;
  }
  void byte(std::uint8_t b) {
    block_[block_size_++] = b;
    if (block_size_ == 255)
      flush_block();
  }
  void flush_block() {
    if (block_size_ == 0)
      return;
    *out_ += static_cast<char>(block_size_);
    out_->append(reinterpret_cast<const char*>(block_.data()), block_size_);
    block_size_ = 0;
  }

  std::string* out_ = nullptr;
  int code_size_ = 9;
  int max_code_ = kEnd;
  std::uint32_t bits_ = 0;
  int bit_count_ = 0;
  std::array<std::uint8_t, 255> block_{};
  std::size_t block_size_ = 0;
  std::uint32_t generation_ = 0;
  std::vector<std::uint32_t> stamp_ = std::vector<std::uint32_t>(kSlots, 0);
  std::vector<std::uint32_t> keys_ = std::vector<std::uint32_t>(kSlots, 0);
  std::vector<std::int16_t> codes_ = std::vector<std::int16_t>(kSlots, 0);
};

class GifWriter final : public VideoWriter {
 public:
  GifWriter(std::filesystem::path file, int width, int height, int fps)
      : file_(std::move(file)), width_(width), height_(height), fps_(fps) {}

  void add(const Image& frame) override {
    check_frame(frame, width_, height_, file_);
    if (frames_ == 0)
      start(frame);
    indices_.resize(frame.rgb.size() / 3);  // kept: one allocation per video
    for (std::size_t i = 0; i < indices_.size(); ++i)
      indices_[i] = nearest(frame.rgb[3 * i], frame.rgb[3 * i + 1], frame.rgb[3 * i + 2]);
    // Delays in hundredths of a second, rounded so that the video keeps its frame rate.
    const int delay = static_cast<int>((frames_ + 1) * 100 / fps_ - frames_ * 100 / fps_);
    out_ += std::string("\x21\xf9\x04\x00", 4);  // graphic control: no disposal, no transparency
    put16(out_, delay);
    out_ += std::string("\x00\x00", 2);
    out_ += '\x2c';  // image descriptor: the whole screen, the global palette
    put16(out_, 0);
    put16(out_, 0);
    put16(out_, width_);
    put16(out_, height_);
    out_ += '\0';
    lzw_.encode(indices_, out_);
    ++frames_;
  }

  void finish() override {
    if (frames_ == 0)
      throw Error(file_.string() + ": no frame to write");
    out_ += '\x3b';
    write_file_atomically(file_, out_);
  }

  std::string format() const override { return "GIF"; }

 private:
  void start(const Image& first) {
    palette_ = median_cut_palette(first);
    out_ = "GIF89a";
    put16(out_, width_);
    put16(out_, height_);
    out_ += std::string("\xf7\x00\x00", 3);  // a global palette of 256 colours
    for (const Color& c : palette_)
      out_.append(reinterpret_cast<const char*>(c.data()), 3);
    // Loop for ever (the NETSCAPE2.0 application extension every viewer reads).
    out_ += std::string("\x21\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00", 19);
    cache_.assign(32 * 32 * 32, -1);
    exact_.assign(kExactSlots, ExactSlot{});
    for (std::size_t i = palette_.size(); i-- > 0;) {  // the first of equal colours wins
      const std::uint32_t key = static_cast<std::uint32_t>(palette_[i][0]) << 16 |
                                static_cast<std::uint32_t>(palette_[i][1]) << 8 | palette_[i][2];
      std::size_t s = (key * 2654435761u) % kExactSlots;
      while (exact_[s].used && exact_[s].key != key)
        s = (s + 1) % kExactSlots;
      exact_[s] = {true, key, static_cast<std::uint8_t>(i)};
    }
  }

  // A palette colour itself, else the nearest palette colour, cached per 5-bit cell (the cell's
  // first colour decides it).
  std::uint8_t nearest(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    const std::uint32_t key =
        static_cast<std::uint32_t>(r) << 16 | static_cast<std::uint32_t>(g) << 8 | b;
    for (std::size_t s = (key * 2654435761u) % kExactSlots; exact_[s].used;
         s = (s + 1) % kExactSlots) {
      if (exact_[s].key == key)
        return exact_[s].index;
    }
    const std::size_t cell = (static_cast<std::size_t>(r >> 3) << 10) |
                             (static_cast<std::size_t>(g >> 3) << 5) | (b >> 3);
    if (cache_[cell] >= 0)
      return static_cast<std::uint8_t>(cache_[cell]);
    int best = 0, best_distance = 1 << 30;
    for (std::size_t i = 0; i < palette_.size(); ++i) {
      const int dr = palette_[i][0] - r, dg = palette_[i][1] - g, db = palette_[i][2] - b;
      const int d = 2 * dr * dr + 4 * dg * dg + 3 * db * db;  // green weighs most to the eye
      if (d < best_distance) {
        best_distance = d;
        best = static_cast<int>(i);
      }
    }
    cache_[cell] = static_cast<std::int16_t>(best);
    return static_cast<std::uint8_t>(best);
  }

  std::filesystem::path file_;
  int width_, height_, fps_;
  std::string out_;
  struct ExactSlot {
    bool used = false;
    std::uint32_t key = 0;
    std::uint8_t index = 0;
  };
  static constexpr std::size_t kExactSlots = 1021;  // prime, > 4 x 256 palette colours
  std::vector<Color> palette_;
  std::vector<ExactSlot> exact_;
  std::vector<std::int16_t> cache_;
  std::vector<std::uint8_t> indices_;  // the frame being encoded, as palette indices
  LzwEncoder lzw_;
  long long frames_ = 0;
};

}  // namespace

std::unique_ptr<VideoWriter> open_video(const std::filesystem::path& file, int width, int height,
                                        int fps) {
  if (width < 16 || height < 16 || width > 16384 || height > 16384) {
    throw Error(file.string() + ": a video of " + std::to_string(width) + "x" +
                std::to_string(height) + " pixels (16 to 16384 a side)");
  }
  if (fps < 1 || fps > 120)
    throw Error(file.string() + ": frame rate " + std::to_string(fps) + " outside 1..120");
  const auto parent = file.parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent))
    throw Error(file.string() + ": no folder " + parent.string());
  const std::string ext = file.extension().string();
  if (ext == ".gif")
    return std::make_unique<GifWriter>(file, width, height, fps);
  if (ext == ".png")
    return std::make_unique<PngStripWriter>(file, width, height);
  if (ext == ".mp4")
    return open_mp4(file, width, height, fps);
  throw Error(file.string() + ": unknown video format '" + ext + "' (use .mp4, .gif or .png)");
}

}  // namespace bcpo
