// `motion fgd --ref REF --pred PRED [--model RUN | --features] [--chunk L] [--hop H]
//  [--save-features DIR]`: Fréchet Gesture Distance and diversity (docs/metrics.md) of two motion
// streams — on raw chunks of L frames, or in the learned space of a trained chunk autoencoder
// (--model) — or of two feature tables given directly (--features: one item per row). JSON out.
#include <torch/torch.h>

#include <filesystem>
#include <optional>
#include <utility>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/fgd.h"
#include "libmotion/eval/streams.h"
#include "libmotion/train/chunk_encoder_run.h"

namespace {

struct Options {
  std::string ref, pred, model, save;
  bool features = false;
  int64_t chunk = 30, hop = 0;
};

motion::app::Registrar reg(
    "fgd", "Fréchet Gesture Distance and diversity of two motion streams or feature tables, as JSON",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Options>();
      sub.add_option("--ref", o->ref, "Reference: motion (.csv, .npy, .bvh) or, with --features, a feature table")->required();
      sub.add_option("--pred", o->pred, "Prediction, same layout")->required();
      sub.add_option("--model", o->model, "Learned feature space: a `motion train` run of models/fgd_ae.yaml");
      sub.add_flag("--features", o->features, "The inputs are feature tables (rows = items), used as they are");
      sub.add_option("--chunk", o->chunk, "Frames per raw chunk (GENEA: 30, 60, 90; with --model its window)");
      sub.add_option("--hop", o->hop, "Frames between chunks (default: half a chunk)");
      sub.add_option("--save-features", o->save, "Folder for ref_features.npy and pred_features.npy");
      return [o] {
        if (o->features && !o->model.empty()) throw motion::UsageError("--features and --model exclude each other");
        if (o->chunk < 1) throw motion::UsageError("--chunk must be >= 1");
        if (o->hop < 0) throw motion::UsageError("--hop must be >= 0");
        nlohmann::json j;
        torch::Tensor fr, fp;
        if (o->features) {
          fr = motion::core::read_table(o->ref).data;
          fp = motion::core::read_table(o->pred).data;
          if (fr.size(1) != fp.size(1))
            throw motion::ShapeError(o->ref + " has " + std::to_string(fr.size(1)) + " columns, " + o->pred + " " +
                                     std::to_string(fp.size(1)));
          j["space"] = "features";
        } else {
          const auto ref = motion::eval::read_motion_stream(o->ref), pred = motion::eval::read_motion_stream(o->pred);
          if (ref.data.size(1) != pred.data.size(1))
            throw motion::ShapeError(o->ref + " has " + std::to_string(ref.data.size(1)) + " columns, " + o->pred +
                                     " " + std::to_string(pred.data.size(1)));
          int64_t chunk = o->chunk;
          std::optional<motion::eval::FgdExtractor> fx;
          if (!o->model.empty()) {
            auto run = motion::train::load_chunk_encoder(o->model);
            fx.emplace(std::move(run.encoder), std::move(run.motion_norm));
            chunk = fx->chunk_length();
          }
          const int64_t hop = o->hop > 0 ? o->hop : std::max<int64_t>(1, chunk / 2);
          fr = fx ? fx->features(ref.data, hop) : motion::eval::motion_chunks(ref.data, chunk, hop);
          fp = fx ? fx->features(pred.data, hop) : motion::eval::motion_chunks(pred.data, chunk, hop);
          for (const auto& [f, path] : {std::pair{fr, o->ref}, std::pair{fp, o->pred}})
            if (f.size(0) < 2)
              throw motion::ShapeError(path + ": " + std::to_string(f.size(0)) + " chunk(s) of " + std::to_string(chunk) +
                                       " frames at hop " + std::to_string(hop) + "; FGD needs at least 2");
          j["space"] = fx ? "learned" : "raw";
          j["chunk_frames"] = chunk;
          j["hop"] = hop;
        }
        const auto r = motion::eval::compare_features(fr, fp);
        if (!o->save.empty()) {
          std::filesystem::create_directories(o->save);
          motion::core::write_npy(o->save + "/ref_features.npy", fr.to(torch::kFloat64));
          motion::core::write_npy(o->save + "/pred_features.npy", fp.to(torch::kFloat64));
        }
        j["fgd"] = r.fgd;
        j["ref_items"] = r.ref_chunks;
        j["pred_items"] = r.pred_chunks;
        j["feature_dims"] = r.feature_dims;
        j["diversity_ref"] = r.diversity_ref;
        j["diversity_pred"] = r.diversity_pred;
        motion::app::print_json(j);
        return 0;
      };
    });

}  // namespace
