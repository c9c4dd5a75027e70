#pragma once
// Viewer pages of the head-motion recipes' reports (thesis ch. 3 and 4; docs/viewer.md): per
// held-out segment, the reference beside each system's prediction, with the target speaker's
// speech of the segment and the frames where the target speaks on the timeline.
#include <torch/types.h>

#include <functional>
#include <string>
#include <vector>

#include "libmotion/data/corpus.h"
#include "libmotion/data/prepare.h"
#include "libmotion/eval/report.h"

namespace motion::recipes {

struct HeadViewers {
  std::string title;   // page titles: title + ", subject S, held-out ID"
  std::string prefix;  // page names: prefix + subject + "_" + id (+ "_from" + first frame)
  std::string label;   // link captions: label + subject + " / " + id (+ " from frame " + first)
  data::Layout layout = data::Layout::kUoe;
  std::string corpus_root;
  double fps = 100;
  std::vector<std::string> systems;
  // Motion in radians [T, 3] of the segment: the reference, and system `name`'s prediction.
  std::function<torch::Tensor(const data::Sequence&)> reference;
  std::function<torch::Tensor(const std::string& name, const data::Sequence&)> prediction;
};

// Adds a viewer (eval::Report::add_viewer) per "test" segment of subject `s`. The audio is the
// recording's (data::scan_corpus), its target speaker's channel (data::target_channel), cut to
// the segment. IoError naming the corpus when a segment's recording is not found there.
void add_head_viewers(eval::Report& rep, const HeadViewers& v, const data::PreparedData& s);

}  // namespace motion::recipes
