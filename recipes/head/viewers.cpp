#include "recipes/head/viewers.h"

#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"

namespace motion::recipes {

void add_head_viewers(eval::Report& rep, const HeadViewers& v, const data::PreparedData& s) {
  const auto scan = data::scan_corpus(v.layout, v.corpus_root);
  for (const auto& q : s.parts.at("test").at("wave")) {
    const data::RecordingFiles* files = nullptr;
    for (const auto& f : scan.recordings)
      if (f.subject == s.name && f.id == q.id) files = &f;
    if (!files) throw IoError(v.corpus_root, "no recording " + q.id + " of subject " + s.name);
    eval::ViewerPage page;
    page.title = v.title + ", subject " + s.name + ", held-out " + q.id +
                 (q.begin ? " from frame " + std::to_string(q.begin) : "");
    page.tracks.push_back(eval::head_track("reference", v.reference(q), v.fps));
    for (const auto& sys : v.systems) page.tracks.push_back(eval::head_track(sys, v.prediction(sys, q), v.fps));
    page.audio = files->audio;
    page.audio_channel =
        static_cast<int>(data::target_channel(*files, audio::read_audio(files->audio), v.layout, data::LoadConfig{}));
    page.audio_begin = static_cast<double>(q.begin) / v.fps;
    page.audio_end = static_cast<double>(q.begin + q.y.size(0)) / v.fps;
    page.speaking = eval::mask_turns(q.speaking, v.fps);
    const std::string suffix = q.begin ? "_from" + std::to_string(q.begin) : "";
    rep.add_viewer(eval::safe_name(v.prefix + s.name + "_" + q.id + suffix), std::move(page),
                   v.label + s.name + " / " + q.id + (q.begin ? " from frame " + std::to_string(q.begin) : ""));
  }
}

}  // namespace motion::recipes
