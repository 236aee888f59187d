#include "wtsim/web/server.hpp"

#include <httplib.h>
#include <pthread.h>

#include <cerrno>
#include <charconv>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#ifndef WTSIM_DYGRAPHS_DIR
#define WTSIM_DYGRAPHS_DIR "/usr/share/javascript/dygraphs"
#endif

namespace wtsim::web {

Address parse_address(std::string_view s) {
  const std::string what =
      "expected HOST:PORT, :PORT or PORT (PORT 0..65535), not '" + std::string(s) + "'";
  Address a;
  std::string_view port = s;
  if (const auto colon = s.rfind(':'); colon != std::string_view::npos) {
    if (colon > 0) a.host = std::string(s.substr(0, colon));
    port = s.substr(colon + 1);
  }
  int p = -1;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || p < 0 || p > 65535 ||
      a.host.empty()) {
    throw std::invalid_argument(what);
  }
  a.port = p;
  return a;
}

namespace {

// True on a thread answering a connection the pool had no room for: the pre-routing handler
// then answers 503 at once.
thread_local bool t_overloaded = false;

// pthreads with a small stack: under mlockall every byte of a stack stays locked, and
// std::thread takes the 8 MiB default.
pthread_t start_thread(std::function<void()>* body) {
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, std::size_t{256} * 1024);
  pthread_t t{};
  const int e = pthread_create(
      &t, &attr,
      [](void* p) -> void* {
        (*static_cast<std::function<void()>*>(p))();
        return nullptr;
      },
      body);
  pthread_attr_destroy(&attr);
  if (e != 0) throw std::runtime_error(std::string("cannot start a thread: ") + std::strerror(e));
  return t;
}

// cpp-httplib's task queue, bounded: n workers, at most max_queue connections waiting; beyond,
// the accepting thread answers the connection itself (503) so that nothing piles up.
class BoundedPool final : public httplib::TaskQueue {
 public:
  BoundedPool(int n, int max_queue, std::atomic<std::uint64_t>& refused)
      : max_queue_(static_cast<std::size_t>(max_queue)),
        refused_(refused),
        body_([this] { work(); }) {
    for (int i = 0; i < n; ++i) threads_.push_back(start_thread(&body_));
  }
  ~BoundedPool() override = default;

  void enqueue(std::function<void()> fn) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (jobs_.size() < max_queue_ && !shutdown_) {
        jobs_.push_back(std::move(fn));
        cv_.notify_one();
        return;
      }
    }
    ++refused_;
    t_overloaded = true;
    fn();
    t_overloaded = false;
  }

  void shutdown() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      shutdown_ = true;
    }
    cv_.notify_all();
    for (pthread_t t : threads_) pthread_join(t, nullptr);
    threads_.clear();
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> fn;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return !jobs_.empty() || shutdown_; });
        if (jobs_.empty()) return;  // shut down
        fn = std::move(jobs_.front());
        jobs_.pop_front();
      }
      fn();
    }
  }

  std::size_t max_queue_;
  std::atomic<std::uint64_t>& refused_;
  std::function<void()> body_;
  std::vector<pthread_t> threads_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool shutdown_ = false;
};

std::string read_asset(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) {
    throw std::runtime_error("the page needs " + p.string() +
                             " (Debian's libjs-dygraphs: apt-get install libjs-dygraphs)");
  }
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const char* content_type(const std::filesystem::path& p) {
  const std::string e = p.extension().string();
  if (e == ".png") return "image/png";
  if (e == ".svg") return "image/svg+xml";
  if (e == ".json") return "application/json";
  if (e == ".csv") return "text/csv; charset=utf-8";
  if (e == ".md" || e == ".txt" || e == ".log" || e == ".yaml") return "text/plain; charset=utf-8";
  if (e == ".html") return "text/html; charset=utf-8";
  return "application/octet-stream";
}

std::string sse_event(const char* name, const std::string& data) {
  std::string e = "event: ";
  e += name;
  e += "\ndata: ";
  e += data;
  e += "\n\n";
  return e;
}

}  // namespace

struct Server::Impl {
  ServerOptions o;
  Site site;
  httplib::Server http;
  std::string dygraph_js, dygraph_css;
  int port = 0;
  pthread_t listener{};
  bool started = false;
  std::function<void()> listen_body;
  std::atomic<bool> stopping{false};
  std::mutex stop_mu;
  std::condition_variable stop_cv;
  std::atomic<std::uint64_t> requests{0}, refused{0}, not_found{0}, opened{0}, dropped{0}, bytes{0};
  std::atomic<int> streams{0};

  // Waits up to d or until stop(); true when stopping.
  bool pause(std::chrono::duration<double> d) {
    std::unique_lock<std::mutex> lock(stop_mu);
    return stop_cv.wait_for(lock, d, [&] { return stopping.load(); });
  }

  nlohmann::json status(std::string_view run) {
    nlohmann::json j = site.status(run);
    j["clients"] = streams.load();
    return j;
  }

  void routes();
  void stream(const httplib::Request&, httplib::Response& res);
};

void Server::Impl::routes() {
  http.new_task_queue = [this] { return new BoundedPool(o.workers, o.max_queue, refused); };
  http.set_read_timeout(std::chrono::duration<double>(o.read_timeout_s));
  http.set_write_timeout(std::chrono::duration<double>(o.write_timeout_s));
  // An idle keep-alive connection holds a worker: let it go soon.
  http.set_keep_alive_timeout(1);
  http.set_payload_max_length(4096);
  // cpp-httplib's default adds SO_REUSEPORT, which lets a second server bind a port this one
  // listens on (the kernel then splits the connections): SO_REUSEADDR only.
  http.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  http.set_pre_routing_handler([this](const httplib::Request&, httplib::Response& res) {
    ++requests;
    if (!t_overloaded) return httplib::Server::HandlerResponse::Unhandled;
    res.status = 503;
    res.set_header("Connection", "close");
    res.set_content("503 busy: too many connections\n", "text/plain");
    return httplib::Server::HandlerResponse::Handled;
  });
  http.set_error_handler([this](const httplib::Request& req, httplib::Response& res) {
    if (res.status == 404) ++not_found;  // every 404, the routes' own included
    if (res.body.empty()) {
      res.set_content(std::to_string(res.status) + ": " + req.method + " " + req.path + "\n",
                      "text/plain");
    }
  });
  http.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, const std::exception_ptr& ep) {
        res.status = 500;
        try {
          std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          res.set_content(std::string("500 error: ") + e.what() + "\n", "text/plain");
        } catch (...) {
          res.set_content("500 error\n", "text/plain");
        }
      });
  auto page = [](const httplib::Request&, httplib::Response& res) {
    res.set_content(std::string(page_html()), "text/html; charset=utf-8");
  };
  http.Get("/", page);
  http.Get("/index.html", page);
  http.Get("/dygraph.min.js", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(dygraph_js, "application/javascript");
  });
  http.Get("/dygraph.min.css", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(dygraph_css, "text/css");
  });
  http.Get("/api/status", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string run = req.get_param_value("run");
    res.set_header("Cache-Control", "no-store");
    res.set_content(status(run).dump(), "application/json");
  });
  http.Get("/api/series", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string run = req.get_param_value("run");
    std::optional<std::string> s;
    if (site.live && run.empty()) {
      s = site.live->points_json(0, nullptr);
    } else if (site.series) {
      s = site.series(run);
    }
    if (!s) {
      res.status = 404;
      res.set_content("404 not found: no run '" + run + "'\n", "text/plain");
      return;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(*s, "application/json");
  });
  http.Get("/api/stream",
           [this](const httplib::Request& req, httplib::Response& res) { stream(req, res); });
  http.Get(R"(/files/(.+))", [this](const httplib::Request& req, httplib::Response& res) {
    namespace fs = std::filesystem;
    const fs::path rel = fs::path(req.matches[1].str()).lexically_normal();
    bool inside = !site.files.empty() && rel.is_relative() && !rel.empty();
    for (const auto& part : rel) inside = inside && part != "..";
    std::error_code ec;
    const fs::path p = site.files / rel;
    if (!inside || !fs::is_regular_file(p, ec)) {
      res.status = 404;
      res.set_content("404 not found: " + req.path + "\n", "text/plain");
      return;
    }
    const fs::path root = fs::weakly_canonical(site.files, ec);
    const fs::path real = fs::weakly_canonical(p, ec);
    const auto [a, b] = std::mismatch(root.begin(), root.end(), real.begin(), real.end());
    if (a != root.end()) {  // a symbolic link out of the directory
      res.status = 404;
      res.set_content("404 not found: " + req.path + "\n", "text/plain");
      return;
    }
    res.set_content(read_asset(p), content_type(p));
  });
  // Read-only: nothing can be commanded from the page.
  auto refuse = [](const httplib::Request& req, httplib::Response& res) {
    res.status = 405;
    res.set_header("Allow", "GET, HEAD");
    res.set_content("405 method not allowed: the page is read-only (" + req.method + ")\n",
                    "text/plain");
  };
  for (const char* pattern : {".*"}) {
    http.Post(pattern, refuse);
    http.Put(pattern, refuse);
    http.Patch(pattern, refuse);
    http.Delete(pattern, refuse);
    http.Options(pattern, refuse);
  }
}

void Server::Impl::stream(const httplib::Request&, httplib::Response& res) {
  if (!site.live) {
    res.status = 404;
    res.set_content("404 not found: no live run here (a recorded one: /api/series)\n",
                    "text/plain");
    return;
  }
  if (streams.fetch_add(1) >= o.max_streams) {
    streams.fetch_sub(1);
    ++refused;
    res.status = 503;
    res.set_content("503 busy: " + std::to_string(o.max_streams) + " streams open already\n",
                    "text/plain");
    return;
  }
  ++opened;
  struct State {
    std::uint64_t cursor = 0;
    bool started = false;
    bool ended = false;
    std::chrono::steady_clock::time_point last_status{};
  };
  auto st = std::make_shared<State>();
  res.set_header("Cache-Control", "no-store");
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, st](std::size_t, httplib::DataSink& sink) {
        if (stopping.load()) return false;
        std::string chunk;
        const auto now = std::chrono::steady_clock::now();
        if (!st->started) {
          chunk = "retry: 1000\n\n";
          st->started = true;
        } else if (pause(std::chrono::duration<double>(o.stream_interval_s))) {
          return false;
        }
        const bool closed = site.live->closed();
        if (site.live->last_seq() > st->cursor) {
          chunk += sse_event("points", site.live->points_json(st->cursor, &st->cursor));
        }
        if (now - st->last_status >= std::chrono::seconds(1) || closed) {
          chunk += sse_event("status", status("").dump());
          st->last_status = now;
        }
        if (closed && site.live->last_seq() <= st->cursor) {
          chunk += sse_event("end", "{}");
          st->ended = true;
        }
        if (!chunk.empty()) {
          if (!sink.write(chunk.data(), chunk.size())) {
            ++dropped;
            return false;
          }
          bytes += chunk.size();
        }
        if (st->ended) sink.done();
        return true;
      },
      [this](bool) { streams.fetch_sub(1); });
}

Server::Server(ServerOptions o, Site site) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.o = std::move(o);
  m.site = std::move(site);
  if (!m.site.status) throw std::invalid_argument("web::Server: the site has no status");
  const std::filesystem::path dir =
      std::filesystem::path(m.o.dygraphs_dir.empty() ? WTSIM_DYGRAPHS_DIR : m.o.dygraphs_dir);
  m.dygraph_js = read_asset(dir / "dygraph.min.js");
  m.dygraph_css = read_asset(dir / "dygraph.min.css");
  m.routes();
  const Address& a = m.o.address;
  if (a.port == 0) {
    m.port = m.http.bind_to_any_port(a.host);
  } else {
    m.port = m.http.bind_to_port(a.host, a.port) ? a.port : -1;
  }
  if (m.port <= 0) {
    throw std::runtime_error("cannot listen on " + a.host + ":" + std::to_string(a.port) + ": " +
                             std::strerror(errno));
  }
}

Server::~Server() {
  stop();
}

void Server::start() {
  Impl& m = *impl_;
  if (m.started) return;
  m.listen_body = [&m] { m.http.listen_after_bind(); };
  m.listener = start_thread(&m.listen_body);
  m.started = true;
  // stop() ends a listening server only: wait until it is (bounded).
  for (int i = 0; i < 2000 && !m.http.is_running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void Server::stop() {
  Impl& m = *impl_;
  // cpp-httplib closes the bound socket only when listening: a server bound but never started
  // listens for the moment, to let its port go.
  if (!m.started && !m.stopping) start();
  {
    std::lock_guard<std::mutex> lock(m.stop_mu);
    m.stopping = true;
  }
  m.stop_cv.notify_all();
  m.http.stop();
  if (m.started) {
    pthread_join(m.listener, nullptr);
    m.started = false;
  }
}

int Server::port() const {
  return impl_->port;
}

std::string Server::url() const {
  return "http://" + impl_->o.address.host + ":" + std::to_string(impl_->port) + "/";
}

ServerStats Server::stats() const {
  const Impl& m = *impl_;
  ServerStats s;
  s.requests = m.requests.load();
  s.refused_busy = m.refused.load();
  s.not_found = m.not_found.load();
  s.streams_opened = m.opened.load();
  s.streams_dropped = m.dropped.load();
  s.streams_open = m.streams.load();
  s.bytes_streamed = m.bytes.load();
  return s;
}

}  // namespace wtsim::web
