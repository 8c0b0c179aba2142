// POST /v1/scenes/{id}/render: one frame, answered as an image (or JSON) with its stage timings.
#include <httplib.h>

#include "server/daemon/api.h"
#include "server/daemon/connection.h"
#include "server/daemon/daemon.h"
#include "server/daemon/frame_request.h"

namespace arealight::daemon {

using Clock = std::chrono::steady_clock;

namespace {

bool wants_json(const httplib::Request& req) {
  if (req.has_param("timings")) return req.get_param_value("timings") == "json";
  const std::string accept = req.get_header_value("Accept");
  return accept.find("application/json") != std::string::npos &&
         accept.find("image/") == std::string::npos;
}

}  // namespace

void Daemon::render(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto entry = store_.get(p.at("id"));
  ImageFormat format = ImageFormat::png;
  const FrameRequest request =
      parse_frame_request(parse_json_body(req), FrameRequest{}, options_, &format);
  const Camera camera = request_camera(*entry, request);
  check_workers();
  const int fd = connection_socket(req);
  auto job = submit_frame(entry, camera, request.settings, request.time, fd, false);
  if (!job || !await_frame(*job, fd)) {
    res.status = 499;  // the client closed the request; nobody reads this
    return;
  }
  const auto t0 = Clock::now();
  std::vector<std::uint8_t> bytes;
  std::string error;
  const Image& image = format == ImageFormat::exr && !job->frame.radiance.empty()
                           ? job->frame.radiance
                           : job->frame.image;
  if (!encode_image(image, format, bytes, error)) {
    throw ApiError(500, "encode_failed", "cannot encode the frame: " + error);
  }
  const double encode_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  record_frame(*job, encode_ms);
  res.set_header("Server-Timing", server_timing(job->frame, job->queue_ms, encode_ms));
  if (wants_json(req)) {
    const FrameStats& st = job->frame.stats;
    json body = {{"width", image.width},
                 {"height", image.height},
                 {"format", format == ImageFormat::png    ? "png"
                            : format == ImageFormat::jpeg ? "jpeg"
                                                          : "exr"},
                 {"mime_type", mime_type(format)},
                 {"image", base64_encode(bytes.data(), bytes.size())},
                 {"timings", timings_json(job->frame)},
                 {"backend", to_string(job->frame.backend)},
                 {"total_ms", job->frame.total_ms()},
                 {"queue_ms", job->queue_ms},
                 {"render_ms", job->render_ms},
                 {"encode_ms", encode_ms},
                 {"stats",
                  {{"vpl_count", st.vpl_count},
                   {"marked_fraction", st.marked_fraction},
                   {"level_fraction", st.level_fraction},
                   {"texels_reused", st.texels_reused}}},
                 {"camera", camera_json(camera)},
                 {"settings", settings_json(request.settings)},
                 {"view", to_string(request.settings.view)}};
    send_json(res, body);
    return;
  }
  res.status = 200;
  res.set_content(reinterpret_cast<const char*>(bytes.data()), bytes.size(), mime_type(format));
}

}  // namespace arealight::daemon
