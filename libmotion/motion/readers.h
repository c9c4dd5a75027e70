#pragma once
// Readers (and writers, for synthetic corpora) of the motion files of the corpora (docs/motion.md).
//
// IEMOCAP `SessionN/dialog/MOCAP_head/<dialog>.txt`: whitespace-separated columns named in a
// header line: Frame#, Time, pitch, roll, yaw (degrees), tra_x, tra_y, tra_z (mm), 120 fps.
// Columns are found by name (any order, extra columns ignored). One line right after the header
// whose first field is not a number (a units or sub-header line) is skipped.
//
// UoEMocap-style (ours, docs/synthetic_corpora.md):
//   <recording>_markers.csv  time, then <marker>_x,<marker>_y,<marker>_z per head marker
//                            (mm, 100 Hz), NaN (or "nan") where a marker is lost
//   <recording>_head.csv     time,rx,ry,rz (rotation vector, rad)
// Time is in seconds; row t is at time t / fps (the first row's time need not be 0).
//
// Frame rate: from the time column, fps = (T - 1) / (t_last - t_first), rounded to the
// nearest integer when within 0.5 % of it (IEMOCAP's 4-decimal times give 120.05 -> 120),
// unless an fps is given. Rows whose time step deviates from 1/fps by more than half a frame
// are a ParseError naming the line (dropped or duplicated frames).
#include <string>

#include "libmotion/motion/clip.h"

namespace motion::motion {

struct IemocapHeadOptions {
  double fps = 0;  // 0: from the Time column (see above)
  // Euler sequence (rotations.h naming) of the angles (pitch, roll, yaw) in that order, used
  // for the rotation vectors. (ours) pitch about x, roll about z, yaw about y, extrinsic.
  std::string sequence = "xzy";
};

struct IemocapHead {
  Clip angles;       // [T, 3] kEuler, degrees as in the file; channels pitch, roll, yaw
  Clip rotation;     // [T, 3] kRotvec, radians; channels rx, ry, rz (NaN where angles are)
  Clip translation;  // [T, 3] kPosition, mm; channels tra_x, tra_y, tra_z
  torch::Tensor time;  // [T] seconds, the Time column
};

// ParseError "<path>:<line>: ..." for a missing column, ragged or non-numeric rows, a bad time
// column; IoError if unreadable. NaN values ("NaN", lost tracking) are kept.
IemocapHead read_iemocap_head(const std::string& path, const IemocapHeadOptions& options = {});
// Writes the IEMOCAP layout (header "Frame# Time pitch roll yaw tra_x tra_y tra_z"), frames
// numbered from 1, Time = (t + 1) / fps as in the corpus; `angles` in degrees, `translation`
// in mm, same frames and fps. Atomic.
void write_iemocap_head(const std::string& path, const Clip& angles, const Clip& translation);

// Marker clip: [T, 3M] kPosition, channels "<marker>_x", "<marker>_y", "<marker>_z" as in the
// file, mm, NaN where lost. `fps` 0: from the time column. ParseError when the columns are not
// time + triples, the time column is bad, a value is infinite.
Clip read_uoe_markers(const std::string& path, double fps = 0);
// Marker names of a marker clip ("<marker>" of each triple).
std::vector<std::string> marker_names(const Clip& markers);
// Writes a marker clip (kPosition, channels <marker>_x/_y/_z) with a time column t / fps.
void write_uoe_markers(const std::string& path, const Clip& markers);

// Head rotation clip: [T, 3] kRotvec, radians, channels rx, ry, rz.
Clip read_uoe_head(const std::string& path, double fps = 0);
// Writes a kRotvec clip of 3 columns as time,rx,ry,rz.
void write_uoe_head(const std::string& path, const Clip& rotation);

// The frame rate of a time column [T] (seconds) by the rule above; `path` and `first_line`
// (the file line of row 0) for error messages.
double fps_from_times(const torch::Tensor& time, const std::string& path, int64_t first_line);

}  // namespace motion::motion
