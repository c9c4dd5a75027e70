#pragma once
// A blocking client of `motion serve` (docs/serve.md) for C++ programs, the tests and the
// benchmark: one connection, one session. Every PCM message is answered by one frames message,
// so send_audio() returns the frames the chunk released.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libmotion/serve/session.h"

namespace motion::serve {

// Frames of one frames message: frame i has index[i], time[i] (s) and values[i*dim .. +dim).
struct Frames {
  std::vector<int64_t> index;
  std::vector<double> time;
  std::vector<float> values;
  int64_t dim = 0;
  size_t size() const { return index.size(); }
  void append(const Frames& other);
};

// Decodes a frames message, JSON or binary (session.h); ProtocolError for anything else (an
// error message's text is in what()).
Frames parse_frames(const Message& m);

class Client {
 public:
  // Connects to ws://host:port/stream (IoError naming host:port when it cannot).
  Client(const std::string& host, uint16_t port, double timeout_s = 30);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Sends {"type":"start", ...options} and returns the ready message (ProtocolError when the
  // server answers with an error).
  nlohmann::json start(const nlohmann::json& options = nlohmann::json::object());
  // Sends one PCM message and returns its frames.
  Frames send_audio(const void* data, size_t bytes);
  Frames send_float32(const float* samples, size_t n) { return send_audio(samples, n * sizeof(float)); }
  Frames send_int16(const int16_t* samples, size_t n) { return send_audio(samples, n * sizeof(int16_t)); }
  // Sends {"type":"end"}; returns the last frames, the end message in *end, and closes.
  Frames end(nlohmann::json* end = nullptr);

  // The raw messages.
  void send_text(const std::string& text);
  void send_binary(const void* data, size_t bytes);
  Message read();  // IoError when the connection is closed (the close reason in what())

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// GET http://host:port<target>: {status, body}.
std::pair<int, std::string> http_get(const std::string& host, uint16_t port, const std::string& target,
                                     double timeout_s = 10);

}  // namespace motion::serve
