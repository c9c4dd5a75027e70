// `motion serve`: speech in, motion out over WebSocket (docs/serve.md).
#include <spdlog/spdlog.h>

#include <iostream>

#include "command.h"
#include "libmotion/serve/server.h"

namespace {

struct Opts {
  std::vector<std::string> models;
  motion::serve::ServerOptions server;
};

int run(Opts o) {
  namespace sv = motion::serve;
  o.server.handle_signals = true;
  o.server.validate();
  sv::Server server(sv::load_models(o.models), o.server);
  nlohmann::json ready = {{"listening", "ws://" + o.server.host + ":" + std::to_string(server.port()) + "/stream"},
                          {"port", server.port()},
                          {"models", server.health()["models"]}};
  // The address on stdout (one JSON line, for scripts that start the server on port 0).
  std::cout << ready.dump() << std::endl;
  spdlog::info("serve: listening on {}:{} (max {} sessions, {} byte messages, idle {} s)", o.server.host, server.port(),
               o.server.max_sessions, o.server.max_message_bytes, o.server.idle_timeout_s);
  server.run();
  spdlog::info("serve: stopped");
  return 0;
}

motion::app::Registrar reg("serve", "Stream speech in and motion out over WebSocket (HTTP /health, /metrics, /model, /live)",
                           [](CLI::App& sub) -> motion::app::Runner {
                             auto o = std::make_shared<Opts>();
                             auto& s = o->server;
                             sub.add_option("--model", o->models, "Exported model, PATH or NAME=PATH (repeatable)")->required();
                             sub.add_option("--host", s.host, "Address to bind (default 127.0.0.1: this machine only)");
                             sub.add_option("--port", s.port, "Port (default 8765; 0: any free port, printed)");
                             sub.add_option("--max-sessions", s.max_sessions, "Open sessions at most (default 16)");
                             sub.add_option("--max-message-bytes", s.max_message_bytes, "Largest message (default 1 MiB)");
                             sub.add_option("--idle-timeout", s.idle_timeout_s, "Close a session idle this long (s, default 30)");
                             sub.add_option("--workers", s.threads, "Threads serving sessions (default 1)");
                             return [o] { return run(*o); };
                           });

}  // namespace
