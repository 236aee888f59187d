// The operator page's server (web::Server over cpp-httplib) on a real socket, spoken to with
// plain POSIX sockets and raw HTTP/1.1: what it serves, what it refuses, and that it stays
// bounded (idle connections, too many streams, a stream whose client stops reading) without the
// feed ever waiting for a client. Every wait is a bounded deadline on a server-side effect.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "common.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/web/live.hpp"
#include "wtsim/web/server.hpp"

namespace wtsim::web {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using std::chrono::seconds;

using test::kTable1;

// --- A tiny HTTP/1.1 client on POSIX sockets ---------------------------------------------------

class Socket {
 public:
  Socket() = default;
  explicit Socket(int fd) : fd_(fd) {}
  Socket(Socket&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  Socket& operator=(Socket&& o) noexcept {
    close();
    fd_ = std::exchange(o.fd_, -1);
    return *this;
  }
  ~Socket() { close(); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  int fd() const { return fd_; }
  bool open() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

int ms_until(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now()).count();
  return left <= 0 ? 0 : static_cast<int>(std::min<long long>(left, 1000));
}

// A non-blocking connect to 127.0.0.1:port, begun (rcvbuf > 0: SO_RCVBUF set before it).
Socket begin_connect(int port, int rcvbuf = 0) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return {};
  Socket s(fd);
  if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 && errno != EINPROGRESS) {
    return {};
  }
  return s;
}

bool finish_connect(const Socket& s, Clock::time_point deadline) {
  if (!s.open()) return false;
  pollfd p{s.fd(), POLLOUT, 0};
  while (Clock::now() < deadline) {
    const int r = ::poll(&p, 1, ms_until(deadline));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return false;
    if (r == 0) continue;
    int err = 0;
    socklen_t len = sizeof err;
    ::getsockopt(s.fd(), SOL_SOCKET, SO_ERROR, &err, &len);
    return err == 0;
  }
  return false;
}

Socket connect_to(int port, Clock::time_point deadline, int rcvbuf = 0) {
  Socket s = begin_connect(port, rcvbuf);
  if (!finish_connect(s, deadline)) return {};
  return s;
}

bool send_all(const Socket& s, std::string_view data, Clock::time_point deadline) {
  while (!data.empty()) {
    pollfd p{s.fd(), POLLOUT, 0};
    const int r = ::poll(&p, 1, ms_until(deadline));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return false;
    if (r == 0) {
      if (Clock::now() >= deadline) return false;
      continue;
    }
    const ssize_t n = ::send(s.fd(), data.data(), data.size(), MSG_NOSIGNAL);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) return false;
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

enum class Read { kData, kEof, kTimeout, kError };

// What arrives until the deadline (at least one byte: kData).
Read read_some(const Socket& s, std::string& buf, Clock::time_point deadline) {
  for (;;) {
    pollfd p{s.fd(), POLLIN, 0};
    const int r = ::poll(&p, 1, ms_until(deadline));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return Read::kError;
    if (r == 0) {
      if (Clock::now() >= deadline) return Read::kTimeout;
      continue;
    }
    char tmp[16384];
    const ssize_t n = ::recv(s.fd(), tmp, sizeof tmp, 0);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n < 0) return Read::kError;
    if (n == 0) return Read::kEof;
    buf.append(tmp, static_cast<std::size_t>(n));
    return Read::kData;
  }
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

struct Head {
  int status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::size_t size = 0;                        // bytes up to the body
};

// The status line and headers, once they are all in buf.
std::optional<Head> parse_head(const std::string& buf) {
  const std::size_t end = buf.find("\r\n\r\n");
  if (end == std::string::npos) return std::nullopt;
  Head h;
  h.size = end + 4;
  std::istringstream in(buf.substr(0, end));
  std::string line;
  std::getline(in, line);
  if (line.rfind("HTTP/1.", 0) != 0 || line.size() < 12) return Head{-1, {}, h.size};
  h.status = std::atoi(line.c_str() + 9);
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string v = line.substr(colon + 1);
    while (!v.empty() && v.front() == ' ') v.erase(0, 1);
    h.headers[lower(line.substr(0, colon))] = v;
  }
  return h;
}

// Decodes the chunked body in raw from pos into out; true once the last chunk is there.
bool dechunk(const std::string& raw, std::size_t& pos, std::string& out) {
  for (;;) {
    const std::size_t eol = raw.find("\r\n", pos);
    if (eol == std::string::npos) return false;
    const std::size_t n = std::strtoul(raw.c_str() + pos, nullptr, 16);
    if (n == 0) return raw.size() >= eol + 4;  // the last chunk, its empty trailer
    if (raw.size() < eol + 2 + n + 2) return false;
    out.append(raw, eol + 2, n);
    pos = eol + 2 + n + 2;
  }
}

struct Response {
  bool complete = false;
  int status = 0;
  std::map<std::string, std::string> headers;
  std::string body;
  std::string header(const std::string& name) const {
    const auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
};

// Reads one response (Content-Length, chunked, or to the end of the connection).
Response read_response(const Socket& s, Clock::time_point deadline) {
  Response r;
  std::string raw;
  bool eof = false;
  for (;;) {
    if (const std::optional<Head> h = parse_head(raw)) {
      r.status = h->status;
      r.headers = h->headers;
      const std::string length = r.header("content-length");
      if (!length.empty()) {
        const std::size_t n = std::stoul(length);
        if (raw.size() >= h->size + n) {
          r.body = raw.substr(h->size, n);
          r.complete = true;
          return r;
        }
      } else if (lower(r.header("transfer-encoding")) == "chunked") {
        std::size_t pos = h->size;
        std::string body;
        if (dechunk(raw, pos, body)) {
          r.body = body;
          r.complete = true;
          return r;
        }
      } else if (eof) {
        r.body = raw.substr(h->size);
        r.complete = true;
        return r;
      }
    }
    if (eof) return r;
    const Read got = read_some(s, raw, deadline);
    if (got == Read::kEof) eof = true;
    if (got == Read::kTimeout || got == Read::kError) return r;
  }
}

std::string get_request(const std::string& target, const std::string& method = "GET") {
  std::string r = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (method != "GET") r += "Content-Length: 0\r\n";
  return r + "\r\n";
}

Response request(int port, const std::string& raw, Clock::time_point deadline) {
  const Socket s = connect_to(port, deadline);
  if (!s.open() || !send_all(s, raw, deadline)) return {};
  return read_response(s, deadline);
}

Response get(int port, const std::string& target, seconds timeout = seconds(20)) {
  return request(port, get_request(target), Clock::now() + timeout);
}

// An /api/stream reader: the response's head, then its server-sent events one by one.
struct Event {
  std::string name;
  std::string data;
};

class EventStream {
 public:
  // Connects and sends the request; head() reads the response's head.
  EventStream(int port, Clock::time_point deadline, int rcvbuf = 0)
      : sock_(connect_to(port, deadline, rcvbuf)) {
    sent_ = sock_.open() && send_all(sock_, get_request("/api/stream"), deadline);
  }
  bool sent() const { return sent_; }
  // The status of the response (0: none by the deadline).
  int head(Clock::time_point deadline) {
    while (!head_) {
      head_ = parse_head(raw_);
      if (head_) break;
      if (read_some(sock_, raw_, deadline) != Read::kData) return 0;
    }
    pos_ = head_->size;
    return head_->status;
  }
  // The next named event; none when the stream ended or by the deadline.
  std::optional<Event> next(Clock::time_point deadline) {
    for (;;) {
      last_chunk_ = last_chunk_ || dechunk(raw_, pos_, body_);
      const std::size_t end = body_.find("\n\n", used_);
      if (end != std::string::npos) {
        const std::string block = body_.substr(used_, end - used_);
        used_ = end + 2;
        Event e;
        std::istringstream in(block);
        std::string line;
        while (std::getline(in, line)) {
          if (line.rfind("event: ", 0) == 0) e.name = line.substr(7);
          if (line.rfind("data: ", 0) == 0) e.data += line.substr(6);
        }
        if (!e.name.empty()) return e;
        continue;  // e.g. "retry: 1000"
      }
      if (last_chunk_) return std::nullopt;
      const Read got = read_some(sock_, raw_, deadline);
      if (got != Read::kData) {
        eof_ = got == Read::kEof;
        return std::nullopt;
      }
    }
  }
  // The next event named name (others skipped).
  std::optional<Event> next_named(const std::string& name, Clock::time_point deadline) {
    while (std::optional<Event> e = next(deadline)) {
      if (e->name == name) return e;
    }
    return std::nullopt;
  }
  bool finished() const { return last_chunk_; }
  bool eof() const { return eof_; }
  Socket& socket() { return sock_; }

 private:
  Socket sock_;
  bool sent_ = false;
  std::string raw_, body_;
  std::optional<Head> head_;
  std::size_t pos_ = 0, used_ = 0;
  bool last_chunk_ = false, eof_ = false;
};

// A listening socket of this process's own, on a free port of 127.0.0.1 (port 0: failed), the
// way any other program holds a port: SO_REUSEADDR only.
struct PlainListener {
  PlainListener() {
    sock = Socket(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
    const int yes = 1;
    ::setsockopt(sock.fd(), SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = 0;
    ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (::bind(sock.fd(), reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(sock.fd(), 4) != 0) {
      return;
    }
    socklen_t len = sizeof a;
    ::getsockname(sock.fd(), reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
  }
  Socket sock;
  int port = 0;
};

// --- The server over a live feed ---------------------------------------------------------------

struct TempDir {
  TempDir() {
    static std::atomic<int> n{0};
    path = std::filesystem::temp_directory_path() /
           ("wtsim_web_server_test_" + std::to_string(::getpid()) + "_" + std::to_string(n++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::filesystem::path path;
};

void write_file(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

ServerOptions local(ServerOptions o = {}) {
  o.address.host = "127.0.0.1";
  o.address.port = 0;
  return o;
}

// The linear input: the feed's references need neither turbine nor wind.
config::Scenario sine_scenario() {
  return config::load_scenario(kTable1, {"input.type=torque_sine", "duration_s=20"});
}

LiveSample sample_at(std::uint64_t k) {
  LiveSample x;
  x.rec.time_s = 0.04 * static_cast<double>(k);
  x.rec.speed_radps = 100.0 + 0.001 * static_cast<double>(k);
  x.rec.delta_torque_nm = 1.0;
  x.wakeup_latency_us = 15.0;
  x.sync_to_command_us = 300.0;
  return x;
}

struct LiveServer {
  explicit LiveServer(ServerOptions o = {}, std::filesystem::path files = {},
                      double history_s = 60.0)
      : scenario(sine_scenario()),
        feed(scenario, nullptr, nullptr, nullptr, history_s),
        server(local(std::move(o)), site(std::move(files))) {
    server.start();
  }
  Site site(std::filesystem::path files) {
    Site s;
    s.status = [this](std::string_view) { return feed.status(); };
    s.live = &feed;
    s.files = std::move(files);
    return s;
  }
  int port() const { return server.port(); }
  config::Scenario scenario;
  LiveFeed feed;
  Server server;
};

// Polls f until it is true or the deadline passes.
template <class F>
bool eventually(F f, seconds within) {
  const auto deadline = Clock::now() + within;
  for (;;) {
    if (f()) return true;
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(milliseconds(20));
  }
}

TEST(WebServer, ServesThePageTheAssetsAndTheStatus) {
  LiveServer ls;
  ASSERT_GT(ls.port(), 0);
  EXPECT_EQ(ls.server.url(), "http://127.0.0.1:" + std::to_string(ls.port()) + "/");

  const Response page = get(ls.port(), "/");
  ASSERT_TRUE(page.complete);
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.header("content-type").rfind("text/html", 0), 0u) << page.header("content-type");
  EXPECT_NE(page.body.find("wtsim"), std::string::npos);
  EXPECT_EQ(page.body, std::string(page_html()));

  // Debian's libjs-dygraphs, as installed.
  const Response js = get(ls.port(), "/dygraph.min.js");
  ASSERT_TRUE(js.complete);
  EXPECT_EQ(js.status, 200);
  EXPECT_FALSE(js.body.empty());
  EXPECT_EQ(js.body, read_file(std::filesystem::path(WTSIM_DYGRAPHS_DIR) / "dygraph.min.js"));
  const Response css = get(ls.port(), "/dygraph.min.css");
  EXPECT_EQ(css.status, 200);
  EXPECT_EQ(css.body, read_file(std::filesystem::path(WTSIM_DYGRAPHS_DIR) / "dygraph.min.css"));

  for (std::uint64_t k = 1; k <= 30; ++k) ls.feed.push(sample_at(k));
  const Response st = get(ls.port(), "/api/status");
  ASSERT_TRUE(st.complete);
  EXPECT_EQ(st.status, 200);
  EXPECT_EQ(st.header("content-type").rfind("application/json", 0), 0u);
  const json j = json::parse(st.body);
  EXPECT_EQ(j["mode"], "live");
  ASSERT_TRUE(j.contains("clients"));
  EXPECT_EQ(j["clients"], 0);
  EXPECT_EQ(j["cycles"], 30);

  const Response series = get(ls.port(), "/api/series");
  ASSERT_TRUE(series.complete);
  EXPECT_EQ(series.status, 200);
  const json sj = json::parse(series.body);
  ASSERT_EQ(sj["t"].size(), 30u);
  EXPECT_NEAR(sj["t"][29].get<double>(), 1.2, 1e-9);
}

TEST(WebServer, ServesItsOwnDygraphsDir) {
  TempDir d;
  write_file(d.path / "dygraph.min.js", "/* js */ var Dygraph = 1;");
  write_file(d.path / "dygraph.min.css", ".dygraph {}");
  ServerOptions o;
  o.dygraphs_dir = d.path.string();
  LiveServer ls(o);
  EXPECT_EQ(get(ls.port(), "/dygraph.min.js").body, "/* js */ var Dygraph = 1;");
  EXPECT_EQ(get(ls.port(), "/dygraph.min.css").body, ".dygraph {}");
}

TEST(WebServer, RefusesOtherMethodsUnknownPathsAndPathsOutOfItsFiles) {
  TempDir d;
  write_file(d.path / "x", "outside");
  write_file(d.path / "files" / "report.md", "# report\n");
  write_file(d.path / "files" / "run" / "t.csv", "a,b\n1,2\n");
  std::filesystem::create_symlink(d.path / "x", d.path / "files" / "link");
  LiveServer ls({}, d.path / "files");
  const int port = ls.port();

  const Response nf = get(port, "/nothing/here");
  ASSERT_TRUE(nf.complete);
  EXPECT_EQ(nf.status, 404);
  for (const char* m : {"POST", "PUT", "DELETE", "PATCH"}) {
    SCOPED_TRACE(m);
    for (const char* target : {"/", "/api/status", "/api/stream"}) {
      const Response r = request(port, get_request(target, m), Clock::now() + seconds(20));
      ASSERT_TRUE(r.complete) << target;
      EXPECT_EQ(r.status, 405) << target;
      EXPECT_NE(r.header("allow").find("GET"), std::string::npos) << target;
    }
  }

  const Response md = get(port, "/files/report.md");
  EXPECT_EQ(md.status, 200);
  EXPECT_EQ(md.body, "# report\n");
  EXPECT_EQ(md.header("content-type").rfind("text/plain", 0), 0u);
  const Response csv = get(port, "/files/run/t.csv");
  EXPECT_EQ(csv.status, 200);
  EXPECT_EQ(csv.body, "a,b\n1,2\n");
  for (const char* out :
       {"/files/../x", "/files/%2e%2e/x", "/files/run/../../x", "/files/run/..%2f..%2fx",
        "/files//etc/passwd", "/files/link", "/files/run", "/files/missing.md"}) {
    const Response r = get(port, out);
    ASSERT_TRUE(r.complete) << out;
    EXPECT_EQ(r.status, 404) << out;
    EXPECT_EQ(r.body.find("outside"), std::string::npos) << out;
  }
}

// ServerStats::not_found counts the answers 404, each once (the 404s of the routes' own, a file
// not there or a stream without a live run, as those of no route).
TEST(WebServer, CountsEachNotFoundOnce) {
  TempDir d;
  write_file(d.path / "report.md", "# report\n");
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, nullptr);
  Site site;  // a recorded run's: no live feed
  site.status = [&](std::string_view) { return feed.status(); };
  site.files = d.path;
  Server server(local(), site);
  server.start();
  const int port = server.port();
  EXPECT_EQ(get(port, "/no/route").status, 404);
  EXPECT_EQ(get(port, "/no/route/either").status, 404);
  EXPECT_EQ(get(port, "/files/missing.md").status, 404);
  EXPECT_EQ(get(port, "/files/../report.md").status, 404);
  EXPECT_EQ(get(port, "/api/stream").status, 404);
  EXPECT_EQ(get(port, "/files/report.md").status, 200);
  const ServerStats st = server.stats();
  EXPECT_EQ(st.not_found, 5u) << "5 answers 404";
  EXPECT_EQ(st.requests, 6u);
}

TEST(WebServer, RefusesAnOversizedRequestAndKeepsServing) {
  LiveServer ls;
  const int port = ls.port();
  // A 20 kB header line (cpp-httplib's limit is CPPHTTPLIB_HEADER_MAX_LENGTH, 8 kB).
  const std::string big_header =
      "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n"
      "Connection: close\r\nX-Big: " +
      std::string(20000, 'a') + "\r\n\r\n";
  const Response h = request(port, big_header, Clock::now() + seconds(20));
  ASSERT_TRUE(h.complete) << "no complete answer to a 20 kB header line";
  EXPECT_GE(h.status, 400);
  EXPECT_LE(h.status, 431);
  const Response ok = get(port, "/api/status");
  ASSERT_TRUE(ok.complete);
  EXPECT_EQ(ok.status, 200);

  // A 20 kB request target.
  const Response u = get(port, "/api/status?x=" + std::string(20000, 'b'));
  ASSERT_TRUE(u.complete) << "no complete answer to a 20 kB request line";
  EXPECT_GE(u.status, 400);
  EXPECT_LE(u.status, 431);
  EXPECT_EQ(get(port, "/api/status").status, 200);
}

TEST(WebServer, AnswersWhileManyConnectionsSitIdle) {
  LiveServer ls;
  const int port = ls.port();
  std::vector<Socket> idle;
  for (int i = 0; i < 60; ++i) {
    idle.push_back(begin_connect(port));  // connect only, never a byte
    ASSERT_TRUE(idle.back().open());
  }
  const auto t0 = Clock::now();
  const Response r = get(port, "/api/status", seconds(20));
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_TRUE(r.complete) << "no complete answer within 20 s beside 60 idle connections";
  EXPECT_TRUE(r.status == 200 || r.status == 503) << r.status;
  std::printf("[          ] beside 60 idle connections: HTTP %d after %.2f s\n", r.status, took);
  // The timeouts free the workers while the idle connections stay open on the client's side:
  // the server answers 200 again (not only 503) with all 60 still connected.
  Response again;
  EXPECT_TRUE(eventually(
      [&] {
        again = get(port, "/api/status", seconds(20));
        return again.complete && again.status == 200;
      },
      seconds(30)))
      << again.status;
  // Those the server accepted it lets go (the keep-alive timeout): they see the end of the
  // connection, with nothing sent. (Beyond cpp-httplib's listen backlog of 5 the kernel drops a
  // handshake's last ACK: such a connection is established for the client only, and never seen
  // by the server; so this is counted, not asserted.)
  std::size_t ended = 0;
  const auto eof_deadline = Clock::now() + seconds(3);
  for (Socket& s : idle) {
    std::string got;
    Read end = Read::kData;
    while (end == Read::kData) end = read_some(s, got, eof_deadline);
    ended += end == Read::kEof || end == Read::kError ? 1 : 0;
    EXPECT_EQ(got.find("200 OK"), std::string::npos) << "an answer without a request";
  }
  std::printf("[          ] %zu of the 60 idle connections ended by the server\n", ended);
  for (Socket& s : idle) s.close();
  Response after;
  EXPECT_TRUE(eventually(
      [&] {
        after = get(port, "/api/status", seconds(20));
        return after.complete && after.status == 200;
      },
      seconds(30)))
      << after.status;
}

TEST(WebServer, LimitsTheStreams) {
  ServerOptions o;
  o.max_streams = 2;
  LiveServer ls(o);
  const int port = ls.port();
  ls.feed.push(sample_at(1));
  const auto deadline = Clock::now() + seconds(20);
  auto a = std::make_unique<EventStream>(port, deadline);
  EventStream b(port, deadline);
  ASSERT_EQ(a->head(deadline), 200);
  ASSERT_TRUE(a->next(deadline)) << "no first event on stream a";
  ASSERT_EQ(b.head(deadline), 200);
  ASSERT_TRUE(b.next(deadline)) << "no first event on stream b";
  EXPECT_EQ(ls.server.stats().streams_open, 2);

  const Response c = get(port, "/api/stream");
  ASSERT_TRUE(c.complete);
  EXPECT_EQ(c.status, 503);
  EXPECT_GE(ls.server.stats().refused_busy, 1u);
  // The status counts the open streams.
  EXPECT_EQ(json::parse(get(port, "/api/status").body)["clients"], 2);

  a.reset();  // the client goes away; its stream ends at its next failed write
  std::optional<EventStream> d;
  int last = 0;
  EXPECT_TRUE(eventually(
      [&] {
        d.emplace(port, Clock::now() + seconds(20));
        last = d->head(Clock::now() + seconds(20));
        return last == 200;
      },
      seconds(20)))
      << "a new stream still refused (" << last << ") after one closed";
  ASSERT_EQ(last, 200);
  EXPECT_TRUE(d->next(Clock::now() + seconds(20)));
  const ServerStats s = ls.server.stats();
  EXPECT_EQ(s.streams_opened, 3u);
  EXPECT_GE(s.streams_dropped, 1u);
  EXPECT_LE(s.streams_open, 2);
  // b still streams.
  ls.feed.push(sample_at(2));
  EXPECT_TRUE(b.next_named("points", Clock::now() + seconds(20)));
}

TEST(WebServer, DropsAStreamWhoseClientDoesNotReadAndTheFeedNeverWaits) {
  ServerOptions o;
  o.write_timeout_s = 0.5;
  // A long history: every points event is large (6001 points, ~350 kB), so that the socket
  // buffers (the server's send buffer grows to net.ipv4.tcp_wmem's 4 MB) fill in seconds.
  LiveServer ls(o, {}, 240.0);
  const int port = ls.port();
  const auto deadline = Clock::now() + seconds(20);
  // A small receive buffer: the client's side holds next to nothing.
  EventStream lazy(port, deadline, 1024);
  ASSERT_TRUE(lazy.sent());
  ASSERT_TRUE(eventually([&] { return ls.server.stats().streams_opened == 1; }, seconds(20)));

  // The writer thread's side: sample after sample, in batches, until told to stop (bounded).
  constexpr std::uint64_t kBatch = 2000, kMaxPushes = 20'000'000;
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> pushed{0};
  auto pusher = std::async(std::launch::async, [&] {
    std::uint64_t k = 0;
    while (!stop.load() && k < kMaxPushes) {
      for (std::uint64_t i = 0; i < kBatch; ++i) ls.feed.push(sample_at(++k));
      pushed = k;
      std::this_thread::sleep_for(milliseconds(10));  // pacing, not a wait for anything
    }
  });
  // (b) the stream is dropped after the write timeout, the client's socket still open, unread.
  ServerStats s;
  const bool dropped = eventually(
      [&] {
        s = ls.server.stats();
        return s.streams_dropped >= 1 && s.streams_open == 0;
      },
      seconds(30));
  const std::uint64_t pushed_when_dropped = pushed.load();
  stop = true;
  // (a) the feed never waits for a client: every push returned, the thread is done.
  ASSERT_EQ(pusher.wait_for(seconds(30)), std::future_status::ready)
      << "the feed's pushes blocked at " << pushed.load();
  EXPECT_GE(pushed.load(), 10 * kBatch);
  EXPECT_EQ(ls.feed.last_seq(), pushed.load());
  EXPECT_TRUE(dropped) << "dropped " << s.streams_dropped << ", open " << s.streams_open
                       << ", streamed " << s.bytes_streamed << " bytes, " << pushed_when_dropped
                       << " samples pushed";
  std::printf("[          ] dropped after %llu bytes streamed, %llu samples pushed\n",
              static_cast<unsigned long long>(s.bytes_streamed),
              static_cast<unsigned long long>(pushed_when_dropped));
  EXPECT_TRUE(lazy.socket().open());
  // (c) the server still answers.
  const Response st = get(port, "/api/status");
  ASSERT_TRUE(st.complete);
  EXPECT_EQ(st.status, 200);
  EXPECT_EQ(json::parse(st.body)["clients"], 0);
}

TEST(WebServer, StreamSendsThePointsTheStatusAndTheEnd) {
  LiveServer ls;
  const int port = ls.port();
  for (std::uint64_t k = 1; k <= 50; ++k) ls.feed.push(sample_at(k));
  const auto deadline = Clock::now() + seconds(20);
  EventStream es(port, deadline);
  ASSERT_EQ(es.head(deadline), 200);
  bool saw_points = false, saw_status = false;
  while (!(saw_points && saw_status)) {
    const std::optional<Event> e = es.next(deadline);
    ASSERT_TRUE(e) << "the stream ended before its points and status";
    if (e->name == "points") {
      ASSERT_FALSE(saw_points);
      saw_points = true;
      const json p = json::parse(e->data);
      ASSERT_EQ(p["t"].size(), 50u);
      for (std::size_t i = 0; i < 50; ++i) {
        EXPECT_NEAR(p["t"][i].get<double>(), 0.04 * static_cast<double>(i + 1), 1e-9);
        EXPECT_NEAR(p["speed"][i].get<double>(), 100.0 + 0.001 * static_cast<double>(i + 1), 1e-4);
      }
      EXPECT_EQ(p["ref_speed"].size(), 50u);
    } else if (e->name == "status") {
      saw_status = true;
      const json st = json::parse(e->data);
      EXPECT_EQ(st["mode"], "live");
      EXPECT_GE(st["clients"].get<int>(), 1);
    }
  }
  // What is new since: exactly the next points, once each, in order.
  for (std::uint64_t k = 51; k <= 60; ++k) ls.feed.push(sample_at(k));
  std::vector<double> t;
  while (t.size() < 10) {
    const std::optional<Event> e = es.next_named("points", Clock::now() + seconds(20));
    ASSERT_TRUE(e) << "got " << t.size() << " of the 10 new points";
    const json p = json::parse(e->data);
    for (const json& v : p.at("t")) t.push_back(v.get<double>());
  }
  ASSERT_EQ(t.size(), 10u);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_NEAR(t[i], 0.04 * static_cast<double>(51 + i), 1e-9);

  ls.feed.close();
  std::optional<json> last_status;
  for (;;) {
    const std::optional<Event> e = es.next(Clock::now() + seconds(20));
    ASSERT_TRUE(e) << "no end event after close()";
    if (e->name == "status") last_status = json::parse(e->data);
    if (e->name == "points") {
      ADD_FAILURE() << "points after the last push: " << e->data.substr(0, 200);
    }
    if (e->name == "end") break;
  }
  ASSERT_TRUE(last_status);
  EXPECT_EQ((*last_status)["closed"], true);
  EXPECT_EQ((*last_status)["state"], "stopped");
  // And the response finishes: the last chunk, no further event.
  EXPECT_FALSE(es.next(Clock::now() + seconds(20)));
  EXPECT_TRUE(es.finished());
  EXPECT_TRUE(eventually([&] { return ls.server.stats().streams_open == 0; }, seconds(20)));
  EXPECT_EQ(ls.server.stats().streams_dropped, 0u);
}

TEST(WebServer, StopEndsTheStreamsAndJoins) {
  LiveServer ls;
  const int port = ls.port();
  ls.feed.push(sample_at(1));
  const auto deadline = Clock::now() + seconds(20);
  EventStream es(port, deadline);
  ASSERT_EQ(es.head(deadline), 200);
  ASSERT_TRUE(es.next(deadline));
  auto stopped = std::async(std::launch::async, [&] { ls.server.stop(); });
  ASSERT_EQ(stopped.wait_for(seconds(30)), std::future_status::ready)
      << "stop() did not return with a stream open";
  // The client sees its stream end (no "end" event: the run did not end, the server did).
  std::optional<Event> e;
  do {
    e = es.next(Clock::now() + seconds(20));
  } while (e && e->name != "end");
  EXPECT_FALSE(e);
  EXPECT_TRUE(es.eof() || es.finished());
  EXPECT_EQ(ls.server.stats().streams_open, 0);
  // Nothing listens any more.
  const Socket s = connect_to(port, Clock::now() + seconds(5));
  EXPECT_FALSE(s.open());
}

TEST(WebServer, ConstructionErrorsNameTheMissingFileAndTheAddress) {
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, nullptr);
  Site site;
  site.status = [&](std::string_view) { return feed.status(); };
  site.live = &feed;

  TempDir empty;
  ServerOptions o = local();
  o.dygraphs_dir = empty.path.string();
  try {
    Server bad(o, site);
    ADD_FAILURE() << "a server without dygraphs";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("dygraph.min.js"), std::string::npos) << m;
    EXPECT_NE(m.find("libjs-dygraphs"), std::string::npos) << m;
  }
  write_file(empty.path / "dygraph.min.js", "x");
  try {
    Server bad(o, site);
    ADD_FAILURE() << "a server without dygraph.min.css";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("dygraph.min.css"), std::string::npos) << e.what();
  }

  // The port taken by a plain listening socket (another program).
  const PlainListener holder;
  ASSERT_GT(holder.port, 0);
  ServerOptions taken = local();
  taken.address.port = holder.port;
  try {
    Server second(taken, site);
    ADD_FAILURE() << "a server on port " << holder.port << ", which another socket listens on";
  } catch (const std::runtime_error& e) {
    const std::string want = "127.0.0.1:" + std::to_string(holder.port);
    EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
  }

  Site no_status;
  EXPECT_THROW({ Server srv(local(), no_status); }, std::invalid_argument);
}

// A second server on the port a first one listens on is refused, as any other holder of the
// port is (above): two servers must not share a port and split its connections between them.
TEST(WebServer, RefusesThePortAnotherServerListensOn) {
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, nullptr);
  Site site;
  site.status = [&](std::string_view) { return feed.status(); };
  site.live = &feed;
  Server first(local(), site);
  first.start();
  ASSERT_GT(first.port(), 0);
  ServerOptions same = local();
  same.address.port = first.port();
  try {
    Server second(same, site);
    ADD_FAILURE() << "a second server bound port " << first.port()
                  << ", which the first one listens on";
  } catch (const std::runtime_error& e) {
    const std::string want = "127.0.0.1:" + std::to_string(first.port());
    EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
  }
}

// Whether a socket listens on 127.0.0.1:port or *:port, as the kernel lists them (/proc/net/tcp:
// hex addresses, state 0A listening).
bool listening_on(int port) {
  std::ifstream in("/proc/net/tcp");
  std::string line;
  std::getline(in, line);  // the column names
  char want_local[16], want_any[16];
  std::snprintf(want_local, sizeof want_local, "0100007F:%04X", static_cast<unsigned>(port));
  std::snprintf(want_any, sizeof want_any, "00000000:%04X", static_cast<unsigned>(port));
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string slot, local, remote, state;
    f >> slot >> local >> remote >> state;
    if ((local == want_local || local == want_any) && state == "0A") return true;
  }
  return false;
}

// A server gives its port back when it goes, started or not (wtsim-controller builds it before
// the rest of its setup, which can fail, and starts it only then).
TEST(WebServer, ReleasesItsPortWhenDestroyed) {
  const config::Scenario s = sine_scenario();
  LiveFeed feed(s, nullptr, nullptr, nullptr);
  Site site;
  site.status = [&](std::string_view) { return feed.status(); };
  site.live = &feed;
  int port = 0;
  {
    Server started(local(), site);
    port = started.port();
    started.start();
    EXPECT_EQ(get(port, "/api/status").status, 200);
    EXPECT_TRUE(listening_on(port));
  }
  EXPECT_FALSE(listening_on(port)) << "a stopped server still listens on " << port;
  {
    Server unstarted(local(), site);
    port = unstarted.port();
    ASSERT_GT(port, 0);
    EXPECT_TRUE(listening_on(port));
  }
  EXPECT_FALSE(listening_on(port)) << "a server destroyed before start() still listens on " << port;
}

}  // namespace
}  // namespace wtsim::web
