#pragma once
// Whole synthetic corpora on disk, in the three layouts of the real corpora
// (docs/synthetic_corpora.md):
//
// uoe      ROOT/<subject>/<recording>.wav           3 channels (target, partner, sync), 16-bit
//          ROOT/<subject>/<recording>_markers.csv   time, LFHD_x..RBHD_z (mm, 100 Hz, nan = lost)
//          ROOT/<subject>/<recording>_head.csv      time, rx, ry, rz (rad): the rotation relative
//                                                   to the first frame with every marker present
//          ROOT/<subject>/<recording>_turns.csv     start, end, speaker (0 target, 1 partner)
//          subjects A, B, C, ... (S27, S28, ... beyond Z); recordings rec01, rec02, ...
// iemocap  ROOT/SessionN/dialog/wav/<dialog>.wav    2 channels (the F actor's mic, the M actor's)
//          ROOT/SessionN/dialog/MOCAP_head/<dialog>.txt  120 fps, degrees and mm
//          ROOT/SessionN/dialog/transcriptions/<dialog>.txt
//          one session per subject pair (--subjects = sessions, two actors each); dialogs
//          Ses01F_impro01, Ses01M_impro02, ...: the marker wearer alternates F, M.
// trinity  ROOT/Audio/Recording_NNN.wav (mono), ROOT/Motion/Recording_NNN.bvh (60 fps),
//          ROOT/Transcripts/Recording_NNN.json (GENEA's word-timing JSON);
//          takes numbered 001.. over subjects x recordings.
// With `truth`, each recording also gets <name>_prosody.csv (time, energy, f0_st, f0, voiced at
// 100 Hz: the generating prosody) next to its motion file.
#include <cstdint>
#include <string>
#include <vector>

#include "libmotion/data/synth/model.h"

namespace motion::data::synth {

enum class Layout { kUoe, kIemocap, kTrinity };

// "uoe", "iemocap", "trinity"; UsageError otherwise.
Layout parse_layout(const std::string& name);
std::string layout_name(Layout layout);

struct CorpusOptions {
  Layout layout = Layout::kUoe;
  int64_t subjects = 2;     // uoe: subjects; iemocap: sessions (2 actors each); trinity: actors
  int64_t recordings = 2;   // per subject (per session for iemocap)
  double minutes = 1.0;     // length of each recording
  uint64_t seed = 1;
  double sample_rate = 0;   // Hz; 0 = the layout's default (uoe, iemocap 16000; trinity 44100)
  bool truth = false;       // also write the generating prosody
  int jobs = 1;             // recordings generated in parallel, on up to this many of LibTorch's
                            // intra-op threads (output is identical for any value)
  ProsodyConfig prosody;
  SpeechConfig speech;
  HeadConfig head;

  double effective_sample_rate() const;
  // UsageError naming the option: subjects/recordings in 1..99, recordings >= 2 s, rate 8-96 kHz.
  void validate() const;
};

struct CorpusSummary {
  std::vector<std::string> files;  // written, relative to the root, in generation order
  int64_t recordings = 0;
  double seconds = 0;              // total duration of the recordings
};

// Generates and writes the corpus under `root` (created if missing). Each file is written
// atomically; the same options give byte-identical files.
CorpusSummary write_corpus(const std::string& root, const CorpusOptions& options);

// The seed of recording r of subject (session) s: every recording draws from its own stream,
// so generate_conversation(..., recording_seed(...)) reproduces it in memory.
uint64_t recording_seed(const CorpusOptions& options, int64_t subject, int64_t recording);

// Subject folder names of the uoe layout: A..Z, then S27, S28, ...
std::string uoe_subject_name(int64_t index);

}  // namespace motion::data::synth
