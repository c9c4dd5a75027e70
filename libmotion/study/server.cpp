// serve_study: StudyApp behind Boost.Beast's HTTP/1.1 server (asynchronous, one thread; the app
// is fast and answers are committed before the response is written).
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <atomic>
#include <chrono>
#include <iostream>
#include <memory>
#include <optional>

#include "libmotion/core/error.h"
#include "libmotion/study/app.h"

namespace motion::study {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

struct Shared {
  StudyApp& app;
  ServeOptions options;
  std::atomic<int64_t> connections{0};
  bool stopping = false;
};

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(tcp::socket socket, Shared& shared) : stream_(std::move(socket)), shared_(shared) { ++shared_.connections; }
  ~Connection() { --shared_.connections; }

  void start() { read(); }

 private:
  void read() {
    parser_.emplace();
    parser_->body_limit(static_cast<uint64_t>(shared_.options.max_body_bytes));
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(shared_.options.idle_seconds));
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == asio::error::operation_aborted) {
      close();
      return;
    }
    if (ec) {
      // Too large or malformed: one answer, then close.
      const bool too_large = ec == http::error::body_limit || ec == http::error::header_limit;
      HttpResponse r;
      r.status = too_large ? 413 : 400;
      r.content_type = "text/plain";
      r.body = too_large ? "request too large\n" : "bad request\n";
      write(r, false, 11);
      return;
    }
    const auto& req = parser_->get();
    HttpRequest in;
    in.method = std::string(req.method_string());
    in.target = std::string(req.target());
    in.body = req.body();
    const HttpResponse out = shared_.app.handle(in);
    write(out, req.keep_alive() && !shared_.stopping, req.version());
  }

  void write(const HttpResponse& r, bool keep_alive, unsigned version) {
    auto res = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(r.status), version);
    res->set(http::field::server, "libmotion-study");
    res->set(http::field::content_type, r.content_type);
    res->set(http::field::cache_control, "no-store");
    res->set("X-Content-Type-Options", "nosniff");
    if (!r.location.empty()) res->set(http::field::location, r.location);
    res->keep_alive(keep_alive);
    res->body() = r.body;
    res->prepare_payload();
    stream_.expires_after(std::chrono::seconds(shared_.options.idle_seconds));
    http::async_write(stream_, *res, [self = shared_from_this(), res, keep_alive](beast::error_code ec, size_t) {
      if (ec || !keep_alive) {
        self->close();
        return;
      }
      self->read();
    });
  }

  void close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.socket().close(ignored);
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Shared& shared_;
};

}  // namespace

void serve_study(StudyApp& app, const ServeOptions& options) {
  asio::io_context ioc(1);
  Shared shared{app, options};
  beast::error_code ec;
  const auto address = asio::ip::make_address(options.host, ec);
  if (ec) throw UsageError("--host " + options.host + ": not an IP address");
  tcp::acceptor acceptor(ioc);
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(options.port));
  acceptor.open(endpoint.protocol());
  acceptor.set_option(asio::socket_base::reuse_address(true));
  acceptor.bind(endpoint, ec);
  if (ec) throw IoError(options.host + ":" + std::to_string(options.port), "cannot listen: " + ec.message());
  acceptor.listen(asio::socket_base::max_listen_connections);
  std::cout << "listening on http://" << options.host << ":" << acceptor.local_endpoint().port() << "/" << std::endl;

  std::function<void()> accept = [&] {
    acceptor.async_accept([&](beast::error_code aec, tcp::socket socket) {
      if (aec) return;  // closed by the signal handler
      if (shared.connections.load() >= options.max_connections) {
        beast::error_code ignored;
        socket.close(ignored);
      } else {
        std::make_shared<Connection>(std::move(socket), shared)->start();
      }
      accept();
    });
  };
  accept();

  asio::signal_set signals(ioc, SIGINT, SIGTERM);
  asio::steady_timer drain(ioc);
  signals.async_wait([&](beast::error_code, int sig) {
    std::cerr << "study: signal " << sig << ", stopping\n";
    shared.stopping = true;
    beast::error_code ignored;
    acceptor.close(ignored);
    // Requests are answered as they arrive; idle keep-alive connections get two seconds.
    drain.expires_after(std::chrono::seconds(2));
    drain.async_wait([&](beast::error_code) { ioc.stop(); });
  });
  ioc.run();
}

}  // namespace motion::study
