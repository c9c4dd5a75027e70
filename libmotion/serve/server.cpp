#include "libmotion/serve/server.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "libmotion/audio/resample.h"
#include "libmotion/core/version.h"
#include "libmotion/serve/live.h"

namespace motion::serve {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

void ServerOptions::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0)) throw UsageError(std::string("serve: ") + name + " must be positive, got " + std::to_string(v));
  };
  positive(max_sessions, "--max-sessions");
  positive(max_pending_http, "max_pending_http");
  positive(static_cast<double>(max_message_bytes), "--max-message-bytes");
  positive(static_cast<double>(max_pending_bytes), "max_pending_bytes");
  positive(idle_timeout_s, "--idle-timeout");
  positive(handshake_timeout_s, "handshake_timeout_s");
  positive(drain_timeout_s, "drain_timeout_s");
  positive(threads, "--workers");
  for (double r : warm_rates)
    if (!(r >= session.min_input_rate && r <= session.max_input_rate))
      throw UsageError("serve: warm rate " + std::to_string(r) + " Hz is outside the input rates clients may declare");
}

namespace {

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// A connection the server can drain or cut (registry entry).
class Conn {
 public:
  virtual ~Conn() = default;
  virtual void drain() = 0;  // on the connection's strand
  virtual void cut() = 0;    // on the connection's strand
};

}  // namespace

struct Server::Impl {
  Impl(std::vector<ModelEntry> m, ServerOptions o)
      : models(std::move(m)), opt(std::move(o)), acceptor(ioc), signals(ioc), drain_timer(ioc), retry_timer(ioc) {}

  std::vector<ModelEntry> models;
  ServerOptions opt;
  std::string live_page = live_page_html();  // GET /live
  std::map<std::string, std::string> model_docs = [this] {  // GET /model?name=NAME
    std::map<std::string, std::string> d;
    for (const auto& m : models) d[m.name] = model_description(m).dump();
    return d;
  }();
  // Declared before the io_context: connections destroyed with it still find the registry.
  mutable std::mutex mu;  // the registry and counters
  std::map<uint64_t, std::pair<std::weak_ptr<Conn>, net::any_io_executor>> conns;
  int sockets = 0, sessions = 0;
  uint64_t sessions_total = 0, refused = 0, errors = 0, chunks_total = 0, frames_total = 0;
  std::deque<std::pair<Clock::time_point, double>> recent;  // last chunks: when, compute ms
  static constexpr size_t kRecent = 10000;
  net::io_context ioc;
  tcp::acceptor acceptor;
  net::signal_set signals;
  net::steady_timer drain_timer, retry_timer;
  Clock::time_point started = Clock::now();
  uint16_t bound_port = 0;
  std::atomic<bool> stopping{false};
  std::atomic<uint64_t> next_id{1};


  void do_accept();
  void begin_stop();

  // Registry: a socket slot for every accepted connection; a session slot once upgraded.
  void add_conn(uint64_t id, const std::shared_ptr<Conn>& c, net::any_io_executor ex) {
    std::lock_guard<std::mutex> lock(mu);
    conns[id] = {c, std::move(ex)};
  }
  void remove_conn(uint64_t id, bool was_session) {
    bool last = false;
    {
      std::lock_guard<std::mutex> lock(mu);
      conns.erase(id);
      --sockets;
      if (was_session) --sessions;
      last = conns.empty();
    }
    if (last && stopping) net::post(ioc, [this] { drain_timer.cancel(); });
  }
  bool reserve_session() {
    std::lock_guard<std::mutex> lock(mu);
    if (stopping || sessions >= opt.max_sessions) {
      ++refused;
      return false;
    }
    ++sessions;
    ++sessions_total;
    return true;
  }
  void record_chunk(double ms, int64_t frames) {
    std::lock_guard<std::mutex> lock(mu);
    ++chunks_total;
    frames_total += static_cast<uint64_t>(frames);
    recent.emplace_back(Clock::now(), ms);
    if (recent.size() > kRecent) recent.pop_front();
  }
  void record_error() {
    std::lock_guard<std::mutex> lock(mu);
    ++errors;
  }

  nlohmann::json health() const {
    std::vector<std::string> names;
    for (const auto& m : models) names.push_back(m.name);
    std::lock_guard<std::mutex> lock(mu);
    return {{"status", stopping ? "stopping" : "ok"}, {"sessions", sessions}, {"models", names}};
  }

  nlohmann::json metrics() const {
    const auto now = Clock::now();
    const double uptime = std::chrono::duration<double>(now - started).count();
    std::lock_guard<std::mutex> lock(mu);
    // Chunks per second and compute percentiles over the last 10 s (at most kRecent chunks).
    const double window = std::min(10.0, std::max(uptime, 1e-3));
    std::vector<double> ms;
    for (auto it = recent.rbegin(); it != recent.rend() && now - it->first <= seconds(window); ++it) ms.push_back(it->second);
    return {{"uptime_s", uptime},
            {"sessions", {{"active", sessions}, {"total", sessions_total}, {"refused", refused}}},
            {"connections", sockets},
            {"chunks_total", chunks_total},
            {"frames_total", frames_total},
            {"errors", errors},
            {"window_s", window},
            {"chunks_per_second", static_cast<double>(ms.size()) / window},
            {"chunk_compute_ms",
             {{"p50", percentile(ms, 0.5)}, {"p90", percentile(ms, 0.9)}, {"p99", percentile(ms, 0.99)},
              {"max", ms.empty() ? 0.0 : *std::max_element(ms.begin(), ms.end())}}}};
  }
};

namespace {

using Impl = Server::Impl;

// A WebSocket session: reads messages, hands them to its Session, queues the replies.
class WsConn : public Conn, public std::enable_shared_from_this<WsConn> {
 public:
  WsConn(beast::tcp_stream&& stream, Impl& s, uint64_t id, std::string peer)
      : ws_(std::move(stream)), s_(s), id_(id), peer_(std::move(peer)), session_(s.models, id, s.opt.session) {}

  ~WsConn() override {
    const double dur = std::chrono::duration<double>(Clock::now() - t0_).count();
    spdlog::info("session {} {} model {} {:.2f} s, {} chunks, {:.2f} s audio, {} frames, p99 compute {:.3f} ms, end: {}", id_,
                 peer_, session_.model_name().empty() ? "-" : session_.model_name(), dur, session_.chunks(),
                 session_.audio_seconds(), session_.frames(), percentile(session_.chunk_ms(), 0.99),
                 reason_.empty() ? "closed" : reason_);
    s_.remove_conn(id_, true);
  }

  void start(http::request<http::string_body> req) {
    req_ = std::move(req);
    ws_.set_option(websocket::stream_base::timeout{seconds(s_.opt.handshake_timeout_s), seconds(s_.opt.idle_timeout_s), false});
    ws_.read_message_max(s_.opt.max_message_bytes);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "libmotion/" MOTION_VERSION); }));
    ws_.async_accept(req_, [self = shared_from_this()](beast::error_code ec) { self->on_accept(ec); });
  }

  void drain() override {
    if (closing_) return;
    if (session_.started() && !session_.ended()) {
      for (auto& m : session_.finish("shutdown")) enqueue(std::move(m));
      if (!closing_) set_reason("shutdown");
      close_after_write(websocket::close_code::going_away);
    } else {
      set_reason("shutdown");
      close_after_write(websocket::close_code::going_away);
    }
  }

  void cut() override {
    set_reason("cut at shutdown");
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
    closing_ = true;
  }

 private:
  void set_reason(const std::string& r) {
    if (reason_.empty()) reason_ = r;
  }

  void on_accept(beast::error_code ec) {
    if (ec) return set_reason("handshake failed: " + ec.message());
    accepted_ = true;
    if (s_.stopping) return drain();
    do_read();
  }

  void do_read() {
    ws_.async_read(buf_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) {
      if (ec == websocket::error::closed)
        set_reason(session_.started() && !session_.ended() ? "client closed mid-stream" : "client closed");
      else if (ec == websocket::error::message_too_big) {
        s_.record_error();
        set_reason("error: message over " + std::to_string(s_.opt.max_message_bytes) + " bytes (closed with 1009)");
      } else if (ec == beast::error::timeout)
        set_reason("idle for " + std::to_string(s_.opt.idle_timeout_s) + " s");
      else if (ec != net::error::operation_aborted)
        set_reason(session_.started() && !session_.ended() ? "client vanished mid-stream: " + ec.message() : ec.message());
      return;
    }
    if (closing_) return;
    try {
      if (ws_.got_text()) {
        for (auto& m : session_.on_text(beast::buffers_to_string(buf_.data()))) enqueue(std::move(m));
      } else {
        const auto data = buf_.data();
        const int64_t before = session_.frames();
        // One contiguous buffer: flat_buffer.
        Message m = session_.on_audio(data.data(), data.size());
        s_.record_chunk(session_.chunk_ms().back(), session_.frames() - before);
        enqueue(std::move(m));
      }
    } catch (const ProtocolError& e) {
      fail(e.what(), websocket::close_code::policy_error);
      return;
    } catch (const std::exception& e) {
      fail(std::string("internal error: ") + e.what(), websocket::close_code::internal_error);
      return;
    }
    buf_.consume(buf_.size());
    if (closing_) return;
    if (session_.ended()) {
      set_reason("end");
      return close_after_write(websocket::close_code::normal);
    }
    do_read();
  }

  void fail(const std::string& what, websocket::close_code code) {
    s_.record_error();
    set_reason("error: " + what);
    enqueue(error_message(what));
    close_after_write(code);
  }

  void enqueue(Message m) {
    if (dropped_) return;
    pending_ += m.payload.size();
    if (pending_ > s_.opt.max_pending_bytes) {
      // The client is not reading: no message would reach it; drop the connection.
      s_.record_error();
      set_reason("error: client not reading (" + std::to_string(pending_) + " bytes unsent)");
      dropped_ = closing_ = true;
      beast::error_code ec;
      beast::get_lowest_layer(ws_).socket().close(ec);
      return;
    }
    queue_.push_back(std::move(m));
    if (!writing_) write_next();
  }

  void write_next() {
    writing_ = true;
    ws_.binary(queue_.front().binary);
    ws_.async_write(net::buffer(queue_.front().payload),
                    [self = shared_from_this()](beast::error_code ec, size_t) { self->on_write(ec); });
  }

  void on_write(beast::error_code ec) {
    writing_ = false;
    pending_ -= queue_.front().payload.size();
    queue_.pop_front();
    if (ec) {
      if (ec != net::error::operation_aborted) set_reason("write failed: " + ec.message());
      closing_ = dropped_ = true;
      beast::error_code ignored;
      beast::get_lowest_layer(ws_).socket().close(ignored);
      return;
    }
    if (!queue_.empty()) return write_next();
    if (close_code_) do_close();
  }

  void close_after_write(websocket::close_code code) {
    closing_ = true;
    if (dropped_ || close_code_) return;
    close_code_ = code;
    if (!accepted_) return;
    if (!writing_ && queue_.empty()) do_close();
  }

  void do_close() {
    ws_.async_close(*close_code_, [self = shared_from_this()](beast::error_code) {});
  }

  websocket::stream<beast::tcp_stream> ws_;
  http::request<http::string_body> req_;  // the upgrade request, alive until the handshake ends
  beast::flat_buffer buf_;
  Impl& s_;
  uint64_t id_;
  std::string peer_;
  Session session_;
  Clock::time_point t0_ = Clock::now();
  std::deque<Message> queue_;
  size_t pending_ = 0;
  bool writing_ = false, closing_ = false, dropped_ = false, accepted_ = false;
  std::optional<websocket::close_code> close_code_;
  std::string reason_;
};

// A connection before its upgrade: one HTTP request (health, metrics, or the WebSocket upgrade).
class HttpConn : public Conn, public std::enable_shared_from_this<HttpConn> {
 public:
  HttpConn(tcp::socket&& socket, Impl& s, uint64_t id) : stream_(std::move(socket)), s_(s), id_(id) {}
  ~HttpConn() override {
    if (!upgraded_) s_.remove_conn(id_, false);
  }

  void start() {
    parser_.emplace();
    parser_->header_limit(8192);
    parser_->body_limit(4096);
    stream_.expires_after(seconds(s_.opt.handshake_timeout_s));
    http::async_read(stream_, buf_, *parser_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

  void drain() override { cut(); }
  void cut() override {
    if (upgraded_) return;
    beast::error_code ec;
    stream_.socket().close(ec);
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec) return;  // timeout, garbage, closed: nothing to answer
    auto req = parser_->release();
    const std::string target(req.target().data(), req.target().size());
    const std::string path = target.substr(0, target.find('?'));
    if (websocket::is_upgrade(req)) {
      if (path != "/stream") return respond(req, http::status::not_found, "{\"error\":\"WebSocket sessions are at /stream\"}");
      if (!s_.reserve_session())
        return respond(req, http::status::service_unavailable,
                       s_.stopping ? "{\"error\":\"shutting down\"}" : "{\"error\":\"too many sessions\"}");
      upgraded_ = true;
      std::string peer;
      beast::error_code pe;
      const auto ep = stream_.socket().remote_endpoint(pe);
      if (!pe) peer = ep.address().to_string() + ":" + std::to_string(ep.port());
      stream_.expires_never();
      auto ex = stream_.get_executor();
      auto ws = std::make_shared<WsConn>(std::move(stream_), s_, id_, peer);
      s_.add_conn(id_, ws, ex);
      ws->start(std::move(req));
      return;
    }
    if (req.method() != http::verb::get) return respond(req, http::status::method_not_allowed, "{\"error\":\"GET only\"}");
    if (path == "/health") return respond(req, http::status::ok, s_.health().dump());
    if (path == "/metrics") return respond(req, http::status::ok, s_.metrics().dump());
    if (path == "/live") return respond(req, http::status::ok, s_.live_page, "text/html; charset=utf-8");
    if (path == "/model") return model(req, target);
    respond(req, http::status::not_found, "{\"error\":\"not found (/health, /metrics, /live, /model, ws /stream)\"}");
  }

  // GET /model?name=NAME (name may be left out when the server has one model).
  void model(const http::request<http::string_body>& req, const std::string& target) {
    const size_t q = target.find('?');
    std::string name;
    if (q != std::string::npos) {
      const std::string query = target.substr(q + 1);
      for (size_t p = 0; p < query.size();) {
        const size_t amp = std::min(query.find('&', p), query.size());
        if (query.compare(p, 5, "name=") == 0) name = query.substr(p + 5, amp - p - 5);
        p = amp + 1;
      }
    }
    if (name.empty() && s_.model_docs.size() == 1) name = s_.model_docs.begin()->first;
    const auto it = s_.model_docs.find(name);
    if (it != s_.model_docs.end()) return respond(req, http::status::ok, it->second);
    nlohmann::json names = nlohmann::json::array();
    for (const auto& m : s_.models) names.push_back(m.name);
    respond(req, http::status::not_found,
            nlohmann::json{{"error", name.empty() ? "name a model: /model?name=NAME" : "no model \"" + name + "\""},
                           {"models", names}}.dump());
  }

  void respond(const http::request<http::string_body>& req, http::status status, std::string body,
               const char* type = "application/json") {
    auto res = std::make_shared<http::response<http::string_body>>(status, req.version());
    res->set(http::field::server, "libmotion/" MOTION_VERSION);
    res->set(http::field::content_type, type);
    res->keep_alive(false);
    res->body() = std::move(body);
    res->prepare_payload();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code, size_t) {
      beast::error_code ec;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    });
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buf_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Impl& s_;
  uint64_t id_;
  bool upgraded_ = false;
};

}  // namespace

void Server::Impl::do_accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (stopping || ec == net::error::operation_aborted) return;
    if (ec) {
      // E.g. out of file descriptors: try again shortly instead of spinning.
      spdlog::warn("serve: accept failed: {}", ec.message());
      retry_timer.expires_after(std::chrono::milliseconds(100));
      retry_timer.async_wait([this](beast::error_code e) {
        if (!e) do_accept();
      });
      return;
    }
    const uint64_t id = next_id++;
    bool admit = false;
    {
      std::lock_guard<std::mutex> lock(mu);
      // Sessions plus connections still in their HTTP request.
      admit = sockets < opt.max_sessions + opt.max_pending_http;
      if (admit)
        ++sockets;
      else
        ++refused;
    }
    if (admit) {
      auto ex = socket.get_executor();
      auto c = std::make_shared<HttpConn>(std::move(socket), *this, id);
      add_conn(id, c, ex);
      c->start();
    } else {
      beast::error_code ignored;
      socket.close(ignored);
    }
    do_accept();
  });
}

void Server::Impl::begin_stop() {
  if (stopping.exchange(true)) return;
  beast::error_code ec;
  acceptor.close(ec);
  signals.cancel(ec);
  retry_timer.cancel();
  std::vector<std::pair<std::shared_ptr<Conn>, net::any_io_executor>> open;
  {
    std::lock_guard<std::mutex> lock(mu);
    for (auto& [id, c] : conns)
      if (auto p = c.first.lock()) open.emplace_back(p, c.second);
  }
  spdlog::info("serve: stopping, draining {} connection(s)", open.size());
  if (open.empty()) return;
  for (auto& [c, ex] : open) net::post(ex, [c = c] { c->drain(); });
  drain_timer.expires_after(seconds(opt.drain_timeout_s));
  drain_timer.async_wait([this](beast::error_code e) {
    if (e) return;  // every connection closed in time
    std::lock_guard<std::mutex> lock(mu);
    spdlog::warn("serve: {} connection(s) still open after {} s: cut", conns.size(), opt.drain_timeout_s);
    for (auto& [id, c] : conns)
      if (auto p = c.first.lock()) net::post(c.second, [p] { p->cut(); });
  });
}

namespace {

// The resampler delay of every warm rate to every model's rate, measured now (docs/serve.md,
// "Latency"), with one log line.
void warm_up(const std::vector<ModelEntry>& models, const std::vector<double>& rates) {
  std::set<std::pair<double, double>> pairs;
  for (const auto& m : models)
    for (double r : rates)
      if (r != m.model->sample_rate()) pairs.insert({r, m.model->sample_rate()});
  if (pairs.empty()) return;
  const auto t0 = Clock::now();
  std::string list;
  for (const auto& [from, to] : pairs)
    list += fmt::format("{}{:g} -> {:g} Hz {:.5f} s", list.empty() ? "" : ", ", from, to,
                        audio::stream_delay_seconds(from, to));
  spdlog::info("serve: resampler delays measured in {:.3f} s: {}",
               std::chrono::duration<double>(Clock::now() - t0).count(), list);
}

}  // namespace

Server::Server(std::vector<ModelEntry> models, ServerOptions options) {
  options.validate();
  if (models.empty()) throw UsageError("serve: no model");
  impl_ = std::make_unique<Impl>(std::move(models), std::move(options));
  auto& s = *impl_;
  warm_up(s.models, s.opt.warm_rates);
  beast::error_code ec;
  const auto address = net::ip::make_address(s.opt.host, ec);
  if (ec) throw UsageError("serve: --host " + s.opt.host + " is not an IP address");
  const tcp::endpoint ep(address, s.opt.port);
  const std::string where = s.opt.host + ":" + std::to_string(s.opt.port);
  s.acceptor.open(ep.protocol(), ec);
  if (!ec) s.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor.bind(ep, ec);
  if (!ec) s.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw IoError(where, "cannot listen: " + ec.message());
  s.bound_port = s.acceptor.local_endpoint().port();
  if (s.opt.handle_signals) {
    s.signals.add(SIGTERM);
    s.signals.add(SIGINT);
    s.signals.async_wait([this](beast::error_code e, int sig) {
      if (e) return;
      spdlog::info("serve: signal {}", sig);
      impl_->begin_stop();
    });
  }
  s.do_accept();
}

Server::~Server() = default;

uint16_t Server::port() const { return impl_->bound_port; }

void Server::run() {
  auto& s = *impl_;
  std::vector<std::thread> extra;
  for (int i = 1; i < s.opt.threads; ++i) extra.emplace_back([&s] { s.ioc.run(); });
  s.ioc.run();
  for (auto& t : extra) t.join();
}

void Server::stop() {
  net::post(impl_->ioc, [s = impl_.get()] { s->begin_stop(); });
}

nlohmann::json Server::health() const { return impl_->health(); }
nlohmann::json Server::metrics() const { return impl_->metrics(); }

}  // namespace motion::serve
