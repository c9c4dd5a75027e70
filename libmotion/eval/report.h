#pragma once
// Reports of an evaluation run: a Report collects results (JSON), Markdown tables (in the
// layouts of thesis tables 3.1–3.5, 5.2, 5.3) and SVG figures, and writes them into a run folder:
//
//   DIR/results.json      results() plus every table as {"caption", "header", "rows"}
//   DIR/results.md        title, text blocks, tables and figure links in insertion order
//   DIR/figures/<name>.svg
//   DIR/viewers/<name>.html  browser viewer pages (eval/viewer.h), linked from results.md
//
// Every file is written atomically (temporary name, then rename); figures first, results.md
// last, so a results.md never links a missing figure. The directory is created if needed.
#include <nlohmann/json.hpp>
#include <torch/types.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "libmotion/eval/svg.h"
#include "libmotion/eval/viewer.h"

namespace motion::eval {

struct Evaluation;

struct MarkdownTable {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string markdown() const;  // GitHub-flavoured pipe table with the caption above
  nlohmann::json json() const;
};

// `s` as a name for Report's tables, figures and viewers: characters other than letters,
// digits, '_', '-' and '.' become '_'.
std::string safe_name(const std::string& s);

// Formats a value with `precision` decimals; missing values are "–".
std::string format_value(std::optional<double> v, int precision = 3);

class Report {
 public:
  explicit Report(std::string title);
  nlohmann::json& results() { return results_; }
  const nlohmann::json& results() const { return results_; }
  void add_text(const std::string& markdown);
  // `name` keys the table in results.json (letters, digits, '_', '-', '.'; UsageError otherwise,
  // also for a duplicate name).
  void add_table(const std::string& name, MarkdownTable table);
  void add_figure(const std::string& name, const Figure& figure, const std::string& caption);
  // A viewer page (validated now, written by write()) and a link to it with `caption`, e.g. one
  // per held-out recording: reference against a system with the recording's audio.
  void add_viewer(const std::string& name, ViewerPage page, const std::string& caption);
  std::string markdown() const;
  void write(const std::string& run_dir) const;

 private:
  struct Block {
    enum Kind { kText, kTable, kFigure, kViewer } kind;
    std::string name, text;
  };
  std::string title_;
  nlohmann::json results_ = nlohmann::json::object();
  std::vector<Block> blocks_;
  std::map<std::string, MarkdownTable> tables_;
  std::map<std::string, std::string> figures_;  // name -> SVG document
  std::map<std::string, ViewerPage> viewers_;
  void check_name(const std::string& name, const char* kind) const;
};

// Adds the figures of an evaluation (docs/metrics.md): trajectories of reference vs prediction with
// the speaking turns shaded (one panel per column, at most 6), the peak signal with the
// detected reference and predicted peaks, and the speed/acceleration/jerk histograms; plus a
// summary table. ref, pred [T, D]; speaking: empty or [T].
void add_evaluation(Report& report, const Evaluation& e, const torch::Tensor& ref, const torch::Tensor& pred,
                    const torch::Tensor& speaking = {}, const std::vector<std::string>& columns = {},
                    const std::string& prefix = "");

// Per-subject (or per-system) bars of one metric: categories on x, one bar per series.
Figure bar_figure(const std::string& title, const std::string& ylabel, const std::vector<std::string>& categories,
                  const std::vector<std::pair<std::string, std::vector<double>>>& series);

// ---- Tables in the layouts of thesis tables 3.1–3.5, 5.2, 5.3. Missing values print "–". ----
struct SplitScores {
  std::optional<double> train, valid, test;
};

// Table 3.1: CCCAE bottleneck width × {NMSE, local CCA} × {train, valid, test}; when any row
// has a chance level (the same CCA on time-shuffled pairs, eval/set_cca.h), three
// "CCA chance" columns follow.
struct WidthRow {
  int64_t width = 0;
  SplitScores nmse, cca;
  SplitScores cca_chance;
};
MarkdownTable thesis_table_3_1(const std::vector<WidthRow>& rows, const std::string& caption = "");

// Table 3.2 (symmetric KL per feature) and 3.4 (unsynchronised local CCA per subject):
// one value per named row.
struct NamedValue {
  std::string name;
  double value = 0;
};
MarkdownTable thesis_table_3_2(const std::vector<NamedValue>& rows, const std::string& caption = "");
MarkdownTable thesis_table_3_4(const std::vector<NamedValue>& rows, const std::string& caption = "");

// Table 3.3: system × {NMSE, local CCA} × {train, test}.
struct SystemRow {
  std::string system;
  SplitScores first, second;  // 3.3: NMSE, CCA; 5.3: MSE, CCA
};
MarkdownTable thesis_table_3_3(const std::vector<SystemRow>& rows, const std::string& caption = "");

// Table 3.5: subject × system → P_miss, P_FA, TWV.
struct TwvRow {
  std::string subject, system;
  double p_miss = 0, p_fa = 0, twv = 0;
};
MarkdownTable thesis_table_3_5(const std::vector<TwvRow>& rows, const std::string& caption = "");

// Table 5.2: feature × stacking width (1, 3, 5, 7 by default) → local CCA; with chance levels
// (eval/set_cca.h) a "chance" column follows each width.
struct StackedRow {
  std::string feature;
  std::map<int64_t, double> by_width;
  std::map<int64_t, double> chance_by_width;
};
MarkdownTable thesis_table_5_2(const std::vector<StackedRow>& rows, const std::vector<int64_t>& widths = {1, 3, 5, 7},
                               const std::string& caption = "");

// Table 5.3: system × {MSE, local CCA} × {train, valid}.
MarkdownTable thesis_table_5_3(const std::vector<SystemRow>& rows, const std::string& caption = "");

}  // namespace motion::eval
