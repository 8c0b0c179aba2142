// cpp-httplib's server with our own connection handling and socket reader. Debian's 0.11.4 grows
// a header line without bound, times out per recv rather than per request, and gives a worker
// thread to every connection from its first byte; this layer bounds what a connection may send
// and for how long, before any of the library's parsing sees it.
//
// One reader thread holds every connection until its request's headers have arrived whole (poll,
// no worker held: a slow client costs a socket and at most a header's bytes). Then the request
// goes to a worker: `GET /v1/health` and `GET /metrics` to a small pool of their own, everything
// else to the main pool. After its answer a kept-alive connection goes back to the reader.
#pragma once

#include <httplib.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace arealight::daemon {

struct ConnectionLimits {
  std::size_t max_header_bytes = 16 << 10;  // request line plus headers
  std::size_t max_body_bytes = 256 << 20;   // bytes read after the headers (framing included)
  int request_timeout_s = 30;               // to receive one whole request
  int keep_alive_timeout_s = 2;
  int first_byte_timeout_s = 10;  // a new connection that sends nothing
  int read_slice_ms = 250;        // how often a blocked read or write looks at `stopping`
  int write_timeout_s = 10;
  int threads = 64;
  int reserve = 4;        // workers kept for quick requests when renders and streams hold the rest
  int quick_threads = 2;  // the pool of health and metrics alone
  int max_connections = 512;  // open in all; past it the oldest still sending headers is dropped
};

class GuardedServer : public httplib::Server {
 public:
  GuardedServer(ConnectionLimits limits, const std::atomic<bool>& stopping);
  ~GuardedServer() override;

  int busy() const { return busy_.load(); }
  // True when only the reserved workers of the main pool are left.
  bool nearly_full() const { return busy_.load() > limits_.threads - limits_.reserve; }
  std::size_t refused_headers() const { return refused_headers_.load(); }
  std::size_t timed_out() const { return timed_out_.load(); }
  // Called on the reader thread with a request refused before any route (431: its line and
  // headers outgrew max_header_bytes): `req` holds its method, path and peer as far as they
  // arrived, `res` the status and JSON error body; it may add headers (the daemon's request id)
  // and log the answer. Set before listening.
  std::function<void(const httplib::Request&, httplib::Response&)> on_refused;

  // A connection between requests: what it sent so far and its deadline.
  struct Conn {
    int fd = -1;
    std::string buf;  // bytes received, not yet given to a request
    std::chrono::steady_clock::time_point deadline{}, first_byte{};
    bool started = false;  // a byte of the request has arrived (its request timeout runs)
    int served = 0;        // requests answered on this connection
  };

 private:
  friend class GuardedStream;
  friend class Dispatcher;
  // Called on the accept thread (the task queue runs it inline): hands the socket to the reader.
  bool process_and_close_socket(socket_t sock) override;
  void start_workers();
  void stop_workers();
  void read_loop();
  // The reader's steps: hands on connections whose headers are whole, closes those past their
  // deadline (lowering `next` to the earliest one left); then reads what `fds` says arrived.
  void sweep(std::list<Conn>& conns, std::chrono::steady_clock::time_point& next);
  void receive(std::list<Conn>& conns, const std::vector<pollfd>& fds,
               const std::vector<std::list<Conn>::iterator>& order);
  // Queues `c` for the reader (a new or kept-alive connection).
  void to_reader(Conn c);
  // Hands a connection whose headers are whole to a worker pool.
  void dispatch(Conn c);
  // Serves one request on a worker, then gives the connection back to the reader.
  void serve(Conn c, bool main_pool);
  void close_conn(Conn& c);
  // Answers 431 on `c` (on_refused fills in and logs the answer); the caller closes it.
  void refuse_headers(const Conn& c);

  ConnectionLimits limits_;
  const std::atomic<bool>& stopping_;
  std::unique_ptr<httplib::ThreadPool> workers_, quick_;
  std::thread reader_;
  std::mutex mu_;
  std::list<Conn> incoming_;  // handed to the reader, not yet polled
  int wake_[2] = {-1, -1};    // a pipe: wakes the reader's poll
  std::atomic<int> open_{0};  // connections open, in any state
  std::atomic<int> busy_{0};  // main-pool workers serving a request
  std::atomic<std::size_t> refused_headers_{0};
  std::atomic<std::size_t> timed_out_{0};
};

}  // namespace arealight::daemon
