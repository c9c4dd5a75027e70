#pragma once
// Synthesis from a loaded model and writing its output (`motion synth`, docs/export.md).
#include <torch/types.h>

#include <string>

#include "libmotion/export/model.h"
#include "libmotion/motion/bvh.h"

namespace motion::exporting {

// Audio for synthesis, reduced to one channel at the model's rate.
struct InputAudio {
  torch::Tensor samples;   // [n] float32 at the model's sample rate
  double source_rate = 0;  // the file's own rate (Hz)
};

// Reads `path` for a model running at `target_rate` Hz: a sound file through libmotion/audio
// (audio::read_audio; channel >= 0 takes that channel, 0 = the target speaker of the UoE
// layout, -1 mixes all down; audio::resample to target_rate), or a .npy of 1-D samples already
// at target_rate. IoError naming the file when it is unreadable, empty, not 1-D (.npy) or lacks
// the channel.
InputAudio load_audio_for_model(const std::string& path, double target_rate, int channel = -1);

// The whole signal through the model in blocks of `block_seconds` through the streaming path
// (equal to Model::forward to float rounding, with memory bounded by the block size instead
// of the signal length), for head and body models alike.
// waveform [n] at model.sample_rate(); returns [T, D]. The default,
// 10 s (1 000 frames per matrix product at 100 fps), measured no slower than 60 s blocks for
// the thesis-size M, with a sixth of the intermediate memory (its first layer's output is
// 16 MB instead of 98 MB); 2 s blocks were slower (bench_export BM_Synth, docs/performance.md).
torch::Tensor synthesize(const Model& model, const torch::Tensor& waveform, double block_seconds = 10);

// A two-joint skeleton for head rotation: ROOT Neck (3 position + ZXY rotation channels, at
// rest) and its child Head (ZXY rotation) with an End Site; units cm, Y up.
motion::Bvh head_neck_skeleton();

// Checks, before any synthesis, that `path` can be written for `model` (what write_motion
// checks): a known extension, and for .bvh a rotation-vector model, --skeleton for a body
// model without a recorded skeleton, and a skeleton with every joint the model drives. UsageError / IoError naming the
// file (the skeleton's when a joint is missing).
void check_output(const std::string& path, const Model& model, const std::string& skeleton_path = "");

// Writes motion [T, D] of `model`:
//  .csv: a header `time,<channels>`, time = t / fps in seconds;  .npy: the [T, D] array;
//  .bvh: rotation-vector models only. Head models (3 channels) drive the Head joint of
//        head_neck_skeleton() or, given a reference skeleton, its joint named "Head"; body models
//        name their channels "<joint>_rx/_ry/_rz" and need `skeleton_path` (e.g. the dataset's
//        BVH) unless the model file records a skeleton (Model::skeleton(), used when
//        skeleton_path is ""): those joints take the motion, every other joint the skeleton's
//        first frame;
//        frame time = 1 / fps.
// UsageError for an unknown extension or a BVH request the model cannot satisfy.
void write_motion(const std::string& path, const torch::Tensor& motion, const Model& model,
                  const std::string& skeleton_path = "");

}  // namespace motion::exporting
