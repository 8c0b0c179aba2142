// Noticing a client that went away while its request waits for the render thread. cpp-httplib
// 0.11 gives handlers no socket, so the connection's socket is found by its address pair.
#pragma once

#include <string>

namespace httplib {
struct Request;
}

namespace arealight::daemon {

// The socket carrying `req` (matched on both ends' ports and the peer address), or -1. Valid for
// the handler's lifetime: the worker thread closes it only after the handler returns.
int connection_socket(const httplib::Request& req);
// True when the peer closed or reset the connection (pipelined bytes do not count).
bool peer_closed(int fd);

}  // namespace arealight::daemon
