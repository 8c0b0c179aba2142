// Shared by the HTTP tests: the real arealightd as a child process on a free loopback port, and
// helpers to read its answers (Server-Timing, multipart streams, images, JSON Schemas).
#pragma once

#include <httplib.h>
#include <sys/types.h>

#include <atomic>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "renderer/image/image.h"

namespace arealight::test {

using nlohmann::json;

class DaemonProcess {
 public:
  // Starts arealightd --port 0 with `args`; waits for its "listening on" line.
  explicit DaemonProcess(std::vector<std::string> args = {});
  ~DaemonProcess();
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;

  bool ok() const { return port_ > 0; }
  int port() const { return port_; }
  std::unique_ptr<httplib::Client> client(int timeout_s = 120) const;
  // SIGTERM, then waits up to `timeout_s`; the exit status, or -1 if it had to be killed.
  int terminate(int timeout_s = 30);
  bool running();
  // SIGKILL, as a crash: no drain, nothing flushed.
  void kill_hard();
  const std::string& log_path() const { return log_; }

 private:
  pid_t pid_ = -1;
  int port_ = -1;
  std::string log_;
};

// A loopback port free now (bound and released): for a process that must be told its port.
int free_port();

// The one daemon most tests share (started on first use; ctest runs each test in its own process).
DaemonProcess& shared_daemon();

std::string read_file(const std::string& path);

// "gbuffer;dur=1.8, gather;dur=2" -> {{"gbuffer", 1.8}, {"gather", 2}}.
std::vector<std::pair<std::string, double>> parse_server_timing(const std::string& header);

struct Part {
  std::map<std::string, std::string> headers;  // names lower-cased
  std::string body;
};
// Parses a multipart/x-mixed-replace body, leaving out X-Frame-Repeat parts; incremental:
// `consumed` tells how much was used.
std::vector<Part> parse_multipart(const std::string& data, const std::string& boundary,
                                  std::size_t* consumed = nullptr);

// A viewer of a multipart stream (a live session's, a path's) on its own thread and client,
// counting the frames as they arrive.
class StreamViewer {
 public:
  StreamViewer(const DaemonProcess& d, const std::string& url);
  ~StreamViewer();
  StreamViewer(const StreamViewer&) = delete;
  StreamViewer& operator=(const StreamViewer&) = delete;
  // Waits up to 30 s for `n` frames in all; true when they came.
  bool wait_for(int n);
  int parts() const { return parts_.load(); }
  // Waits for the stream to end; then its frames.
  std::vector<Part> finish();

 private:
  std::string got_;
  std::atomic<int> parts_{0};
  std::thread thread_;
};

Image decode(const std::string& bytes);
// Mean of each RGB channel over the image, in [0, 255].
std::array<double, 3> mean_rgb(const Image& im);
double mean_abs_diff(const Image& a, const Image& b);

// A glTF model in memory: the JSON, buffer 0's bytes and any external files by URI.
struct Model {
  json doc;
  std::string bin;                           // buffer 0 (GLB BIN chunk or its .bin file)
  std::map<std::string, std::string> files;  // other external URIs (images)
};
Model load_glb(const std::string& bytes);
Model load_gltf(const std::string& path);
std::string to_glb(Model m);
// A .gltf whose buffers and images are all data: URIs.
std::string to_embedded_gltf(Model m);
// Parts for a multipart upload: the .gltf as "scene" plus its files under their URIs.
httplib::MultipartFormDataItems to_multipart(Model m, const std::string& name);

// A PNG of one colour.
std::string solid_png(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b);

// JSON Schema 2020-12 validation by ajv (npm), through tests/http/validate.mjs under node.
class SchemaValidator {
 public:
  explicit SchemaValidator(std::string root) : root_(std::move(root)) {}
  // Validates against the schema file (e.g. "schemas/scene.json"); errors describe each failure.
  bool validate(const std::string& file, const json& instance, std::vector<std::string>& errors);
  const json& load(const std::string& file);

 private:
  std::string root_;
  std::map<std::string, json> cache_;
};

// Validates `body` against the schema the OpenAPI document gives for that route's answer.
bool matches_contract(const std::string& method, const std::string& path, int status,
                      const json& body, std::vector<std::string>& errors);

}  // namespace arealight::test
