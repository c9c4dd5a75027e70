// `motion view`: a self-contained HTML page playing motion with its speech (docs/viewer.md).
#include <filesystem>
#include <memory>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/data/annotations.h"
#include "libmotion/eval/viewer.h"

namespace {

struct Opts {
  std::string motion, ref, audio, speaking, out, title, motion_name = "prediction", ref_name = "reference";
  double fps = 0;
  int channel = -1;
  bool overlay = false;
};

int run(const Opts& o) {
  namespace ev = motion::eval;
  if (std::filesystem::is_directory(o.out)) throw motion::UsageError("--out " + o.out + " is a folder, not a file");
  ev::ViewerPage page;
  page.title = o.title.empty() ? std::filesystem::path(o.motion).filename().string() : o.title;
  if (!o.ref.empty()) page.tracks.push_back(ev::load_viewer_track(o.ref, o.ref_name, o.fps));
  page.tracks.push_back(ev::load_viewer_track(o.motion, o.motion_name, o.fps));
  page.audio = o.audio;
  page.audio_channel = o.channel;
  if (!o.speaking.empty()) page.speaking = motion::data::read_turns_csv(o.speaking);
  page.overlay = o.overlay;
  ev::write_viewer(o.out, page);
  nlohmann::json report;
  report["out"] = o.out;
  report["tracks"] = nlohmann::json::array();
  for (const auto& t : page.tracks)
    report["tracks"].push_back({{"name", t.name}, {"frames", t.frames()}, {"fps", t.fps()},
                                {"kind", t.kind == ev::ViewerTrack::Kind::kHead ? "head" : "body"}});
  report["audio"] = o.audio;
  report["speaking_turns"] = page.speaking.size();
  report["bytes"] = std::filesystem::file_size(o.out);
  motion::app::print_json(report);
  return 0;
}

motion::app::Registrar reg(
    "view", "Write a self-contained HTML page that plays motion (and a reference) with its audio",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Opts>();
      sub.add_option("--motion", o->motion, "Motion: .bvh (body), .csv time,rx,ry,rz or .npy [T, 3] (head)")->required();
      sub.add_option("--ref", o->ref, "Reference motion shown beside it (same kinds of file)");
      sub.add_option("--audio", o->audio, "Speech to embed and play (WAV, FLAC, OGG)");
      sub.add_option("--channel", o->channel, "Audio channel to embed (default: mix-down of all)");
      sub.add_option("--speaking", o->speaking, "Speaking turns CSV (start,end,speaker) for the timeline");
      sub.add_option("--fps", o->fps, "Frame rate of .npy motion (checked against the others)");
      sub.add_option("--title", o->title, "Page title (default: the motion file's name)");
      sub.add_option("--name", o->motion_name, "Label of --motion (default: prediction)");
      sub.add_option("--ref-name", o->ref_name, "Label of --ref (default: reference)");
      sub.add_flag("--overlay", o->overlay, "Open with the tracks drawn over each other (default: side by side)");
      sub.add_option("--out", o->out, "Output .html")->required();
      return [o] { return run(*o); };
    });

}  // namespace
