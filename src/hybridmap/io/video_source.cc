// A video file without poses (`--format video`, or a file with a video's extension): FFmpeg's
// libavformat demuxes it, libavcodec decodes it, libswscale converts each picture to RGB, and
// the calibration undistorts it. Frames are read in order (random access reopens the file when
// it must go back). Each frame's time is its presentation time stamp; a stream without time
// stamps (raw H.264) is taken at its nominal rate, or at the given one, with a warning.

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "hybridmap/core/log.h"
#include "hybridmap/io/sequence_internal.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap::io_internal {

namespace fs = std::filesystem;

namespace {

std::string AvError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, text, sizeof(text));
  return text;
}

// One open demuxer and decoder, reading forward.
class VideoDecoder {
 public:
  ~VideoDecoder() {
    sws_freeContext(sws_);
    av_frame_free(&frame_);
    av_packet_free(&packet_);
    avcodec_free_context(&codec_);
    avformat_close_input(&format_);
  }

  static StatusOr<std::unique_ptr<VideoDecoder>> Open(const fs::path& path) {
    auto d = std::unique_ptr<VideoDecoder>(new VideoDecoder());
    d->path_ = path;
    int rc = avformat_open_input(&d->format_, path.c_str(), nullptr, nullptr);
    if (rc < 0)
      return DataLossError(fmt::format("cannot open video {}: {}", Quoted(path), AvError(rc)));
    if ((rc = avformat_find_stream_info(d->format_, nullptr)) < 0)
      return DataLossError(fmt::format("cannot read video {}: {}", Quoted(path), AvError(rc)));
    const AVCodec* codec = nullptr;
    d->stream_ = av_find_best_stream(d->format_, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
    if (d->stream_ < 0 || codec == nullptr)
      return DataLossError(fmt::format("{} holds no video stream FFmpeg can decode", Quoted(path)));
    d->codec_ = avcodec_alloc_context3(codec);
    avcodec_parameters_to_context(d->codec_, d->format_->streams[d->stream_]->codecpar);
    d->codec_->thread_count = 1;  // the pipeline's thread budget
    if ((rc = avcodec_open2(d->codec_, codec, nullptr)) < 0)
      return DataLossError(fmt::format("cannot decode {}: {}", Quoted(path), AvError(rc)));
    d->frame_ = av_frame_alloc();
    d->packet_ = av_packet_alloc();
    return d;
  }

  const AVStream* stream() const { return format_->streams[stream_]; }

  // The next picture in presentation order as RGB, with its time stamp (in stream time base;
  // AV_NOPTS_VALUE when none); false at the end.
  StatusOr<bool> Next(ColorImage* image, std::int64_t* pts) {
    for (;;) {
      int rc = avcodec_receive_frame(codec_, frame_);
      if (rc == 0) {
        HM_RETURN_IF_ERROR(Convert(image));
        *pts = frame_->best_effort_timestamp;
        ++decoded_;
        return true;
      }
      if (rc == AVERROR_EOF) return false;
      if (rc != AVERROR(EAGAIN))
        return DataLossError(fmt::format("{}: decoding failed: {}", Quoted(path_), AvError(rc)));
      if (draining_) return false;
      rc = av_read_frame(format_, packet_);
      if (rc == AVERROR_EOF) {
        draining_ = true;
        avcodec_send_packet(codec_, nullptr);
        continue;
      }
      if (rc < 0)
        return DataLossError(fmt::format("{}: reading failed: {}", Quoted(path_), AvError(rc)));
      if (packet_->stream_index == stream_) {
        rc = avcodec_send_packet(codec_, packet_);
        if (rc < 0 && rc != AVERROR(EAGAIN) && rc != AVERROR_INVALIDDATA) {
          av_packet_unref(packet_);
          return DataLossError(fmt::format("{}: decoding failed: {}", Quoted(path_), AvError(rc)));
        }
      }
      av_packet_unref(packet_);
    }
  }

  int decoded() const { return decoded_; }

 private:
  VideoDecoder() = default;

  Status Convert(ColorImage* image) {
    const int w = frame_->width, h = frame_->height;
    sws_ = sws_getCachedContext(sws_, w, h, static_cast<AVPixelFormat>(frame_->format), w, h,
                                AV_PIX_FMT_RGB24, SWS_BILINEAR, nullptr, nullptr, nullptr);
    if (sws_ == nullptr) return InternalError(Quoted(path_) + ": cannot convert its pixels to RGB");
    *image = ColorImage(w, h);
    std::uint8_t* dst[1] = {reinterpret_cast<std::uint8_t*>(image->data())};
    const int dst_stride[1] = {3 * w};
    sws_scale(sws_, frame_->data, frame_->linesize, 0, h, dst, dst_stride);
    return Status::Ok();
  }

  fs::path path_;
  AVFormatContext* format_ = nullptr;
  AVCodecContext* codec_ = nullptr;
  AVFrame* frame_ = nullptr;
  AVPacket* packet_ = nullptr;
  SwsContext* sws_ = nullptr;
  int stream_ = -1;
  int decoded_ = 0;
  bool draining_ = false;
};

class VideoFrameSource final : public FrameSource {
 public:
  VideoFrameSource(fs::path path, std::vector<double> times, PinholeCamera camera,
                   std::shared_ptr<const Undistorter> undistorter,
                   const CameraCalibration& calibration)
      : path_(std::move(path)),
        times_(std::move(times)),
        camera_(camera),
        undistorter_(std::move(undistorter)),
        calibration_(calibration) {}

  int size() const override { return static_cast<int>(times_.size()); }
  std::string name() const override { return "video:" + path_.filename().string(); }
  bool has_depth() const override { return false; }
  bool has_poses() const override { return false; }
  StatusOr<TimedPose> ReadPose(int i) const override {
    HM_RETURN_IF_ERROR(CheckPosition(i));
    return TimedPose{times_[static_cast<size_t>(i)], Rigid3d()};
  }

  StatusOr<Frame> Read(int i) const override {
    HM_RETURN_IF_ERROR(CheckPosition(i));
    std::lock_guard<std::mutex> lock(mutex_);
    if (decoder_ == nullptr || decoder_->decoded() > i) {
      decoder_.reset();
      HM_ASSIGN_OR_RETURN(decoder_, VideoDecoder::Open(path_));
    }
    ColorImage image;
    std::int64_t pts = 0;
    while (decoder_->decoded() <= i) {
      HM_ASSIGN_OR_RETURN(const bool got, decoder_->Next(&image, &pts));
      if (!got) {
        return DataLossError(
            fmt::format("{} ended at frame {} of {}", Quoted(path_), decoder_->decoded(), size()));
      }
    }
    HM_RETURN_IF_ERROR(calibration_.CheckImageSize(
        image.width(), image.height(), fmt::format("frame {} of {}", i, Quoted(path_))));
    Frame frame;
    frame.index = i;
    frame.timestamp_s = times_[static_cast<size_t>(i)];
    frame.color_camera = camera_;
    if (undistorter_ != nullptr) {
      HM_ASSIGN_OR_RETURN(frame.color, undistorter_->Apply(image));
    } else {
      frame.color = std::move(image);
    }
    return frame;
  }

 private:
  Status CheckPosition(int i) const {
    if (i < 0 || i >= size()) {
      return InvalidArgumentError(
          fmt::format("frame position {} is outside [0, {}) of {}", i, size(), Quoted(path_)));
    }
    return Status::Ok();
  }

  const fs::path path_;
  const std::vector<double> times_;
  const PinholeCamera camera_;
  const std::shared_ptr<const Undistorter> undistorter_;
  const CameraCalibration calibration_;
  mutable std::mutex mutex_;
  mutable std::unique_ptr<VideoDecoder> decoder_;  // guarded by mutex_
};

}  // namespace

StatusOr<std::unique_ptr<FrameSource>> OpenVideo(const fs::path& path,
                                                 const UnposedInputOptions& options) {
  HM_RETURN_IF_ERROR(CheckFileExists(path, "video"));
  HM_ASSIGN_OR_RETURN(const CameraCalibration calibration,
                      LoadCameraCalibration(options.calibration));
  // One pass decodes every frame once for its time stamp and checks the size: a video that
  // does not decode fails here, not halfway through a run.
  HM_ASSIGN_OR_RETURN(std::unique_ptr<VideoDecoder> decoder, VideoDecoder::Open(path));
  const AVStream* stream = decoder->stream();
  const double time_base = av_q2d(stream->time_base);
  std::vector<std::int64_t> stamps;
  ColorImage image;
  std::int64_t pts = 0;
  for (;;) {
    HM_ASSIGN_OR_RETURN(const bool got, decoder->Next(&image, &pts));
    if (!got) break;
    if (stamps.empty()) {
      HM_RETURN_IF_ERROR(
          calibration.CheckImageSize(image.width(), image.height(), "the video " + Quoted(path)));
    }
    stamps.push_back(pts);
  }
  if (stamps.empty()) return DataLossError(Quoted(path) + " holds no decodable frame");
  std::vector<double> times;
  const bool stamped = std::none_of(stamps.begin(), stamps.end(),
                                    [](std::int64_t p) { return p == AV_NOPTS_VALUE; }) &&
                       std::is_sorted(stamps.begin(), stamps.end()) &&
                       std::adjacent_find(stamps.begin(), stamps.end()) == stamps.end();
  if (stamped) {
    for (const std::int64_t p : stamps) times.push_back((p - stamps.front()) * time_base);
  } else {
    double fps = av_q2d(stream->avg_frame_rate);
    if (!(fps > 0 && fps < 1000)) fps = options.fps;
    HM_LOG_WARN("video '{}' has no usable time stamps: its frames are taken as {:g} fps",
                path.string(), fps);
    for (size_t i = 0; i < stamps.size(); ++i) times.push_back(i / fps);
  }
  HM_ASSIGN_OR_RETURN(Undistorter undistorter, Undistorter::Make(calibration));
  const PinholeCamera camera = undistorter.camera();
  std::shared_ptr<const Undistorter> shared;
  if (calibration.HasDistortion())
    shared = std::make_shared<const Undistorter>(std::move(undistorter));
  return std::unique_ptr<FrameSource>(
      new VideoFrameSource(path, std::move(times), camera, std::move(shared), calibration));
}

}  // namespace hybridmap::io_internal
