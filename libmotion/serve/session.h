#pragma once
// One streaming session of `motion serve` (docs/serve.md): the protocol without the network.
// The server hands every WebSocket message of a connection to its Session and sends back what
// it returns; a ProtocolError means "send error_message(e) and close this connection".
//
//   client -> {"type":"start", "model":NAME, "format":"int16"|"float32", "sample_rate":HZ,
//              "output":"json"|"binary", "fixed_latency":true}          (text, once, first)
//   server -> {"type":"ready", "session", "model", "sample_rate", "input_rate", "fps", "channels",
//              "representation", "latency_s", "latency_frames", "resampler_delay_s", ...}
//   client -> PCM (binary: mono little-endian int16 or float32 at input_rate), any length
//   server -> exactly one frames message per PCM message (possibly with no frame), in order
//   client -> {"type":"end"}
//   server -> one frames message with the rest, then {"type":"end", "frames", "samples", ...}
//
// Frames are those of exporting::Streamer (export/stream.h) on the audio resampled to the
// model's rate by audio::StreamResampler, so they equal `motion synth --stream` of the same
// audio. JSON frames: {"type":"frames","frames":[{"index":t,"time":t/fps,"values":[D]}...]};
// binary frames: "MOFR", uint32 count, uint32 D, then per frame uint32 index, float32 time,
// D float32 values (all little-endian).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libmotion/core/error.h"
#include "libmotion/export/model.h"

namespace motion::audio {
class StreamResampler;
}
namespace motion::exporting {
class Streamer;
}

namespace motion::serve {

// A malformed or out-of-order message; what() is the message for the client.
class ProtocolError : public Error {
 public:
  explicit ProtocolError(const std::string& message) : Error(message) {}
};

// A model the server offers, under the name clients ask for.
struct ModelEntry {
  std::string name;
  std::shared_ptr<const exporting::Model> model;
};

// Loads models given as PATH or NAME=PATH (name: the file's stem); UsageError on a repeated
// name, the model file's own error when it does not load.
std::vector<ModelEntry> load_models(const std::vector<std::string>& specs);

// One outgoing WebSocket message.
struct Message {
  bool binary = false;
  std::string payload;
};

// {"type":"error","message":...}
Message error_message(const std::string& what);

struct SessionLimits {
  double max_input_rate = 192000;  // Hz a client may declare
  double min_input_rate = 1000;
};

class Session {
 public:
  // `models` must outlive the session.
  Session(const std::vector<ModelEntry>& models, uint64_t id, SessionLimits limits = {});
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // A text message (start or end). ProtocolError when malformed or out of order.
  std::vector<Message> on_text(const std::string& text);
  // A binary (PCM) message: returns its frames message. ProtocolError before start, after end,
  // for a length that is not whole samples, or non-finite float samples.
  Message on_audio(const void* data, size_t bytes);
  // Ends the stream (what {"type":"end"} does; the server calls it when draining): the last
  // frames and the end message, with `reason` in it. Nothing once ended or before start.
  std::vector<Message> finish(const std::string& reason = "client");

  bool started() const { return started_; }
  bool ended() const { return ended_; }
  uint64_t id() const { return id_; }
  const std::string& model_name() const { return model_name_; }
  int64_t chunks() const { return chunks_; }
  int64_t frames() const { return frames_; }
  double audio_seconds() const;
  // Compute time of each PCM message (resampling, synthesis, encoding), ms.
  const std::vector<double>& chunk_ms() const { return chunk_ms_; }

 private:
  Message frames_message(const torch::Tensor& frames);
  const std::vector<ModelEntry>& models_;
  uint64_t id_;
  SessionLimits limits_;
  const exporting::Model* model_ = nullptr;
  std::string model_name_;
  std::unique_ptr<audio::StreamResampler> resampler_;
  std::unique_ptr<exporting::Streamer> streamer_;
  bool started_ = false, ended_ = false, binary_out_ = false, int16_ = true;
  double input_rate_ = 0, fps_ = 0;
  int64_t chunks_ = 0, frames_ = 0, input_samples_ = 0;
  std::vector<double> chunk_ms_;
};

// p-th quantile (0..1) of `v` by the nearest-rank rule, 0 for an empty vector.
double percentile(std::vector<double> v, double p);

}  // namespace motion::serve
