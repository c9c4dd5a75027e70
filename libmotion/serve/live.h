#pragma once
// The live page of `motion serve` (docs/serve.md, "Live page"): the viewer page of docs/viewer.md
// (eval::viewer_html) with the live script libmotion/eval/viewer/live.js, which streams the
// browser's microphone to /stream and appends the frames it receives to the page's head track.
#include <string>

namespace motion::serve {

// The whole page, self-contained (three.js and the scripts embedded): what GET /live returns.
std::string live_page_html();

}  // namespace motion::serve
