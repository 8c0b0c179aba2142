// The web viewer's static files (web/) and the public JSON Schemas (proto/schemas/): read from
// disk on each request, so a page edit shows on reload. Names are plain file names: no folders.
#include <httplib.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "server/daemon/api.h"
#include "server/daemon/daemon.h"

namespace arealight::daemon {

namespace {

const char* content_type(const std::string& name) {
  const std::string ext = name.substr(name.rfind('.') + 1);
  if (ext == "html") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "json") return "application/json";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "png") return "image/png";
  return nullptr;
}

// A file name of [A-Za-z0-9._-] that does not start with a dot and has a type we serve.
bool servable(const std::string& name) {
  if (name.empty() || name.size() > 128 || name[0] == '.') return false;
  const bool plain = std::all_of(name.begin(), name.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '.' || c == '_' || c == '-';
  });
  return plain && name.find('.') != std::string::npos && content_type(name) != nullptr;
}

void send_file(httplib::Response& res, const std::string& dir, const std::string& name) {
  if (!servable(name)) throw ApiError(404, "not_found", "no file '" + name + "'", "file");
  std::ifstream f(dir + "/" + name, std::ios::binary);
  if (!f) throw ApiError(404, "not_found", "no file '" + name + "'", "file");
  std::ostringstream body;
  body << f.rdbuf();
  res.set_header("Cache-Control", "no-cache");
  res.set_content(body.str(), content_type(name));
}

}  // namespace

std::string Daemon::web_dir() const {
  return options_.web_dir.empty() ? std::string(AREALIGHT_WEB_DIR) : options_.web_dir;
}

void Daemon::web_index(const httplib::Request&, httplib::Response& res, const PathParams&) {
  send_file(res, web_dir(), "index.html");
}

void Daemon::web_file(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  send_file(res, web_dir(), p.at("file"));
}

void Daemon::schema_file(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  const std::string& name = p.at("file");
  if (name.size() < 5 || name.compare(name.size() - 5, 5, ".json") != 0)
    throw ApiError(404, "not_found", "no schema '" + name + "'", "file");
  send_file(res, AREALIGHT_PROTO_DIR "/schemas", name);
}

}  // namespace arealight::daemon
