#include "hybridmap/drone/h264.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavutil/imgutils.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace hybridmap::drone {

namespace {

std::string AvError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, text, sizeof(text));
  return text;
}

// FFmpeg's h264 decoder logs every damaged slice ("non-existing PPS 0 referenced" until the
// first key frame, concealment after a lost datagram): expected on this link and counted here.
void QuietFfmpeg() {
  static const bool once = [] {
    av_log_set_level(AV_LOG_FATAL);
    return true;
  }();
  (void)once;
}

}  // namespace

Status H264EncoderOptions::Validate() const {
  if (width < 16 || height < 16 || width % 2 != 0 || height % 2 != 0 || width > 8192 ||
      height > 8192)
    return InvalidArgumentError(
        fmt::format("H.264 picture size {}x{}: even sizes in [16, 8192] only", width, height));
  if (!(fps > 0 && fps <= 240))
    return InvalidArgumentError(fmt::format("H.264 fps {} is outside (0, 240]", fps));
  if (keyframe_interval < 1 || keyframe_interval > 10000)
    return InvalidArgumentError(
        fmt::format("H.264 keyframe_interval {} is outside [1, 10000]", keyframe_interval));
  if (bit_rate < 10'000 || bit_rate > 100'000'000)
    return InvalidArgumentError(fmt::format("H.264 bit_rate {} is outside [1e4, 1e8]", bit_rate));
  return Status::Ok();
}

struct H264Encoder::Impl {
  ~Impl() {
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
  }
  H264EncoderOptions options;
  AVCodecContext* codec = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  std::int64_t next_pts = 0;
};

H264Encoder::~H264Encoder() = default;

StatusOr<std::unique_ptr<H264Encoder>> H264Encoder::Create(const H264EncoderOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  QuietFfmpeg();
  const AVCodec* codec = avcodec_find_encoder_by_name("libx264");
  if (codec == nullptr)
    return UnimplementedError(
        "FFmpeg's libavcodec has no libx264 encoder here (Debian's libavcodec59 has it)");
  auto e = std::unique_ptr<H264Encoder>(new H264Encoder());
  e->impl_ = std::make_unique<Impl>();
  Impl& m = *e->impl_;
  m.options = options;
  m.codec = avcodec_alloc_context3(codec);
  m.codec->width = options.width;
  m.codec->height = options.height;
  m.codec->pix_fmt = AV_PIX_FMT_YUV420P;
  const int rate = static_cast<int>(std::lround(options.fps * 1000));
  m.codec->time_base = AVRational{1000, rate};
  m.codec->framerate = AVRational{rate, 1000};
  m.codec->gop_size = options.keyframe_interval;
  m.codec->keyint_min = options.keyframe_interval;
  m.codec->max_b_frames = 0;
  m.codec->bit_rate = options.bit_rate;
  m.codec->thread_count = 1;
  av_opt_set(m.codec->priv_data, "preset", "ultrafast", 0);
  av_opt_set(m.codec->priv_data, "tune", "zerolatency", 0);
  // Parameter sets before every key frame (no global header), so that a decoder that joins or
  // loses data recovers at the next one; no scene-cut key frames, so the interval holds; eight
  // slices a picture, each its own NAL unit, so that a lost datagram costs a slice (the decoder
  // finds the next slice's start code), not the rest of the picture.
  av_opt_set(m.codec->priv_data, "x264-params", "scenecut=0:repeat-headers=1:slices=8", 0);
  av_opt_set(m.codec->priv_data, "forced-idr", "1", 0);  // a forced key frame is an IDR
  int rc = avcodec_open2(m.codec, codec, nullptr);
  if (rc < 0) return InternalError("cannot open the libx264 encoder: " + AvError(rc));
  m.frame = av_frame_alloc();
  m.frame->format = AV_PIX_FMT_YUV420P;
  m.frame->width = options.width;
  m.frame->height = options.height;
  if ((rc = av_frame_get_buffer(m.frame, 0)) < 0)
    return InternalError("cannot allocate an H.264 picture: " + AvError(rc));
  m.packet = av_packet_alloc();
  m.sws =
      sws_getContext(options.width, options.height, AV_PIX_FMT_RGB24, options.width, options.height,
                     AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr, nullptr, nullptr);
  if (m.sws == nullptr) return InternalError("cannot make the RGB to YUV conversion");
  return e;
}

StatusOr<std::vector<std::uint8_t>> H264Encoder::Encode(const ColorImage& picture, bool* keyframe,
                                                        bool force_keyframe) {
  Impl& m = *impl_;
  if (picture.width() != m.options.width || picture.height() != m.options.height)
    return InvalidArgumentError(fmt::format("H.264 encoder: a {}x{} picture for a {}x{} stream",
                                            picture.width(), picture.height(), m.options.width,
                                            m.options.height));
  int rc = av_frame_make_writable(m.frame);
  if (rc < 0) return InternalError("H.264 encoder: " + AvError(rc));
  const std::uint8_t* src[1] = {reinterpret_cast<const std::uint8_t*>(picture.data())};
  const int src_stride[1] = {3 * picture.width()};
  sws_scale(m.sws, src, src_stride, 0, picture.height(), m.frame->data, m.frame->linesize);
  m.frame->pts = m.next_pts++;
  m.frame->pict_type = force_keyframe ? AV_PICTURE_TYPE_I : AV_PICTURE_TYPE_NONE;
  if ((rc = avcodec_send_frame(m.codec, m.frame)) < 0)
    return InternalError("H.264 encoder: " + AvError(rc));
  std::vector<std::uint8_t> unit;
  bool key = false;
  for (;;) {
    rc = avcodec_receive_packet(m.codec, m.packet);
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) break;
    if (rc < 0) return InternalError("H.264 encoder: " + AvError(rc));
    unit.insert(unit.end(), m.packet->data, m.packet->data + m.packet->size);
    key = key || (m.packet->flags & AV_PKT_FLAG_KEY);
    av_packet_unref(m.packet);
  }
  if (unit.empty()) return InternalError("H.264 encoder: no access unit for a picture");
  if (keyframe != nullptr) *keyframe = key;
  return unit;
}

std::vector<std::vector<std::uint8_t>> PacketizeAccessUnit(std::span<const std::uint8_t> unit,
                                                           size_t max_size) {
  std::vector<std::vector<std::uint8_t>> out;
  if (max_size < 2) max_size = 2;
  for (size_t at = 0; at < unit.size(); at += max_size) {
    const size_t n = std::min(max_size, unit.size() - at);
    out.emplace_back(unit.begin() + static_cast<std::ptrdiff_t>(at),
                     unit.begin() + static_cast<std::ptrdiff_t>(at + n));
  }
  // The last datagram must be short: one of exactly max_size would not end the unit. A zero
  // byte after the last NAL unit is allowed by Annex B (trailing_zero_8bits).
  if (out.empty() || out.back().size() == max_size) out.push_back({0});
  return out;
}

std::optional<std::vector<std::uint8_t>> AccessUnitAssembler::Add(
    std::span<const std::uint8_t> datagram) {
  if (!overflow_) {
    if (unit_.size() + datagram.size() > max_unit_bytes_) {
      overflow_ = true;
      unit_.clear();
    } else {
      unit_.insert(unit_.end(), datagram.begin(), datagram.end());
    }
  }
  if (datagram.size() >= max_size_) return std::nullopt;
  if (overflow_) {
    overflow_ = false;
    ++dropped_units_;
    return std::nullopt;
  }
  std::vector<std::uint8_t> done;
  done.swap(unit_);
  return done;
}

namespace {
// A UUID for the stamp (no zero bytes, so the payload needs no emulation prevention).
constexpr std::uint8_t kStampUuid[16] = {0x68, 0x79, 0x62, 0x72, 0x69, 0x64, 0x6d, 0x61,
                                         0x70, 0x2d, 0x74, 0x65, 0x6c, 0x6c, 0x6f, 0x31};
}  // namespace

std::vector<std::uint8_t> CaptureStampNal(const CaptureStamp& stamp) {
  // Text only: digits, '.', ' ' and letters contain no 0x00 bytes.
  const std::string text = fmt::format("t={:.6f} i={}", stamp.time_s, stamp.index);
  std::vector<std::uint8_t> nal(7 + 16 + text.size() + 1);
  const std::uint8_t head[7] = {
      0, 0, 0, 1, 0x06, 0x05, static_cast<std::uint8_t>(16 + text.size())};
  std::copy(std::begin(head), std::end(head), nal.begin());
  std::copy(std::begin(kStampUuid), std::end(kStampUuid), nal.begin() + 7);
  std::copy(text.begin(), text.end(), nal.begin() + 23);
  nal.back() = 0x80;  // rbsp trailing bits
  return nal;
}

std::optional<CaptureStamp> FindCaptureStamp(std::span<const std::uint8_t> unit) {
  // Only the unit's first bytes: the stamp leads it.
  const size_t limit = std::min<size_t>(unit.size(), 512);
  for (size_t i = 0; i + 4 + 16 < limit; ++i) {
    if (unit[i] != 0 || unit[i + 1] != 0 || unit[i + 2] != 1 || unit[i + 3] != 0x06 ||
        unit[i + 4] != 0x05)
      continue;
    const size_t size = unit[i + 5];
    const size_t at = i + 6;
    if (size < 16 || at + size > unit.size()) return std::nullopt;
    if (!std::equal(std::begin(kStampUuid), std::end(kStampUuid), unit.begin() + at)) continue;
    const std::string text(reinterpret_cast<const char*>(unit.data()) + at + 16, size - 16);
    CaptureStamp stamp;
    if (std::sscanf(text.c_str(), "t=%lf i=%d", &stamp.time_s, &stamp.index) != 2 ||
        !std::isfinite(stamp.time_s))
      return std::nullopt;
    return stamp;
  }
  return std::nullopt;
}

struct H264Decoder::Impl {
  ~Impl() {
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
  }
  AVCodecContext* codec = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
};

H264Decoder::~H264Decoder() = default;

StatusOr<std::unique_ptr<H264Decoder>> H264Decoder::Create() {
  QuietFfmpeg();
  const AVCodec* codec = avcodec_find_decoder(AV_CODEC_ID_H264);
  if (codec == nullptr) return UnimplementedError("FFmpeg's libavcodec has no H.264 decoder");
  auto d = std::unique_ptr<H264Decoder>(new H264Decoder());
  d->impl_ = std::make_unique<Impl>();
  Impl& m = *d->impl_;
  m.codec = avcodec_alloc_context3(codec);
  m.codec->thread_count = 1;  // one picture in, one out: no frame-threading delay
  m.codec->flags |= AV_CODEC_FLAG_LOW_DELAY;
  // Damage is detected and concealed (the picture still comes, marked damaged): a lossy link
  // still gives pictures a tracker can use, whose damage stays local.
  m.codec->err_recognition = AV_EF_BITSTREAM | AV_EF_BUFFER | AV_EF_CAREFUL;
  const int rc = avcodec_open2(m.codec, codec, nullptr);
  if (rc < 0) return InternalError("cannot open FFmpeg's H.264 decoder: " + AvError(rc));
  m.frame = av_frame_alloc();
  m.packet = av_packet_alloc();
  return d;
}

namespace {

// The slices (coded-slice NAL units, types 1 and 5) of an access unit, by its start codes.
int CountSlices(std::span<const std::uint8_t> unit) {
  int slices = 0;
  for (size_t i = 0; i + 3 < unit.size(); ++i) {
    if (unit[i] == 0 && unit[i + 1] == 0 && unit[i + 2] == 1) {
      const int type = unit[i + 3] & 0x1f;
      slices += type == 1 || type == 5;
      i += 2;
    }
  }
  return slices;
}

}  // namespace

StatusOr<std::optional<DecodedPicture>> H264Decoder::Decode(std::span<const std::uint8_t> unit) {
  Impl& m = *impl_;
  // A picture with fewer slices than the stream's clean key frames had lost a datagram (the
  // decoder conceals a missing slice without a word).
  const int slices = CountSlices(unit);
  const bool short_of_slices = slices_per_picture_ > 0 && slices < slices_per_picture_;
  if (short_of_slices) ++errors_;
  // A unit that does not begin with a start code lost its first datagram.
  const bool starts = unit.size() >= 4 && unit[0] == 0 && unit[1] == 0 &&
                      (unit[2] == 1 || (unit[2] == 0 && unit[3] == 1));
  if (!starts) {
    ++errors_;
    damaged_until_key_ = true;
    if (unit.size() < 4) return std::optional<DecodedPicture>();
  }
  if (av_new_packet(m.packet, static_cast<int>(unit.size())) < 0)
    return InternalError("H.264 decoder: out of memory");
  std::copy(unit.begin(), unit.end(), m.packet->data);
  int rc = avcodec_send_packet(m.codec, m.packet);
  av_packet_unref(m.packet);
  bool failed = rc < 0;
  if (failed && rc != AVERROR_INVALIDDATA && rc != AVERROR(EAGAIN) && rc != AVERROR(ENOSYS) &&
      rc != AVERROR_PATCHWELCOME)
    return InternalError("H.264 decoder: " + AvError(rc));
  std::optional<DecodedPicture> out;
  for (;;) {
    rc = avcodec_receive_frame(m.codec, m.frame);
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) break;
    if (rc < 0) {
      failed = true;
      break;
    }
    const bool key = m.frame->key_frame != 0;
    const bool corrupt = (m.frame->flags & AV_FRAME_FLAG_CORRUPT) ||
                         m.frame->decode_error_flags != 0 || short_of_slices;
    const int w = m.frame->width, h = m.frame->height;
    m.sws = sws_getCachedContext(m.sws, w, h, static_cast<AVPixelFormat>(m.frame->format), w, h,
                                 AV_PIX_FMT_RGB24, SWS_BILINEAR, nullptr, nullptr, nullptr);
    if (m.sws == nullptr) return InternalError("H.264 decoder: cannot convert its pixels to RGB");
    DecodedPicture p;
    p.rgb = ColorImage(w, h);
    std::uint8_t* dst[1] = {reinterpret_cast<std::uint8_t*>(p.rgb.data())};
    const int dst_stride[1] = {3 * w};
    sws_scale(m.sws, m.frame->data, m.frame->linesize, 0, h, dst, dst_stride);
    p.keyframe = key;
    if (key && starts && !failed && !corrupt) {
      damaged_until_key_ = false;
      slices_per_picture_ = std::max(slices_per_picture_, slices);
    }
    if (corrupt || !starts || failed) damaged_until_key_ = true;
    p.damaged = damaged_until_key_;
    ++decoded_;
    av_frame_unref(m.frame);
    out = std::move(p);
  }
  if (failed) {
    ++errors_;
    damaged_until_key_ = true;
    if (out) out->damaged = true;
  }
  return out;
}

}  // namespace hybridmap::drone
