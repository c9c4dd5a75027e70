#include <torch/torch.h>

#include <cmath>
#include <optional>
#include <tuple>

#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/kinematics.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/summary.h"
#include "recipes/ch4_head_lstm/ch4.h"
#include "recipes/head/viewers.h"

namespace motion::recipes::ch4 {

namespace {

// Speed (order 1) or acceleration (order 2) magnitudes of rotation-vector motion [T, 3].
torch::Tensor magnitude(const torch::Tensor& m, int64_t order, double fps) {
  return eval::finite_difference(m, order, fps).norm(2, 1);
}

}  // namespace

json write_report(const Config& c, const std::vector<CorpusRun>& corpora,
                  const std::map<std::string, std::map<std::string, json>>& embedding_in,
                  const std::map<std::string, std::map<std::string, json>>& evaluation_in,
                  const json& stimuli, const std::string& out) {
  // Mutable copies: a missing entry reads as null (NaN in the tables), never as an error.
  auto embedding = embedding_in;
  auto evaluation = evaluation_in;
  eval::Report rep("Chapter 4: head motion with LSTM regressors");
  auto opt = [](const json& j) -> std::optional<double> {
    if (j.is_number() && !std::isnan(j.get<double>())) return j.get<double>();
    return std::nullopt;
  };
  std::string corpora_text;
  for (const auto& run : corpora) {
    std::string names;
    for (const auto& s : run.subjects) names += (names.empty() ? "" : ", ") + s.name;
    corpora_text += "\n- " + run.name + ": `" + run.root + "` (" + run.spec.layout + "), subjects " + names;
  }
  rep.add_text("Regressors trained on speaking frames (a frame counts when it and t ± 20 speak, Fig. 3.2) "
               "with the MSE normalised by the ground-truth variance, evaluated on all frames of the "
               "held-out segments; the anchor is natural motion of another utterance (unsynchronised). "
               "Protocol (docs/fidelity.md): head rotation relative to each recording's mean orientation; "
               "features at 4 kHz; TWV counts every unmatched predicted peak as a false alarm. Corpora:" +
               corpora_text);
  // Figs. 4.3 and 4.4 (per-subject test NMSE and local CCA of every system) and the head
  // kinematics (speed and acceleration distributions, not a thesis figure).
  json fig43 = json::object(), fig44 = json::object(), kinematics = json::object();
  eval::MarkdownTable summary;
  summary.caption = "Chapter 4 summary: test NMSE / local CCA / TWV per system and corpus (mean over subjects)";
  summary.header = {"System"};
  for (const auto& run : corpora)
    for (const std::string m : {"NMSE", "Local CCA", "TWV"}) summary.header.push_back(run.name + " " + m);
  std::map<std::string, std::vector<std::string>> summary_rows;
  std::vector<std::string> row_names;
  for (const auto& sys : c.systems) row_names.push_back(sys.name);
  row_names.push_back("Anchor");
  for (const auto& run : corpora) {
    eval::MarkdownTable t;
    t.caption = "Chapter 4 (" + run.name + "): NMSE, local CCA (train / test) and peak detection (test) per subject and system";
    t.header = {"Subject", "System", "NMSE train", "NMSE test", "Local CCA train", "Local CCA test", "P_miss", "P_FA", "TWV"};
    std::map<std::string, std::vector<eval::Summary>> per_subject;  // test summaries per system
    for (const auto& s : run.subjects) {
      const auto& e = evaluation[run.name][s.name];
      for (const auto& rn : row_names) {
        const json& tr = rn == "Anchor" ? json() : e["systems"][rn]["train"];
        const json& te = rn == "Anchor" ? e["anchor"]["test"] : e["systems"][rn]["test"];
        t.rows.push_back({s.name, rn, eval::format_value(opt(tr.is_null() ? json() : tr["nmse"])),
                          eval::format_value(opt(te["nmse"])),
                          eval::format_value(opt(tr.is_null() ? json() : tr["local_cca"])),
                          eval::format_value(opt(te["local_cca"])), eval::format_value(opt(te["twv"]["p_miss"])),
                          eval::format_value(opt(te["twv"]["p_fa"]), 4), eval::format_value(opt(te["twv"]["twv"]))});
        per_subject[rn].push_back(eval::Summary::from_json(te));
      }
    }
    rep.add_table("table_4_" + run.name, t);
    for (const auto& rn : row_names) {
      auto& row = summary_rows[rn];
      const eval::Summary m = eval::mean_over(per_subject[rn]);
      row.push_back(eval::format_value(opt(m.nmse)));
      row.push_back(eval::format_value(opt(m.local_cca)));
      row.push_back(eval::format_value(opt(m.twv.twv)));
    }
    // Figs. 4.3 and 4.4 data: per-subject test NMSE (4.3) and local CCA (4.4) of every system.
    for (const auto& s : run.subjects)
      for (const auto& sys : c.systems) {
        const auto& te = evaluation[run.name][s.name]["systems"][sys.name]["test"];
        fig43[run.name][s.name][sys.name] = te["nmse"];
        fig44[run.name][s.name][sys.name] = te["local_cca"];
      }
    // Kinematics data: speed and acceleration distributions of the head rotation on the test
    // segments (pooled over subjects), ground truth against every system, shared bin edges.
    for (const auto& [qname, order] : std::vector<std::pair<std::string, int64_t>>{{"speed", 1}, {"acceleration", 2}}) {
      std::map<std::string, std::vector<torch::Tensor>> vals;
      for (const auto& s : run.subjects)
        for (const auto& q : s.parts.at("test").at("wave")) {
          vals["ground_truth"].push_back(magnitude(truth(s, q), order, c.fps));
          for (const auto& sys : c.systems)
            vals[sys.name].push_back(magnitude(core::read_npy(prediction_path(*run.runner, s.name, sys.name, q)), order, c.fps));
        }
      double hi = 0;
      for (const auto& [k, v] : vals) hi = std::max(hi, torch::cat(v).max().item<double>());
      if (!(hi > 0)) hi = 1;
      for (const auto& [k, v] : vals) {
        auto h = eval::histogram(torch::cat(v), 0, hi, c.bins);
        kinematics[run.name][qname]["edges"] = h.edges;
        kinematics[run.name][qname]["p"][k] = h.p;
        kinematics[run.name][qname]["mean"][k] = torch::cat(v).mean().item<double>();
      }
    }
  }
  for (const auto& rn : row_names) {
    std::vector<std::string> row = {rn};
    row.insert(row.end(), summary_rows[rn].begin(), summary_rows[rn].end());
    summary.rows.push_back(row);
  }
  rep.add_table("table_4_summary", summary);

  // Figs. 4.3 (NMSE) and 4.4 (local CCA): subjects of every corpus on x, one bar per system.
  {
    std::vector<std::string> cats;
    for (const auto& run : corpora)
      for (const auto& s : run.subjects) cats.push_back(run.name + "/" + s.name);
    for (const auto& [name, label, data] : std::vector<std::tuple<std::string, std::string, const json*>>{
             {"fig_4_3", "NMSE", &fig43}, {"fig_4_4", "local CCA", &fig44}}) {
      std::vector<std::pair<std::string, std::vector<double>>> series;
      for (const auto& sys : c.systems) {
        std::vector<double> v;
        for (const auto& run : corpora)
          for (const auto& s : run.subjects) {
            const auto& x = (*data)[run.name][s.name][sys.name];
            v.push_back(x.is_number() ? x.get<double>() : std::nan(""));
          }
        series.push_back({sys.name, v});
      }
      eval::Figure f;
      f.add(eval::Plot("Test " + label + " per subject", "subject", label).bars(cats, series), 320);
      rep.add_figure(name, f, (name == "fig_4_3" ? "Fig. 4.3" : "Fig. 4.4") + std::string(": per-subject test ") +
                                  label + " of every system");
    }
  }
  // Head kinematics: per corpus and quantity, the ground truth against each regressor, one panel per feature.
  {
    eval::Figure f;
    const auto& pal = eval::palette();
    for (const auto& run : corpora)
      for (const std::string qname : {"speed", "acceleration"}) {
        const auto& d = kinematics[run.name][qname];
        const auto edges = d["edges"].get<std::vector<double>>();
        for (const auto& l : c.labels) {
          eval::Plot p(run.name + ": head " + qname + " distribution, " + l + " features",
                     qname == "speed" ? "rad/s" : "rad/s^2", "fraction of frames");
          p.histogram(edges, d["p"]["ground_truth"].get<std::vector<double>>(), pal[0], "ground truth");
          size_t k = 1;
          for (const auto& sys : c.systems)
            if (sys.feature == l)
              p.histogram(edges, d["p"][sys.name].get<std::vector<double>>(), pal[k++ % pal.size()], sys.name);
          f.add(p, 240);
        }
      }
    rep.add_figure("head_kinematics", f, "Distributions of head speed and acceleration, ground truth against M / MR / MR2 (test segments)");
  }
  // A viewer per held-out segment (docs/viewer.md): the reference beside the systems of the
  // subjective test, with the target speaker's speech.
  rep.add_text("Viewers (held-out segments: the reference and the systems of the subjective test with the speech):");
  for (const auto& run : corpora) {
    HeadViewers v;
    v.title = "Chapter 4: " + run.name;
    v.prefix = run.name + "_";
    v.label = run.name + ": ";
    v.layout = data::layout_from_string(run.spec.layout);
    v.corpus_root = run.root;
    v.fps = c.fps;
    v.systems = c.stim_systems;
    for (const auto& s : run.subjects) {
      v.reference = [&](const data::Sequence& q) { return truth(s, q); };
      v.prediction = [&](const std::string& sys, const data::Sequence& q) {
        return core::read_npy(prediction_path(*run.runner, s.name, sys, q));
      };
      add_head_viewers(rep, v, s);
    }
  }
  rep.add_text("Stimuli of the subjective test: `" + stimuli["manifest"].get<std::string>() + "` (" +
               std::to_string(stimuli["stimuli"].get<int64_t>()) + " utterances; page `" +
               stimuli["page"].get<std::string>() + "`).");
  json emb_out = json::object(), ev_out = json::object();
  for (const auto& [k, v] : embedding) emb_out[k] = v;
  for (const auto& [k, v] : evaluation) ev_out[k] = v;
  rep.results() = {{"embedding", emb_out}, {"evaluation", ev_out},
                   {"figures", {{"fig_4_3", fig43}, {"fig_4_4", fig44}, {"head_kinematics", kinematics}}}, {"stimuli", stimuli}};
  rep.write(out);
  return json{{"markdown", out + "/results.md"}, {"json", out + "/results.json"}};
}

}  // namespace motion::recipes::ch4
