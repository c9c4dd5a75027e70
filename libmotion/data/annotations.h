#pragma once
// Who speaks when: the annotation formats of the three corpus layouts
// (docs/synthetic_corpora.md) read into time intervals, and intervals turned into one speaking
// flag per motion frame.
//
// Frame rule (the same as audio/framing.h and motion/clip.h): motion frame t is the pose at time
// t / fps. A frame is speaking when its time lies in a half-open interval [start, end) of the
// target speaker. Intervals may overlap or touch; their union counts.
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace motion::data {

// One annotated span, in seconds from the start of the recording.
struct Interval {
  double start = 0;
  double end = 0;
  // Who speaks: UoE turns use 0 = target, 1 = partner; IEMOCAP uses 0 = the marker-wearing actor,
  // 1 = the other one; Trinity words are all 0 (one speaker).
  int speaker = 0;
};

// UoE-style turns file `<recording>_turns.csv`: header `start,end,speaker` (any column order,
// found by name), one turn per line, seconds, speaker 0 (target) or 1 (partner). ParseError
// naming file:line for a missing column, a non-numeric cell, end < start, a negative time or a
// speaker other than 0/1. An empty table (header only) is valid: nobody speaks.
std::vector<Interval> read_turns_csv(const std::string& path);

// IEMOCAP transcription `SessionN/dialog/transcriptions/<dialog>.txt`. Utterance lines look like
//   Ses01F_impro01_F000 [006.2901-008.2357]: Excuse me.
// The letter before the utterance number (F/M) is the utterance's speaker; it becomes 0 when it
// equals `wearer` (the actor with markers, the letter after the session number of the dialog
// name, e.g. 'F' in Ses01F_impro01) and 1 otherwise. Only lines starting with "Ses" are
// utterances; others (IEMOCAP files carry a few, e.g. "M: [BREATHING]") are skipped. An
// utterance line whose span or name does not parse is a ParseError with file:line.
std::vector<Interval> read_iemocap_transcription(const std::string& path, char wearer);

// The wearer letter of an IEMOCAP dialog name ("Ses01F_impro01" -> 'F'). ParseError (naming
// `name`) if the name does not start with "Ses<digits><F|M>".
char iemocap_wearer(const std::string& dialog_name);

// Trinity / GENEA 2020 transcript JSON: a list of `{"alternatives": [{"words": [{"start_time":
// "1.2s", "end_time": "1.5s", "word": "..."}]}]}`. Every word of the first alternative of each
// entry becomes an interval (speaker 0). Times are strings with an "s" suffix (plain numbers are
// accepted too). ParseError naming the file (and the entry/word index) for malformed JSON or times.
std::vector<Interval> read_trinity_transcript(const std::string& path);

// Per-frame speaking mask [frames] (bool): frame t is set when t / fps lies in [start, end) of an
// interval whose speaker == `speaker`. `merge_gap_s` > 0 also fills pauses shorter than that
// between consecutive intervals (word-level transcripts leave short holes between words).
torch::Tensor intervals_to_mask(const std::vector<Interval>& intervals, int64_t frames, double fps,
                                int speaker = 0, double merge_gap_s = 0.0);

}  // namespace motion::data
