#pragma once
// The operator page's HTTP server (cpp-httplib, Debian's libcpp-httplib-dev): read-only, on its
// own threads at normal priority, never on the cyclic thread.
//
//   GET /                 the page (one page: live, a recorded run, a campaign)
//   GET /dygraph.min.js   Debian's libjs-dygraphs, from its installed path (no CDN)
//   GET /dygraph.min.css
//   GET /api/status       the status as JSON (?run=ID: a campaign's run); "clients": the
//                         streams open now
//   GET /api/series       the points as JSON (live: the history; ?run=ID: a campaign's run)
//   GET /api/stream       live only: server-sent events, "points" (what is new since the last)
//                         every stream_interval_s, "status" every second, "end" when the run is
//   GET /files/PATH       a file under Site::files (a campaign's report, figures, CSVs)
// Anything else is 404, any other method 405. Bounded: a fixed pool of workers with a bounded
// queue (beyond it a request is answered 503 by the accepting thread), at most max_streams
// streams (503 beyond), read and write timeouts (a client that stops reading loses its stream
// after write_timeout_s; what it missed is dropped, not queued), cpp-httplib's own header limits
// (400 beyond).

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "wtsim/web/live.hpp"

namespace wtsim::web {

struct Address {
  std::string host = "127.0.0.1";
  int port = 8080;
};
// "HOST:PORT", ":PORT" or "PORT" (the host then 127.0.0.1); PORT 0 picks a free one. Throws
// std::invalid_argument naming what was expected.
Address parse_address(std::string_view s);

// What the server serves. status is required; the rest may be empty.
struct Site {
  std::function<nlohmann::json(std::string_view run)> status;  // run: "" or ?run=
  // The points as series_json; nullopt: no such run (404).
  std::function<std::optional<std::string>(std::string_view run)> series;
  const LiveFeed* live = nullptr;  // /api/stream
  std::filesystem::path files;     // /files/ (empty: none)
};

struct ServerOptions {
  Address address;
  int workers = 8;      // request threads
  int max_streams = 6;  // open /api/stream connections (each holds a worker)
  int max_queue = 32;   // accepted connections waiting for a worker
  double stream_interval_s = 0.2;
  double read_timeout_s = 2.0;
  double write_timeout_s = 2.0;
  std::string dygraphs_dir;  // default: WTSIM_DYGRAPHS_DIR (Debian: /usr/share/javascript/dygraphs)
};

struct ServerStats {
  std::uint64_t requests = 0;
  std::uint64_t refused_busy = 0;  // 503: queue or streams full
  std::uint64_t not_found = 0;     // 404
  std::uint64_t streams_opened = 0;
  std::uint64_t streams_dropped = 0;  // ended by a failed write (a client gone or not reading)
  int streams_open = 0;
  std::uint64_t bytes_streamed = 0;
};

class Server {
 public:
  // Reads the page's assets (throws std::runtime_error naming a missing dygraphs file and the
  // package) and binds the address (throws naming it when it cannot); serves nothing until
  // start().
  Server(ServerOptions o, Site site);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;
  // Starts the listening thread and the workers, with small stacks and the scheduling policy of
  // the calling thread: call before the cyclic thread goes SCHED_FIFO.
  void start();
  // Ends every stream and joins every thread.
  void stop();
  int port() const;
  std::string url() const;  // http://HOST:PORT/
  ServerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The page's HTML (embedded at build time from src/web/page.html).
std::string_view page_html();

}  // namespace wtsim::web
