#pragma once
// A subjective study as data (thesis §4.5.2): the clips, the conditions shown for each, the
// MUSHRA-like appropriateness test and the A/B naturalness test, and which pairs of conditions
// the analysis compares. Read from a YAML file (docs/study.md shows one); paths in it are
// relative to the file's folder. No LibTorch.
//
//   study: ch4_head                       # a name for the results
//   title: "Head motion and speech"
//   seed: 7                               # orders of pages and conditions derive from it and the rater
//   fps: 100
//   consent: "..."                        # shown before anything else
//   instructions: "..."
//   mushra:
//     question: "How appropriate are the head motions for the speech?"
//     conditions: [ground_truth, anchor, M_AE, M_CCCAE]
//     duplicate: ground_truth             # hidden attention check: shown twice on every page
//     max_difference: 30                  # a page fails when the two ratings differ by more
//     max_failures: 1                     # a rater with more failing pages is excluded
//     pairs: [[M_AE, M_CCCAE]]            # paired tests in the analysis
//   ab:
//     question: "Which head motion looks more natural?"
//     no_preference: true
//     pairs: [[M_AE, MR2_AE]]             # one page per clip and pair, left/right randomised
//   clips:
//     - id: A_1
//       subject: A
//       audio: A_1/audio.wav
//       reference: A_1/reference.csv      # natural motion of another utterance, shown on top
//       motion: {ground_truth: A_1/ground_truth.csv, anchor: A_1/anchor.csv, ...}
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace motion::study {

struct Clip {
  std::string id, subject;
  std::string audio;                          // absolute after loading
  std::string reference;                      // "" = no reference row
  std::map<std::string, std::string> motion;  // condition -> motion file (absolute)
};

struct MushraTest {
  std::string question;
  std::vector<std::string> conditions;
  std::string duplicate;  // "" = no hidden duplicate
  double max_difference = 30;
  int64_t max_failures = 1;
  std::vector<std::pair<std::string, std::string>> pairs;
  bool enabled() const { return !conditions.empty(); }
};

struct AbTest {
  std::string question;
  bool no_preference = true;
  std::vector<std::pair<std::string, std::string>> pairs;
  bool enabled() const { return !pairs.empty(); }
};

struct Study {
  std::string name, title, consent, instructions;
  uint64_t seed = 1;
  double fps = 0;  // 0: motion files give their own rate (CSV time column, BVH frame time)
  MushraTest mushra;
  AbTest ab;
  std::vector<Clip> clips;
  std::string file, folder;  // where it was read from
};

// The name a hidden duplicate has in answers and CSV: condition + "~duplicate".
std::string duplicate_name(const std::string& condition);

// Reads and checks a study: unknown keys, ids outside [A-Za-z0-9_.-], duplicate clip ids, a
// condition of a test or pair missing from a clip's motion, a pair naming a condition twice or
// outside the MUSHRA conditions (when MUSHRA is defined), missing files — each a ConfigError
// naming the file, line and key. No test defined is an error too.
// check_files = false skips the existence checks (an analysis away from the stimuli).
Study load_study(const std::string& path, bool check_files = true);

// One page a rater sees, in the order shown.
struct PagePlan {
  enum class Kind { kMushra, kAb } kind = Kind::kMushra;
  std::string clip;
  std::vector<std::string> shown;  // MUSHRA: conditions top to bottom; A/B: {left, right}
  std::pair<std::string, std::string> pair;  // A/B: the pair as the study names it
};

// A rater's pages: the MUSHRA pages (one per clip, clips shuffled, conditions and the hidden
// duplicate shuffled on each page), then the A/B pages (every clip × pair, shuffled, left and
// right drawn at random), all from a generator seeded by the study's seed and the rater's token.
std::vector<PagePlan> plan_pages(const Study& study, const std::string& token);

// Seeded random clips for a study (thesis §4.5.2: "10 clips of 8–12 s per subject drawn at random
// from the test set"): `count` non-overlapping windows with lengths drawn uniformly from
// [min_frames, max_frames] over segments of the given lengths (frames), each window inside one
// segment; a segment shorter than min_frames is not used. Returns (segment, start, length) sorted
// by segment and start; ShapeError when fewer than `count` fit after 1000 draws per clip.
struct ClipWindow {
  int64_t segment = 0, start = 0, length = 0;
};
std::vector<ClipWindow> draw_clips(const std::vector<int64_t>& segment_frames, int64_t count,
                                   int64_t min_frames, int64_t max_frames, uint64_t seed);

}  // namespace motion::study
