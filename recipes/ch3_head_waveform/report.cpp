#include <torch/torch.h>

#include <cmath>
#include <fstream>
#include <optional>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/divergence.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/summary.h"
#include "libmotion/eval/tsne.h"
#include "recipes/ch3_head_waveform/ch3.h"
#include "recipes/head/embeddings.h"
#include "recipes/head/viewers.h"

namespace motion::recipes::ch3 {

json write_report(const Config& c, const std::vector<data::PreparedData>& subjects,
                  const ReportInputs& in, const StageRunner& runner) {
  // Mutable copies: a missing entry reads as null (NaN in the tables), never as an error.
  auto embedding = in.embedding;
  auto results = in.results;
  json analysis = in.analysis;
  eval::Report rep("Chapter 3: head motion from the speech waveform");
  rep.add_text("Corpus: `" + in.corpus_root + "` (" + in.layout + "), " +
               std::to_string(subjects.size()) + " subjects; systems trained on speaking frames "
               "(a context when its centre and t ± 20 speak, Fig. 3.2), evaluated on all frames of the "
               "held-out recordings.");
  for (const auto& [name, b] : in.benchmarks) {
    std::string names;
    for (const auto& subject : b["subjects"]) names += (names.empty() ? "" : ", ") + subject.get<std::string>();
    rep.add_text("Benchmark corpus " + name + ": `" + b["root"].get<std::string>() + "` (" +
                 b["layout"].get<std::string>() + "), subjects " + names + "; analysed only (Table 3.4, fig. 3.5, "
                 "§3.6.2), no system trained on it.");
  }
  const std::string reference =
      c.head_reference == data::HeadReference::kRecordingMean ? "each recording's mean orientation"
      : c.head_reference == data::HeadReference::kFirstFrame  ? "each recording's first complete frame"
                                                              : "each subject's neutral orientation (its training frames)";
  rep.add_text("Protocol (docs/fidelity.md): head rotation relative to " + reference + " (protocol.head_reference: " +
               data::to_string(c.head_reference) + "), for training targets, predictions and metrics alike; audio "
               "features at the sample rates the feature configurations give (4 kHz by default, §3.4); CCCAE "
               "reconstruction error summed (eq. 3.1) unless the model sets reconstruction: mean; TWV false alarms: " +
               eval::to_string(c.twv_false_alarms) + " (protocol.twv_false_alarms); Table 3.2 and the t-SNE on each "
               "subject's features in its own units, scaled " + eval::to_string(c.subject_scaling) +
               " (protocol.subject_scaling); regressors evaluated with the weights of their " +
               (c.regressor_best_epoch ? "best validation epoch (regressor.train.restore_best: true)"
                                       : "last epoch (regressor.train.restore_best: false)") +
               ". CCA chance columns: the same CCA on time-shuffled pairs of the same sizes.");
  auto opt = [](const json& j) -> std::optional<double> {
    if (j.is_number() && !std::isnan(j.get<double>())) return j.get<double>();
    return std::nullopt;
  };
  for (const auto& s : subjects) {
    std::vector<eval::WidthRow> rows;
    for (auto w : c.widths) {
      const auto& t = embedding[s.name]["table"]["cccae" + std::to_string(w)];
      rows.push_back({w, {opt(t["train"]["nmse"]), opt(t["valid"]["nmse"]), opt(t["test"]["nmse"])},
                      {opt(t["train"]["cca"]), opt(t["valid"]["cca"]), opt(t["test"]["cca"])},
                      {opt(t["train"]["cca_chance"]), opt(t["valid"]["cca_chance"]), opt(t["test"]["cca_chance"])}});
    }
    rep.add_table("table_3_1_" + s.name, eval::thesis_table_3_1(rows,
        "Table 3.1 (subject " + s.name + "): CCCAE bottleneck width, reconstruction NMSE and local CCA of the bottleneck with head motion"));
    const auto& t = embedding[s.name]["table"]["ae" + std::to_string(c.width)];
    rep.add_table("table_3_1_ae_" + s.name, eval::thesis_table_3_1(
        {{c.width, {opt(t["train"]["nmse"]), opt(t["valid"]["nmse"]), opt(t["test"]["nmse"])},
          {opt(t["train"]["cca"]), opt(t["valid"]["cca"]), opt(t["test"]["cca"])},
          {opt(t["train"]["cca_chance"]), opt(t["valid"]["cca_chance"]), opt(t["test"]["cca_chance"])}}},
        "Table 3.1, plain AE (alpha = 0) at width " + std::to_string(c.width) + " (subject " + s.name + ")"));
  }
  // Table 3.2: symmetric KL between subjects per feature (embeddings pooled the same way).
  std::vector<eval::NamedValue> kl;
  const std::vector<std::pair<std::string, std::string>> kl_rows = {
      {"F0+Energy", "prosody"}, {"FBank", "fbank"}, {"MFCC", "mfcc"}, {"Waveform", "wave"},
      {"Wav_AE", "wav_ae"}, {"Wav_CCCAE", "wav_cccae"}};
  // Each subject's training features in their own units (its standardisation undone), then
  // scaled as protocol.subject_scaling says (docs/fidelity.md item 7).
  std::map<std::string, std::vector<torch::Tensor>> cross;
  for (const auto& [label, kind] : kl_rows) {
    std::vector<torch::Tensor> raw;
    for (auto& s : subjects) {
      raw.push_back(s.feature_norm.at(kind).invert(data::concat_x(s.parts.at("train").at(kind)), torch::kFloat64));
      // Saved, so that the tests recompute the table (features/<subject>/<kind>_train.npy).
      core::write_npy(runner.path("features/" + s.name + "/" + kind + "_train.npy"), raw.back());
    }
    cross[kind] = eval::scale_subject_sets(raw, c.subject_scaling);
    kl.push_back({label, subjects.size() > 1 ? eval::mean_symmetric_kl(cross[kind]) : std::nan("")});
  }
  rep.add_table("table_3_2", eval::thesis_table_3_2(kl, "Table 3.2: symmetric KL divergence between subjects per feature "
                                                        "(features scaled " + eval::to_string(c.subject_scaling) + ")"));
  // The picture behind table 3.2: t-SNE of each feature's training frames, coloured by
  // subject (the same number of frames from each subject, evenly spaced in time).
  json tsne_json;
  if (subjects.size() > 1) {
    std::vector<std::string> names;
    for (const auto& s : subjects) names.push_back(s.name);
    for (const auto& [label, kind] : kl_rows) {
      std::vector<torch::Tensor> xs;
      std::vector<int64_t> labels;
      for (size_t i = 0; i < subjects.size(); ++i) {
        const auto& x = cross[kind][i];
        const int64_t n = std::min<int64_t>(c.tsne_points, x.size(0));
        const auto rows = torch::linspace(0, static_cast<double>(x.size(0) - 1), n, torch::kFloat64)
                              .round().to(torch::kLong);
        xs.push_back(x.index_select(0, rows).to(torch::kFloat64));
        labels.insert(labels.end(), static_cast<size_t>(n), static_cast<int64_t>(i));
      }
      auto o = c.tsne;
      o.max_points = static_cast<int64_t>(labels.size());
      const auto t = eval::tsne(torch::cat(xs), o);
      const std::string fig = "tsne_" + kind;
      rep.add_figure(fig, eval::tsne_figure(t.embedding, labels, names, "t-SNE of " + label + " frames by subject"),
                     "t-SNE of " + label + " training frames, coloured by subject (table 3.2's picture)");
      tsne_json[kind] = {{"points", labels.size()}, {"kl", t.kl}};
    }
  }
  // Table 3.4 and fig. 3.5's values: the subjects of the main corpus, then those of each
  // corpus under `benchmarks` (§3.6.2: IEMOCAP), labelled "<benchmark> <subject>".
  auto number = [](const json& j) { return j.is_number() ? j.get<double>() : std::nan(""); };
  struct Analysed {
    std::string corpus, subject;
    const json* analysis;
  };
  std::vector<Analysed> analysed;
  for (const auto& s : subjects) analysed.push_back({in.layout, s.name, &analysis});
  for (const auto& [name, b] : in.benchmarks)
    for (const auto& subject : b["subjects"]) analysed.push_back({name, subject.get<std::string>(), &b["analysis"]});
  std::vector<eval::NamedValue> chance;
  for (size_t i = 0; i < analysed.size(); ++i) {
    const auto& a = analysed[i];
    chance.push_back({i < subjects.size() ? a.subject : a.corpus + " " + a.subject, number((*a.analysis)["chance"][a.subject])});
  }
  rep.add_table("table_3_4", eval::thesis_table_3_4(chance, "Table 3.4: local CCA of unsynchronised head motion (chance level)"));
  // Fig. 3.5 (the thesis: the test set): each feature's local CCA with head motion on the test
  // recordings, with the width-`width` AE and CCCAE embeddings of the main corpus's subjects
  // (no embedding is trained on a benchmark corpus: "–").
  std::vector<std::string> fig_kinds = feature_kinds();
  fig_kinds.insert(fig_kinds.end(), {"wav_ae", "wav_cccae"});
  json fig35 = json::object();
  std::vector<std::string> fig_labels;
  for (size_t i = 0; i < analysed.size(); ++i) {
    const auto& a = analysed[i];
    const std::string label = i < subjects.size() ? a.subject : a.corpus + " " + a.subject;
    fig_labels.push_back(label);
    const json& done = (*a.analysis)["feature_cca"][a.subject];
    for (const auto& kind : fig_kinds)
      fig35[label][kind] = done.contains(kind)    ? done[kind]
                           : i < subjects.size() ? json(feature_cca(subjects[i].parts.at("test").at(kind), c.cca_window, c.cca_hop))
                                                 : json(nullptr);
  }
  eval::MarkdownTable fcca;
  fcca.caption = "Fig. 3.5's values: local CCA of each feature with head motion (test recordings)";
  fcca.header = {"Corpus", "Subject"};
  for (const auto& kind : fig_kinds) fcca.header.push_back(kind);
  for (size_t i = 0; i < analysed.size(); ++i) {
    std::vector<std::string> row = {analysed[i].corpus, analysed[i].subject};
    for (const auto& kind : fig_kinds) row.push_back(eval::format_value(opt(fig35[fig_labels[i]][kind])));
    fcca.rows.push_back(row);
  }
  rep.add_table("feature_cca", fcca);
  std::vector<eval::TwvRow> twv_rows;
  for (const auto& s : subjects) {
    std::vector<eval::SystemRow> raw, post;
    for (const auto& [sys, kind] : systems()) {
      const auto& r = results[s.name][sys];
      raw.push_back({sys, {opt(r["none"]["train"]["nmse"]), std::nullopt, opt(r["none"]["test"]["nmse"])},
                     {opt(r["none"]["train"]["local_cca"]), std::nullopt, opt(r["none"]["test"]["local_cca"])}});
      post.push_back({sys, {opt(r["postfilter"]["train"]["nmse"]), std::nullopt, opt(r["postfilter"]["test"]["nmse"])},
                      {opt(r["postfilter"]["train"]["local_cca"]), std::nullopt, opt(r["postfilter"]["test"]["local_cca"])}});
      const auto& tw = r["postfilter"]["test"]["twv"];
      twv_rows.push_back({s.name, sys, tw["p_miss"].get<double>(), tw["p_fa"].get<double>(), tw["twv"].get<double>()});
    }
    rep.add_table("table_3_3_" + s.name, eval::thesis_table_3_3(raw, "Table 3.3 (subject " + s.name + "): NMSE and local CCA, regressor output"));
    rep.add_table("table_3_3_postfilter_" + s.name, eval::thesis_table_3_3(post, "Table 3.3 (subject " + s.name + "), after the learned post-filter"));
    // Post-filter against the classical filters, test set.
    eval::MarkdownTable ft;
    ft.caption = "Post-filters compared (subject " + s.name + ", test): NMSE / local CCA / TWV / mean jerk (ground truth " +
                 eval::format_value(opt(results[s.name]["M_CCCAE"]["none"]["test"]["jerk_ref"])) + ")";
    ft.header = {"System", "Filter", "NMSE", "Local CCA", "TWV", "Mean jerk"};
    for (const auto& [sys, kind] : systems())
      for (const std::string f : {"none", "postfilter", "moving_average", "gaussian", "savitzky_golay"}) {
        const auto& m = results[s.name][sys][f]["test"];
        ft.rows.push_back({sys, f, eval::format_value(opt(m["nmse"])), eval::format_value(opt(m["local_cca"])),
                           eval::format_value(opt(m["twv"]["twv"])), eval::format_value(opt(m["jerk"]))});
      }
    rep.add_table("postfilters_" + s.name, ft);
  }
  rep.add_table("table_3_5", eval::thesis_table_3_5(twv_rows, "Table 3.5: peak detection on the test set after the post-filter"));
  // Fig. 3.5: local CCA of each feature with head motion on the test recordings, per subject.
  std::vector<std::pair<std::string, std::vector<double>>> series;
  for (const auto& label : fig_labels) {
    std::vector<double> v;
    for (const auto& kind : fig_kinds) v.push_back(number(fig35[label][kind]));
    series.push_back({label, v});
  }
  rep.add_figure("fig_3_5_feature_cca", eval::bar_figure("Local CCA of each feature with head motion (test set)",
                                                         "local CCA", fig_kinds, series),
                 "Fig. 3.5: local CCA of each feature with head motion (test recordings)");
  // Fig. 3.7: per-subject NMSE and local CCA of each system (post-filtered), test and training
  // recordings, and each regressor's training and validation loss by epoch
  // (RUN/models/<subject>/<system>/metrics.jsonl, the full network's epochs).
  std::vector<std::string> names;
  for (const auto& s : subjects) names.push_back(s.name);
  for (const std::string part : {"test", "train"})
    for (const std::string metric : {"nmse", "local_cca"}) {
      std::vector<std::pair<std::string, std::vector<double>>> bars;
      for (const auto& [sys, kind] : systems()) {
        std::vector<double> v;
        for (const auto& s : subjects) v.push_back(number(results[s.name][sys]["postfilter"][part][metric]));
        bars.push_back({sys, v});
      }
      const std::string suffix = part == "test" ? "" : "_train";
      rep.add_figure("subjects_" + metric + suffix,
                     eval::bar_figure((part == "test" ? "Test " : "Training ") + metric + " per subject", metric, names, bars),
                     "Fig. 3.7: per-subject " + part + " " + metric + " of each system (post-filtered)");
    }
  json fig37 = json::object();
  for (const auto& s : subjects) {
    eval::Plot tl("Training loss by epoch (subject " + s.name + ")", "epoch", "normalised MSE");
    eval::Plot vl("Validation loss by epoch (subject " + s.name + ")", "epoch", "normalised MSE");
    size_t k = 0;
    for (const auto& [sys, kind] : systems()) {
      const std::string log = runner.run_dir() + "/models/" + s.name + "/" + sys + "/metrics.jsonl";
      std::vector<double> epoch, train_loss, valid_loss;
      std::ifstream in(log);
      std::string line;
      while (std::getline(in, line)) {
        const auto m = json::parse(line, nullptr, false);
        if (m.is_discarded()) throw IoError(log, "not a JSON line: " + line);
        if (m.value("stage", "") != "full") continue;
        epoch.push_back(m["epoch"].get<double>());
        train_loss.push_back(number(m["train_loss"]));
        valid_loss.push_back(m.contains("valid_loss") ? number(m["valid_loss"]) : std::nan(""));
      }
      fig37[s.name][sys] = {{"epoch", epoch}, {"train_loss", train_loss}, {"valid_loss", valid_loss}};
      const auto& color = eval::palette()[++k % eval::palette().size()];
      tl.line(epoch, train_loss, color, sys);
      vl.line(epoch, valid_loss, color, sys);
    }
    eval::Figure f;
    f.add(tl, 260).add(vl, 260);
    rep.add_figure("fig_3_7_training_" + s.name, f,
                   "Fig. 3.7, training: each regressor's training and validation loss by epoch (subject " + s.name + ")");
  }
  // Figs. 3.8-3.11: trajectories, peaks and kinematic histograms of the first held-out recording
  // of every subject, for every system with the post-filter.
  eval::EvalOptions eo;
  eo.fps = c.fps;
  eo.local_cca.window = c.cca_window;
  eo.local_cca.hop = c.cca_hop;
  eo.twv.false_alarms = c.twv_false_alarms;
  json examples = json::object();
  for (const auto& s : subjects) {
    const auto& q = s.parts.at("test").at("wave").front();
    const auto ref = s.motion_norm.invert(q.y, torch::kFloat32);
    for (const auto& [sys, kind] : systems()) {
      const auto pred = core::read_npy(runner.path("predictions/" + s.name + "/" + sys + "/postfiltered/" + q.id + ".npy"));
      const auto e = eval::evaluate(ref, pred, {"rx", "ry", "rz"}, q.speaking, eo);
      rep.add_text("Held-out recording " + q.id + " of subject " + s.name + ", " + sys + " with the post-filter:");
      eval::add_evaluation(rep, e, ref, pred, q.speaking, {"rx", "ry", "rz"}, "example_" + s.name + "_" + sys);
      examples[s.name][sys] = eval::summarise({e}).to_json();
      examples[s.name][sys]["recording"] = q.id;
    }
  }
  // A viewer per held-out recording (docs/viewer.md): the reference beside every system's
  // post-filtered prediction, with the target speaker's speech.
  rep.add_text("Viewers (held-out recordings: the reference and the post-filtered systems with the speech):");
  HeadViewers v;
  v.title = "Chapter 3";
  v.layout = data::layout_from_string(in.layout);
  v.corpus_root = in.corpus_root;
  v.fps = c.fps;
  for (const auto& sk : systems()) v.systems.push_back(sk.first);
  for (const auto& s : subjects) {
    v.reference = [&](const data::Sequence& q) { return s.motion_norm.invert(q.y, torch::kFloat32); };
    v.prediction = [&](const std::string& sys, const data::Sequence& q) {
      return core::read_npy(runner.path("predictions/" + s.name + "/" + sys + "/postfiltered/" + q.id + ".npy"));
    };
    add_head_viewers(rep, v, s);
  }
  // The protocol choices the tables were computed under (docs/fidelity.md), as stated above.
  const json protocol = {{"head_reference", data::to_string(c.head_reference)},
                         {"twv_false_alarms", eval::to_string(c.twv_false_alarms)},
                         {"subject_scaling", eval::to_string(c.subject_scaling)},
                         {"regressor_weights", c.regressor_best_epoch ? "best_validation_epoch" : "last_epoch"}};
  json benchmarks = json::object();
  for (const auto& [name, b] : in.benchmarks) benchmarks[name] = b;
  rep.results() = {{"protocol", protocol}, {"analysis", analysis}, {"benchmarks", benchmarks}, {"embedding", embedding},
                   {"results", results}, {"tsne", tsne_json},
                   {"figures", {{"fig_3_5", fig35}, {"fig_3_7_training", fig37}, {"examples", examples}}}};
  rep.write(runner.run_dir());
  return json{{"markdown", runner.run_dir() + "/results.md"}, {"json", runner.run_dir() + "/results.json"}};
}

}  // namespace motion::recipes::ch3
