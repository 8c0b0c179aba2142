#include "server/daemon/guarded_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <vector>

namespace arealight::daemon {

using Clock = std::chrono::steady_clock;

namespace {

constexpr int kMaxRequestsPerConnection = 100;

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

// The quick requests, which have a pool of their own: answered from counters, no scene lock, no
// body. Read from the request line as it arrived.
bool quick_request(const std::string& buf) {
  const std::size_t eol = buf.find("\r\n");
  const std::string line = buf.substr(0, eol);
  for (const char* prefix : {"GET /v1/health", "GET /metrics"}) {
    const std::size_t n = std::strlen(prefix);
    if (line.compare(0, n, prefix) == 0 && line.size() > n && (line[n] == ' ' || line[n] == '?'))
      return true;
  }
  return false;
}

void send_now(int fd, const std::string& s) {
  (void)send(fd, s.data(), s.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

}  // namespace

// cpp-httplib's listen loop hands each accepted socket to its task queue. This queue runs the
// task at once, on the accept thread: our process_and_close_socket only hands the socket on.
class Dispatcher : public httplib::TaskQueue {
 public:
  explicit Dispatcher(GuardedServer& server) : server_(server) { server_.start_workers(); }
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override { server_.stop_workers(); }

 private:
  GuardedServer& server_;
};

// Reads one request from what the reader already received, then the socket, counting what it
// delivers against its limits and its deadline. A read past a limit or the deadline fails, and
// cpp-httplib drops the request. Writes wait in slices, so a stop is seen within one.
class GuardedStream : public httplib::Stream {
 public:
  GuardedStream(GuardedServer& server, int fd, std::string buffered, Clock::time_point deadline)
      : server_(server), fd_(fd), buf_(std::move(buffered)), deadline_(deadline) {}

  void end_headers() {
    in_headers_ = false;
    delivered_ = 0;
  }
  // What arrived past this request (a pipelined next one).
  std::string leftover() const { return buf_.substr(at_); }

  bool is_readable() const override { return true; }  // read() waits itself, to its deadline
  bool is_writable() const override {
    const auto until = Clock::now() + std::chrono::seconds(server_.limits_.write_timeout_s);
    for (;;) {
      if (server_.stopping_) {
        // Stopping: what can go out now does (a 503 to a reading client), nothing waits.
        pollfd p{fd_, POLLOUT, 0};
        return poll(&p, 1, 0) > 0 && !(p.revents & (POLLERR | POLLHUP | POLLNVAL));
      }
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
      if (left <= 0) return false;
      pollfd p{fd_, POLLOUT, 0};
      const int r = poll(&p, 1, int(std::min<long long>(left, server_.limits_.read_slice_ms)));
      if (r > 0) return !(p.revents & (POLLERR | POLLHUP | POLLNVAL));
      if (r < 0 && errno != EINTR) return false;
    }
  }

  ssize_t read(char* ptr, std::size_t size) override {
    const std::size_t cap =
        in_headers_ ? server_.limits_.max_header_bytes : server_.limits_.max_body_bytes;
    if (delivered_ >= cap) {
      if (in_headers_) ++server_.refused_headers_;
      return -1;
    }
    size = std::min(size, cap - delivered_);
    if (at_ >= buf_.size() && !fill()) return -1;
    const std::size_t n = std::min(size, buf_.size() - at_);
    std::memcpy(ptr, buf_.data() + at_, n);
    at_ += n;
    delivered_ += n;
    return ssize_t(n);
  }

  ssize_t write(const char* ptr, std::size_t size) override {
    if (!is_writable()) return -1;
    const ssize_t n = send(fd_, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return 0;
    return n;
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
    buf_.clear();
    at_ = 0;
    char chunk[4096];
    for (;;) {
      if (server_.stopping_) return false;
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - Clock::now()).count();
      if (left <= 0) {
        ++server_.timed_out_;
        return false;
      }
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, int(std::min<long long>(left, server_.limits_.read_slice_ms)));
      if (r < 0 && errno != EINTR) return false;
      if (r <= 0) continue;
      const ssize_t n = recv(fd_, chunk, sizeof chunk, MSG_DONTWAIT);
      if (n > 0) {
        buf_.assign(chunk, std::size_t(n));
        return true;
      }
      if (n == 0 || (errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK)) return false;
    }
  }

  GuardedServer& server_;
  int fd_;
  std::string buf_;
  std::size_t at_ = 0;
  bool in_headers_ = true;
  std::size_t delivered_ = 0;
  Clock::time_point deadline_;
};

GuardedServer::GuardedServer(ConnectionLimits limits, const std::atomic<bool>& stopping)
    : limits_(limits), stopping_(stopping) {
  new_task_queue = [this] { return new Dispatcher(*this); };
}

GuardedServer::~GuardedServer() {
  for (int fd : wake_)
    if (fd >= 0) close(fd);
}

void GuardedServer::start_workers() {
  if (pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) wake_[0] = wake_[1] = -1;
  workers_ = std::make_unique<httplib::ThreadPool>(std::size_t(limits_.threads));
  quick_ = std::make_unique<httplib::ThreadPool>(std::size_t(std::max(1, limits_.quick_threads)));
  reader_ = std::thread([this] { read_loop(); });
}

void GuardedServer::stop_workers() {
  // `stopping_` is set before the listener stops: the reader and every read and write end within
  // a slice, and queued requests are closed unserved.
  if (wake_[1] >= 0) (void)!::write(wake_[1], "x", 1);
  if (reader_.joinable()) reader_.join();
  if (quick_) quick_->shutdown();
  if (workers_) workers_->shutdown();
  std::list<Conn> left;
  {
    std::lock_guard lock(mu_);
    left.swap(incoming_);
  }
  for (Conn& c : left) close_conn(c);
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  ++open_;
  Conn c;
  c.fd = sock;
  c.deadline = Clock::now() + std::chrono::seconds(std::min(limits_.request_timeout_s,
                                                            limits_.first_byte_timeout_s));
  to_reader(std::move(c));
  return true;
}

void GuardedServer::close_conn(Conn& c) {
  if (c.fd < 0) return;
  shutdown(c.fd, SHUT_RDWR);
  close(c.fd);
  c.fd = -1;
  --open_;
}

void GuardedServer::to_reader(Conn c) {
  // Stopping: the reader may be gone (what is queued after it is closed by stop_workers).
  if (stopping_) {
    close_conn(c);
    return;
  }
  {
    std::lock_guard lock(mu_);
    incoming_.push_back(std::move(c));
  }
  if (wake_[1] >= 0) (void)!::write(wake_[1], "x", 1);
}

namespace {

// The JSON error body of a request whose line and headers outgrow --max-header-kb.
const std::string& header_refusal_body() {
  static const std::string body =
      R"({"error":{"code":"header_too_large","message":"the request line )"
      R"(and headers exceed the daemon's --max-header-kb","field":"headers"}})";
  return body;
}

// What the request line of `buf` says (a method the API has, else OTHER: the request metrics
// are labelled by it; the path cut short), for the log.
void request_line_of(const std::string& buf, httplib::Request& req) {
  const std::string line = buf.substr(0, std::min(buf.find("\r\n"), std::size_t(512)));
  const std::size_t sp = line.find(' ');
  req.method = "OTHER";
  for (const char* m : {"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"})
    if (line.compare(0, sp, m) == 0) req.method = m;
  if (sp == std::string::npos) return;
  const std::string target = line.substr(sp + 1, line.find(' ', sp + 1) - sp - 1);
  req.path = target.substr(0, target.find('?'));
}

}  // namespace

void GuardedServer::refuse_headers(const Conn& c) {
  httplib::Request req;
  request_line_of(c.buf, req);
  sockaddr_storage ss{};
  socklen_t len = sizeof ss;
  if (getpeername(c.fd, reinterpret_cast<sockaddr*>(&ss), &len) == 0)
    address_of(ss, req.remote_addr, req.remote_port);
  httplib::Response res;
  res.status = 431;
  res.set_content(header_refusal_body(), "application/json");
  if (on_refused) on_refused(req, res);
  std::string out = "HTTP/1.1 431 Request Header Fields Too Large\r\n";
  for (const auto& [name, value] : res.headers) out += name + ": " + value + "\r\n";
  out += "Connection: close\r\nContent-Length: " + std::to_string(res.body.size()) + "\r\n\r\n";
  send_now(c.fd, out + res.body);
}

void GuardedServer::sweep(std::list<Conn>& conns, Clock::time_point& next) {
  const auto now = Clock::now();
  for (auto it = conns.begin(); it != conns.end();) {
    const std::size_t end = it->buf.find("\r\n\r\n");
    if (end != std::string::npos || it->buf.size() > limits_.max_header_bytes) {
      if (end == std::string::npos || end + 4 > limits_.max_header_bytes) {
        ++refused_headers_;
        refuse_headers(*it);
        close_conn(*it);
      } else {
        dispatch(std::move(*it));
      }
      it = conns.erase(it);
    } else if (now >= it->deadline) {
      if (it->started) ++timed_out_;
      close_conn(*it);
      it = conns.erase(it);
    } else {
      next = std::min(next, it->deadline);
      ++it;
    }
  }
}

void GuardedServer::receive(std::list<Conn>& conns, const std::vector<pollfd>& fds,
                            const std::vector<std::list<Conn>::iterator>& order) {
  for (std::size_t i = 1; i < fds.size(); ++i) {
    if (!fds[i].revents) continue;
    Conn& c = *order[i - 1];
    char chunk[4096];
    const ssize_t n = recv(c.fd, chunk, sizeof chunk, MSG_DONTWAIT);
    if (n > 0) {
      if (!c.started) {
        // The request's clock starts with its first byte: headers and body in request_timeout.
        c.started = true;
        c.first_byte = Clock::now();
        c.deadline = c.first_byte + std::chrono::seconds(limits_.request_timeout_s);
      }
      c.buf.append(chunk, std::size_t(n));
    } else if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
      close_conn(c);
      conns.erase(order[i - 1]);
    }
  }
}

void GuardedServer::read_loop() {
  std::list<Conn> conns;  // in arrival order: the front has waited longest
  std::vector<pollfd> fds;
  std::vector<std::list<Conn>::iterator> order;
  while (!stopping_) {
    {
      std::lock_guard lock(mu_);
      conns.splice(conns.end(), incoming_);
    }
    auto next = Clock::now() + std::chrono::milliseconds(limits_.read_slice_ms);
    sweep(conns, next);
    // Past the connection limit the one that has sent headers longest gives way.
    while (open_.load() > limits_.max_connections && !conns.empty()) {
      ++timed_out_;
      close_conn(conns.front());
      conns.pop_front();
    }
    fds.clear();
    order.clear();
    fds.push_back({wake_[0], POLLIN, 0});
    for (auto it = conns.begin(); it != conns.end(); ++it) {
      fds.push_back({it->fd, POLLIN, 0});
      order.push_back(it);
    }
    const auto wait =
        std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()).count();
    const int r = poll(fds.data(), nfds_t(fds.size()), int(std::max<long long>(0, wait)) + 1);
    if (r <= 0) continue;
    if (fds[0].revents & POLLIN) {
      char drain[256];
      while (::read(wake_[0], drain, sizeof drain) > 0) {
      }
    }
    receive(conns, fds, order);
  }
  for (Conn& c : conns) close_conn(c);
}

void GuardedServer::dispatch(Conn c) {
  const bool quick = quick_request(c.buf);
  auto conn = std::make_shared<Conn>(std::move(c));
  (quick ? quick_ : workers_)->enqueue([this, conn, quick] { serve(std::move(*conn), !quick); });
}

void GuardedServer::serve(Conn c, bool main_pool) {
  if (main_pool) ++busy_;
  struct Hold {
    std::atomic<int>* n;
    ~Hold() {
      if (n) --*n;
    }
  } hold{main_pool ? &busy_ : nullptr};
  if (stopping_) {
    close_conn(c);
    return;
  }
  GuardedStream strm(*this, c.fd, std::move(c.buf), c.deadline);
  const bool last = c.served + 1 >= kMaxRequestsPerConnection;
  bool closed = false;
  const bool ok = process_request(strm, last, closed, [&](httplib::Request& req) {
    strm.end_headers();
    // Several ranges are ignored: the whole answer is sent once.
    auto range = req.headers.find("Range");
    if (range != req.headers.end() && multi_range(range->second)) {
      req.headers.erase("Range");
      req.ranges.clear();
    }
  });
  ++c.served;
  if (!ok || closed || last || stopping_) {
    close_conn(c);
    return;
  }
  // Kept alive: back to the reader, which holds it without a worker until its next request.
  c.buf = strm.leftover();
  const auto now = Clock::now();
  c.started = !c.buf.empty();
  c.first_byte = now;
  c.deadline = now + std::chrono::seconds(c.started ? limits_.request_timeout_s
                                                    : limits_.keep_alive_timeout_s);
  to_reader(std::move(c));
}

}  // namespace arealight::daemon
