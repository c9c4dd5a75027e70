#pragma once
// The browser viewer: one self-contained HTML page that plays motion with its speech from
// file:// without a network (docs/viewer.md). three.js r111 (Debian's libjs-three) and the
// page's script are compiled into the library; the motion, the speaking turns and the audio
// are embedded in the page.
//
// Head tracks are rotation vectors (radians, rx ry rz, as the recipes write them) applied to a
// head with a face looking along +z (x to the head's left from the viewer's side, y up), so
// pitch (about x), yaw (about y) and roll (about z) are each visible. Body tracks are BVH
// skeletons posed by their channels (the BVH conventions of motion/bvh.h), the GENEA upper-body
// joints (motion::genea_upper_body_joints) drawn larger and coloured.
//
// The page's clock is the audio's currentTime when there is audio (so motion stays in step at any
// playback speed), a wall clock otherwise; at time t it shows frame floor(t * fps) (clamped to
// the track), the pose at time frame / fps (motion/clip.h). `page.html#t=12.5` opens paused at
// 12.5 s. Its motion input is the JavaScript API `motionViewer` (load / setFrames / pushFrames,
// docs/viewer.md), so a live source can feed the same page.
#include <string>
#include <vector>

#include "libmotion/data/annotations.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/motion/clip.h"

namespace motion::eval {

struct ViewerTrack {
  std::string name;  // shown above its view, e.g. "reference", "M_CCCAE"
  enum class Kind { kHead, kBody } kind = Kind::kHead;
  motion::Clip head;  // kHead: [T, 3] kRotvec, radians
  motion::Bvh body;   // kBody: skeleton and motion
  double fps() const;
  int64_t frames() const;
};

struct ViewerPage {
  std::string title;
  std::vector<ViewerTrack> tracks;  // one view each (side by side) or drawn together (overlay)
  // Audio file to embed ("" = none): anything audio::read_audio opens; the selected channel
  // (-1: mix-down of all) is embedded as 16-bit PCM WAV at the file's rate.
  std::string audio;
  int audio_channel = -1;
  // The part of the audio to embed, seconds (audio_end 0: to the end), for a page of a segment
  // of a recording: page time 0 is audio time audio_begin.
  double audio_begin = 0, audio_end = 0;
  std::vector<data::Interval> speaking;  // turns on the timeline (speaker 0 and 1 rows)
  bool overlay = false;                  // initial layout (the page can switch)
};

// A head track of rotation vectors [T, 3] (radians, any floating dtype) at `fps`.
ViewerTrack head_track(const std::string& name, const torch::Tensor& rotvec, double fps);
// A body track of a BVH (skeleton and motion).
ViewerTrack body_track(const std::string& name, motion::Bvh bvh);

// Speaking turns of a per-frame mask [T] (bool; frame t at t / fps, data/annotations.h): each run
// of set frames [a, b) becomes the turn [a / fps, b / fps) of `speaker`.
std::vector<data::Interval> mask_turns(const torch::Tensor& mask, double fps, int speaker = 0);

// A track from a motion file, by extension:
//   .bvh  a body track (motion::read_bvh)
//   .csv  a head track: header time,rx,ry,rz (motion::read_uoe_head; the time column gives the
//         frame rate unless fps > 0)
//   .npy  a head track: [T, 3] rotation vectors; needs fps > 0
// UsageError for another extension, a .npy without fps or of another shape, a CSV of other
// columns (an unknown layout); ParseError / IoError naming the file for bad or unreadable data.
ViewerTrack load_viewer_track(const std::string& path, const std::string& name, double fps = 0);

// Checks what the page needs: at least one track, all of one kind, the same frame rate (a
// UsageError naming both tracks and rates otherwise), each with >= 1 frame, head tracks [T, 3]
// and finite; the audio readable (IoError naming the file). Called by viewer_html.
void validate(const ViewerPage& page);

// The page's embedded data (what motionViewer.load takes), as JSON text: title, fps, tracks
// (head: frames [[rx, ry, rz], ...]; body: joints [{name, parent, offset, channels, end}] and
// frames [[channel values in file order], ...]), speaking [[start, end, speaker], ...] and the
// GENEA joint names.
std::string viewer_data_json(const ViewerPage& page);

// The whole page (validate first). The audio becomes a data: URI.
std::string viewer_html(const ViewerPage& page);

// viewer_html written atomically: on any error nothing is written.
void write_viewer(const std::string& path, const ViewerPage& page);

}  // namespace motion::eval
