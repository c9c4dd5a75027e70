#include "libmotion/data/annotations.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"

namespace motion::data {

std::vector<Interval> read_turns_csv(const std::string& path) {
  // An empty table (header only) is legal; read_csv rejects it, so look at the text first.
  const std::string text = core::read_file(path);
  {
    std::istringstream in(text);
    std::string line;
    int64_t nonblank = 0;
    while (std::getline(in, line)) {
      if (line.find_first_not_of(" \t\r") != std::string::npos) ++nonblank;
    }
    if (nonblank == 0) throw ParseError(path, 1, "empty turns file (expected header start,end,speaker)");
    if (nonblank == 1) {
      std::istringstream h(text);
      std::getline(h, line);
      for (const char* col : {"start", "end", "speaker"}) {
        if (line.find(col) == std::string::npos)
          throw ParseError(path, 1, std::string("missing column '") + col + "'");
      }
      return {};
    }
  }
  core::Table t = core::read_csv(path);
  const int64_t cs = t.column("start", path), ce = t.column("end", path),
                ck = t.column("speaker", path);
  auto acc = t.data.accessor<double, 2>();
  std::vector<Interval> out;
  out.reserve(static_cast<size_t>(t.rows()));
  for (int64_t r = 0; r < t.rows(); ++r) {
    const int64_t line = r + 2;  // header is line 1
    Interval iv{acc[r][cs], acc[r][ce], 0};
    const double sp = acc[r][ck];
    if (!std::isfinite(iv.start) || !std::isfinite(iv.end))
      throw ParseError(path, line, "turn times must be finite");
    if (iv.start < 0) throw ParseError(path, line, "negative turn start");
    if (iv.end < iv.start) throw ParseError(path, line, "turn ends before it starts");
    if (sp != 0 && sp != 1)
      throw ParseError(path, line, "speaker must be 0 (target) or 1 (partner), got " +
                                       std::to_string(sp));
    iv.speaker = static_cast<int>(sp);
    out.push_back(iv);
  }
  return out;
}

char iemocap_wearer(const std::string& name) {
  static const std::regex re("^Ses[0-9]+([FM]).*");
  std::smatch m;
  if (!std::regex_match(name, m, re))
    throw ParseError(name, 0, "not an IEMOCAP dialog name (expected Ses<NN><F|M>_...)");
  return m[1].str()[0];
}

std::vector<Interval> read_iemocap_transcription(const std::string& path, char wearer) {
  std::ifstream in(path);
  if (!in) throw IoError(path, "cannot open transcription");
  // name [start-end]: text
  static const std::regex re(R"(^\s*(\S+)\s+\[([^\]]*)\]\s*:?.*$)");
  static const std::regex span(R"(^\s*([0-9]+(?:\.[0-9]*)?)\s*-\s*([0-9]+(?:\.[0-9]*)?)\s*$)");
  std::vector<Interval> out;
  std::string line;
  int64_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::smatch m;
    // Utterance lines start with the utterance name ("Ses..."); others (e.g. "M: [BREATHING]")
    // carry no timing and are skipped.
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line.compare(first, 3, "Ses") != 0) continue;
    if (!std::regex_match(line, m, re))
      throw ParseError(path, n, "utterance line without a [start-end] time span");
    const std::string name = m[1].str();
    std::smatch s;
    const std::string sp = m[2].str();
    if (!std::regex_match(sp, s, span))
      throw ParseError(path, n, "cannot parse time span [" + sp + "]");
    Interval iv{std::stod(s[1].str()), std::stod(s[2].str()), 0};
    if (iv.end < iv.start) throw ParseError(path, n, "utterance ends before it starts");
    // Speaker letter: first character of the last '_' token ("F000" -> 'F').
    const size_t us = name.rfind('_');
    const std::string last = us == std::string::npos ? name : name.substr(us + 1);
    if (last.size() < 2 || (last[0] != 'F' && last[0] != 'M') ||
        !std::all_of(last.begin() + 1, last.end(), [](char c) { return std::isdigit(c); }))
      throw ParseError(path, n, "utterance name '" + name + "' does not end in _F<nnn> or _M<nnn>");
    iv.speaker = last[0] == wearer ? 0 : 1;
    out.push_back(iv);
  }
  if (in.bad()) throw IoError(path, "read failed");
  return out;
}

namespace {

double parse_time(const nlohmann::json& v, const std::string& path, const std::string& where) {
  if (v.is_number()) return v.get<double>();
  if (!v.is_string()) throw ParseError(path, 0, where + ": time is neither a string nor a number");
  std::string s = v.get<std::string>();
  if (!s.empty() && s.back() == 's') s.pop_back();
  size_t pos = 0;
  double t = 0;
  try {
    t = std::stod(s, &pos);
  } catch (const std::exception&) {
    pos = std::string::npos;
  }
  if (pos != s.size() || s.empty() || !std::isfinite(t) || t < 0)
    throw ParseError(path, 0, where + ": bad time '" + v.get<std::string>() + "'");
  return t;
}

}  // namespace

std::vector<Interval> read_trinity_transcript(const std::string& path) {
  const std::string text = core::read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for 1e999
    throw ParseError(path, 0, std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_array()) throw ParseError(path, 0, "expected a JSON list of transcript entries");
  std::vector<Interval> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string where = "entry " + std::to_string(i);
    const auto& e = j[i];
    if (!e.is_object() || !e.contains("alternatives") || !e["alternatives"].is_array())
      throw ParseError(path, 0, where + ": missing \"alternatives\" list");
    if (e["alternatives"].empty()) continue;
    const auto& alt = e["alternatives"][0];
    if (!alt.is_object()) throw ParseError(path, 0, where + ": alternative is not an object");
    if (!alt.contains("words")) continue;  // an alternative without word timings
    if (!alt["words"].is_array()) throw ParseError(path, 0, where + ": \"words\" is not a list");
    const auto& words = alt["words"];
    for (size_t w = 0; w < words.size(); ++w) {
      const std::string ww = where + " word " + std::to_string(w);
      if (!words[w].is_object() || !words[w].contains("start_time") ||
          !words[w].contains("end_time"))
        throw ParseError(path, 0, ww + ": needs start_time and end_time");
      Interval iv{parse_time(words[w]["start_time"], path, ww),
                  parse_time(words[w]["end_time"], path, ww), 0};
      if (iv.end < iv.start) throw ParseError(path, 0, ww + ": ends before it starts");
      out.push_back(iv);
    }
  }
  return out;
}

torch::Tensor intervals_to_mask(const std::vector<Interval>& intervals, int64_t frames, double fps,
                                int speaker, double merge_gap_s) {
  if (frames < 0) throw ShapeError("intervals_to_mask: negative frame count");
  if (!(fps > 0)) throw ShapeError("intervals_to_mask: fps must be positive");
  std::vector<Interval> iv;
  for (const auto& i : intervals)
    if (i.speaker == speaker && i.end > i.start) iv.push_back(i);
  std::sort(iv.begin(), iv.end(), [](const Interval& a, const Interval& b) { return a.start < b.start; });
  if (merge_gap_s > 0 && !iv.empty()) {
    std::vector<Interval> merged{iv[0]};
    for (size_t k = 1; k < iv.size(); ++k) {
      if (iv[k].start - merged.back().end < merge_gap_s)
        merged.back().end = std::max(merged.back().end, iv[k].end);
      else
        merged.push_back(iv[k]);
    }
    iv.swap(merged);
  }
  torch::Tensor mask = torch::zeros({frames}, torch::kBool);
  auto m = mask.accessor<bool, 1>();
  for (const auto& i : iv) {
    // Frames with start <= t / fps < end: t in [ceil(start*fps), ceil(end*fps)).
    // A tiny tolerance keeps t / fps == start exactly inside despite rounding.
    const int64_t a = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(i.start * fps - 1e-9)));
    const int64_t b = std::min<int64_t>(frames, static_cast<int64_t>(std::ceil(i.end * fps - 1e-9)));
    for (int64_t t = a; t < b; ++t) m[t] = true;
  }
  return mask;
}

}  // namespace motion::data
