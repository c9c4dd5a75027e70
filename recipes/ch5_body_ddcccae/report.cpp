#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/nn/postfilter.h"
#include "recipes/ch5_body_ddcccae/ch5.h"

namespace motion::recipes::ch5 {

json write_report(const Context& c, BodyData& data, const ReportInputs& in, const StageRunner& runner) {
  // Mutable copies: a missing entry reads as null (NaN in the tables), never as an error.
  json stacking = in.stacking, dcccae = in.dcccae, ddcccae = in.ddcccae, results = in.results;
  const auto eo = c.eval_options(data.representation);
  eval::Report r("Chapter 5: upper-body gesture from the speech waveform (double DCCCAE)");
  const int64_t block = dd_block_frames(c, data);
  const std::string fit = c.cca.fit == eval::CcaFit::kTrainingSet   ? "the training frames"
                          : c.cca.fit == eval::CcaFit::kEvaluatedSet ? "the frames of each evaluated set (eq. 3.7)"
                                                                     : "each sequence";
  r.add_text("Corpus: `" + in.corpus_root + "` (trinity), " + std::to_string(data.parts.at("train")["wave"].size()) +
             " training and " + std::to_string(data.parts.at("valid")["wave"].size()) +
             " validation segments; motion: " + std::to_string(data.joints()) + " upper-body joints as " +
             data.representation + " (" + std::to_string(data.motion_dims()) + " modelled columns) at " + eval::format_value(c.fps, 0) + " fps. Table 5.2's local CCA: linear CCA fitted on " + fit +
             " (analysis.cca_fit: " + eval::to_string(c.cca.fit) + "), windows of " + std::to_string(c.cca.local.window) +
             " frames, hop " + std::to_string(c.cca.local.hop) + "; each chance column is the same CCA on time-shuffled "
             "pairs of the same sizes (" + std::to_string(c.chance.repeats) + " shuffles). Protocol (docs/fidelity.md): "
             "double DCCCAE blocks of " + std::to_string(block) + " motion frames; M_MFCC and M_DCCCAE map " +
             std::to_string(2 * c.mfcc_context + 1) + " input frames to " + std::to_string(2 * c.output_context + 1) +
             " motion frames (regressor.output_context); reconstruction errors summed (eqs. 3.1, 5.6) unless a "
             "model sets reconstruction: mean; MFCC at the sample rate data.features.mfcc gives.");
  for (const std::string part : {"valid", "train"}) {
    std::vector<eval::StackedRow> rows;
    for (const auto& [label, kind] : std::vector<std::pair<std::string, std::string>>{{"Waveform", "wave"}, {"MFCC", "mfcc"}}) {
      eval::StackedRow row{label, {}, {}};
      for (auto w : c.stack_widths) {
        if (auto v = opt(stacking[kind][std::to_string(w)][part])) row.by_width[w] = *v;
        if (auto v = opt(stacking[kind][std::to_string(w)][part + "_chance"])) row.chance_by_width[w] = *v;
      }
      rows.push_back(row);
    }
    eval::StackedRow drow{"DCCCAE", {}, {}};
    for (auto w : c.dc_widths) {
      if (auto v = opt(dcccae[std::to_string(w)][part])) drow.by_width[w] = *v;
      if (auto v = opt(dcccae[std::to_string(w)][part + "_chance"])) drow.chance_by_width[w] = *v;
    }
    rows.push_back(drow);
    for (const auto& [name, beta] : dd_variants(c)) {
      eval::StackedRow row{name, {}, {}};
      const int64_t w = ddcccae[name]["width"].get<int64_t>();
      if (auto v = opt(ddcccae[name][part])) row.by_width[w] = *v;
      if (auto v = opt(ddcccae[name][part + "_chance"])) row.chance_by_width[w] = *v;
      rows.push_back(row);
    }
    r.add_table("table_5_2_" + part, eval::thesis_table_5_2(rows, c.stack_widths,
        "Table 5.2 (" + part + "): local CCA of stacked features with body motion, by stacking width"));
    if (part == "valid") {
      std::vector<std::pair<std::string, std::vector<double>>> series;
      std::vector<std::string> cats;
      for (auto w : c.stack_widths) cats.push_back("width " + std::to_string(w));
      for (const auto& row : rows) {
        std::vector<double> v;
        for (auto w : c.stack_widths) v.push_back(row.by_width.count(w) ? row.by_width.at(w) : std::nan(""));
        series.push_back({row.feature, v});
      }
      r.add_figure("fig_table_5_2", eval::bar_figure("Local CCA of stacked features with body motion (valid)",
                                                    "local CCA", cats, series),
                   "Table 5.2 as bars (validation)");
    }
  }
  for (const std::string f : {"none", "postfilter"}) {
    std::vector<eval::SystemRow> rows;
    for (const auto& sys : systems()) {
      const auto& m = results[sys][f];
      // Rows labelled by what they map: input frames "to" motion frames.
      const int64_t out_frames = sys.rfind("M_D-DCCCAE", 0) == 0 ? block : 2 * c.output_context + 1;
      const std::string label =
          sys + " (" + std::to_string(2 * c.mfcc_context + 1) + "to" + std::to_string(out_frames) + ")";
      rows.push_back({label, {opt(m["train"]["mse"]), opt(m["valid"]["mse"]), std::nullopt},
                      {opt(m["train"]["local_cca"]), opt(m["valid"]["local_cca"]), std::nullopt}});
    }
    r.add_table(f == "none" ? "table_5_3" : "table_5_3_postfilter",
                eval::thesis_table_5_3(rows, f == "none" ? "Table 5.3: MSE (standardised motion) and local CCA of the regressors"
                                                       : "Table 5.3, after the body post-filter"));
  }
  {
    eval::MarkdownTable kt;
    kt.caption = "Kinematics (validation, GENEA-style): mean speed, acceleration and jerk over joints "
                 "(units/s, /s², /s³), Hellinger distances of their histograms to the ground truth, NMSE" +
                 std::string(eo.positions ? ", mean absolute position error" : "") +
                 "; FGD in the learned space of a chunk autoencoder and on raw chunks (standardised modelled "
                 "motion, " + std::to_string(fgd_chunk_length(c)) + "-frame chunks), diversity (mean pairwise "
                 "distance of the learned features), beat alignment of speech onsets and kinematic beats (σ = " +
                 eval::format_value(eo.beat.sigma) + " s); docs/metrics.md";
    kt.header = {"System", "Filter", "Speed", "Accel.", "Jerk", "H speed", "H accel.", "H jerk", "NMSE", "MAE",
                 "FGD", "FGD raw", "Diversity", "Beat align."};
    const auto& g = results[systems().front()]["none"]["valid"];
    kt.rows.push_back({"Ground truth", "–", eval::format_value(opt(g["speed_ref"])), eval::format_value(opt(g["acceleration_ref"])),
                       eval::format_value(opt(g["jerk_ref"])), "0", "0", "0", "0", "0", "0", "0",
                       eval::format_value(opt(g["diversity_ref"])), eval::format_value(opt(g["beat_alignment_ref"]))});
    for (const auto& sys : systems())
      for (const std::string f : {"none", "postfilter"}) {
        const auto& m = results[sys][f]["valid"];
        kt.rows.push_back({sys, f, eval::format_value(opt(m["speed"])), eval::format_value(opt(m["acceleration"])),
                           eval::format_value(opt(m["jerk"])), eval::format_value(opt(m["hellinger_speed"])),
                           eval::format_value(opt(m["hellinger_acceleration"])), eval::format_value(opt(m["hellinger_jerk"])),
                           eval::format_value(opt(m["nmse"])), eval::format_value(opt(m["mae"])),
                           eval::format_value(opt(m["fgd"])), eval::format_value(opt(m["fgd_raw"])),
                           eval::format_value(opt(m["diversity"])), eval::format_value(opt(m["beat_alignment"]))});
      }
    r.add_table("kinematics", kt);
  }
  for (const std::string metric : {"mse", "local_cca"}) {
    std::vector<std::pair<std::string, std::vector<double>>> bars;
    for (const std::string f : {"none", "postfilter"}) {
      std::vector<double> v;
      for (const auto& sys : systems()) v.push_back(results[sys][f]["valid"][metric].get<double>());
      bars.push_back({f == "none" ? "regressor" : "post-filtered", v});
    }
    r.add_figure("table_5_3_" + metric, eval::bar_figure("Validation " + metric, metric, systems(), bars),
                 "Table 5.3 as bars: validation " + metric + " of each system");
  }
  {
    const auto& q = data.parts.at("valid")["wave"].front();
    const auto& ref = data.full_motion["valid"].front();
    auto pf_net = train_postfilter(c, data);
    nn::AutoencoderFilter filter(std::dynamic_pointer_cast<nn::PostFilterAeImpl>(pf_net));
    torch::Tensor pred;
    {
      torch::NoGradGuard ng;
      pred = data.to_full(filter.apply(core::read_npy(prediction_path(runner, "M_D-DCCCAE", "valid", q))));
    }
    const auto e = eval::evaluate(ref, pred, data.all_channels, {}, eo);
    r.add_text("Validation segment " + q.id + ", M_D-DCCCAE with the post-filter:");
    eval::add_evaluation(r, e, ref, pred, {}, data.all_channels, "example");
  }
  // A viewer per synthesised file (docs/viewer.md): a held-out take's motion, at the recipe's
  // frame rate, beside M_D-DCCCAE's synthesis with the speech; audio-only takes alone.
  if (in.synthesis.contains("files")) {
    r.add_text("Viewers (held-out takes: the reference and M_D-DCCCAE with the speech):");
    data::ScanOptions so;
    so.skip_incomplete = true;
    std::map<std::string, std::string> motion_of;  // audio file -> its take's BVH
    for (const auto& f : data::scan_corpus(data::Layout::kTrinity, in.corpus_root, so).recordings)
      motion_of[f.audio] = f.motion;
    for (const auto& f : in.synthesis["files"]) {
      const std::string wav = f["audio"], take = std::filesystem::path(wav).stem().string();
      const auto ref = motion_of.find(wav);
      eval::ViewerPage page;
      page.title = "Chapter 5: " + take;
      if (ref != motion_of.end())
        page.tracks.push_back(eval::body_track("reference", motion::resample(motion::read_bvh(ref->second), c.fps)));
      page.tracks.push_back(eval::body_track("M_D-DCCCAE", motion::read_bvh(f["bvh"].get<std::string>())));
      page.audio = wav;
      r.add_viewer(eval::safe_name(take), std::move(page), take + (ref == motion_of.end() ? " (audio only)" : ""));
    }
  }
  // The protocol choices the tables were computed under (docs/fidelity.md), as stated above.
  const json protocol = {{"cca_fit", eval::to_string(c.cca.fit)}, {"fit_frames", c.cca.fit_frames},
                         {"cca_reg", c.cca.reg}, {"block_frames", block}};
  r.results() = {{"protocol", protocol}, {"stacking", stacking}, {"dcccae", dcccae}, {"ddcccae", ddcccae},
                 {"results", results}};
  r.write(runner.run_dir());
  return json{{"markdown", runner.run_dir() + "/results.md"}, {"json", runner.run_dir() + "/results.json"}};
}

}  // namespace motion::recipes::ch5
