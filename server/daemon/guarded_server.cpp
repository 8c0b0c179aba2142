#include "server/daemon/guarded_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>

namespace arealight::daemon {

using Clock = std::chrono::steady_clock;

namespace {

void address_of(const sockaddr_storage& ss, std::string& ip, int& port) {
  char buf[INET6_ADDRSTRLEN] = {};
  if (ss.ss_family == AF_INET) {
    const auto& a = reinterpret_cast<const sockaddr_in&>(ss);
    inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf);
    port = ntohs(a.sin_port);
  } else if (ss.ss_family == AF_INET6) {
    const auto& a = reinterpret_cast<const sockaddr_in6&>(ss);
    inet_ntop(AF_INET6, &a.sin6_addr, buf, sizeof buf);
    port = ntohs(a.sin6_port);
  }
  ip = buf;
}

// "bytes=0-1,2-3" names several ranges; cpp-httplib would build a multipart copy of the body
// for each.
bool multi_range(const std::string& v) { return v.find(',') != std::string::npos; }

}  // namespace

// Reads the socket through a small buffer, counting what a request delivers against its limits
// and its deadlines. A read past a limit or a deadline fails, and cpp-httplib drops the request.
class GuardedStream : public httplib::Stream {
 public:
  GuardedStream(GuardedServer& server, int fd) : server_(server), fd_(fd) {}

  void begin_request(bool busy) {
    const auto now = Clock::now();
    deadline_ = now + std::chrono::seconds(server_.limits_.request_timeout_s);
    header_deadline_ =
        busy ? now + std::chrono::seconds(server_.limits_.busy_header_timeout_s) : deadline_;
    in_headers_ = true;
    delivered_ = 0;
  }
  void end_headers() {
    in_headers_ = false;
    delivered_ = 0;
  }
  bool buffered() const { return at_ < filled_; }

  // Waits up to `ms` for a byte (the next request on a kept-alive connection).
  bool wait_for_request(int ms) {
    if (buffered()) return true;
    for (int waited = 0; waited < ms; waited += server_.limits_.read_slice_ms) {
      if (server_.stopping_) return false;
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, std::min(ms - waited, server_.limits_.read_slice_ms));
      if (r > 0) return true;
      if (r < 0 && errno != EINTR) return false;
    }
    return false;
  }

  bool is_readable() const override { return true; }  // read() waits itself, to its deadline
  bool is_writable() const override {
    pollfd p{fd_, POLLOUT, 0};
    return poll(&p, 1, server_.limits_.write_timeout_s * 1000) > 0 && !(p.revents & POLLERR);
  }

  ssize_t read(char* ptr, std::size_t size) override {
    const std::size_t cap =
        in_headers_ ? server_.limits_.max_header_bytes : server_.limits_.max_body_bytes;
    if (delivered_ >= cap) {
      if (in_headers_) ++server_.refused_headers_;
      return -1;
    }
    size = std::min(size, cap - delivered_);
    if (!buffered() && !fill()) return -1;
    const std::size_t n = std::min(size, filled_ - at_);
    std::memcpy(ptr, buf_ + at_, n);
    at_ += n;
    delivered_ += n;
    return ssize_t(n);
  }

  ssize_t write(const char* ptr, std::size_t size) override {
    if (!is_writable()) return -1;
    return send(fd_, ptr, size, MSG_NOSIGNAL);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    if (getpeername(fd_, reinterpret_cast<sockaddr*>(&ss), &len) == 0) address_of(ss, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    if (getsockname(fd_, reinterpret_cast<sockaddr*>(&ss), &len) == 0) address_of(ss, ip, port);
  }
  socket_t socket() const override { return fd_; }

 private:
  // Refills the buffer, waiting in slices until the request's deadline.
  bool fill() {
    at_ = filled_ = 0;
    for (;;) {
      if (server_.stopping_) return false;
      const auto deadline = in_headers_ ? header_deadline_ : deadline_;
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) {
        ++server_.timed_out_;
        return false;
      }
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, int(std::min<long long>(left, server_.limits_.read_slice_ms)));
      if (r < 0 && errno != EINTR) return false;
      if (r <= 0) continue;
      const ssize_t n = recv(fd_, buf_, sizeof buf_, 0);
      if (n > 0) {
        filled_ = std::size_t(n);
        return true;
      }
      if (n == 0 || (errno != EINTR && errno != EAGAIN)) return false;
    }
  }

  GuardedServer& server_;
  int fd_;
  char buf_[4096];
  std::size_t at_ = 0, filled_ = 0;
  bool in_headers_ = true;
  std::size_t delivered_ = 0;
  Clock::time_point deadline_{}, header_deadline_{};
};

bool GuardedServer::process_and_close_socket(socket_t sock) {
  ++busy_;
  struct Hold {
    std::atomic<int>& n;
    ~Hold() { --n; }
  } hold{busy_};
  GuardedStream strm(*this, sock);
  constexpr int kMaxRequestsPerConnection = 100;
  for (int n = 0; n < kMaxRequestsPerConnection && !stopping_; ++n) {
    const bool busy = busy_.load() > limits_.threads - limits_.reserve;
    // A new connection has the request timeout to start; a kept-alive one the keep-alive timeout,
    // and none at all when the workers are nearly all held.
    const int first_s = std::min(limits_.request_timeout_s, limits_.first_byte_timeout_s);
    const int wait_ms = n == 0 ? (busy ? limits_.busy_header_timeout_s : first_s) * 1000
                               : (busy ? 0 : limits_.keep_alive_timeout_s * 1000);
    if (!strm.wait_for_request(wait_ms)) break;
    strm.begin_request(busy);
    bool closed = false;
    const bool last = busy || n + 1 == kMaxRequestsPerConnection;
    const bool ok = process_request(strm, last, closed, [&](httplib::Request& req) {
      strm.end_headers();
      // Several ranges are ignored: the whole answer is sent once.
      auto range = req.headers.find("Range");
      if (range != req.headers.end() && multi_range(range->second)) {
        req.headers.erase("Range");
        req.ranges.clear();
      }
    });
    if (!ok || closed || last) break;
  }
  shutdown(sock, SHUT_RDWR);
  close(sock);
  return true;
}

}  // namespace arealight::daemon
