#pragma once
// The live page of `motion serve` (docs/serve.md, "Live page"): the viewer page of docs/viewer.md
// (eval::viewer_html) with the live script libmotion/eval/viewer/live.js, which streams the
// browser's microphone to /stream and appends the frames it receives to the page's head track,
// or, for a body model, poses the skeleton GET /model hands it.
#include <string>

#include <nlohmann/json.hpp>

#include "libmotion/serve/session.h"

namespace motion::serve {

// What GET /model?name=NAME returns (docs/serve.md, "HTTP endpoints"): {"model", "sample_rate",
// "fps", "channels", "representation", "latency_s" (the model's), "skeleton"}; skeleton is null
// unless the file records one (exporting::Model::skeleton), else {"bvh": its BVH text,
// "viewer": the skeleton as eval::viewer_data_json writes a body track, one frame (the pose of
// the joints the model does not drive)} — what the live page builds the body from.
nlohmann::json model_description(const ModelEntry& entry);

// The whole page, self-contained (three.js and the scripts embedded): what GET /live returns.
std::string live_page_html();

}  // namespace motion::serve
