// Chapter 3 recipe (thesis ch. 3, Lu & Shimodaira, Interspeech 2020): head motion from
// the speech waveform with an FNN, against MFCC, FBank and F0+energy features, the plain AE and
// the CCCAE, with the learned post-filter and classical filters. Writes tables 3.1–3.5 and the
// data of fig. 3.5 for any UoE-style corpus (or the embedded synthetic one), exports the
// M_CCCAE pipeline to TorchScript and synthesises held-out audio with it.
#include <CLI/CLI.hpp>
#include <torch/script.h>
#include <torch/torch.h>

#include <filesystem>
#include <iostream>
#include <map>
#include <set>

#include "libmotion/audio/io.h"
#include "libmotion/audio/resample.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/exit_status.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/logging.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/core/threads.h"
#include "libmotion/data/splits.h"
#include "libmotion/eval/cca.h"
#include "libmotion/eval/divergence.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/metrics.h"
#include "libmotion/eval/tsne.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/nn/postfilter.h"
#include "recipes/common/cli.h"
#include "recipes/common/corpus.h"
#include "recipes/common/experiment.h"
#include "recipes/common/export.h"
#include "recipes/common/stages.h"
#include "recipes/common/subjects.h"

namespace fs = std::filesystem;
using motion::core::ConfigNode;
using nlohmann::json;
namespace mr = motion::recipes;

namespace {

const std::vector<std::string> kFeatureKinds = {"wave", "mfcc", "fbank", "prosody"};
const std::vector<std::string>& kParts = mr::split_parts();

std::string default_config() {
  return mr::data_root() + "/recipes/ch3_head_waveform/ch3.yaml";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Chapter 3: head motion from the speech waveform (CCCAE + FNN + post-filter)"};
  mr::RecipeCommandLine cl;
  cl.config_path = default_config();
  cl.out = "runs/ch3";
  std::string root;
  cl.add_to(app, "ch3.yaml",
            "Run only these stages (corpus, analysis, embedding, regression, postfilter, "
            "report, export); the others must be done already");
  app.add_option("--root", root, "Corpus root (overrides corpus.root; empty: synthetic corpus)");
  if (auto status = cl.parse(app, argc, argv)) return *status;
  const std::string& out = cl.out;
  const std::vector<std::string>& stages = cl.stages;
  const bool force = cl.force;
  try {
    auto cfg = cl.load_config();
    if (!root.empty()) cfg.apply_override("corpus.root=" + root);
    cfg.check_keys({"corpus", "split", "fps", "cccae", "regressor", "postfilter", "eval", "threads"});
    auto threads = motion::core::ThreadConfig::from_config(cfg.child("threads"));
    threads.apply();
    const double fps = cfg.required<double>("fps");
    auto ev = cfg.child("eval");
    ev.check_keys({"cca_window", "cca_hop", "tsne"});
    const int64_t cw = ev.required<int64_t>("cca_window"), ch = ev.required<int64_t>("cca_hop");
    auto ts = ev.child("tsne");
    ts.check_keys({"points_per_subject", "perplexity", "iterations", "seed"});
    const int64_t tsne_points = ts.required<int64_t>("points_per_subject");
    if (tsne_points < 2) ts.fail("points_per_subject", "must be at least 2");
    motion::eval::TsneOptions tsne_opt;
    tsne_opt.perplexity = ts.required<double>("perplexity");
    tsne_opt.iterations = ts.required<int64_t>("iterations");
    tsne_opt.seed = ts.required<uint64_t>("seed");
    tsne_opt.validate();
    auto cc = cfg.child("cccae");
    cc.check_keys({"model", "widths", "width", "train"});
    auto rg = cfg.child("regressor");
    rg.check_keys({"model", "hidden", "train"});
    auto pf = cfg.child("postfilter");
    pf.check_keys({"model", "train", "moving_average", "gaussian_sigma", "savgol_window"});
    const auto widths = cc.required<std::vector<int64_t>>("widths");
    const auto width = cc.required<int64_t>("width");
    const auto reg_hidden = rg.required<std::vector<int64_t>>("hidden");

    fs::create_directories(out);
    motion::core::write_file_atomic(out + "/config.yaml",
                                    [&](std::ostream& o) { o << cfg.dump() << "\n"; });
    mr::StageRunner runner(out, std::set<std::string>(stages.begin(), stages.end()), force);
    const auto spec = mr::CorpusSpec::from_config(cfg.child("corpus"));
    const std::string cfg_key = motion::core::hash_bytes(cfg.dump());

    // Stage corpus: the data itself.
    json corpus = runner.run("corpus", mr::stage_key({"corpus", spec.key()}), [&] {
      return json{{"root", mr::prepare_corpus(spec, out)}};
    });
    const std::string corpus_root = corpus["root"];
    const std::string data_key = mr::stage_key({spec.key(), cfg.child("split").dump(), std::to_string(fps)});
    auto subjects = mr::load_subjects(spec, corpus_root, cfg.child("split"), fps, out + "/cache", kFeatureKinds);
    spdlog::info("{} subjects: {}", subjects.size(), [&] {
      std::string s;
      for (const auto& x : subjects) s += (s.empty() ? "" : ", ") + x.name;
      return s;
    }());

    // Stage analysis: local CCA of each feature with head motion (fig. 3.5), chance level
    // between subjects (table 3.4). Symmetric KL (table 3.2) is computed by the report, once
    // the embeddings exist.
    json analysis = runner.run("analysis", mr::stage_key({"analysis", data_key, ev.dump()}), [&] {
      json j;
      for (auto& s : subjects) {
        for (const auto& kind : kFeatureKinds) {
          std::vector<mr::Sequence> all;
          for (const auto& part : kParts)
            for (const auto& q : s.parts[part][kind]) all.push_back(q);
          j["feature_cca"][s.name][kind] = mr::feature_cca(all, cw, ch);
        }
      }
      // Chance: ground truth of subject s against the motion of the next subject (unsynchronised).
      for (size_t i = 0; i < subjects.size(); ++i) {
        const auto& a = subjects[i].parts["test"]["wave"].front().y;
        const auto& b = subjects[(i + 1) % subjects.size()].parts["test"]["wave"].back().y;
        const int64_t n = std::min(a.size(0), b.size(0));
        motion::eval::LocalCcaOptions o;
        o.window = cw;
        o.hop = ch;
        o.reg = 1e-6;
        j["chance"][subjects[i].name] =
            subjects.size() > 1 ? motion::eval::local_cca(a.slice(0, 0, n).to(torch::kFloat64),
                                                          b.slice(0, 0, n).to(torch::kFloat64), o)
                                      .score
                                : std::nan("");
      }
      return j;
    });

    // Stage embedding: CCCAE at each width (alpha = 1) and the AE (alpha = 0) per subject
    // (table 3.1); the width-`width` CCCAE and AE features feed the regressors.
    std::map<std::string, json> embedding;
    for (auto& s : subjects) {
      embedding[s.name] = runner.run("embedding." + s.name,
                                     mr::stage_key({"embedding", data_key, cc.dump(), s.name}), [&] {
        std::vector<mr::EmbeddingSpec> specs;
        for (auto w : widths) specs.push_back({"cccae" + std::to_string(w), w, 1.0});
        specs.push_back({"ae" + std::to_string(width), width, 0.0});
        return mr::train_embeddings(s, specs, cc, runner, cw, ch);
      });
    }
    // Embedded features back into the subjects (standardised on training frames).
    for (auto& s : subjects) {
      mr::attach_embedding(s, "ae" + std::to_string(width), "wav_ae", runner);
      mr::attach_embedding(s, "cccae" + std::to_string(width), "wav_cccae", runner);
    }

    // Stage regression: M on each feature (table 3.3 before post-filtering); predictions of
    // every train and test recording saved in motion units, with the reference motion they
    // are scored against (predictions/<subject>/reference/<part>/), so the tables can be
    // recomputed.
    const std::vector<std::pair<std::string, std::string>> systems = {
        {"M_waveform", "wave"}, {"M_MFCC", "mfcc"}, {"M_AE", "wav_ae"}, {"M_CCCAE", "wav_cccae"}};
    for (auto& s : subjects) {
      runner.run("regression." + s.name,
                 mr::stage_key({"regression", data_key, cc.dump(), rg.dump(), s.name}), [&] {
        json j;
        for (const auto& part : kParts)
          for (const auto& q : s.parts[part]["wave"])
            motion::core::write_npy(runner.path("predictions/" + s.name + "/reference/" + part + "/" + q.id + ".npy"),
                                    s.motion_norm.invert(q.y, torch::kFloat32));
        for (const auto& [sys, kind] : systems) {
          auto model = mr::model_node(rg);
          model.apply_override("feature_dim=" + std::to_string(s.parts["train"][kind].front().x.size(1)));
          model.apply_override("hidden=" + mr::list_text(reg_hidden));
          auto net = mr::train_network(model, rg.child("train"), s.parts["train"][kind],
                                       s.parts["valid"][kind], out + "/models/" + s.name + "/" + sys,
                                       s.name + "/" + sys);
          for (const auto& part : {"train", "test"})
            for (const auto& q : s.parts[part][kind]) {
              auto pred = s.motion_norm.invert(mr::run_frames(*net, q.x), torch::kFloat32);
              motion::core::write_npy(runner.path("predictions/" + s.name + "/" + sys + "/" + q.id + ".npy"), pred);
            }
          j[sys] = "done";
        }
        return j;
      });
    }

    // Stage postfilter: the learned post-filter (trained on clean ground truth) and the
    // classical filters, applied to every system's predictions; all metrics (tables 3.3, 3.5).
    std::map<std::string, json> results;
    for (auto& s : subjects) {
      results[s.name] = runner.run("postfilter." + s.name,
                                   mr::stage_key({"postfilter", data_key, cc.dump(), rg.dump(), pf.dump(), ev.dump(), s.name}), [&] {
        auto model = mr::model_node(pf);
        auto net = mr::train_network(model, pf.child("train"), s.parts["train"]["wave"],
                                     s.parts["valid"]["wave"], out + "/models/" + s.name + "/postfilter",
                                     s.name + "/postfilter");
        std::vector<std::pair<std::string, std::shared_ptr<motion::nn::MotionFilter>>> filters;
        filters.push_back({"none", nullptr});
        filters.push_back({"postfilter", std::make_shared<motion::nn::AutoencoderFilter>(
                                             std::dynamic_pointer_cast<motion::nn::PostFilterAeImpl>(net))});
        filters.push_back({"moving_average", motion::nn::moving_average_filter(pf.required<int64_t>("moving_average"))});
        filters.push_back({"gaussian", motion::nn::gaussian_filter(pf.required<double>("gaussian_sigma"))});
        filters.push_back({"savitzky_golay", motion::nn::savitzky_golay_filter(pf.required<int64_t>("savgol_window"), 3)});
        json j;
        motion::eval::EvalOptions eo;
        eo.fps = fps;
        eo.local_cca.window = cw;
        eo.local_cca.hop = ch;
        for (const auto& [sys, kind] : systems) {
          for (const auto& part : {"train", "test"}) {
            std::map<std::string, std::vector<motion::eval::Evaluation>> per_filter;
            for (const auto& q : s.parts[part]["wave"]) {
              const auto ref = s.motion_norm.invert(q.y, torch::kFloat32);
              const auto pred = motion::core::read_npy(runner.path("predictions/" + s.name + "/" + sys + "/" + q.id + ".npy"));
              for (const auto& [fname, filter] : filters) {
                torch::Tensor out_pred = pred;
                if (filter) {
                  torch::NoGradGuard ng;
                  // Filters work on standardised motion, like the post-filter's training data.
                  out_pred = s.motion_norm.invert(filter->apply(s.motion_norm.apply(pred, torch::kFloat32)), torch::kFloat32);
                }
                if (fname == "postfilter" && std::string(part) == "test")
                  motion::core::write_npy(runner.path("predictions/" + s.name + "/" + sys + "/postfiltered/" + q.id + ".npy"), out_pred);
                per_filter[fname].push_back(
                    motion::eval::evaluate(ref, out_pred, {"rx", "ry", "rz"}, q.speaking, eo));
              }
            }
            for (const auto& [fname, v] : per_filter) j[sys][fname][part] = mr::aggregate(v);
          }
        }
        return j;
      });
    }

    // Stage report: tables in the thesis's layouts (tables 3.1–3.5) and figures.
    runner.run("report", mr::stage_key({"report", cfg_key}), [&] {
      namespace ev_ = motion::eval;
      ev_::Report rep("Chapter 3: head motion from the speech waveform");
      rep.add_text("Corpus: `" + corpus_root + "` (" + spec.layout + "), " +
                   std::to_string(subjects.size()) + " subjects; systems trained on speaking frames, "
                   "evaluated on all frames of the held-out recordings.");
      auto opt = [](const json& j) -> std::optional<double> {
        if (j.is_number() && !std::isnan(j.get<double>())) return j.get<double>();
        return std::nullopt;
      };
      for (const auto& s : subjects) {
        std::vector<ev_::WidthRow> rows;
        for (auto w : widths) {
          const auto& t = embedding[s.name]["table"]["cccae" + std::to_string(w)];
          rows.push_back({w, {opt(t["train"]["nmse"]), opt(t["valid"]["nmse"]), opt(t["test"]["nmse"])},
                          {opt(t["train"]["cca"]), opt(t["valid"]["cca"]), opt(t["test"]["cca"])}});
        }
        rep.add_table("table_3_1_" + s.name, ev_::thesis_table_3_1(rows,
            "Table 3.1 (subject " + s.name + "): CCCAE bottleneck width, reconstruction NMSE and local CCA of the bottleneck with head motion"));
        const auto& t = embedding[s.name]["table"]["ae" + std::to_string(width)];
        rep.add_table("table_3_1_ae_" + s.name, ev_::thesis_table_3_1(
            {{width, {opt(t["train"]["nmse"]), opt(t["valid"]["nmse"]), opt(t["test"]["nmse"])},
              {opt(t["train"]["cca"]), opt(t["valid"]["cca"]), opt(t["test"]["cca"])}}},
            "Table 3.1, plain AE (alpha = 0) at width " + std::to_string(width) + " (subject " + s.name + ")"));
      }
      // Table 3.2: symmetric KL between subjects per feature (embeddings pooled the same way).
      std::vector<ev_::NamedValue> kl;
      const std::vector<std::pair<std::string, std::string>> kl_rows = {
          {"F0+Energy", "prosody"}, {"FBank", "fbank"}, {"MFCC", "mfcc"}, {"Waveform", "wave"},
          {"Wav_AE", "wav_ae"}, {"Wav_CCCAE", "wav_cccae"}};
      for (const auto& [label, kind] : kl_rows) {
        std::vector<torch::Tensor> sets_;
        for (auto& s : subjects) sets_.push_back(mr::concat_x(s.parts["train"][kind]));
        kl.push_back({label, subjects.size() > 1 ? ev_::mean_symmetric_kl(sets_) : std::nan("")});
      }
      rep.add_table("table_3_2", ev_::thesis_table_3_2(kl, "Table 3.2: symmetric KL divergence between subjects per feature"));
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
            const auto x = mr::concat_x(subjects[i].parts["train"][kind]);
            const int64_t n = std::min<int64_t>(tsne_points, x.size(0));
            const auto rows = torch::linspace(0, static_cast<double>(x.size(0) - 1), n, torch::kFloat64)
                                  .round().to(torch::kLong);
            xs.push_back(x.index_select(0, rows).to(torch::kFloat64));
            labels.insert(labels.end(), static_cast<size_t>(n), static_cast<int64_t>(i));
          }
          auto o = tsne_opt;
          o.max_points = static_cast<int64_t>(labels.size());
          const auto t = ev_::tsne(torch::cat(xs), o);
          const std::string fig = "tsne_" + kind;
          rep.add_figure(fig, ev_::tsne_figure(t.embedding, labels, names, "t-SNE of " + label + " frames by subject"),
                         "t-SNE of " + label + " training frames, coloured by subject (table 3.2's picture)");
          tsne_json[kind] = {{"points", labels.size()}, {"kl", t.kl}};
        }
      }
      std::vector<ev_::NamedValue> chance;
      for (const auto& s : subjects) chance.push_back({s.name, analysis["chance"][s.name].is_number() ? analysis["chance"][s.name].get<double>() : std::nan("")});
      rep.add_table("table_3_4", ev_::thesis_table_3_4(chance, "Table 3.4: local CCA of unsynchronised head motion (chance level)"));
      std::vector<ev_::TwvRow> twv_rows;
      for (const auto& s : subjects) {
        std::vector<ev_::SystemRow> raw, post;
        for (const auto& [sys, kind] : systems) {
          const auto& r = results[s.name][sys];
          raw.push_back({sys, {opt(r["none"]["train"]["nmse"]), std::nullopt, opt(r["none"]["test"]["nmse"])},
                         {opt(r["none"]["train"]["local_cca"]), std::nullopt, opt(r["none"]["test"]["local_cca"])}});
          post.push_back({sys, {opt(r["postfilter"]["train"]["nmse"]), std::nullopt, opt(r["postfilter"]["test"]["nmse"])},
                          {opt(r["postfilter"]["train"]["local_cca"]), std::nullopt, opt(r["postfilter"]["test"]["local_cca"])}});
          const auto& tw = r["postfilter"]["test"]["twv"];
          twv_rows.push_back({s.name, sys, tw["p_miss"].get<double>(), tw["p_fa"].get<double>(), tw["twv"].get<double>()});
        }
        rep.add_table("table_3_3_" + s.name, ev_::thesis_table_3_3(raw, "Table 3.3 (subject " + s.name + "): NMSE and local CCA, regressor output"));
        rep.add_table("table_3_3_postfilter_" + s.name, ev_::thesis_table_3_3(post, "Table 3.3 (subject " + s.name + "), after the learned post-filter"));
        // Post-filter against the classical filters, test set.
        ev_::MarkdownTable ft;
        ft.caption = "Post-filters compared (subject " + s.name + ", test): NMSE / local CCA / TWV / mean jerk (ground truth " +
                     ev_::format_value(opt(results[s.name]["M_CCCAE"]["none"]["test"]["jerk_ref"])) + ")";
        ft.header = {"System", "Filter", "NMSE", "Local CCA", "TWV", "Mean jerk"};
        for (const auto& [sys, kind] : systems)
          for (const std::string f : {"none", "postfilter", "moving_average", "gaussian", "savitzky_golay"}) {
            const auto& m = results[s.name][sys][f]["test"];
            ft.rows.push_back({sys, f, ev_::format_value(opt(m["nmse"])), ev_::format_value(opt(m["local_cca"])),
                               ev_::format_value(opt(m["twv"]["twv"])), ev_::format_value(opt(m["jerk_pred"]))});
          }
        rep.add_table("postfilters_" + s.name, ft);
      }
      rep.add_table("table_3_5", ev_::thesis_table_3_5(twv_rows, "Table 3.5: peak detection on the test set after the post-filter"));
      // Fig. 3.5: local CCA of each feature with head motion, per subject.
      std::vector<std::pair<std::string, std::vector<double>>> series;
      for (const auto& s : subjects) {
        std::vector<double> v;
        for (const auto& kind : kFeatureKinds) v.push_back(analysis["feature_cca"][s.name][kind].get<double>());
        series.push_back({s.name, v});
      }
      rep.add_figure("fig_3_5_feature_cca", ev_::bar_figure("Local CCA of each feature with head motion", "local CCA",
                                                             kFeatureKinds, series),
                     "Fig. 3.5: local CCA of each feature with head motion");
      // Figs. 3.7-3.9: per-subject test NMSE and local CCA of each system (post-filtered).
      std::vector<std::string> names;
      for (const auto& s : subjects) names.push_back(s.name);
      for (const std::string metric : {"nmse", "local_cca"}) {
        std::vector<std::pair<std::string, std::vector<double>>> bars;
        for (const auto& [sys, kind] : systems) {
          std::vector<double> v;
          for (const auto& s : subjects) v.push_back(results[s.name][sys]["postfilter"]["test"][metric].get<double>());
          bars.push_back({sys, v});
        }
        rep.add_figure("subjects_" + metric, ev_::bar_figure("Test " + metric + " per subject", metric, names, bars),
                       "Per-subject test " + metric + " of each system (post-filtered)");
      }
      // Trajectories, peaks and kinematic histograms of one held-out recording.
      {
        auto& s = subjects.front();
        const auto& q = s.parts["test"]["wave"].front();
        const auto ref = s.motion_norm.invert(q.y, torch::kFloat32);
        const auto pred = motion::core::read_npy(runner.path("predictions/" + s.name + "/M_CCCAE/postfiltered/" + q.id + ".npy"));
        motion::eval::EvalOptions eo;
        eo.fps = fps;
        eo.local_cca.window = cw;
        eo.local_cca.hop = ch;
        const auto e = ev_::evaluate(ref, pred, {"rx", "ry", "rz"}, q.speaking, eo);
        rep.add_text("Held-out recording " + q.id + " of subject " + s.name + ", M_CCCAE with the post-filter:");
        ev_::add_evaluation(rep, e, ref, pred, q.speaking, {"rx", "ry", "rz"}, "example_");
      }
      rep.results() = {{"analysis", analysis}, {"embedding", embedding}, {"results", results}, {"tsne", tsne_json}};
      rep.write(out);
      return json{{"markdown", out + "/results.md"}, {"json", out + "/results.json"}};
    });

    // Stage export: the M_CCCAE pipeline of the first subject as one TorchScript file, and
    // held-out audio synthesised by it.
    json exported = runner.run("export", mr::stage_key({"export", cfg_key}), [&] {
      const auto& s = subjects.front();
      const std::string dir = out + "/models/" + s.name;
      const std::string pt = out + "/model/m_cccae_" + s.name + ".pt";
      fs::create_directories(out + "/model");
      mr::ExportInputs in;
      in.cccae_dir = dir + "/cccae" + std::to_string(width);
      in.regressor_dir = dir + "/M_CCCAE";
      in.postfilter_dir = dir + "/postfilter";
      in.cccae_model = mr::model_node(cc);
      in.cccae_model.apply_override("bottleneck=" + std::to_string(width));
      in.cccae_model.apply_override("input_dim=" + std::to_string(s.parts.at("train").at("wave").front().x.size(1)));
      in.regressor_model = mr::model_node(rg);
      in.regressor_model.apply_override("feature_dim=" + std::to_string(width));
      in.regressor_model.apply_override("hidden=" + mr::list_text(reg_hidden));
      in.postfilter_model = mr::model_node(pf);
      in.wave_norm = s.feature_norm.at("wave");
      in.embedding_norm = s.feature_norm.at("wav_cccae");
      in.motion_norm = s.motion_norm;
      in.fps = fps;
      auto info = mr::export_head_pipeline(in, pt);
      // Synthesis of the first held-out recording with the exported file.
      const std::string id = s.test_audio.front();
      const std::string wav = mr::recording_audio(spec, corpus_root, s.name, id);
      const std::string motion_out = out + "/synth/" + id + ".csv";
      fs::create_directories(out + "/synth");
      auto synth = mr::synthesise_file(pt, wav, motion_out);
      info["synth"] = synth;
      return info;
    });

    std::cout << motion::core::read_file(out + "/results.md") << "\n";
    std::cout << "report:  " << out << "/results.md (and results.json, figures/)\n";
    std::cout << "model:   " << exported["model"].get<std::string>() << "\n";
    std::cout << "motion:  " << exported["synth"]["motion"].get<std::string>() << "\n";
    return 0;
  } catch (...) {
    return motion::core::report_current_exception();
  }
}
