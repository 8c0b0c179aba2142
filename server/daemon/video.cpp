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

VideoResult decode_video(const std::string& bytes, std::vector<Image>& frames, double& fps,
                         std::string& error, const VideoLimits& limits) {
  frames.clear();
  fps = 30.0;
  const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
  const char* container = video_container(data, bytes.size());
  if (!container) {
    error = "not an MP4, MOV or WebM file (no ftyp box or EBML header)";
    return VideoResult::invalid;
  }
  const AVInputFormat* demuxer =
      av_find_input_format(std::strcmp(container, "webm") == 0 ? "matroska" : "mov");
  if (!demuxer) {
    error = "this build of libavformat has no " + std::string(container) + " demuxer";
    return VideoResult::invalid;
  }

  Memory mem{data, std::int64_t(bytes.size())};
  constexpr int kIoBuffer = 1 << 16;
  auto* buffer = static_cast<std::uint8_t*>(av_malloc(kIoBuffer));
  if (!buffer) {
    error = "out of memory";
    return VideoResult::too_large;
  }
  std::unique_ptr<AVIOContext, IoCloser> io(
      avio_alloc_context(buffer, kIoBuffer, 0, &mem, &read_packet, nullptr, &seek));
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
  std::unique_ptr<AVFormatContext, FormatCloser> fmt(raw);
  fmt->max_analyze_duration = 5 * AV_TIME_BASE;
  if (const int r = avformat_find_stream_info(fmt.get(), nullptr); r < 0) {
    error = "not a readable video: " + av_error(r);
    return VideoResult::invalid;
  }
  const int stream = av_find_best_stream(fmt.get(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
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
  const AVCodec* codec = avcodec_find_decoder(par->codec_id);
  if (!codec || !av_match_list(codec->name, kDecoders, ',')) {
    error = std::string("video codec '") + avcodec_get_name(par->codec_id) + "' is not accepted";
    return VideoResult::invalid;
  }
  std::unique_ptr<AVCodecContext, CodecCloser> dec(avcodec_alloc_context3(codec));
  if (!dec || avcodec_parameters_to_context(dec.get(), par) < 0) {
    error = "cannot set up the video decoder";
    return VideoResult::invalid;
  }
  dec->max_pixels = std::int64_t(limits.max_width) * limits.max_height;
  dec->thread_count = 1;
  if (const int r = avcodec_open2(dec.get(), codec, nullptr); r < 0) {
    error = "cannot open the video decoder: " + av_error(r);
    return VideoResult::invalid;
  }
  AVRational rate = st->avg_frame_rate.num > 0 ? st->avg_frame_rate : st->r_frame_rate;
  if (rate.num > 0 && rate.den > 0) fps = av_q2d(rate);
  if (!(fps > 0.0 && fps <= 1000.0)) fps = 30.0;

  std::unique_ptr<AVPacket, PacketCloser> pkt(av_packet_alloc());
  std::unique_ptr<AVFrame, FrameCloser> frame(av_frame_alloc());
  std::unique_ptr<SwsContext, SwsCloser> sws;
  int sws_w = 0, sws_h = 0, sws_fmt = -1;
  std::size_t total = 0;
  VideoResult failure = VideoResult::ok;

  // Converts one decoded frame to RGBA8; false (with `error`, `failure`) ends decoding.
  auto take = [&]() {
    if (frame->width <= 0 || frame->height <= 0 || frame->width > limits.max_width ||
        frame->height > limits.max_height) {
      error = "video frame size out of range";
      failure = VideoResult::invalid;
      return false;
    }
    if (int(frames.size()) >= limits.max_frames) {
      error = "the video has more than " + std::to_string(limits.max_frames) + " frames";
      failure = VideoResult::invalid;
      return false;
    }
    const std::size_t need = std::size_t(frame->width) * std::size_t(frame->height) * 4;
    if (total + need > limits.max_bytes) {
      error = "the decoded video needs more than " + std::to_string(limits.max_bytes >> 20) +
              " MB, the room left in the daemon's --max-scenes-mb budget";
      failure = VideoResult::too_large;
      return false;
    }
    if (!sws || sws_w != frame->width || sws_h != frame->height || sws_fmt != frame->format) {
      sws.reset(sws_getContext(frame->width, frame->height, AVPixelFormat(frame->format),
                               frame->width, frame->height, AV_PIX_FMT_RGBA, SWS_BILINEAR,
                               nullptr, nullptr, nullptr));
      sws_w = frame->width;
      sws_h = frame->height;
      sws_fmt = frame->format;
      if (!sws) {
        error = "cannot convert the video's pixel format";
        failure = VideoResult::invalid;
        return false;
      }
    }
    Image im = Image::make_u8(frame->width, frame->height);
    std::uint8_t* dst[4] = {im.rgba8.data(), nullptr, nullptr, nullptr};
    int dst_stride[4] = {frame->width * 4, 0, 0, 0};
    sws_scale(sws.get(), frame->data, frame->linesize, 0, frame->height, dst, dst_stride);
    total += need;
    frames.push_back(std::move(im));
    return true;
  };
  auto drain = [&]() {
    for (;;) {
      const int r = avcodec_receive_frame(dec.get(), frame.get());
      if (r == AVERROR(EAGAIN) || r == AVERROR_EOF) return true;
      if (r < 0) return true;  // a damaged frame: keep what decoded
      const bool ok = take();
      av_frame_unref(frame.get());
      if (!ok) return false;
    }
  };
  bool ok = true;
  while (ok && av_read_frame(fmt.get(), pkt.get()) >= 0) {
    if (pkt->stream_index == stream) {
      // A packet the decoder refuses (damaged) is skipped; the frames before it are kept.
      avcodec_send_packet(dec.get(), pkt.get());
      ok = drain();
    }
    av_packet_unref(pkt.get());
  }
  if (ok) {
    avcodec_send_packet(dec.get(), nullptr);  // flush the frames held back for reordering
    ok = drain();
  }
  if (!ok) {
    frames.clear();
    return failure;
  }
  if (frames.empty()) {
    error = "the video has no decodable frames";
    return VideoResult::invalid;
  }
  return VideoResult::ok;
}

}  // namespace arealight::daemon
