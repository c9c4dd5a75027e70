#include "libmotion/export/synthesis.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "libmotion/audio/io.h"
#include "libmotion/audio/resample.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/export/skeleton.h"
#include "libmotion/export/stream.h"
#include "libmotion/motion/clip.h"

namespace motion::exporting {

namespace {

std::string extension(const std::string& path) {
  const auto dot = path.rfind('.');
  if (dot == std::string::npos) return "";
  std::string e = path.substr(dot);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

}  // namespace

InputAudio load_audio_for_model(const std::string& path, double target_rate, int channel) {
  InputAudio a;
  if (extension(path) == ".npy") {
    torch::Tensor x = core::read_npy(path);
    if (x.dim() != 1) throw IoError(path, "a .npy waveform must be 1-D mono samples at the model's rate");
    a.samples = x.to(torch::kFloat32).contiguous();
    a.source_rate = target_rate;
  } else {
    const audio::Audio in = audio::read_audio(path);  // IoError for unreadable or empty files
    if (channel >= in.channels())
      throw IoError(path, "has " + std::to_string(in.channels()) + " channel(s), channel " +
                              std::to_string(channel) + " asked for");
    a.source_rate = in.sample_rate;
    a.samples = audio::resample(audio::select_channel(in, channel < 0 ? -1 : channel), in.sample_rate,
                                target_rate);
  }
  if (a.samples.size(0) == 0) throw IoError(path, "the audio is empty");
  return a;
}

torch::Tensor synthesize(const Model& model, const torch::Tensor& waveform, double block_seconds) {
  if (!waveform.defined() || waveform.dim() != 1) throw ShapeError(model.path() + ": the waveform must be 1-D");
  const auto block = std::max<int64_t>(1, std::llround(block_seconds * model.sample_rate()));
  Streamer s(model);
  std::vector<torch::Tensor> parts;
  for (int64_t pos = 0; pos < waveform.size(0); pos += block)
    parts.push_back(s.push(waveform.slice(0, pos, std::min<int64_t>(pos + block, waveform.size(0)))));
  parts.push_back(s.finish());
  return torch::cat(parts);
}

motion::Bvh head_neck_skeleton() {
  static const char* text =
      "HIERARCHY\n"
      "ROOT Neck\n{\n\tOFFSET 0 150 0\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "\tJOINT Head\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
      "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 20 0\n\t\t}\n\t}\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.01\n0 150 0 0 0 0 0 0 0\n";
  return motion::parse_bvh(text, "<head-and-neck skeleton>");
}

namespace {

// The skeleton a BVH output of `model` is written into and the clip's channel names (checked:
// every driven joint exists in the skeleton).
std::pair<motion::Bvh, std::vector<std::string>> bvh_target(const std::string& path, const Model& model,
                                                           const std::string& skeleton_path) {
  if (model.representation() != "rotvec")
    throw UsageError(path + ": BVH output needs a rotation-vector model; this model's representation is '" +
                     model.representation() + "' (write .csv or .npy)");
  const std::vector<std::string> channels = model.channels();
  const bool head = channels.size() == 3 && channels[0].find('_') == std::string::npos;
  std::vector<std::string> names = head ? std::vector<std::string>{"Head_rx", "Head_ry", "Head_rz"} : channels;
  const bool recorded = !head && skeleton_path.empty() && model.has_skeleton();
  if (!head && skeleton_path.empty() && !recorded)
    throw UsageError(path + ": body motion needs --skeleton REF.bvh (the skeleton the model was trained on; this "
                     "model file records none)");
  const std::vector<std::string> joints = rotvec_joints(names, model.path());
  // A given skeleton first, then the one the model file records, then the built-in head.
  motion::Bvh skeleton = !skeleton_path.empty() ? motion::read_bvh(skeleton_path)
                         : recorded             ? model_skeleton(model)
                                                : head_neck_skeleton();
  const std::string where = !skeleton_path.empty() ? skeleton_path
                            : recorded             ? model.path() + " (its skeleton)"
                                                   : std::string("the built-in head skeleton");
  require_joints(skeleton, joints, where, model.path());
  return {std::move(skeleton), std::move(names)};
}

}  // namespace

void check_output(const std::string& path, const Model& model, const std::string& skeleton_path) {
  const std::string ext = extension(path);
  if (ext == ".npy" || ext == ".csv") return;
  if (ext != ".bvh") throw UsageError(path + ": unknown output type '" + ext + "' (.csv, .npy or .bvh)");
  bvh_target(path, model, skeleton_path);
}

void write_motion(const std::string& path, const torch::Tensor& motion, const Model& model,
                  const std::string& skeleton_path) {
  const std::string ext = extension(path);
  const std::vector<std::string> channels = model.channels();
  if (ext == ".npy") {
    core::write_npy(path, motion.to(torch::kFloat32));
  } else if (ext == ".csv") {
    std::vector<std::string> cols{"time"};
    cols.insert(cols.end(), channels.begin(), channels.end());
    torch::Tensor time = torch::arange(motion.size(0), torch::kFloat64).unsqueeze(1) / model.fps();
    core::write_csv(path, torch::cat({time, motion.to(torch::kFloat64)}, 1), cols);
  } else if (ext == ".bvh") {
    auto [skeleton, names] = bvh_target(path, model, skeleton_path);
    motion::Clip clip;
    clip.data = motion.to(torch::kFloat64);
    clip.fps = model.fps();
    clip.representation = motion::Representation::kRotvec;
    clip.channels = names;
    motion::Bvh out = motion::bvh_from_rotvec_clip(skeleton, clip);
    motion::write_bvh(path, out);
  } else {
    throw UsageError(path + ": unknown output type '" + ext + "' (.csv, .npy or .bvh)");
  }
}

}  // namespace motion::exporting
