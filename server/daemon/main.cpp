// arealightd: parse options, start the daemon, stop cleanly on SIGTERM/SIGINT.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <thread>

#include "renderer/frame.h"
#include "renderer/log.h"
#include "server/daemon/daemon.h"

int main(int argc, char** argv) {
  arealight::keep_freed_frame_memory();
  using namespace arealight::daemon;
  Options options;
  std::string error;
  bool help = false;
  if (!parse_options(argc, argv, options, error, help)) {
    // As far as the options were read: --log-format json keeps stderr to JSON lines.
    arealight::set_log_format(options.log_format);
    arealight::log_error("arealightd: " + error);
    if (options.log_format == arealight::LogFormat::text) std::cerr << usage();
    return 2;
  }
  if (help) {
    std::cout << usage();
    return 0;
  }
  arealight::set_log_format(options.log_format);
  // Signals go to one thread that waits for them; every other thread (created below) blocks them.
  signal(SIGPIPE, SIG_IGN);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  // Libraries print to stderr themselves (libpng on a damaged upload, ffmpeg, Mesa): their lines
  // are read back and logged in the log's format (a JSON line, or the text format's time and
  // level). Its reader thread, like every other, blocks the signals.
  arealight::capture_stderr();

  Daemon daemon(options);
  const int port = daemon.start(error);
  if (port < 0) {
    arealight::log_error("arealightd: " + error);
    return 1;
  }
  std::atomic<bool> signalled{false};
  std::thread signals([&] {
    int sig = 0;
    sigwait(&set, &sig);
    signalled = true;
    arealight::log_info("arealightd: signal " + std::to_string(sig) + ", stopping");
    daemon.stop();
  });
  std::cout << "arealightd listening on http://" << options.host << ":" << port << std::endl;
  const bool joined = daemon.serve();
  // serve() also returns when listening failed: wake the signal thread so it can be joined.
  if (!signalled) pthread_kill(signals.native_handle(), SIGTERM);
  signals.join();
  if (!joined) {
    // A frame is still drawing: GL cannot be interrupted, so the process ends without it (the
    // render thread still owns the context; no destructor may run under it).
    arealight::log_warn("arealightd: a frame still ran " +
                        std::to_string(Daemon::kShutdownGrace.count() / 1000) +
                        " s after the stop; exiting without it");
    std::cout << std::flush;
    std::_Exit(0);
  }
  arealight::log_info("arealightd: stopped");
  return 0;
}
