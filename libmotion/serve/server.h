#pragma once
// The `motion serve` HTTP and WebSocket server (docs/serve.md), on Boost.Beast.
//
//   ws://HOST:PORT/stream  one streaming session per connection (serve/session.h protocol)
//   GET /health            {"status":"ok", "sessions", "models"}
//   GET /metrics           sessions (active, total, rejected), chunks per second, chunk compute
//                          percentiles, frames, errors
//   GET /live              the viewer page in live mode: microphone -> /stream -> moving head
//                          or body (serve/live.h)
//   GET /model?name=NAME   a model's rate, channels, latency and recorded skeleton (live.h)
//
// Defaults are those of a server facing untrusted clients: loopback only, a bounded number of
// sessions and of connections not yet upgraded (further ones are refused, the others go on),
// a bounded message size (larger: closed with 1009), a bounded queue of unsent output per
// connection (a client that does not read is dropped), an idle limit (nothing received:
// closed). A malformed message gets an error message and its connection closes; the server
// and its other sessions go on. stop() (and SIGTERM/SIGINT with handle_signals) stops
// accepting, flushes every open session (its last frames and an end message, reason
// "shutdown"), closes it, and run() returns. One log line per session (id, peer, model,
// duration, chunks, audio, frames, p99 compute, how it ended).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libmotion/serve/session.h"

namespace motion::serve {

struct ServerOptions {
  std::string host = "127.0.0.1";      // loopback unless told otherwise
  uint16_t port = 8765;                // 0: any free port (see Server::port())
  int max_sessions = 16;               // open WebSocket sessions; more get HTTP 503
  int max_pending_http = 16;           // connections not yet upgraded; more are closed at once
  size_t max_message_bytes = 1 << 20;  // one WebSocket message (1 MiB: 32 s of 16 kHz int16)
  size_t max_pending_bytes = 4 << 20;  // output queued for one client that is not reading
  double idle_timeout_s = 30;          // nothing received for this long: the session closes
  double handshake_timeout_s = 10;     // HTTP request / WebSocket handshake
  double drain_timeout_s = 10;         // stop(): sessions still open after this are cut
  int threads = 1;                     // I/O and synthesis threads (sessions are sequential)
  bool handle_signals = false;         // SIGTERM / SIGINT call stop()
  // Input rates whose resampler delay (audio::stream_delay_seconds, to each model's rate) is
  // measured before listening, so that a first session at one of them does not wait for it.
  std::vector<double> warm_rates{16000, 22050, 44100, 48000};
  SessionLimits session;

  void validate() const;  // UsageError naming the option
};

class Server {
 public:
  // Measures the resampler delays of options.warm_rates (one log line), binds host:port
  // (IoError when it cannot) and starts listening; run() serves.
  Server(std::vector<ModelEntry> models, ServerOptions options = {});
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  uint16_t port() const;
  // Serves until stop() (or a handled signal) has drained every session.
  void run();
  // Thread-safe; returns at once (run() returns when the sessions are drained).
  void stop();

  nlohmann::json health() const;
  nlohmann::json metrics() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace motion::serve
