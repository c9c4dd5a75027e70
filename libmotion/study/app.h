#pragma once
// The raters' web app of a study (docs/study.md): consent and instructions, the MUSHRA pages
// (every condition of a clip on one page in the rater's random order, each a viewer page with
// the clip's audio, sliders 0–100, the reference on top, at least one 100 required), the A/B
// pages (left and right at random, "no preference" where the study allows it) and a completion
// code. Answers go to the Store as each page is submitted.
//
// What a rater can see reveals no condition: samples are numbered per page, the viewer pages
// have random 128-bit names (made by build_pages, the map from name to clip and condition kept
// in <study folder>/private/, which is never served), form fields are positions on the page.
// Only /stimulus/<name>.html files of <study folder>/pages/ are served as files.
//
// StudyApp::handle is the whole app as a function of the request, so it can be tested without a
// network; serve_study runs it behind Boost.Beast's HTTP server.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "libmotion/study/definition.h"
#include "libmotion/study/store.h"

namespace motion::study {

// Writes one viewer page per clip and condition (and per reference) into <folder>/pages/ under
// random names, and the map to <folder>/private/pages.json; a page already listed there and
// present is kept. Returns the number of pages written. Progress on stderr.
int64_t build_pages(const Study& study);

struct HttpRequest {
  std::string method;  // "GET", "POST", ...
  std::string target;  // path and query, as sent
  std::string body;    // POST: application/x-www-form-urlencoded
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "text/html; charset=utf-8";
  std::string body;
  std::string location;  // for 303
};

class StudyApp {
 public:
  // Opens <study folder>/answers.sqlite (or `database`) and reads the page map; IoError when
  // build_pages has not run.
  explicit StudyApp(Study study, std::string database = "");
  HttpResponse handle(const HttpRequest& request);
  const Study& study() const { return study_; }
  Store& store() { return store_; }

 private:
  HttpResponse start();
  HttpResponse page(const std::string& token, int64_t index);
  HttpResponse submit(const std::string& token, int64_t index, const std::string& body);
  HttpResponse done(const std::string& token);
  HttpResponse stimulus(const std::string& name);
  std::string page_of(const std::string& clip, const std::string& condition) const;

  Study study_;
  Store store_;
  std::map<std::string, std::string> names_;  // "clip/condition" -> random page name
  std::string pages_dir_;
  std::mutex mutex_;  // the store and plans are used by one request at a time
};

struct ServeOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                 // 0: any free port
  int64_t max_connections = 64;    // beyond it a connection is closed at once
  int64_t max_body_bytes = 65536;  // a larger request is refused (413)
  int64_t idle_seconds = 30;       // a connection without a complete request for this long is closed
};

// Runs the app until SIGINT or SIGTERM (then finishes the requests in progress and returns).
// Prints "listening on http://HOST:PORT/" on stdout once the socket is bound.
void serve_study(StudyApp& app, const ServeOptions& options);

}  // namespace motion::study
