// cpp-httplib's server with our own connection loop and socket reader. Debian's 0.11.4 grows a
// header line without bound, times out per recv rather than per request, and serves every
// connection the same however many workers are held; this layer bounds what a connection may
// send and for how long, before any of the library's parsing sees it.
#pragma once

#include <httplib.h>

#include <atomic>
#include <cstddef>

namespace arealight::daemon {

struct ConnectionLimits {
  std::size_t max_header_bytes = 16 << 10;  // request line plus headers
  std::size_t max_body_bytes = 256 << 20;   // bytes read after the headers (framing included)
  int request_timeout_s = 30;               // to receive one whole request
  int busy_header_timeout_s = 2;            // for the headers, when few workers are free
  int keep_alive_timeout_s = 2;
  int first_byte_timeout_s = 10;            // a new connection that sends nothing
  int read_slice_ms = 250;                  // how often a blocked read looks at `stopping`
  int write_timeout_s = 10;
  int threads = 64;
  int reserve = 4;  // workers kept for quick requests (health, metrics) when the rest are held
};

class GuardedServer : public httplib::Server {
 public:
  GuardedServer(ConnectionLimits limits, const std::atomic<bool>& stopping)
      : limits_(limits), stopping_(stopping) {}

  int busy() const { return busy_.load(); }
  // True when only the reserved workers are left.
  bool nearly_full() const { return busy_.load() > limits_.threads - limits_.reserve; }
  std::size_t refused_headers() const { return refused_headers_.load(); }
  std::size_t timed_out() const { return timed_out_.load(); }

 private:
  bool process_and_close_socket(socket_t sock) override;

  ConnectionLimits limits_;
  const std::atomic<bool>& stopping_;
  std::atomic<int> busy_{0};  // connections a worker holds
  std::atomic<std::size_t> refused_headers_{0};
  std::atomic<std::size_t> timed_out_{0};
  friend class GuardedStream;
};

}  // namespace arealight::daemon
