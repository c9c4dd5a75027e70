#pragma once
// The corpus of a recipe: an existing corpus root, or the embedded synthetic default generated
// into the run folder (the recipes then prepare it with libmotion/data/prepare.h).
#include <string>
#include <vector>

#include "libmotion/core/config.h"

namespace motion::recipes {

struct CorpusSpec {
  std::string layout = "uoe";  // uoe | iemocap | trinity
  std::string root;            // empty: generate the synthetic corpus into RUN/corpus
  int64_t subjects = 2, recordings = 4;
  double minutes = 1.0;
  uint64_t seed = 1;
  static CorpusSpec from_config(const core::ConfigNode& node);  // keys: layout, root, synthetic
  std::string key() const;  // what identifies the corpus (for stage keys)
};

// Generates the synthetic corpus when spec.root is empty; returns the corpus root.
std::string prepare_corpus(const CorpusSpec& spec, const std::string& run_dir);

}  // namespace motion::recipes
