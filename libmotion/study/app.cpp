#include "libmotion/study/app.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/eval/svg.h"
#include "libmotion/eval/viewer.h"

namespace motion::study {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

std::string esc(const std::string& s) { return eval::svg_escape(s); }

bool is_page_name(const std::string& s) {
  if (s.size() != 32 + 5 || s.compare(32, 5, ".html") != 0) return false;
  for (size_t i = 0; i < 32; ++i)
    if (!std::isxdigit(static_cast<unsigned char>(s[i])) || std::isupper(static_cast<unsigned char>(s[i]))) return false;
  return true;
}

std::set<std::string> shown_conditions(const Study& s) {
  std::set<std::string> out(s.mushra.conditions.begin(), s.mushra.conditions.end());
  for (const auto& [a, b] : s.ab.pairs) out.insert({a, b});
  return out;
}

std::string map_file(const Study& s) { return s.folder + "/private/pages.json"; }

// The page map (`motion study build` writes it): clip/condition key -> page file name. A file
// that is not that (edited, truncated by a full disk) is one error naming it.
json read_page_map(const std::string& path) {
  json map;
  try {
    map = json::parse(core::read_file(path));
  } catch (const json::exception& e) {
    throw IoError(path, std::string("page map is not valid JSON: ") + e.what());
  }
  if (!map.is_object()) throw IoError(path, "page map must be a JSON object of page names");
  for (const auto& [k, v] : map.items())
    if (!v.is_string()) throw IoError(path, "page map entry '" + k + "' is not a page name");
  return map;
}

// application/x-www-form-urlencoded -> fields (a repeated key keeps the last value).
std::map<std::string, std::string> parse_form(const std::string& body) {
  std::map<std::string, std::string> out;
  auto decode = [](const std::string& s) {
    std::string r;
    for (size_t i = 0; i < s.size(); ++i) {
      if (s[i] == '+') {
        r += ' ';
      } else if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
                 std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
        r += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
        i += 2;
      } else {
        r += s[i];
      }
    }
    return r;
  };
  size_t pos = 0;
  while (pos <= body.size()) {
    size_t amp = body.find('&', pos);
    if (amp == std::string::npos) amp = body.size();
    const std::string part = body.substr(pos, amp - pos);
    if (!part.empty()) {
      const size_t eq = part.find('=');
      out[decode(part.substr(0, eq))] = eq == std::string::npos ? "" : decode(part.substr(eq + 1));
    }
    pos = amp + 1;
  }
  return out;
}

HttpResponse html(int status, const std::string& title, const std::string& body) {
  HttpResponse r;
  r.status = status;
  r.body = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + esc(title) +
           "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em}"
           "iframe{width:100%;height:330px;border:1px solid #ccc}.sample{margin:1em 0;padding:.5em;border:1px solid #ddd}"
           ".ab{display:flex;gap:1em}.ab>div{flex:1}input[type=range]{width:60%}.error{color:#a00}</style>"
           "</head>\n<body>\n" + body + "\n</body></html>\n";
  return r;
}

HttpResponse error(int status, const std::string& message) {
  return html(status, "Error", "<h1>Sorry</h1>\n<p class=\"error\" id=\"error\">" + esc(message) + "</p>");
}

HttpResponse redirect(const std::string& to) {
  HttpResponse r;
  r.status = 303;
  r.location = to;
  r.body = "";
  return r;
}

std::vector<std::string> split_path(const std::string& target) {
  std::string path = target.substr(0, target.find('?'));
  std::vector<std::string> out;
  std::string cur;
  for (char ch : path) {
    if (ch == '/') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

bool parse_index(const std::string& s, int64_t& out) {
  if (s.empty() || s.size() > 9) return false;
  for (char ch : s)
    if (!std::isdigit(static_cast<unsigned char>(ch))) return false;
  out = std::stoll(s);
  return true;
}

bool is_token(const std::string& s) {
  if (s.size() != 32) return false;
  for (char ch : s)
    if (!std::isxdigit(static_cast<unsigned char>(ch)) || std::isupper(static_cast<unsigned char>(ch))) return false;
  return true;
}

}  // namespace

int64_t build_pages(const Study& study) {
  fs::create_directories(study.folder + "/pages");
  fs::create_directories(study.folder + "/private");
  json map = json::object();
  if (fs::exists(map_file(study))) map = read_page_map(map_file(study));
  const auto conditions = shown_conditions(study);
  std::vector<std::tuple<std::string, std::string, std::string, bool>> todo;  // key, motion, clip audio, with audio
  for (const auto& c : study.clips) {
    for (const auto& cond : conditions) todo.emplace_back(c.id + "/" + cond, c.motion.at(cond), c.audio, true);
    if (!c.reference.empty()) todo.emplace_back(c.id + "/~reference", c.reference, "", false);
  }
  int64_t written = 0, done = 0;
  for (const auto& [key, motion_file, audio, with_audio] : todo) {
    ++done;
    if (map.contains(key) && fs::exists(study.folder + "/pages/" + map[key].get<std::string>())) continue;
    eval::ViewerPage page;
    page.title = with_audio ? "Sample" : "Reference";
    page.tracks.push_back(eval::load_viewer_track(motion_file, with_audio ? "Sample" : "Reference", study.fps));
    if (with_audio) page.audio = audio;
    const std::string name = random_hex(16) + ".html";
    eval::write_viewer(study.folder + "/pages/" + name, page);
    map[key] = name;
    ++written;
    std::cerr << "\rstudy pages: " << done << "/" << todo.size() << std::flush;
  }
  if (!todo.empty()) std::cerr << "\rstudy pages: " << todo.size() << "/" << todo.size() << " (" << written << " new)\n";
  core::write_file_atomic(map_file(study), [&](std::ostream& o) { o << map.dump(2) << "\n"; });
  return written;
}

StudyApp::StudyApp(Study study, std::string database)
    : study_(std::move(study)),
      store_(database.empty() ? study_.folder + "/answers.sqlite" : database),
      pages_dir_(fs::weakly_canonical(study_.folder + "/pages").string()) {
  if (!fs::exists(map_file(study_)))
    throw IoError(map_file(study_), "no page map: run `motion study build` on the study first");
  const auto map = read_page_map(map_file(study_));
  for (const auto& [k, v] : map.items()) names_[k] = v.get<std::string>();
  for (const auto& c : study_.clips)
    for (const auto& cond : shown_conditions(study_))
      if (!names_.count(c.id + "/" + cond))
        throw IoError(map_file(study_), "no page for clip " + c.id + ": run `motion study build` again");
}

std::string StudyApp::page_of(const std::string& clip, const std::string& condition) const {
  // The hidden duplicate shows the same page as its condition.
  std::string cond = condition;
  const std::string suffix = "~duplicate";
  if (cond.size() > suffix.size() && cond.compare(cond.size() - suffix.size(), suffix.size(), suffix) == 0)
    cond = cond.substr(0, cond.size() - suffix.size());
  return "/stimulus/" + names_.at(clip + "/" + cond);
}

HttpResponse StudyApp::handle(const HttpRequest& req) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    const auto parts = split_path(req.target);
    if (req.target.find("..") != std::string::npos || req.target.find('\\') != std::string::npos ||
        req.target.find("%2") != std::string::npos || req.target.find("%5") != std::string::npos)
      return error(404, "not found");
    if (req.method == "GET" && parts.empty()) {
      std::string body = "<h1>" + esc(study_.title) + "</h1>\n";
      if (!study_.consent.empty()) body += "<h2>Consent</h2>\n<p>" + esc(study_.consent) + "</p>\n";
      if (!study_.instructions.empty()) body += "<h2>Instructions</h2>\n<p>" + esc(study_.instructions) + "</p>\n";
      body += "<p>No personal data is collected: your answers are stored under a random code.</p>\n"
              "<form method=\"post\" action=\"/start\"><label><input type=\"checkbox\" name=\"consent\" value=\"yes\" "
              "id=\"consent\" required> I agree to take part.</label><br><br>"
              "<button type=\"submit\" id=\"start\">Start</button></form>";
      return html(200, study_.title, body);
    }
    if (parts.size() == 1 && parts[0] == "health" && req.method == "GET") {
      HttpResponse r;
      r.content_type = "text/plain";
      r.body = "ok\n";
      return r;
    }
    if (parts.size() == 1 && parts[0] == "start" && req.method == "POST") {
      if (parse_form(req.body)["consent"] != "yes") return error(400, "please agree to take part first");
      return start();
    }
    if (parts.size() == 2 && parts[0] == "stimulus" && req.method == "GET") return stimulus(parts[1]);
    if (parts.size() >= 2 && parts[0] == "r") {
      const std::string& token = parts[1];
      if (!is_token(token) || !store_.has_rater(token)) return error(404, "unknown rater code");
      if (parts.size() == 2 && req.method == "GET") {
        const int64_t next = store_.next_page(token);
        return redirect(next < static_cast<int64_t>(store_.plan(token).size())
                            ? "/r/" + token + "/page/" + std::to_string(next)
                            : "/r/" + token + "/done");
      }
      if (parts.size() == 3 && parts[2] == "done" && req.method == "GET") return done(token);
      int64_t index = 0;
      if (parts.size() == 4 && parts[2] == "page" && parse_index(parts[3], index)) {
        if (req.method == "GET") return page(token, index);
        if (req.method == "POST") return submit(token, index, req.body);
      }
    }
    return error(404, "not found");
  } catch (const UsageError& e) {
    return error(400, e.what());
  } catch (const std::exception& e) {
    std::cerr << "study: " << req.method << " " << req.target.substr(0, 200) << ": " << e.what() << "\n";
    return error(500, "internal error");
  }
}

HttpResponse StudyApp::start() {
  const std::string token = store_.new_rater(study_);
  std::cerr << "study: new rater " << token.substr(0, 8) << "…\n";
  return redirect("/r/" + token + "/page/0");
}

HttpResponse StudyApp::page(const std::string& token, int64_t index) {
  const auto plan = store_.plan(token);
  if (index < 0 || index >= static_cast<int64_t>(plan.size())) return error(404, "no such page");
  if (store_.submitted(token, index)) return error(409, "this page was already submitted");
  const int64_t next = store_.next_page(token);
  if (index != next) return redirect("/r/" + token + "/page/" + std::to_string(next));
  const auto& p = plan[static_cast<size_t>(index)];
  const Clip* clip = nullptr;
  for (const auto& c : study_.clips)
    if (c.id == p.clip) clip = &c;
  const std::string progress = "Page " + std::to_string(index + 1) + " of " + std::to_string(plan.size());
  std::string body = "<p>" + progress + "</p>\n<form method=\"post\" id=\"answers\" action=\"/r/" + token + "/page/" +
                     std::to_string(index) + "\">\n";
  if (p.kind == PagePlan::Kind::kMushra) {
    body += "<h2>" + esc(study_.mushra.question) + "</h2>\n<p>Play each sample with its sound and rate it from 0 "
            "(not at all) to 100 (completely). Rate at least one sample 100.</p>\n";
    if (clip && !clip->reference.empty())
      body += "<div class=\"sample\"><b>Reference</b> (natural motion of another utterance)<br><iframe src=\"/stimulus/" +
              names_.at(clip->id + "/~reference") + "\"></iframe></div>\n";
    for (size_t i = 0; i < p.shown.size(); ++i) {
      const std::string k = std::to_string(i);
      body += "<div class=\"sample\"><b>Sample " + std::to_string(i + 1) + "</b><br><iframe src=\"" +
              page_of(p.clip, p.shown[i]) + "\"></iframe><br><input type=\"range\" min=\"0\" max=\"100\" step=\"1\" value=\"0\" "
              "name=\"s" + k + "\" id=\"s" + k + "\" oninput=\"o" + k + ".value=this.value\"> <output id=\"o" + k +
              "\">0</output></div>\n";
    }
    body += "<p class=\"error\" id=\"need100\" hidden>Please rate at least one sample 100.</p>\n"
            "<button type=\"submit\" id=\"submit\">Next</button></form>\n<script>\n"
            "document.getElementById('answers').addEventListener('submit', function (e) {\n"
            "  var top = 0; document.querySelectorAll('input[type=range]').forEach(function (s) { top = Math.max(top, +s.value); });\n"
            "  if (top < 100) { e.preventDefault(); document.getElementById('need100').hidden = false; }\n});\n</script>";
  } else {
    body += "<h2>" + esc(study_.ab.question) + "</h2>\n<div class=\"ab\">";
    const char* side[2] = {"left", "right"};
    for (int i = 0; i < 2; ++i)
      body += std::string("<div><b>") + (i ? "Right" : "Left") + "</b><br><iframe src=\"" +
              page_of(p.clip, p.shown[static_cast<size_t>(i)]) + "\"></iframe><br><label><input type=\"radio\" name=\"choice\" value=\"" +
              side[i] + "\" id=\"choice_" + side[i] + "\" required> " + (i ? "Right" : "Left") + "</label></div>";
    body += "</div>\n";
    if (study_.ab.no_preference)
      body += "<p><label><input type=\"radio\" name=\"choice\" value=\"none\" id=\"choice_none\"> No preference</label></p>\n";
    body += "<button type=\"submit\" id=\"submit\">Next</button></form>";
  }
  return html(200, progress, body);
}

HttpResponse StudyApp::submit(const std::string& token, int64_t index, const std::string& body) {
  const auto plan = store_.plan(token);
  if (index < 0 || index >= static_cast<int64_t>(plan.size())) return error(404, "no such page");
  if (store_.submitted(token, index)) return error(409, "this page was already submitted");
  auto form = parse_form(body);
  const auto& p = plan[static_cast<size_t>(index)];
  if (p.kind == PagePlan::Kind::kMushra) {
    std::vector<double> scores;
    double top = 0;
    for (size_t i = 0; i < p.shown.size(); ++i) {
      const auto it = form.find("s" + std::to_string(i));
      if (it == form.end()) return error(400, "rating of sample " + std::to_string(i + 1) + " is missing");
      int64_t v = -1;
      if (!parse_index(it->second, v) || v > 100) return error(400, "a rating must be a whole number from 0 to 100");
      scores.push_back(static_cast<double>(v));
      top = std::max(top, scores.back());
    }
    if (form.size() != p.shown.size()) return error(400, "unexpected fields in the answers");
    if (top < 100) return error(400, "please rate at least one sample 100");
    store_.submit_mushra(token, index, scores);
  } else {
    store_.submit_ab(token, index, form["choice"], study_.ab.no_preference);
  }
  return redirect("/r/" + token);
}

HttpResponse StudyApp::done(const std::string& token) {
  if (store_.next_page(token) < static_cast<int64_t>(store_.plan(token).size()))
    return redirect("/r/" + token);
  const std::string code = store_.completion_code(token);
  return html(200, "Thank you", "<h1>Thank you</h1>\n<p>Your completion code: <b id=\"code\">" + esc(code) + "</b></p>");
}

HttpResponse StudyApp::stimulus(const std::string& name) {
  if (!is_page_name(name)) return error(404, "not found");
  const fs::path p = fs::weakly_canonical(fs::path(pages_dir_) / name);
  if (p.parent_path().string() != pages_dir_ || !fs::is_regular_file(p)) return error(404, "not found");
  HttpResponse r;
  r.body = core::read_file(p.string());
  return r;
}

}  // namespace motion::study
