#include "support.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

namespace arealight::test {

namespace {

std::string b64(const std::string& s) {
  static const char k[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < s.size(); i += 3) {
    std::uint32_t v = std::uint32_t(std::uint8_t(s[i])) << 16;
    if (i + 1 < s.size()) v |= std::uint32_t(std::uint8_t(s[i + 1])) << 8;
    if (i + 2 < s.size()) v |= std::uint8_t(s[i + 2]);
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < s.size() ? k[(v >> 6) & 63] : '=';
    out += i + 2 < s.size() ? k[v & 63] : '=';
  }
  return out;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r\n") - a + 1);
}

std::atomic<int> g_daemon_count{0};

}  // namespace

DaemonProcess::DaemonProcess(std::vector<std::string> args) {
  const std::string exe = AREALIGHT_BINARY_DIR "/server/arealightd";
  log_ = std::string(AREALIGHT_BINARY_DIR) + "/tests/arealightd-" + std::to_string(getpid()) + "-" +
         std::to_string(g_daemon_count++) + ".log";
  int out[2];
  if (pipe(out) != 0) return;
  pid_ = fork();
  if (pid_ == 0) {
    dup2(out[1], 1);
    const int err = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) dup2(err, 2);
    close(out[0]);
    std::vector<std::string> all = {exe, "--port", "0"};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  close(out[1]);
  // Read the "listening on http://HOST:PORT" line (context creation on llvmpipe takes a while).
  std::string line;
  char c;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline && read(out[0], &c, 1) == 1) {
    if (c == '\n') {
      const auto colon = line.rfind(':');
      if (line.find("listening on") != std::string::npos && colon != std::string::npos) {
        port_ = std::atoi(line.c_str() + colon + 1);
        break;
      }
      line.clear();
    } else {
      line += c;
    }
  }
  close(out[0]);
}

DaemonProcess::~DaemonProcess() {
  if (pid_ > 0 && running()) terminate(20);
}

bool DaemonProcess::running() {
  if (pid_ <= 0) return false;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    pid_ = -1;
    return false;
  }
  return true;
}

int DaemonProcess::terminate(int timeout_s) {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid_, SIGKILL);
  waitpid(pid_, &status, 0);
  pid_ = -1;
  return -1;
}

void DaemonProcess::kill_hard() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  int port = -1;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  close(fd);
  return port;
}

std::unique_ptr<httplib::Client> DaemonProcess::client(int timeout_s) const {
  auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
  c->set_read_timeout(timeout_s, 0);
  c->set_write_timeout(timeout_s, 0);
  c->set_connection_timeout(10, 0);
  return c;
}

DaemonProcess& shared_daemon() {
  static DaemonProcess d;
  return d;
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<std::pair<std::string, double>> parse_server_timing(const std::string& header) {
  std::vector<std::pair<std::string, double>> out;
  std::stringstream ss(header);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item = trim(item);
    if (item.empty()) continue;
    const auto semi = item.find(';');
    std::string name = trim(item.substr(0, semi));
    double dur = -1;
    if (semi != std::string::npos) {
      const auto d = item.find("dur=", semi);
      if (d != std::string::npos) dur = std::atof(item.c_str() + d + 4);
    }
    out.emplace_back(name, dur);
  }
  return out;
}

std::vector<Part> parse_multipart(const std::string& data, const std::string& boundary,
                                  std::size_t* consumed) {
  std::vector<Part> parts;
  const std::string delim = "--" + boundary;
  std::size_t pos = 0;
  for (;;) {
    const auto start = data.find(delim, pos);
    if (start == std::string::npos) break;
    const std::size_t after = start + delim.size();
    if (data.compare(after, 2, "--") == 0) {
      pos = after + 2;
      break;
    }
    const auto head_end = data.find("\r\n\r\n", after);
    if (head_end == std::string::npos) break;
    Part part;
    std::stringstream hs(data.substr(after, head_end - after));
    std::string line;
    while (std::getline(hs, line)) {
      const auto colon = line.find(':');
      if (colon != std::string::npos)
        part.headers[lower(trim(line.substr(0, colon)))] = trim(line.substr(colon + 1));
    }
    const auto len_it = part.headers.find("content-length");
    if (len_it == part.headers.end()) break;
    const std::size_t len = std::stoul(len_it->second);
    if (head_end + 4 + len > data.size()) break;  // incomplete: wait for more
    part.body = data.substr(head_end + 4, len);
    // A session's repeat of the frame before (for browsers' <img>) is not a frame of its own.
    if (!part.headers.count("x-frame-repeat")) parts.push_back(std::move(part));
    pos = head_end + 4 + len;
  }
  if (consumed) *consumed = pos;
  return parts;
}

StreamViewer::StreamViewer(const DaemonProcess& d, const std::string& url)
    : thread_([this, client = d.client(), url] {
        client->Get(url.c_str(), [this](const char* data, std::size_t n) {
          got_.append(data, n);
          parts_ = int(parse_multipart(got_, "arealightframe").size());
          return true;
        });
      }) {}

StreamViewer::~StreamViewer() {
  if (thread_.joinable()) thread_.join();
}

bool StreamViewer::wait_for(int n) {
  for (int i = 0; i < 600 && parts_ < n; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return parts_ >= n;
}

std::vector<Part> StreamViewer::finish() {
  if (thread_.joinable()) thread_.join();
  return parse_multipart(got_, "arealightframe");
}

Image decode(const std::string& bytes) {
  Image im;
  std::string error;
  if (!decode_image(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), im, error)) {
    return {};
  }
  return im;
}

std::array<double, 3> mean_rgb(const Image& im) {
  std::array<double, 3> m{0, 0, 0};
  const std::size_t n = im.pixel_count();
  if (n == 0) return m;
  for (std::size_t p = 0; p < n; ++p) {
    for (int c = 0; c < 3; ++c) {
      m[std::size_t(c)] += im.is_float()
                               ? 255.0 * std::min(1.0f, im.rgba32f[p * 4 + std::size_t(c)])
                               : double(im.rgba8[p * 4 + std::size_t(c)]);
    }
  }
  for (double& v : m) v /= double(n);
  return m;
}

double mean_abs_diff(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.rgba8.size() != b.rgba8.size() ||
      a.rgba8.empty()) {
    return -1;
  }
  double s = 0;
  for (std::size_t i = 0; i < a.rgba8.size(); ++i) s += std::abs(int(a.rgba8[i]) - int(b.rgba8[i]));
  return s / double(a.rgba8.size());
}

Model load_glb(const std::string& bytes) {
  Model m;
  std::size_t off = 12;
  while (off + 8 <= bytes.size()) {
    std::uint32_t len = 0, type = 0;
    std::memcpy(&len, bytes.data() + off, 4);
    std::memcpy(&type, bytes.data() + off + 4, 4);
    const std::string chunk = bytes.substr(off + 8, len);
    if (type == 0x4E4F534A) m.doc = json::parse(chunk);
    if (type == 0x004E4942) m.bin = chunk;
    off += 8 + len;
  }
  return m;
}

Model load_gltf(const std::string& path) {
  Model m;
  const std::string dir = path.substr(0, path.rfind('/') + 1);
  m.doc = json::parse(read_file(path));
  auto& buffers = m.doc["buffers"];
  if (!buffers.empty() && buffers[0].contains("uri")) {
    m.bin = read_file(dir + buffers[0]["uri"].get<std::string>());
    buffers[0].erase("uri");
  }
  if (m.doc.contains("images")) {
    for (auto& img : m.doc["images"]) {
      if (img.contains("uri")) {
        const std::string uri = img["uri"];
        m.files[uri] = read_file(dir + uri);
      }
    }
  }
  return m;
}

std::string to_glb(Model m) {
  // External images become buffer views appended to the BIN chunk.
  if (m.doc.contains("images")) {
    for (auto& img : m.doc["images"]) {
      if (!img.contains("uri")) continue;
      const std::string data = m.files[img["uri"].get<std::string>()];
      while (m.bin.size() % 4) m.bin += '\0';
      m.doc["bufferViews"].push_back(
          {{"buffer", 0}, {"byteOffset", m.bin.size()}, {"byteLength", data.size()}});
      m.bin += data;
      img.erase("uri");
      img["bufferView"] = m.doc["bufferViews"].size() - 1;
      img["mimeType"] = "image/png";
    }
  }
  while (m.bin.size() % 4) m.bin += '\0';
  m.doc["buffers"][0]["byteLength"] = m.bin.size();
  std::string js = m.doc.dump();
  while (js.size() % 4) js += ' ';
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  std::string out = "glTF" + u32(2) + u32(std::uint32_t(12 + 8 + js.size() + 8 + m.bin.size()));
  out += u32(std::uint32_t(js.size())) + u32(0x4E4F534A) + js;
  out += u32(std::uint32_t(m.bin.size())) + u32(0x004E4942) + m.bin;
  return out;
}

std::string to_embedded_gltf(Model m) {
  m.doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + b64(m.bin);
  if (m.doc.contains("images")) {
    for (auto& img : m.doc["images"]) {
      if (img.contains("uri"))
        img["uri"] = "data:image/png;base64," + b64(m.files[img["uri"].get<std::string>()]);
    }
  }
  return m.doc.dump();
}

httplib::MultipartFormDataItems to_multipart(Model m, const std::string& name) {
  m.doc["buffers"][0]["uri"] = name + ".bin";
  httplib::MultipartFormDataItems items;
  items.push_back({"scene", m.doc.dump(), name + ".gltf", "model/gltf+json"});
  items.push_back({"buffer", m.bin, name + ".bin", "application/octet-stream"});
  for (const auto& [uri, data] : m.files) items.push_back({"file", data, uri, "image/png"});
  return items;
}

std::string solid_png(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Image im = Image::make_u8(w, h);
  for (std::size_t p = 0; p < im.pixel_count(); ++p) {
    im.rgba8[p * 4] = r;
    im.rgba8[p * 4 + 1] = g;
    im.rgba8[p * 4 + 2] = b;
    im.rgba8[p * 4 + 3] = 255;
  }
  std::vector<std::uint8_t> bytes;
  std::string error;
  encode_image(im, ImageFormat::png, bytes, error);
  return std::string(bytes.begin(), bytes.end());
}

const json& SchemaValidator::load(const std::string& file) {
  auto it = cache_.find(file);
  if (it == cache_.end()) {
    const std::string text = read_file(root_ + "/" + file);
    it = cache_.emplace(file, json::parse(text, nullptr, false)).first;
  }
  return it->second;
}

bool SchemaValidator::validate(const std::string& file, const json& instance,
                               std::vector<std::string>& errors) {
  if (root_ != AREALIGHT_SOURCE_DIR "/proto") {
    errors.push_back("the ajv validator reads the schemas of " AREALIGHT_SOURCE_DIR "/proto only");
    return false;
  }
  // The request goes through a file: node reads it on stdin, popen reads node's answer.
  char path[] = AREALIGHT_BINARY_DIR "/tests/ajv-XXXXXX";
  const int fd = mkstemp(path);
  if (fd < 0) {
    errors.push_back("cannot create a temporary file");
    return false;
  }
  const std::string request = json{{"schema", file}, {"instance", instance}}.dump();
  const bool written = write(fd, request.data(), request.size()) == ssize_t(request.size());
  close(fd);
  std::string out;
  if (written) {
    const std::string cmd =
        "node " AREALIGHT_SOURCE_DIR "/tests/http/validate.mjs < " + std::string(path) + " 2>&1";
    if (FILE* p = popen(cmd.c_str(), "r")) {
      char buf[4096];
      std::size_t n;
      while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
      pclose(p);
    }
  }
  unlink(path);
  const json answer = json::parse(out, nullptr, false);
  if (answer.is_discarded() || !answer.contains("valid")) {
    errors.push_back("the ajv validator did not answer (npm ci run?): " + out.substr(0, 500));
    return false;
  }
  for (const auto& e : answer["errors"]) errors.push_back(e.get<std::string>());
  return answer["valid"].get<bool>();
}

bool matches_contract(const std::string& method, const std::string& path, int status,
                      const json& body, std::vector<std::string>& errors) {
  static SchemaValidator validator(AREALIGHT_SOURCE_DIR "/proto");
  const json& doc = validator.load("openapi.json");
  std::string m = lower(method);
  const auto p = json::json_pointer("/paths/" + std::regex_replace(path, std::regex("/"), "~1"));
  if (!doc.contains(p) || !doc[p].contains(m)) {
    errors.push_back(method + " " + path + " is not in openapi.json");
    return false;
  }
  const json& responses = doc[p][m]["responses"];
  const std::string code = std::to_string(status);
  if (!responses.contains(code)) {
    errors.push_back(method + " " + path + " documents no " + code + " answer");
    return false;
  }
  json r = responses[code];
  if (r.contains("$ref")) {
    const std::string ref = r["$ref"];
    r = doc.at(json::json_pointer(ref.substr(1)));
  }
  const json schema = r.at("content").at("application/json").at("schema");
  const std::string file = schema.at("$ref");
  return validator.validate(file, body, errors);
}

}  // namespace arealight::test
