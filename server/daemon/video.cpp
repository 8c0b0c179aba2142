#include "server/daemon/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/avstring.h>
#include <libavutil/dict.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cstring>
#include <memory>
#include <utility>

namespace arealight::daemon {

namespace {

// The demuxers an upload may reach, and the decoders behind them: what browsers record and what
// cameras and encoders write. Nothing that reads a playlist or another file.
constexpr const char* kMovDemuxer = "mov,mp4,m4a,3gp,3g2,mj2";
constexpr const char* kWebmDemuxer = "matroska,webm";
constexpr const char* kDecoders = "h264,hevc,vp8,vp9,av1,libdav1d,mpeg4,mjpeg,png";

// Reads the upload from memory: the only "file" the demuxer can see.
struct Memory {
  const std::uint8_t* data;
  std::int64_t size;
  std::int64_t at = 0;
};

int read_packet(void* opaque, std::uint8_t* buf, int n) {
  auto* m = static_cast<Memory*>(opaque);
  const std::int64_t left = m->size - m->at;
  if (left <= 0) return AVERROR_EOF;
  const int k = int(std::min<std::int64_t>(left, n));
  std::memcpy(buf, m->data + m->at, std::size_t(k));
  m->at += k;
  return k;
}

std::int64_t seek(void* opaque, std::int64_t offset, int whence) {
  auto* m = static_cast<Memory*>(opaque);
  if (whence == AVSEEK_SIZE) return m->size;
  std::int64_t to = 0;
  switch (whence & ~AVSEEK_FORCE) {
    case SEEK_SET:
      to = offset;
      break;
    case SEEK_CUR:
      to = m->at + offset;
      break;
    case SEEK_END:
      to = m->size + offset;
      break;
    default:
      return -1;
  }
  if (to < 0 || to > m->size) return -1;
  m->at = to;
  return to;
}

// A demuxer asking to open another URL (a reference, a fragment, a playlist entry) is refused.
int refuse_open(AVFormatContext*, AVIOContext**, const char*, int, AVDictionary**) {
  return AVERROR(EPERM);
}

std::string av_error(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

struct FormatCloser {
  void operator()(AVFormatContext* f) const { avformat_close_input(&f); }
};
struct IoCloser {
  void operator()(AVIOContext* io) const {
    if (io) av_freep(&io->buffer);
    avio_context_free(&io);
  }
};
struct CodecCloser {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct FrameCloser {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketCloser {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct SwsCloser {
  void operator()(SwsContext* s) const { sws_freeContext(s); }
};

}  // namespace

const char* video_container(const std::uint8_t* data, std::size_t size) {
  if (size >= 4 && data[0] == 0x1A && data[1] == 0x45 && data[2] == 0xDF && data[3] == 0xA3)
    return "webm";
  if (size >= 12) {
    // ISO base media (MP4) and QuickTime (MOV): a box size, then its type.
    const char* type = reinterpret_cast<const char*>(data + 4);
    for (const char* t : {"ftyp", "moov", "mdat", "wide", "free", "skip"}) {
      if (std::memcmp(type, t, 4) == 0) return "mp4";
    }
  }
  return nullptr;
}

namespace {

// What a decoder holds per pixel of its frame size besides the upload: up to 16 reference frames
// of 4:2:0 (1.5 bytes a pixel each), the RGBA frame it converts to, and room for its own buffers.
constexpr std::size_t kWorkingBytesPerPixel = 32;

}  // namespace

// An open demuxer and decoder over the upload, at some frame.
struct VideoDecoder::State {
  Memory mem{nullptr, 0};
  std::unique_ptr<AVIOContext, IoCloser> io;
  std::unique_ptr<AVFormatContext, FormatCloser> fmt;
  std::unique_ptr<AVCodecContext, CodecCloser> dec;
  std::unique_ptr<AVPacket, PacketCloser> pkt;
  std::unique_ptr<AVFrame, FrameCloser> frame;
  std::unique_ptr<SwsContext, SwsCloser> sws;
  int sws_w = 0, sws_h = 0, sws_fmt = -1;
  int stream = -1;
  int width = 0, height = 0;  // as the container declares them
  double fps = 30.0;
  bool flushed = false;

  // Opens `bytes` (kept by the caller for the state's life).
  VideoResult open(const std::string& bytes, const VideoLimits& limits, std::string& error);
  // open's steps: the demuxer over the bytes in memory, pinned to `container`; then the video
  // stream's decoder, its frame size bounded by `limits`.
  VideoResult open_demuxer(const std::string& bytes, const char* container, std::string& error);
  VideoResult open_decoder(const VideoLimits& limits, std::string& error);
  // The packets of the video stream, counting at most `cap`.
  int count_packets(int cap);
  // The next frame in presentation order, converted into `out` unless null: 1, 0 at the end,
  // -1 with `error` for a frame out of bounds.
  int next(Image* out, const VideoLimits& limits, std::string& error);
};

VideoResult VideoDecoder::State::open(const std::string& bytes, const VideoLimits& limits,
                                      std::string& error) {
  const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
  const char* container = video_container(data, bytes.size());
  if (!container) {
    error = "not an MP4, MOV or WebM file (no ftyp box or EBML header)";
    return VideoResult::invalid;
  }
  if (const VideoResult r = open_demuxer(bytes, container, error); r != VideoResult::ok) return r;
  return open_decoder(limits, error);
}

VideoResult VideoDecoder::State::open_demuxer(const std::string& bytes, const char* container,
                                              std::string& error) {
  const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
  const AVInputFormat* demuxer =
      av_find_input_format(std::strcmp(container, "webm") == 0 ? "matroska" : "mov");
  if (!demuxer) {
    error = "this build of libavformat has no " + std::string(container) + " demuxer";
    return VideoResult::invalid;
  }
  mem = Memory{data, std::int64_t(bytes.size())};
  constexpr int kIoBuffer = 1 << 16;
  auto* buffer = static_cast<std::uint8_t*>(av_malloc(kIoBuffer));
  if (!buffer) {
    error = "out of memory";
    return VideoResult::too_large;
  }
  io.reset(avio_alloc_context(buffer, kIoBuffer, 0, &mem, &read_packet, nullptr, &seek));
  if (!io) {
    av_free(buffer);
    error = "out of memory";
    return VideoResult::too_large;
  }
  AVFormatContext* raw = avformat_alloc_context();
  if (!raw) {
    error = "out of memory";
    return VideoResult::too_large;
  }
  raw->pb = io.get();
  raw->flags |= AVFMT_FLAG_CUSTOM_IO;
  raw->io_open = &refuse_open;
  AVDictionary* opts = nullptr;
  av_dict_set(&opts, "format_whitelist",
              std::strcmp(container, "webm") == 0 ? kWebmDemuxer : kMovDemuxer, 0);
  av_dict_set(&opts, "protocol_whitelist", "none", 0);  // matches no protocol
  av_dict_set(&opts, "codec_whitelist", kDecoders, 0);
  av_dict_set(&opts, "enable_drefs", "0", 0);           // mov: never follow data references
  const int opened = avformat_open_input(&raw, nullptr, demuxer, &opts);
  av_dict_free(&opts);
  if (opened < 0) {  // avformat_open_input freed `raw`
    error = "not a readable video: " + av_error(opened);
    return VideoResult::invalid;
  }
  fmt.reset(raw);
  fmt->max_analyze_duration = 5 * AV_TIME_BASE;
  if (const int r = avformat_find_stream_info(fmt.get(), nullptr); r < 0) {
    error = "not a readable video: " + av_error(r);
    return VideoResult::invalid;
  }
  return VideoResult::ok;
}

VideoResult VideoDecoder::State::open_decoder(const VideoLimits& limits, std::string& error) {
  stream = av_find_best_stream(fmt.get(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  if (stream < 0) {
    error = "the file has no video stream";
    return VideoResult::invalid;
  }
  AVStream* st = fmt->streams[stream];
  const AVCodecParameters* par = st->codecpar;
  // Bounded before any frame buffer exists: the container's declared size, then every frame's.
  if (par->width <= 0 || par->height <= 0 || par->width > limits.max_width ||
      par->height > limits.max_height) {
    error = "video frame size " + std::to_string(par->width) + "x" + std::to_string(par->height) +
            " out of range (at most " + std::to_string(limits.max_width) + "x" +
            std::to_string(limits.max_height) + ")";
    return VideoResult::invalid;
  }
  width = par->width;
  height = par->height;
  const AVCodec* codec = avcodec_find_decoder(par->codec_id);
  if (!codec || !av_match_list(codec->name, kDecoders, ',')) {
    error = std::string("video codec '") + avcodec_get_name(par->codec_id) + "' is not accepted";
    return VideoResult::invalid;
  }
  dec.reset(avcodec_alloc_context3(codec));
  if (!dec || avcodec_parameters_to_context(dec.get(), par) < 0) {
    error = "cannot set up the video decoder";
    return VideoResult::invalid;
  }
  // The decoder may make no frame much larger than the container declares: bytes() is counted
  // on that size (the margin is the decoder's own alignment of its buffers).
  dec->max_pixels = std::min(std::int64_t(width + 128) * (height + 128),
                             std::int64_t(limits.max_width) * limits.max_height);
  dec->thread_count = 1;
  if (const int r = avcodec_open2(dec.get(), codec, nullptr); r < 0) {
    error = "cannot open the video decoder: " + av_error(r);
    return VideoResult::invalid;
  }
  AVRational rate = st->avg_frame_rate.num > 0 ? st->avg_frame_rate : st->r_frame_rate;
  if (rate.num > 0 && rate.den > 0) fps = av_q2d(rate);
  if (!(fps > 0.0 && fps <= 1000.0)) fps = 30.0;
  pkt.reset(av_packet_alloc());
  frame.reset(av_frame_alloc());
  if (!pkt || !frame) {
    error = "out of memory";
    return VideoResult::too_large;
  }
  return VideoResult::ok;
}

int VideoDecoder::State::count_packets(int cap) {
  int n = 0;
  while (n < cap && av_read_frame(fmt.get(), pkt.get()) >= 0) {
    if (pkt->stream_index == stream) ++n;
    av_packet_unref(pkt.get());
  }
  return n;
}

int VideoDecoder::State::next(Image* out, const VideoLimits& limits, std::string& error) {
  for (;;) {
    const int r = avcodec_receive_frame(dec.get(), frame.get());
    if (r == 0) {
      struct Unref {
        AVFrame* f;
        ~Unref() { av_frame_unref(f); }
      } unref{frame.get()};
      if (frame->width <= 0 || frame->height <= 0 || frame->width > width ||
          frame->height > height || frame->width > limits.max_width ||
          frame->height > limits.max_height) {
        error = "a video frame is larger than the size the video declares";
        return -1;
      }
      if (!out) return 1;
      if (!sws || sws_w != frame->width || sws_h != frame->height || sws_fmt != frame->format) {
        sws.reset(sws_getContext(frame->width, frame->height, AVPixelFormat(frame->format),
                                 frame->width, frame->height, AV_PIX_FMT_RGBA, SWS_BILINEAR,
                                 nullptr, nullptr, nullptr));
        sws_w = frame->width;
        sws_h = frame->height;
        sws_fmt = frame->format;
        if (!sws) {
          error = "cannot convert the video's pixel format";
          return -1;
        }
      }
      *out = Image::make_u8(frame->width, frame->height);
      std::uint8_t* dst[4] = {out->rgba8.data(), nullptr, nullptr, nullptr};
      int dst_stride[4] = {frame->width * 4, 0, 0, 0};
      sws_scale(sws.get(), frame->data, frame->linesize, 0, frame->height, dst, dst_stride);
      return 1;
    }
    if (r == AVERROR_EOF) return 0;
    // EAGAIN: it needs the next packet. Another error is a damaged frame: go on with the next.
    if (flushed) return 0;
    for (;;) {
      if (av_read_frame(fmt.get(), pkt.get()) < 0) {
        avcodec_send_packet(dec.get(), nullptr);  // flush the frames held back for reordering
        flushed = true;
        break;
      }
      const bool ours = pkt->stream_index == stream;
      // A packet the decoder refuses (damaged) is skipped.
      if (ours) avcodec_send_packet(dec.get(), pkt.get());
      av_packet_unref(pkt.get());
      if (ours) break;
    }
  }
}

VideoDecoder::~VideoDecoder() = default;

std::size_t VideoDecoder::bytes() const {
  return bytes_.size() + std::size_t(width_) * std::size_t(height_) * kWorkingBytesPerPixel;
}

VideoResult VideoDecoder::open(std::string bytes, const VideoLimits& limits,
                               std::shared_ptr<VideoDecoder>& out, Image& first,
                               std::string& error) {
  std::shared_ptr<VideoDecoder> d(new VideoDecoder());
  d->bytes_ = std::move(bytes);
  d->limits_ = limits;
  auto st = std::make_unique<State>();
  if (const VideoResult r = st->open(d->bytes_, limits, error); r != VideoResult::ok) return r;
  d->fps_ = st->fps;
  d->width_ = st->width;
  d->height_ = st->height;
  if (d->bytes() > limits.max_bytes) {
    error = "the video and its decoder need " + std::to_string(d->bytes() >> 20) +
            " MB, more than the " + std::to_string(limits.max_bytes >> 20) +
            " MB left to the scene in the daemon's --max-scenes-mb budget";
    return VideoResult::too_large;
  }
  const int packets = st->count_packets(limits.max_frames + 1);
  if (packets > limits.max_frames) {
    error = "the video has more than " + std::to_string(limits.max_frames) + " frames";
    return VideoResult::invalid;
  }
  // Counting read the file through: start again for the first frame.
  st = std::make_unique<State>();
  if (const VideoResult r = st->open(d->bytes_, limits, error); r != VideoResult::ok) return r;
  const int got = st->next(&first, limits, error);
  if (got < 0) return VideoResult::invalid;
  if (got == 0 || packets == 0) {
    error = "the video has no decodable frames";
    return VideoResult::invalid;
  }
  d->frames_ = packets;
  d->state_ = std::move(st);
  d->next_ = 1;
  out = std::move(d);
  return VideoResult::ok;
}

bool VideoDecoder::frame(int index, Image& out, std::string& error) {
  std::lock_guard lock(mu_);
  if (index < 0 || index >= frames_) {
    error = "no video frame " + std::to_string(index);
    return false;
  }
  if (!state_ || index < next_) {
    auto st = std::make_unique<State>();
    if (st->open(bytes_, limits_, error) != VideoResult::ok) return false;
    state_ = std::move(st);
    next_ = 0;
  }
  // Frames before the one asked for are decoded (the codec needs them) but not converted.
  while (next_ <= index) {
    const int r = state_->next(next_ == index ? &out : nullptr, limits_, error);
    if (r <= 0) {
      if (r == 0) error = "the video stops decoding at frame " + std::to_string(next_);
      state_.reset();
      return false;
    }
    ++next_;
  }
  return true;
}

}  // namespace arealight::daemon
