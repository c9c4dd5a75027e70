#pragma once
// Corpus readers for the three corpus layouts (docs/synthetic_corpora.md): scanning a folder into
// the files of each recording, and loading one recording into aligned frames (data/recording.h).
//
//   UoE-style  ROOT/<subject>/<rec>.wav (channel 0 target, 1 partner, 2 sync)
//              ROOT/<subject>/<rec>_markers.csv (preferred) or <rec>_head.csv
//              ROOT/<subject>/<rec>_turns.csv
//   IEMOCAP    ROOT/SessionN/dialog/wav/<dialog>.wav
//              ROOT/SessionN/dialog/MOCAP_head/<dialog>.txt
//              ROOT/SessionN/dialog/transcriptions/<dialog>.txt
//              subject = session + wearer ("Ses01F"), the actor who wore the markers
//   Trinity    ROOT/Audio/Recording_NNN.wav, ROOT/Motion/Recording_NNN.bvh,
//              ROOT/Transcripts/Recording_NNN.json (optional: speaking from voice activity)
//              subject = "trinity" (one actor)
//
// Alignment: motion is resampled to `fps` (rotations as rotations), audio features are
// computed at `fps` with the audio front-end's frame-count rule. Motion row 0 is at audio
// time 0, except for IEMOCAP, whose MOCAP_head rows are at their Time column's times (the
// first at 1/120 s): the motion is resampled at the frame times t / fps from those times (a
// frame less than one motion row before the first row holds it; earlier frames are masked and
// counted in GapStats::before_start_frames). When the audio and motion frame counts differ by at most
// `max_length_mismatch_s` both are trimmed to the shorter; beyond, a ShapeError names both
// lengths and both files.
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "libmotion/audio/features.h"
#include "libmotion/audio/io.h"
#include "libmotion/audio/vad.h"
#include "libmotion/core/config.h"
#include "libmotion/data/cache.h"
#include "libmotion/data/missing.h"
#include "libmotion/data/recording.h"
#include "libmotion/data/splits.h"

namespace motion::data {

enum class Layout { kUoe, kIemocap, kTrinity };
std::string to_string(Layout layout);             // "uoe", "iemocap", "trinity"
Layout layout_from_string(const std::string& s);  // UsageError listing the three

enum class MotionSource { kUoeMarkers, kUoeHead, kIemocapHead, kBvh };
enum class AnnotationSource { kUoeTurns, kIemocap, kTrinity, kNone };

// The files of one recording, as found by scan_corpus.
struct RecordingFiles {
  std::string subject;
  std::string id;
  std::string audio;
  std::string motion;
  std::string annotation;  // "" with AnnotationSource::kNone
  MotionSource motion_source = MotionSource::kUoeHead;
  AnnotationSource annotation_source = AnnotationSource::kNone;
  char wearer = 0;  // IEMOCAP: 'F' or 'M'
};

struct ScanOptions {
  // false (default): a recording with a missing file is an IoError naming the file.
  // true: it is skipped and listed in CorpusScan::skipped.
  bool skip_incomplete = false;
  // false (default): a recording that does not load (an annotation or motion file that does
  // not parse, audio and motion lengths beyond the tolerance, an unreadable file) stops
  // load_corpus with that error, which names the file. true: load_corpus skips it and lists
  // it in CorpusScan::skipped (the file named by the error, and the error); the configuration
  // itself must still be valid.
  bool skip_unreadable = false;
};

struct CorpusScan {
  Layout layout = Layout::kUoe;
  std::string root;
  std::vector<RecordingFiles> recordings;  // sorted by (subject, id)
  std::vector<std::string> subjects;       // sorted, unique
  std::vector<std::pair<std::string, std::string>> skipped;  // (file, reason), as skipped
};

// Scans ROOT. IoError naming the root when it is not a folder, the expected sub-folder is
// absent, or no recording is found (an empty corpus); IoError naming the missing file of an
// incomplete recording (unless skip_incomplete).
CorpusScan scan_corpus(Layout layout, const std::string& root, const ScanOptions& options = {});

// How recordings are loaded and aligned.
struct LoadConfig {
  double fps = 0;  // motion frame rate; 0: the layout's (UoE, IEMOCAP 100; Trinity 20)
  audio::FeatureConfig features;  // its fps is replaced by `fps`
  bool compute_features = true;   // false: features are [T, 0] (e.g. for a summary)
  // -2: the layout's: UoE 0 (target); IEMOCAP the wearer's microphone (0 for F, 1 for M) in
  // a 2-channel file, else the mono signal; Trinity -1 (mix-down). -1: mix-down; c >= 0: channel c.
  int64_t audio_channel = -2;
  double max_length_mismatch_s = 1.0;  // (ours)
  GapConfig gaps;
  // Body (BVH) motion: "position" (global positions, hip-centric when `hip_centric`) or
  // "rotvec" (local joint rotations as rotation vectors).
  std::string body_representation = "position";
  std::vector<std::string> joints;  // empty: the 15 GENEA upper-body joints
  bool hip_centric = true;          // subtract the root (Hips) position per frame
  // Speaking mask: "annotation" (the layout's files), "vad" (voice activity of the target
  // channel), or "all" (every frame). With "annotation", a Trinity take without a transcript
  // falls back to "vad".
  std::string speaking = "annotation";
  audio::VadConfig vad;
  double word_merge_s = 0.3;  // (ours) Trinity: pauses between words shorter than this speak
  std::string cache_dir;      // feature cache folder; "" = no cache

  double fps_for(Layout layout) const;
  int64_t channel_for(Layout layout) const;
  // Keys: fps, features, compute_features, audio_channel, max_length_mismatch_s, gaps,
  // body_representation, joints, hip_centric, speaking, vad, word_merge_s, cache_dir.
  static LoadConfig from_config(const core::ConfigNode& node);
  void validate() const;
  std::string to_string() const;
};

// The channel of `audio` (read from files.audio) that holds the target speaker as
// load_recording takes it: LoadConfig::audio_channel when set, else channel 0 for UoE, the
// marker wearer's microphone for IEMOCAP dialogs (mono files as they are), the mix otherwise
// (-1). ShapeError naming the file when that channel does not exist.
int64_t target_channel(const RecordingFiles& files, const audio::Audio& audio, Layout layout,
                       const LoadConfig& config);

// Loads and aligns one recording (features via `cache` when given).
Recording load_recording(const RecordingFiles& files, Layout layout, const LoadConfig& config,
                         FeatureCache* cache = nullptr);

struct Corpus {
  CorpusScan scan;
  std::vector<Recording> recordings;  // in scan order
  GapStats gaps;                      // summed over recordings
  int64_t cache_hits = 0, cache_misses = 0;
  std::vector<RecordingKey> keys() const;  // for make_split
};

// scan_corpus + load_recording of every recording (with a cache when config.cache_dir is set).
// With options.skip_unreadable, recordings that fail to load are skipped and appended to
// Corpus::scan.skipped (and removed from scan.recordings, so recordings[i] stays the load of
// scan.recordings[i]); an IoError naming the root when none is left.
Corpus load_corpus(Layout layout, const std::string& root, const LoadConfig& config,
                   const ScanOptions& options = {});

}  // namespace motion::data
