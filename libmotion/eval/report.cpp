#include "libmotion/eval/report.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/eval/evaluate.h"

namespace motion::eval {

namespace fs = std::filesystem;

std::string format_value(std::optional<double> v, int precision) {
  if (!v || !std::isfinite(*v)) return "–";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, *v);
  return buf;
}

namespace {
std::string cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += "\\|";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out;
}
std::vector<double> to_vec(const torch::Tensor& t) {
  auto c = t.to(torch::kFloat64).reshape({-1}).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}
}  // namespace

std::string MarkdownTable::markdown() const {
  std::string s;
  if (!caption.empty()) s += "**" + cell(caption) + "**\n\n";
  s += "|";
  for (const auto& h : header) s += " " + cell(h) + " |";
  s += "\n|";
  for (size_t i = 0; i < header.size(); ++i) s += i == 0 ? " :--- |" : " ---: |";
  s += "\n";
  for (const auto& r : rows) {
    s += "|";
    for (size_t i = 0; i < header.size(); ++i) s += " " + cell(i < r.size() ? r[i] : "") + " |";
    s += "\n";
  }
  return s;
}

nlohmann::json MarkdownTable::json() const { return {{"caption", caption}, {"header", header}, {"rows", rows}}; }

std::string safe_name(const std::string& s) {
  std::string out = s.empty() ? "_" : s;
  for (auto& c : out)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) c = '_';
  return out;
}

Report::Report(std::string title) : title_(std::move(title)) {}

void Report::check_name(const std::string& name, const char* kind) const {
  if (name.empty() || !std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
      }))
    throw UsageError("report: bad name '" + name + "' (letters, digits, _ - . only)");
  const std::string k = kind;
  if (k == "figure" ? figures_.count(name) : k == "table" ? tables_.count(name) : viewers_.count(name))
    throw UsageError("report: duplicate " + k + " '" + name + "'");
}

void Report::add_text(const std::string& markdown) { blocks_.push_back({Block::kText, "", markdown}); }

void Report::add_table(const std::string& name, MarkdownTable table) {
  check_name(name, "table");
  tables_[name] = std::move(table);
  blocks_.push_back({Block::kTable, name, ""});
}

void Report::add_figure(const std::string& name, const Figure& figure, const std::string& caption) {
  check_name(name, "figure");
  if (figure.empty()) throw UsageError("report: figure '" + name + "' has no panels");
  figures_[name] = figure.svg();
  blocks_.push_back({Block::kFigure, name, caption});
}

void Report::add_viewer(const std::string& name, ViewerPage page, const std::string& caption) {
  check_name(name, "viewer");
  validate(page);
  viewers_[name] = std::move(page);
  blocks_.push_back({Block::kViewer, name, caption});
}

std::string Report::markdown() const {
  std::string s = "# " + title_ + "\n\n";
  for (const auto& b : blocks_) {
    if (b.kind == Block::kText) s += b.text + "\n\n";
    else if (b.kind == Block::kTable) s += tables_.at(b.name).markdown() + "\n";
    else if (b.kind == Block::kViewer) s += "- [" + cell(b.text) + "](viewers/" + b.name + ".html)\n\n";
    else s += "![" + cell(b.text) + "](figures/" + b.name + ".svg)\n\n*" + cell(b.text) + "*\n\n";
  }
  return s;
}

void Report::write(const std::string& run_dir) const {
  if (run_dir.empty()) throw UsageError("report: empty run directory");
  std::error_code ec;
  fs::create_directories(fs::path(run_dir) / "figures", ec);
  if (ec) throw IoError(run_dir, "cannot create the run directory: " + ec.message());
  for (const auto& figure : figures_)  // not a structured binding: C++17 lambdas cannot capture one
    core::write_file_atomic((fs::path(run_dir) / "figures" / (figure.first + ".svg")).string(),
                            [&](std::ostream& o) { o << figure.second; });
  if (!viewers_.empty()) {
    fs::create_directories(fs::path(run_dir) / "viewers", ec);
    if (ec) throw IoError(run_dir, "cannot create the viewers folder: " + ec.message());
  }
  for (const auto& [name, page] : viewers_) write_viewer((fs::path(run_dir) / "viewers" / (name + ".html")).string(), page);
  nlohmann::json j = results_;
  if (!j.is_object()) j = nlohmann::json{{"results", results_}};
  if (!tables_.empty()) {
    nlohmann::json t = nlohmann::json::object();
    for (const auto& [name, table] : tables_) t[name] = table.json();
    j["tables"] = t;
  }
  core::write_file_atomic((fs::path(run_dir) / "results.json").string(), [&](std::ostream& o) { o << j.dump(2) << "\n"; });
  const std::string md = markdown();
  core::write_file_atomic((fs::path(run_dir) / "results.md").string(), [&](std::ostream& o) { o << md; });
}

Figure bar_figure(const std::string& title, const std::string& ylabel, const std::vector<std::string>& categories,
                  const std::vector<std::pair<std::string, std::vector<double>>>& series) {
  Figure f;
  f.add(Plot(title, "", ylabel).bars(categories, series), 300);
  return f;
}

void add_evaluation(Report& report, const Evaluation& e, const torch::Tensor& ref_in, const torch::Tensor& pred_in,
                    const torch::Tensor& speaking, const std::vector<std::string>& columns, const std::string& prefix) {
  auto ref = as_frames(ref_in, "report");
  auto pred = as_frames(pred_in, "report");
  check_same_shape(ref, pred, "report");
  const double fps = e.fps;
  const int64_t T = ref.size(0);
  std::vector<double> t(static_cast<size_t>(T));
  for (int64_t i = 0; i < T; ++i) t[static_cast<size_t>(i)] = static_cast<double>(i) / fps;
  std::vector<std::pair<int64_t, int64_t>> spans;
  if (speaking.defined() && speaking.numel() > 0) spans = mask_spans(speaking);
  const auto& pal = palette();

  MarkdownTable summary;
  summary.caption = "Summary" + (prefix.empty() ? "" : " (" + prefix + ")");
  summary.header = {"Metric", "Value"};
  summary.rows = {{"frames", std::to_string(e.frames)},
                  {"fps", format_value(e.fps, 2)},
                  {"NMSE", format_value(e.nmse.nmse)},
                  {"local CCA", e.local_cca ? format_value(e.local_cca->score) : "– (" + e.local_cca_note + ")"},
                  {"P_miss", format_value(e.twv.p_miss)},
                  {"P_FA", format_value(e.twv.p_fa, 4)},
                  {"TWV", format_value(e.twv.twv)},
                  {"N_true / N_correct / N_spurious",
                   std::to_string(e.twv.n_true) + " / " + std::to_string(e.twv.n_correct) + " / " +
                       std::to_string(e.twv.n_spurious)},
                  {"mean speed ref / pred", format_value(e.kinematics.ref.velocity.mean) + " / " +
                                                format_value(e.kinematics.pred.velocity.mean)},
                  {"mean acceleration ref / pred", format_value(e.kinematics.ref.acceleration.mean) + " / " +
                                                       format_value(e.kinematics.pred.acceleration.mean)},
                  {"mean jerk ref / pred",
                   format_value(e.kinematics.ref.jerk.mean) + " / " + format_value(e.kinematics.pred.jerk.mean)},
                  {"Hellinger (speed)", format_value(e.kinematics.hellinger_speed)}};
  if (e.position_error) summary.rows.push_back({"mean absolute position error", format_value(e.position_error->mae)});
  const std::string p = prefix.empty() ? "" : prefix + "_";
  report.add_table(p + "summary", summary);

  // Trajectories with the speaking turns shaded.
  Figure traj;
  const int64_t shown = std::min<int64_t>(ref.size(1), 6);
  for (int64_t d = 0; d < shown; ++d) {
    const std::string name = d < static_cast<int64_t>(columns.size()) ? columns[d] : "dim " + std::to_string(d);
    Plot plot(name, "time (s)", name);
    for (const auto& [a, b] : spans) plot.span(a / fps, b / fps, "#ffd43b", 0.25, "target speaks");
    plot.line(t, to_vec(ref.select(1, d)), pal[0], "reference");
    plot.line(t, to_vec(pred.select(1, d)), pal[1], "prediction");
    traj.add(std::move(plot), 220);
  }
  report.add_figure(p + "trajectories", traj,
                    "Reference vs prediction" + std::string(spans.empty() ? "" : "; shaded: target speaker's turns"));

  // Peak signal with detected peaks.
  Figure peaks;
  for (int64_t s = 0; s < std::min<int64_t>(e.ref_peak_signal.size(1), 6); ++s) {
    const std::string name = e.peak_signal_is_angle ? "rotation angle |r|"
                             : s < static_cast<int64_t>(columns.size()) ? columns[s]
                                                                         : "dim " + std::to_string(s);
    Plot plot("AMPD peaks: " + name, "time (s)", name);
    for (const auto& [a, b] : spans) plot.span(a / fps, b / fps, "#ffd43b", 0.25, "target speaks");
    auto rs = to_vec(e.ref_peak_signal.select(1, s));
    auto ps = to_vec(e.pred_peak_signal.select(1, s));
    plot.line(t, rs, pal[0], "reference");
    plot.line(t, ps, pal[1], "prediction");
    std::vector<double> rx, ry, px, py;
    for (int64_t i : e.ref_peaks[s]) rx.push_back(t[i]), ry.push_back(rs[i]);
    for (int64_t i : e.pred_peaks[s]) px.push_back(t[i]), py.push_back(ps[i]);
    plot.markers(rx, ry, pal[2], "reference peaks", 3.5);
    plot.markers(px, py, pal[3], "predicted peaks", 2.5);
    peaks.add(std::move(plot), 240);
  }
  report.add_figure(p + "peaks", peaks,
                    "Detected peaks (TWV " + format_value(e.twv.twv) + ", P_miss " + format_value(e.twv.p_miss) +
                        ", P_FA " + format_value(e.twv.p_fa, 4) + ")");

  // Kinematic histograms.
  Figure hist;
  auto add_hist = [&](const char* title, const char* unit, const Histogram& a, const Histogram& b) {
    Plot plot(title, unit, "fraction of frames");
    plot.histogram(a.edges, a.p, pal[0], "reference");
    plot.histogram(b.edges, b.p, pal[1], "prediction");
    hist.add(std::move(plot), 240);
  };
  add_hist("Speed", "units/s", e.kinematics.speed_ref, e.kinematics.speed_pred);
  add_hist("Acceleration", "units/s^2", e.kinematics.acceleration_ref, e.kinematics.acceleration_pred);
  add_hist("Jerk", "units/s^3", e.kinematics.jerk_ref, e.kinematics.jerk_pred);
  report.add_figure(p + "kinematics", hist,
                    "Kinematic distributions (Hellinger distance of speed " +
                        format_value(e.kinematics.hellinger_speed) + ")");
}

namespace {
MarkdownTable named_values(const std::vector<NamedValue>& rows, const std::string& what, const std::string& value,
                           const std::string& caption) {
  MarkdownTable t;
  t.caption = caption;
  t.header = {what, value};
  for (const auto& r : rows) t.rows.push_back({r.name, format_value(r.value)});
  return t;
}
}  // namespace

MarkdownTable thesis_table_3_1(const std::vector<WidthRow>& rows, const std::string& caption) {
  MarkdownTable t;
  t.caption = caption.empty() ? "NMSE and local CCA of the regressor on CCCAE features of each bottleneck width" : caption;
  t.header = {"Width", "NMSE train", "NMSE valid", "NMSE test", "CCA train", "CCA valid", "CCA test"};
  bool chance = false;
  for (const auto& r : rows) chance = chance || r.cca_chance.train || r.cca_chance.valid || r.cca_chance.test;
  if (chance) t.header.insert(t.header.end(), {"CCA chance train", "CCA chance valid", "CCA chance test"});
  for (const auto& r : rows) {
    t.rows.push_back({std::to_string(r.width), format_value(r.nmse.train), format_value(r.nmse.valid),
                      format_value(r.nmse.test), format_value(r.cca.train), format_value(r.cca.valid),
                      format_value(r.cca.test)});
    if (chance)
      t.rows.back().insert(t.rows.back().end(), {format_value(r.cca_chance.train), format_value(r.cca_chance.valid),
                                                 format_value(r.cca_chance.test)});
  }
  return t;
}

MarkdownTable thesis_table_3_2(const std::vector<NamedValue>& rows, const std::string& caption) {
  return named_values(rows, "Feature", "Symmetric KL",
                      caption.empty() ? "Symmetric KL divergence between subjects per feature" : caption);
}

MarkdownTable thesis_table_3_4(const std::vector<NamedValue>& rows, const std::string& caption) {
  return named_values(rows, "Subject", "Local CCA (unsynchronised)",
                      caption.empty() ? "Chance level: local CCA with unsynchronised motion" : caption);
}

MarkdownTable thesis_table_3_3(const std::vector<SystemRow>& rows, const std::string& caption) {
  MarkdownTable t;
  t.caption = caption.empty() ? "NMSE and local CCA per system" : caption;
  t.header = {"System", "NMSE train", "NMSE test", "CCA train", "CCA test"};
  for (const auto& r : rows)
    t.rows.push_back({r.system, format_value(r.first.train), format_value(r.first.test), format_value(r.second.train),
                      format_value(r.second.test)});
  return t;
}

MarkdownTable thesis_table_3_5(const std::vector<TwvRow>& rows, const std::string& caption) {
  MarkdownTable t;
  t.caption = caption.empty() ? "Peak detection: P_miss, P_FA and TWV per subject and system" : caption;
  t.header = {"Subject", "System", "P_miss", "P_FA", "TWV"};
  for (const auto& r : rows)
    t.rows.push_back({r.subject, r.system, format_value(r.p_miss), format_value(r.p_fa), format_value(r.twv)});
  return t;
}

MarkdownTable thesis_table_5_2(const std::vector<StackedRow>& rows, const std::vector<int64_t>& widths,
                               const std::string& caption) {
  MarkdownTable t;
  t.caption = caption.empty() ? "Local CCA of stacked features with body motion (validation)" : caption;
  bool chance = false;
  for (const auto& r : rows) chance = chance || !r.chance_by_width.empty();
  t.header = {"Feature"};
  for (int64_t w : widths) {
    t.header.push_back("width " + std::to_string(w));
    if (chance) t.header.push_back("chance " + std::to_string(w));
  }
  auto cell = [](const std::map<int64_t, double>& m, int64_t w) {
    auto it = m.find(w);
    return it == m.end() ? std::string("–") : format_value(it->second);
  };
  for (const auto& r : rows) {
    std::vector<std::string> row{r.feature};
    for (int64_t w : widths) {
      row.push_back(cell(r.by_width, w));
      if (chance) row.push_back(cell(r.chance_by_width, w));
    }
    t.rows.push_back(row);
  }
  return t;
}

MarkdownTable thesis_table_5_3(const std::vector<SystemRow>& rows, const std::string& caption) {
  MarkdownTable t;
  t.caption = caption.empty() ? "MSE and local CCA of the body systems" : caption;
  t.header = {"System", "MSE train", "MSE valid", "CCA train", "CCA valid"};
  for (const auto& r : rows)
    t.rows.push_back({r.system, format_value(r.first.train), format_value(r.first.valid), format_value(r.second.train),
                      format_value(r.second.valid)});
  return t;
}

}  // namespace motion::eval
