// The .mp4 writer: H.264 through libx264 (or MPEG-4 part 2), yuv420p, one encoder thread so the
// file is the same on every run, written to a temporary name and renamed at finish().
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include "bcpo/error.hpp"
#include "video_mp4.hpp"

namespace bcpo {
namespace {

std::string av_message(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, text, sizeof(text));
  return text;
}

class Mp4Writer final : public VideoWriter {
 public:
  Mp4Writer(std::filesystem::path file, int width, int height, int fps)
      : file_(std::move(file)),
        temporary_(file_.string() + ".part"),
        width_(width),
        height_(height),
        coded_width_(width + (width % 2)),
        coded_height_(height + (height % 2)) {
    try {
      open(fps);
    } catch (...) {
      close();
      std::filesystem::remove(temporary_);
      throw;
    }
  }

  ~Mp4Writer() override {
    close();
    if (!finished_)
      std::filesystem::remove(temporary_);
  }

  void add(const Image& image) override {
    if (image.width != width_ || image.height != height_)
      fail("a frame of " + std::to_string(image.width) + "x" + std::to_string(image.height));
    check(av_frame_make_writable(frame_), "av_frame_make_writable");
    // Padding (odd sizes): the last row and column repeated, in a copy; even sizes go as they are.
    const std::uint8_t* source[1] = {image.rgb.data()};
    if (coded_width_ != width_ || coded_height_ != height_) {
      padded_.resize(static_cast<std::size_t>(coded_width_) * coded_height_ * 3);
      for (int y = 0; y < coded_height_; ++y) {
        const int sy = std::min(y, height_ - 1);
        for (int x = 0; x < coded_width_; ++x) {
          const std::uint8_t* p = image.pixel(std::min(x, width_ - 1), sy);
          std::copy(p, p + 3,
                    padded_.data() + (static_cast<std::size_t>(y) * coded_width_ + x) * 3);
        }
      }
      source[0] = padded_.data();
    }
    const int stride[1] = {coded_width_ * 3};
    sws_scale(scaler_, source, stride, 0, coded_height_, frame_->data, frame_->linesize);
    frame_->pts = next_pts_++;
    send(frame_);
  }

  void finish() override {
    send(nullptr);
    check(av_write_trailer(format_), "av_write_trailer");
    check(avio_closep(&format_->pb), "closing the file");
    close();
    std::filesystem::rename(temporary_, file_);
    finished_ = true;
  }

  std::string format() const override { return codec_name_; }

 private:
  void open(int fps) {
    av_log_set_level(AV_LOG_ERROR);  // not libx264's statistics on stderr
    check(avformat_alloc_output_context2(&format_, nullptr, "mp4", temporary_.c_str()),
          "avformat_alloc_output_context2");
    const AVCodec* codec = avcodec_find_encoder_by_name("libx264");
    codec_name_ = "H.264";
    if (codec == nullptr) {
      codec = avcodec_find_encoder(AV_CODEC_ID_MPEG4);
      codec_name_ = "MPEG-4";
    }
    if (codec == nullptr)
      fail("libavcodec has neither an H.264 nor an MPEG-4 encoder");
    stream_ = avformat_new_stream(format_, nullptr);
    encoder_ = avcodec_alloc_context3(codec);
    if (stream_ == nullptr || encoder_ == nullptr)
      fail("out of memory");
    encoder_->width = coded_width_;
    encoder_->height = coded_height_;
    encoder_->time_base = AVRational{1, fps};
    encoder_->framerate = AVRational{fps, 1};
    encoder_->pix_fmt = AV_PIX_FMT_YUV420P;
    encoder_->gop_size = 2 * fps;
    encoder_->thread_count = 1;
    if (codec_name_ == "H.264") {
      av_opt_set(encoder_->priv_data, "preset", "medium", 0);
      av_opt_set(encoder_->priv_data, "crf", "23", 0);
    } else {
      encoder_->flags |= AV_CODEC_FLAG_QSCALE;
      encoder_->global_quality = FF_QP2LAMBDA * 4;
    }
    if (format_->oformat->flags & AVFMT_GLOBALHEADER)
      encoder_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    check(avcodec_open2(encoder_, codec, nullptr), "avcodec_open2");
    check(avcodec_parameters_from_context(stream_->codecpar, encoder_),
          "avcodec_parameters_from_context");
    stream_->time_base = encoder_->time_base;
    check(avio_open(&format_->pb, temporary_.c_str(), AVIO_FLAG_WRITE), "opening the file");
    check(avformat_write_header(format_, nullptr), "avformat_write_header");
    frame_ = av_frame_alloc();
    packet_ = av_packet_alloc();
    if (frame_ == nullptr || packet_ == nullptr)
      fail("out of memory");
    frame_->format = encoder_->pix_fmt;
    frame_->width = coded_width_;
    frame_->height = coded_height_;
    check(av_frame_get_buffer(frame_, 0), "av_frame_get_buffer");
    scaler_ =
        sws_getContext(coded_width_, coded_height_, AV_PIX_FMT_RGB24, coded_width_, coded_height_,
                       AV_PIX_FMT_YUV420P, SWS_BICUBIC, nullptr, nullptr, nullptr);
    if (scaler_ == nullptr)
      fail("sws_getContext failed");
  }

  // Sends a frame (nullptr: the end) and writes every packet the encoder has ready.
  void send(AVFrame* frame) {
    check(avcodec_send_frame(encoder_, frame), "avcodec_send_frame");
    for (;;) {
      const int got = avcodec_receive_packet(encoder_, packet_);
      if (got == AVERROR(EAGAIN) || got == AVERROR_EOF)
        return;
      check(got, "avcodec_receive_packet");
      av_packet_rescale_ts(packet_, encoder_->time_base, stream_->time_base);
      packet_->stream_index = stream_->index;
      check(av_interleaved_write_frame(format_, packet_), "writing a frame");
    }
  }

  void close() {
    sws_freeContext(scaler_);
    scaler_ = nullptr;
    av_frame_free(&frame_);
    av_packet_free(&packet_);
    avcodec_free_context(&encoder_);
    if (format_ != nullptr) {
      if (format_->pb != nullptr)
        avio_closep(&format_->pb);
      avformat_free_context(format_);
      format_ = nullptr;
    }
  }

  void check(int code, const char* what) {
    if (code < 0)
      fail(std::string(what) + ": " + av_message(code));
  }
  [[noreturn]] void fail(const std::string& what) { throw Error(file_.string() + ": " + what); }

  std::filesystem::path file_;
  std::string temporary_;
  int width_, height_, coded_width_, coded_height_;
  std::string codec_name_;
  AVFormatContext* format_ = nullptr;
  AVStream* stream_ = nullptr;
  AVCodecContext* encoder_ = nullptr;
  AVFrame* frame_ = nullptr;
  AVPacket* packet_ = nullptr;
  SwsContext* scaler_ = nullptr;
  std::vector<std::uint8_t> padded_;
  std::int64_t next_pts_ = 0;
  bool finished_ = false;
};

}  // namespace

bool video_mp4_available() {
  return true;
}

std::unique_ptr<VideoWriter> open_mp4(const std::filesystem::path& file, int width, int height,
                                      int fps) {
  return std::make_unique<Mp4Writer>(file, width, height, fps);
}

}  // namespace bcpo
