#pragma once
// Builds the networks of libmotion from YAML architecture files (models/*.yaml). Keys are
// strict (an unknown key is a ConfigError naming its path and line); absent keys keep the
// defaults of the options structs, which follow the thesis (our choices marked; docs/models.md).
//
//   type: cccae | double_dcccae | regressor | frame_to_sequence | postfilter
//   cccae:             input_dim, hidden, bottleneck, activation, bottleneck_activation,
//                      alpha, cca {k, r1, r2}, dropout, context, target_context
//   double_dcccae:     wave_frame_dim, wave_context, wave_hidden, wave_embedding, motion_dim,
//                      motion_frames, motion_hidden, motion_embedding, activation,
//                      alpha_wave, alpha_motion, beta_embedding, cca {k, r1, r2}
//   regressor:         feature_dim, context, output_dim, hidden (ints = feed-forward layers,
//                      "lstmN" = an LSTM layer of N units), activation, dropout, sequence_length
//   frame_to_sequence: wave_embedding, hidden, motion_embedding, decoder_hidden, motion_dim,
//                      motion_frames, activation, train_decoder
//   postfilter:        window, hop, dim, hidden, bottleneck, activation, input_noise
#include <memory>
#include <string>

#include "libmotion/core/config.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

std::shared_ptr<NetworkImpl> build_network(const core::ConfigNode& node);
// Loads a YAML file and builds the network it describes.
std::shared_ptr<NetworkImpl> build_network_file(const std::string& path);

}  // namespace motion::nn
