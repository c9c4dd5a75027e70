#include "libmotion/serve/client.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <chrono>
#include <cstring>

namespace motion::serve {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

void Frames::append(const Frames& o) {
  if (o.size() == 0) return;
  if (dim == 0) dim = o.dim;
  if (o.dim != dim) throw ProtocolError("frames of " + std::to_string(o.dim) + " values after frames of " + std::to_string(dim));
  index.insert(index.end(), o.index.begin(), o.index.end());
  time.insert(time.end(), o.time.begin(), o.time.end());
  values.insert(values.end(), o.values.begin(), o.values.end());
}

Frames parse_frames(const Message& m) {
  Frames f;
  if (m.binary) {
    const std::string& s = m.payload;
    auto get32 = [&](size_t at) {
      uint32_t u = 0;
      for (int i = 0; i < 4; ++i) u |= static_cast<uint32_t>(static_cast<unsigned char>(s[at + i])) << (8 * i);
      return u;
    };
    auto getf = [&](size_t at) {
      const uint32_t u = get32(at);
      float v;
      std::memcpy(&v, &u, 4);
      return v;
    };
    if (s.size() < 12 || s.compare(0, 4, "MOFR") != 0) throw ProtocolError("binary message is not a MOFR frames message");
    const uint32_t k = get32(4), d = get32(8);
    // k frames of 8 + 4 d bytes each; compared by division so that no product overflows.
    const uint64_t frame_bytes = 8 + 4 * static_cast<uint64_t>(d);
    if ((s.size() - 12) % frame_bytes != 0 || (s.size() - 12) / frame_bytes != k)
      throw ProtocolError("MOFR message of " + std::to_string(s.size()) + " bytes for " + std::to_string(k) + " frames");
    f.dim = d;
    size_t at = 12;
    for (uint32_t t = 0; t < k; ++t) {
      f.index.push_back(get32(at));
      f.time.push_back(getf(at + 4));
      at += 8;
      for (uint32_t c = 0; c < d; ++c, at += 4) f.values.push_back(getf(at));
    }
    return f;
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(m.payload);
  } catch (const nlohmann::json::exception&) {
    throw ProtocolError("text message is not JSON: " + m.payload.substr(0, 200));
  }
  const auto text = [&](const nlohmann::json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); };
  const std::string type = j.is_object() && j.contains("type") ? text(j["type"]) : "";
  if (type == "error") throw ProtocolError("server error: " + (j.contains("message") ? text(j["message"]) : ""));
  if (type != "frames") throw ProtocolError("expected a frames message, got " + m.payload.substr(0, 200));
  try {
    f.dim = -1;
    for (const auto& fr : j.at("frames")) {
      if (!fr.at("index").is_number_integer()) throw ProtocolError("frames message: an index is not a whole number");
      f.index.push_back(fr.at("index").get<int64_t>());
      f.time.push_back(fr.at("time").get<double>());
      const auto v = fr.at("values").get<std::vector<float>>();
      if (f.dim >= 0 && f.dim != static_cast<int64_t>(v.size()))
        throw ProtocolError("frames message: frames of " + std::to_string(f.dim) + " and " + std::to_string(v.size()) +
                            " values");
      f.dim = static_cast<int64_t>(v.size());
      f.values.insert(f.values.end(), v.begin(), v.end());
    }
    if (f.dim < 0) f.dim = 0;
  } catch (const nlohmann::json::exception& e) {
    throw ProtocolError(std::string("malformed frames message (") + e.what() + ")");
  }
  return f;
}

// Every operation runs asynchronously on a private io_context for at most `timeout`, so that
// no call blocks forever (sockets in blocking mode have no time limit).
struct Client::Impl {
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buf;
  std::chrono::steady_clock::duration timeout;
  std::string where;

  template <class Start>
  void run(Start&& start, const std::string& what) {
    beast::error_code result;
    bool done = false;
    start([&](beast::error_code ec, auto&&...) {
      result = ec;
      done = true;
    });
    ioc.restart();
    ioc.run_for(timeout);
    if (!done) {
      beast::error_code ignored;
      beast::get_lowest_layer(ws).socket().close(ignored);
      ioc.restart();
      ioc.run();
      throw IoError(where, what + ": timed out");
    }
    if (result) {
      const auto reason = ws.reason();
      throw IoError(where, what + ": " + result.message() +
                               (reason.code != 0 ? " (close code " + std::to_string(reason.code) + ")" : ""));
    }
  }
};

Client::Client(const std::string& host, uint16_t port, double timeout_s) : impl_(std::make_unique<Impl>()) {
  auto& s = *impl_;
  s.timeout = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s));
  s.where = host + ":" + std::to_string(port);
  tcp::resolver resolver(s.ioc);
  beast::error_code ec;
  const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
  if (ec) throw IoError(s.where, "cannot open a session: " + ec.message());
  auto& tcp_stream = beast::get_lowest_layer(s.ws);
  const std::string what = "cannot open a session";
  s.run([&](auto h) { tcp_stream.async_connect(endpoints, [h](beast::error_code e, const tcp::endpoint&) mutable { h(e); }); }, what);
  tcp_stream.socket().set_option(tcp::no_delay(true), ec);
  s.ws.read_message_max(64 << 20);
  s.run([&](auto h) { s.ws.async_handshake(s.where, "/stream", h); }, what);
}

Client::~Client() = default;

void Client::send_text(const std::string& text) {
  impl_->ws.text(true);
  impl_->run([&](auto h) { impl_->ws.async_write(net::buffer(text), h); }, "send");
}

void Client::send_binary(const void* data, size_t bytes) {
  impl_->ws.binary(true);
  impl_->run([&](auto h) { impl_->ws.async_write(net::buffer(data, bytes), h); }, "send");
}

Message Client::read() {
  auto& s = *impl_;
  s.buf.consume(s.buf.size());
  s.run([&](auto h) { s.ws.async_read(s.buf, h); }, "connection closed");
  return {!s.ws.got_text(), beast::buffers_to_string(s.buf.data())};
}

nlohmann::json Client::start(const nlohmann::json& options) {
  nlohmann::json msg = options;
  msg["type"] = "start";
  send_text(msg.dump());
  const Message m = read();
  const auto j = nlohmann::json::parse(m.payload, nullptr, false);
  if (m.binary || !j.is_object() || !j.contains("type") || j["type"] != "ready")
    throw ProtocolError("start refused: " + m.payload.substr(0, 300));
  return j;
}

Frames Client::send_audio(const void* data, size_t bytes) {
  send_binary(data, bytes);
  return parse_frames(read());
}

Frames Client::end(nlohmann::json* end_message) {
  send_text("{\"type\":\"end\"}");
  Frames f = parse_frames(read());
  const Message m = read();
  if (end_message) {
    auto j = nlohmann::json::parse(m.payload, nullptr, false);
    if (m.binary || !j.is_object()) throw ProtocolError("end message is not a JSON object: " + m.payload.substr(0, 300));
    *end_message = std::move(j);
  }
  // The server closes after the end message: answer its close.
  try {
    read();
  } catch (const IoError&) {
  }
  return f;
}

std::pair<int, std::string> http_get(const std::string& host, uint16_t port, const std::string& target, double timeout_s) {
  const std::string where = host + ":" + std::to_string(port);
  net::io_context ioc;
  tcp::resolver resolver(ioc);
  beast::error_code ec;
  const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
  if (ec) throw IoError(where, "GET " + target + ": " + ec.message());
  beast::tcp_stream stream(ioc);
  http::request<http::empty_body> req(http::verb::get, target, 11);
  req.set(http::field::host, where);
  beast::flat_buffer b;
  http::response<http::string_body> res;
  bool done = false;
  // The stream's own deadline bounds every step (connect, write, read).
  stream.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s)));
  stream.async_connect(endpoints, [&](beast::error_code e, const tcp::endpoint&) {
    if ((ec = e)) return void(done = true);
    http::async_write(stream, req, [&](beast::error_code e2, size_t) {
      if ((ec = e2)) return void(done = true);
      http::async_read(stream, b, res, [&](beast::error_code e3, size_t) {
        ec = e3;
        done = true;
      });
    });
  });
  ioc.run();
  if (ec || !done) throw IoError(where, "GET " + target + ": " + (ec ? ec.message() : std::string("no answer")));
  return {static_cast<int>(res.result_int()), res.body()};
}

}  // namespace motion::serve
