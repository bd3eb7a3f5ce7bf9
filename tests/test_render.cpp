// Tests of videos: the GIF and PNG writers decoded back to the pixels they were given (a GIF
// decoder of our own below, zlib's inflate for PNG), the .mp4 container, errors and no
// half-written file; and the commands: bcpo render replays bcpo eval's episodes (the same
// returns), tiles runs and contexts, and bcpo env --render previews a task.
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#ifdef BCPO_TEST_LIBAV
extern "C" {
#include <libavformat/avformat.h>
}
#endif

#include "csv.hpp"
#include "message_of.hpp"
#include "run_command.hpp"

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/run_config.hpp"
#include "bcpo/run_model.hpp"
#include "bcpo/video.hpp"

namespace fs = std::filesystem;
using bcpo::test::message_of;
using Catch::Matchers::Contains;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path dir = bcpo::test::fresh_temp_dir("render", name);
  fs::create_directories(dir);
  return dir;
}

std::uint32_t be32(const std::string& s, std::size_t at) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(s[at])) << 24 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

int le16(const std::string& s, std::size_t at) {
  return static_cast<unsigned char>(s[at]) | static_cast<unsigned char>(s[at + 1]) << 8;
}

// An 8-bit RGB PNG without interlace (what encode_png writes) decoded with zlib.
bcpo::Image decode_png(const std::string& png) {
  REQUIRE(png.substr(0, 8) == std::string("\x89PNG\r\n\x1a\n", 8));
  bcpo::Image image;
  std::string idat;
  for (std::size_t at = 8; at + 8 <= png.size();) {
    const std::uint32_t length = be32(png, at);
    const std::string type = png.substr(at + 4, 4);
    const std::string data = png.substr(at + 8, length);
    const auto crc = crc32(0L, reinterpret_cast<const Bytef*>(png.data() + at + 4), length + 4);
    REQUIRE(be32(png, at + 8 + length) == crc);
    if (type == "IHDR") {
      image.resize(static_cast<int>(be32(data, 0)), static_cast<int>(be32(data, 4)));
      REQUIRE(data.substr(8, 5) == std::string("\x08\x02\x00\x00\x00", 5));
    } else if (type == "IDAT") {
      idat += data;
    }
    at += 12 + length;
  }
  const std::size_t row = static_cast<std::size_t>(image.width) * 3;
  std::string raw((row + 1) * static_cast<std::size_t>(image.height), '\0');
  uLongf size = raw.size();
  REQUIRE(uncompress(reinterpret_cast<Bytef*>(raw.data()), &size,
                     reinterpret_cast<const Bytef*>(idat.data()), idat.size()) == Z_OK);
  REQUIRE(size == raw.size());
  for (int y = 0; y < image.height; ++y) {
    REQUIRE(raw[static_cast<std::size_t>(y) * (row + 1)] == '\0');
    std::copy_n(raw.data() + static_cast<std::size_t>(y) * (row + 1) + 1, row,
                reinterpret_cast<char*>(image.pixel(0, y)));
  }
  return image;
}

// A GIF89a decoder for what GifWriter writes (a global palette, whole-screen frames), written
// from the format's description, independent of the encoder.
struct Gif {
  int width = 0, height = 0;
  bool loops = false;
  std::vector<bcpo::Image> frames;
  std::vector<int> delays;  // hundredths of a second
};

std::vector<std::uint8_t> lzw_decode(const std::string& data, int min_code_size,
                                     std::size_t count) {
  const int clear = 1 << min_code_size, end = clear + 1;
  std::vector<std::vector<std::uint8_t>> table;
  auto reset = [&] {
    table.assign(static_cast<std::size_t>(end + 1), {});
    for (int i = 0; i < clear; ++i)
      table[static_cast<std::size_t>(i)] = {static_cast<std::uint8_t>(i)};
  };
  reset();
  int code_size = min_code_size + 1;
  std::vector<std::uint8_t> out;
  std::uint32_t bits = 0;
  int bit_count = 0;
  std::size_t at = 0;
  int previous = -1;
  for (;;) {
    while (bit_count < code_size) {
      REQUIRE(at < data.size());
      bits |= static_cast<std::uint32_t>(static_cast<unsigned char>(data[at++])) << bit_count;
      bit_count += 8;
    }
    const int code = static_cast<int>(bits & ((1u << code_size) - 1));
    bits >>= code_size;
    bit_count -= code_size;
    if (code == clear) {
      reset();
      code_size = min_code_size + 1;
      previous = -1;
      continue;
    }
    if (code == end)
      break;
    std::vector<std::uint8_t> entry;
    if (code < static_cast<int>(table.size())) {
      entry = table[static_cast<std::size_t>(code)];
      if (previous >= 0) {
        auto added = table[static_cast<std::size_t>(previous)];
        added.push_back(entry[0]);
        table.push_back(added);
      }
    } else {
      REQUIRE(code == static_cast<int>(table.size()));
      REQUIRE(previous >= 0);
      entry = table[static_cast<std::size_t>(previous)];
      entry.push_back(entry[0]);
      table.push_back(entry);
    }
    out.insert(out.end(), entry.begin(), entry.end());
    if (static_cast<int>(table.size()) >= (1 << code_size) && code_size < 12)
      ++code_size;
    previous = code;
  }
  REQUIRE(out.size() == count);
  return out;
}

Gif decode_gif(const std::string& gif) {
  REQUIRE(gif.substr(0, 6) == "GIF89a");
  Gif g;
  g.width = le16(gif, 6);
  g.height = le16(gif, 8);
  const auto packed = static_cast<unsigned char>(gif[10]);
  REQUIRE((packed & 0x80) != 0);
  const std::size_t colours = std::size_t{1} << ((packed & 7) + 1);
  const std::size_t palette_at = 13;
  std::size_t at = palette_at + 3 * colours;
  int delay = 0;
  for (;;) {
    REQUIRE(at < gif.size());
    const auto block = static_cast<unsigned char>(gif[at]);
    if (block == 0x3b)
      break;
    if (block == 0x21) {
      const auto label = static_cast<unsigned char>(gif[at + 1]);
      if (label == 0xf9)
        delay = le16(gif, at + 4);
      if (label == 0xff && gif.substr(at + 3, 11) == "NETSCAPE2.0")
        g.loops = true;
      at += 2;
      while (gif[at] != 0)
        at += 1 + static_cast<unsigned char>(gif[at]);
      ++at;
      continue;
    }
    REQUIRE(block == 0x2c);
    REQUIRE(le16(gif, at + 5) == g.width);
    REQUIRE(le16(gif, at + 7) == g.height);
    const int min_code_size = static_cast<unsigned char>(gif[at + 10]);
    at += 11;
    std::string data;
    while (gif[at] != 0) {
      const auto n = static_cast<unsigned char>(gif[at]);
      data += gif.substr(at + 1, n);
      at += 1 + n;
    }
    ++at;
    const auto indices =
        lzw_decode(data, min_code_size, static_cast<std::size_t>(g.width) * g.height);
    bcpo::Image frame;
    frame.resize(g.width, g.height);
    for (std::size_t i = 0; i < indices.size(); ++i)
      for (int c = 0; c < 3; ++c)
        frame.rgb[3 * i + c] = static_cast<std::uint8_t>(gif[palette_at + 3 * indices[i] + c]);
    g.frames.push_back(std::move(frame));
    g.delays.push_back(delay);
  }
  return g;
}

// A picture of `colours` distinct colours scattered at random (LZW finds few repeats in it, so
// its table fills and is cleared many times).
bcpo::Image noisy_image(int w, int h, int colours, unsigned palette_seed, unsigned place_seed) {
  std::mt19937 colour_rng(palette_seed);
  std::vector<std::array<std::uint8_t, 3>> palette;
  for (int i = 0; i < colours; ++i) {
    palette.push_back({static_cast<std::uint8_t>(colour_rng()),
                       static_cast<std::uint8_t>(colour_rng()),
                       static_cast<std::uint8_t>(colour_rng())});
  }
  std::mt19937 rng(place_seed);
  bcpo::Image image;
  image.resize(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const auto& c = palette[rng() % palette.size()];
      std::copy(c.begin(), c.end(), image.pixel(x, y));
    }
  }
  return image;
}

using Result = bcpo::test::CommandResult;
Result run_cli(const std::string& args) {
  return bcpo::test::run_command("'" BCPO_EXE "' " + args);
}

// A run folder holding a freshly initialised BCPO model of the native CartPole.
fs::path model_dir(const std::string& name) {
  const fs::path dir = temp_dir(name);
  bcpo::ConfigNode config =
      bcpo::load_run_config(fs::path(BCPO_SOURCE_DIR "/configs/cartpole_native.yaml"),
                            {"env.max_steps=60", "agent.name=sac", "agent.actor_hidden=[16,16]",
                             "agent.critic_hidden=[16,16]", "encoder.name=kl",
                             "encoder.hidden=[16]", "encoder.window=5"});
  bcpo::Registry registry(bcpo::Registry::default_search_path(bcpo::config_plugin_path(config)));
  bcpo::RunComponents run = bcpo::resolve_run(config, registry);
  bcpo::save_run_model(dir, config, *run.agent, run.encoder.get());
  return dir;
}

bool renderer_built() {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  return registry.try_find(bcpo::PluginKind::renderer, "mujoco") != nullptr;
}

}  // namespace

TEST_CASE("a GIF decodes to the frames it was given, with their delays, looping") {
  const fs::path file = temp_dir("gif") / "noise.gif";
  // 200 colours: every colour has its own palette entry, so decoding is exact.
  const bcpo::Image first = noisy_image(120, 90, 200, 7, 1);
  const bcpo::Image second = noisy_image(120, 90, 200, 7, 2);  // the same colours, other places
  {
    auto writer = bcpo::open_video(file, 120, 90, 30);
    CHECK(writer->format() == "GIF");
    writer->add(first);
    writer->add(second);
    writer->finish();
  }
  const Gif gif = decode_gif(bcpo::test::read_file(file));
  CHECK(gif.width == 120);
  CHECK(gif.height == 90);
  CHECK(gif.loops);
  REQUIRE(gif.frames.size() == 2);
  CHECK(gif.frames[0].rgb == first.rgb);
  CHECK(gif.frames[1].rgb == second.rgb);
  // 30 fps in hundredths: 3, 3 (then 4), keeping the rate over the video.
  CHECK(gif.delays == std::vector<int>{3, 3});
}

TEST_CASE("a GIF frame with colours the first frame lacks gets the nearest palette colours") {
  const fs::path file = temp_dir("gif_new") / "two.gif";
  bcpo::Image grey, red;
  grey.resize(32, 32);
  std::fill(grey.rgb.begin(), grey.rgb.end(), std::uint8_t{128});
  red.resize(32, 32);
  for (int i = 0; i < 32 * 32; ++i) {
    red.rgb[3 * i] = 225;
    red.rgb[3 * i + 1] = 35;
    red.rgb[3 * i + 2] = 45;
  }
  auto writer = bcpo::open_video(file, 32, 32, 10);
  writer->add(grey);
  writer->add(red);
  writer->finish();
  const Gif gif = decode_gif(bcpo::test::read_file(file));
  REQUIRE(gif.frames.size() == 2);
  CHECK(gif.frames[0].rgb == grey.rgb);
  const auto* p = gif.frames[1].pixel(5, 5);
  CHECK(std::abs(p[0] - 225) + std::abs(p[1] - 35) + std::abs(p[2] - 45) < 30);  // the kept red
  CHECK(gif.delays == std::vector<int>{10, 10});
}

TEST_CASE("a PNG strip shows up to 8 frames spread evenly, first and last included") {
  const fs::path file = temp_dir("png") / "strip.png";
  auto writer = bcpo::open_video(file, 20, 16, 25);
  CHECK(writer->format() == "PNG strip");
  for (int k = 0; k < 37; ++k) {
    bcpo::Image frame;
    frame.resize(20, 16);
    std::fill(frame.rgb.begin(), frame.rgb.end(), static_cast<std::uint8_t>(k));
    writer->add(frame);
  }
  writer->finish();
  const bcpo::Image strip = decode_png(bcpo::test::read_file(file));
  CHECK(strip.width == 8 * 20 + 7 * 4);
  CHECK(strip.height == 16);
  std::vector<int> shown;
  for (int k = 0; k < 8; ++k)
    shown.push_back(strip.pixel(k * 24 + 3, 3)[0]);
  CHECK(shown.front() == 0);
  CHECK(shown.back() >= 32);  // the last frame kept (the stride doubles: 0, 4, ..., 36)
  CHECK(std::is_sorted(shown.begin(), shown.end()));
  CHECK(std::set<int>(shown.begin(), shown.end()).size() == 8);
  CHECK(strip.pixel(20, 3)[0] == 255);  // the white gap between frames
}

TEST_CASE("an .mp4 is an MP4 container with H.264 or MPEG-4 video, and no temporary left") {
  const fs::path dir = temp_dir("mp4");
  const fs::path file = dir / "video.mp4";
  if (!bcpo::video_mp4_available()) {
    CHECK_THAT(message_of<bcpo::Error>([&] { (void)bcpo::open_video(file, 64, 48, 30); }),
               Contains("libavcodec"));
    return;
  }
  {
    auto writer = bcpo::open_video(file, 65, 47, 30);  // odd sides are padded
    CHECK((writer->format() == "H.264" || writer->format() == "MPEG-4"));
    for (unsigned k = 0; k < 20; ++k)
      writer->add(noisy_image(65, 47, 50, 1, k));
    CHECK_FALSE(fs::exists(file));  // written under a temporary name until finish()
    writer->finish();
  }
  const std::string bytes = bcpo::test::read_file(file);
  REQUIRE(bytes.size() > 1000);
  CHECK(bytes.substr(4, 4) == "ftyp");
  CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 1);
#ifdef BCPO_TEST_LIBAV
  // Read back by libavformat: one video stream of 20 frames, 66x48 (padded), 30 fps.
  AVFormatContext* format = nullptr;
  REQUIRE(avformat_open_input(&format, file.c_str(), nullptr, nullptr) == 0);
  REQUIRE(avformat_find_stream_info(format, nullptr) >= 0);
  const int stream = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  REQUIRE(stream >= 0);
  const AVCodecParameters* codec = format->streams[stream]->codecpar;
  CHECK(codec->width == 66);
  CHECK(codec->height == 48);
  CHECK(av_q2d(format->streams[stream]->r_frame_rate) == Approx(30.0));
  AVPacket* packet = av_packet_alloc();
  int frames = 0;
  while (av_read_frame(format, packet) >= 0) {
    frames += packet->stream_index == stream;
    av_packet_unref(packet);
  }
  av_packet_free(&packet);
  avformat_close_input(&format);
  CHECK(frames == 20);
#endif
}

TEST_CASE("video errors name the file and leave nothing half-written") {
  const fs::path dir = temp_dir("errors");
  CHECK_THAT(message_of<bcpo::Error>([&] { (void)bcpo::open_video(dir / "v.avi", 64, 48, 30); }),
             Contains("v.avi") && Contains(".mp4, .gif or .png"));
  CHECK_THAT(message_of<bcpo::Error>([&] { (void)bcpo::open_video(dir / "no/v.gif", 64, 48, 30); }),
             Contains("no folder"));
  CHECK_THAT(message_of<bcpo::Error>([&] { (void)bcpo::open_video(dir / "v.gif", 64, 48, 0); }),
             Contains("frame rate 0"));
  CHECK_THAT(message_of<bcpo::Error>([&] { (void)bcpo::open_video(dir / "v.gif", 8, 48, 30); }),
             Contains("8x48"));
  {
    auto writer = bcpo::open_video(dir / "v.gif", 32, 32, 30);
    bcpo::Image wrong;
    wrong.resize(16, 32);
    CHECK_THAT(message_of<bcpo::Error>([&] { writer->add(wrong); }), Contains("16x32"));
    CHECK_THAT(message_of<bcpo::Error>([&] { writer->finish(); }), Contains("no frame"));
  }
  CHECK(fs::is_empty(dir));
}

TEST_CASE("bcpo render replays bcpo eval's episodes: one tile per context, the same returns") {
  if (!renderer_built()) {
    WARN("skipped: this build has no mujoco renderer (OSMesa)");
    return;
  }
  const fs::path run = model_dir("eval_run");
  const fs::path gif = run / "tiles.gif";
  const Result eval = run_cli("eval '" + run.string() + "' --grid 1:2:1 --episodes 2 --seed 5");
  REQUIRE(eval.exit_code == 0);
  const auto rows = bcpo::test::read_csv_rows(run / "eval_1-2-1.csv");
  const Result render = run_cli("render '" + run.string() +
                                "' --grid 1:2:1 --episodes 2 --seed 5 --size 64x48 --no-shadows "
                                "--out '" +
                                gif.string() + "'");
  INFO(render.output);
  REQUIRE(render.exit_code == 0);
  // Each tile's two returns average to eval.csv's return_mean of its point.
  const std::regex tile_line(R"(tile (\d+): .* return ([-0-9.]+), ([-0-9.]+) \()");
  std::vector<double> means;
  for (auto it = std::sregex_iterator(render.output.begin(), render.output.end(), tile_line);
       it != std::sregex_iterator(); ++it) {
    means.push_back(0.5 * (std::stod((*it)[2]) + std::stod((*it)[3])));
  }
  REQUIRE(rows.size() == 5);  // the header and the 4 points of a 3-feature 1:2:1 grid
  REQUIRE(means.size() == 4);
  const auto& header = rows[0];
  const auto column = std::find(header.begin(), header.end(), "return_mean") - header.begin();
  for (std::size_t p = 0; p < means.size(); ++p)
    CHECK(means[p] ==
          Approx(std::stod(rows[p + 1][static_cast<std::size_t>(column)])).margin(0.01));
  // The same run, contexts, seed and size: the same bytes from another process.
  const fs::path again = run / "again.gif";
  REQUIRE(run_cli("render '" + run.string() +
                  "' --grid 1:2:1 --episodes 2 --seed 5 --size 64x48 --no-shadows --out '" +
                  again.string() + "'")
              .exit_code == 0);
  CHECK(bcpo::test::read_file(again) == bcpo::test::read_file(gif));
  const Gif video = decode_gif(bcpo::test::read_file(gif));
  CHECK(video.width == 4 * 64 + 3 * 4);
  CHECK(video.height == 48);
  CHECK(video.frames.size() >= 2);
  CHECK_THAT(render.output, Contains("video: ") && Contains("GIF"));
}

TEST_CASE("bcpo render tiles runs down and contexts across, and refuses bad input") {
  if (!renderer_built()) {
    WARN("skipped: this build has no mujoco renderer (OSMesa)");
    return;
  }
  const fs::path a = model_dir("run_a"), b = model_dir("run_b");
  const fs::path png = a / "strip.png";
  const Result two = run_cli("render '" + a.string() + "' '" + b.string() +
                             "' --context pole_length=0.5 --context pole_length=1,pole_mass=0.2 "
                             "--backend mujoco --steps 20 --size 40x32 --no-shadows --out '" +
                             png.string() + "'");
  INFO(two.output);
  REQUIRE(two.exit_code == 0);
  CHECK_THAT(two.output, Contains("tile 4:") && Contains("on mujoco") &&
                             Contains("pole_mass=0.2 pole_length=1"));
  const bcpo::Image strip = decode_png(bcpo::test::read_file(png));
  CHECK(strip.height == 2 * 32 + 4);  // two runs, one under the other

  std::string run = "'";  // built in steps: GCC 12 warns falsely (-Wrestrict) on "'" + a.string()
  run += a.string();
  run += "'";
  const Result no_out = run_cli("render " + run);
  CHECK(no_out.exit_code != 0);
  CHECK_THAT(no_out.output, Contains("--out"));
  const Result bad_size = run_cli("render " + run + " --size 64 --out x.gif");
  CHECK(bad_size.exit_code != 0);
  CHECK_THAT(bad_size.output, Contains("--size 64"));
  const Result bad_feature = run_cli("render " + run + " --context mass=2 --out x.gif");
  CHECK(bad_feature.exit_code != 0);
  CHECK_THAT(bad_feature.output, Contains("--context mass=2") && Contains("mass"));
  const Result both = run_cli("render " + run + " --context pole_mass=0.2 --grid in --out x.gif");
  CHECK(both.exit_code != 0);
  CHECK_THAT(both.output, Contains("not both"));
  const Result format = run_cli("render " + run + " --out x.avi");
  CHECK(format.exit_code != 0);
  CHECK_THAT(format.output, Contains("x.avi"));
  const Result none = run_cli("render --out x.gif");
  CHECK(none.exit_code != 0);
  CHECK_THAT(none.output, Contains("RUN"));
}

TEST_CASE("bcpo env --render previews a task: the JSON on stdout, the video line on stderr") {
  if (!renderer_built()) {
    WARN("skipped: this build has no mujoco renderer (OSMesa)");
    return;
  }
  const fs::path dir = temp_dir("env");
  const fs::path gif = dir / "hopper.gif";
  std::string command = "('" BCPO_EXE
                        "' env hopper --backend bullet --steps 30 --zero-actions "
                        "--size 48x32 --render '";
  command += gif.string();
  command += "' 2>/dev/null)";  // stdout only: the JSON
  const Result out = bcpo::test::run_command(command);
  REQUIRE(out.exit_code == 0);
  CHECK(out.output.front() == '{');
  CHECK(out.output.find("video:") == std::string::npos);
  const Gif video = decode_gif(bcpo::test::read_file(gif));
  CHECK(video.width == 48);
  // 30 steps of 0.008 s at 30 fps: a frame every 4 steps, the last step included.
  CHECK(video.frames.size() >= 8);
  CHECK(video.frames.front().rgb != video.frames.back().rgb);  // the body fell
}

TEST_CASE("without OSMesa at run time rendering says what to install, and the env still runs") {
  if (!renderer_built()) {
    WARN("skipped: this build has no mujoco renderer (OSMesa)");
    return;
  }
  const fs::path dir = temp_dir("no_osmesa");
  const std::string missing = "BCPO_OSMESA_LIBRARY=/nonexistent/libOSMesa.so.8 ";
  const Result render = bcpo::test::run_command(
      missing + "'" BCPO_EXE "' env hopper --steps 5 --render '" + (dir / "x.gif").string() + "'");
  CHECK(render.exit_code != 0);
  CHECK_THAT(render.output, Contains("cannot load OSMesa") && Contains("libosmesa6"));
  CHECK(fs::is_empty(dir));
  const Result plain = bcpo::test::run_command(missing + "'" BCPO_EXE "' env hopper --steps 5");
  CHECK(plain.exit_code == 0);
  CHECK_THAT(plain.output, Contains("\"backend\": \"mujoco\""));
}
