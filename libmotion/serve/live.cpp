#include "libmotion/serve/live.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/eval/viewer.h"
#include "libmotion/export/skeleton.h"

namespace motion::eval::viewer_assets {
// Generated at build time by cmake/EmbedText.cmake (libmotion/CMakeLists.txt).
extern const char* const live_js;
}  // namespace motion::eval::viewer_assets

namespace motion::serve {

nlohmann::json model_description(const ModelEntry& entry) {
  const exporting::Model& m = *entry.model;
  nlohmann::json j = {{"model", entry.name},
                      {"sample_rate", m.sample_rate()},
                      {"fps", m.fps()},
                      {"channels", m.channels()},
                      {"representation", m.representation()},
                      {"latency_s", m.meta().at("latency_s")},
                      {"skeleton", nullptr}};
  if (m.has_skeleton()) {
    eval::ViewerPage page;
    page.title = entry.name;
    page.tracks.push_back(eval::body_track(entry.name, exporting::model_skeleton(m)));
    j["skeleton"] = {{"bvh", m.skeleton_bvh()}, {"viewer", nlohmann::json::parse(eval::viewer_data_json(page))}};
  }
  return j;
}

std::string live_page_html() {
  // The page starts with one still frame; live.js loads the model's track once the server's
  // ready message gives its frame rate.
  eval::ViewerPage page;
  page.title = "libmotion live";
  page.tracks.push_back(eval::head_track("live", torch::zeros({1, 3}), 100));
  std::string html = eval::viewer_html(page);
  std::string script = eval::viewer_assets::live_js;
  // Inside <script>, "</" would end the element early.
  for (size_t p = script.find("</"); p != std::string::npos; p = script.find("</", p + 3)) script.replace(p, 2, "<\\/");
  const size_t body = html.rfind("</body>");
  if (body == std::string::npos) throw Error("serve: the viewer page has no </body>");
  html.insert(body, "<script>" + script + "</script>\n");
  return html;
}

}  // namespace motion::serve
