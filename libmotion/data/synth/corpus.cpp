#include "libmotion/data/synth/corpus.h"

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <mutex>

#include "libmotion/audio/io.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/parallel.h"
#include "libmotion/data/synth/body.h"
#include "libmotion/data/synth/fixed.h"
#include "libmotion/data/synth/rng.h"
#include "libmotion/motion/rotations.h"

namespace motion::data::synth {
namespace fs = std::filesystem;
namespace {

// Text output with fast fixed-precision numbers (std::to_chars: locale-free, exact).
class Text {
 public:
  Text& num(double v, int precision) {
    append_fixed(s_, v, precision);  // = std::to_chars fixed, faster
    return *this;
  }
  Text& integer(int64_t v) {
    char buf[32];
    auto res = std::to_chars(buf, buf + sizeof buf, v);
    s_.append(buf, res.ptr);
    return *this;
  }
  Text& str(const std::string& v) {
    s_ += v;
    return *this;
  }
  Text& ch(char c) {
    s_ += c;
    return *this;
  }
  void save(const std::string& path) const {
    core::write_file_atomic(path, [&](std::ostream& o) { o.write(s_.data(), static_cast<std::streamsize>(s_.size())); },
                            true);
  }
  std::string& raw() { return s_; }

 private:
  std::string s_;
};

// 16-bit PCM WAV of [C, n] float samples in [-1, 1] (audio::write_audio: libsndfile, atomic).
void write_wav16(const std::string& path, const torch::Tensor& samples, double sample_rate) {
  audio::Audio a;
  a.samples = samples;
  a.sample_rate = sample_rate;
  audio::write_audio(path, a);
}

std::string two_digits(int64_t v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02lld", static_cast<long long>(v));
  return buf;
}

void write_turns(const std::string& path, const std::vector<Turn>& turns) {
  Text t;
  t.str("start,end,speaker\n");
  for (const auto& tr : turns) t.num(tr.start, 3).ch(',').num(tr.end, 3).ch(',').integer(tr.speaker).ch('\n');
  t.save(path);
}

void write_truth(const std::string& path, const Prosody& p, double duration) {
  const int64_t T = static_cast<int64_t>(std::floor(duration * p.fps));
  auto drv = prosody_drivers(p, p.fps, T);
  const float* d = drv.data_ptr<float>();
  Text t;
  t.str("time,energy,f0_st,f0,voiced\n");
  for (int64_t k = 0; k < T; ++k)
    t.num(k / p.fps, 2).ch(',').num(d[2 * k], 5).ch(',').num(d[2 * k + 1], 5).ch(',')
        .num(p.f0[k], 3).ch(',').integer(p.voiced[k] > 0 ? 1 : 0).ch('\n');
  t.save(path);
}

struct Word {
  double start, end;
  std::string text;
};

// Pseudo-words from the syllables of `p` that start in [a, b): an onset consonant (voiceless
// after an unvoiced onset) and the syllable's vowel.
std::vector<Word> words_in(const Prosody& p, double a, double b, Rng& rng, std::vector<bool>* phrase_end) {
  static const char* kVoiceless[] = {"s", "f", "sh", "th", "h", "k", "t", "p"};
  static const char* kVoiced[] = {"m", "n", "l", "r", "b", "d", "g", "w", "v", "y", ""};
  static const char kVowel[] = {'a', 'e', 'i', 'o', 'u'};
  std::vector<Word> words;
  Word cur{0, 0, ""};
  for (const auto& s : p.syllables) {
    if (s.start < a || s.start >= b) continue;
    if (cur.text.empty()) cur.start = s.start;
    cur.text += s.onset_end > s.start ? kVoiceless[rng.below(8)] : kVoiced[rng.below(11)];
    cur.text += kVowel[s.vowel];
    cur.end = s.end;
    if (s.word_end) {
      words.push_back(cur);
      if (phrase_end) phrase_end->push_back(s.phrase_end);
      cur = {0, 0, ""};
    }
  }
  if (!cur.text.empty()) {
    words.push_back(cur);
    if (phrase_end) phrase_end->push_back(true);
  }
  return words;
}

// GENEA's duration strings: seconds with up to three decimals, trailing zeros dropped.
std::string seconds_string(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s + "s";
}

struct Task {
  std::function<std::vector<std::string>()> run;
};

void run_tasks(const std::vector<Task>& tasks, int jobs, std::vector<std::vector<std::string>>& out) {
  out.assign(tasks.size(), {});
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::mutex mutex;
  auto worker = [&] {
    for (;;) {
      const size_t i = next++;
      if (i >= tasks.size()) return;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (error) return;
      }
      try {
        out[i] = tasks[i].run();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  // Up to `jobs` workers on LibTorch's intra-op threads (core::parallel_for, the library's one
  // threading mechanism: core/parallel.h), each taking the next task from the shared counter.
  const int64_t n = std::max<int64_t>(
      1, std::min<int64_t>({jobs, static_cast<int64_t>(tasks.size()), at::get_num_threads()}));
  core::parallel_for(0, n, 1, [&](int64_t b, int64_t e) {
    for (int64_t k = b; k < e; ++k) worker();
  });
  if (error) std::rethrow_exception(error);
}

void make_dir(const fs::path& p) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec || !fs::is_directory(p)) throw IoError(p.string(), "cannot create folder: " + ec.message());
}

}  // namespace

Layout parse_layout(const std::string& name) {
  if (name == "uoe") return Layout::kUoe;
  if (name == "iemocap") return Layout::kIemocap;
  if (name == "trinity") return Layout::kTrinity;
  throw UsageError("--layout: expected uoe, iemocap or trinity, got '" + name + "'");
}

std::string layout_name(Layout layout) {
  switch (layout) {
    case Layout::kUoe: return "uoe";
    case Layout::kIemocap: return "iemocap";
    case Layout::kTrinity: return "trinity";
  }
  return "?";
}

double CorpusOptions::effective_sample_rate() const {
  if (sample_rate > 0) return sample_rate;
  return layout == Layout::kTrinity ? 44100.0 : 16000.0;
}

void CorpusOptions::validate() const {
  if (subjects < 1 || subjects > 99) throw UsageError("--subjects: must be in 1..99, got " + std::to_string(subjects));
  if (recordings < 1 || recordings > 99)
    throw UsageError("--recordings: must be in 1..99, got " + std::to_string(recordings));
  if (!(minutes * 60.0 >= 2.0) || !(minutes <= 600.0))
    throw UsageError("--minutes: a recording must last 2 s to 600 min, got " + std::to_string(minutes));
  const double sr = effective_sample_rate();
  if (!(sr >= 8000 && sr <= 96000)) throw UsageError("--sample-rate: must be 8000..96000 Hz, got " + std::to_string(sr));
  if (jobs < 1) throw UsageError("--jobs: must be >= 1");
}

uint64_t recording_seed(const CorpusOptions& o, int64_t subject, int64_t recording) {
  return derive_seed(o.seed, {10 + static_cast<uint64_t>(o.layout), static_cast<uint64_t>(subject),
                              static_cast<uint64_t>(recording)});
}

std::string uoe_subject_name(int64_t index) {
  if (index < 26) return std::string(1, static_cast<char>('A' + index));
  return "S" + std::to_string(index + 1);
}

CorpusSummary write_corpus(const std::string& root_path, const CorpusOptions& o) {
  o.validate();
  const fs::path root(root_path);
  make_dir(root);
  const double D = o.minutes * 60.0;
  const double sr = o.effective_sample_rate();
  std::vector<Task> tasks;

  if (o.layout == Layout::kUoe) {
    for (int64_t s = 0; s < o.subjects; ++s) {
      const std::string subject = uoe_subject_name(s);
      make_dir(root / subject);
      for (int64_t r = 0; r < o.recordings; ++r) {
        tasks.push_back({[=, &o]() {
          const uint64_t seed = recording_seed(o, s, r);
          const auto target = make_subject(o.seed, s);
          const auto partner = make_subject(o.seed, 1000 + s * 100 + r);
          const auto conv = generate_conversation(target, partner, D, seed, o.prosody);
          const auto s0 = synthesize_speech(conv.prosody[0], D, sr, derive_seed(seed, {20}), o.speech);
          const auto s1 = synthesize_speech(conv.prosody[1], D, sr, derive_seed(seed, {21}), o.speech);
          const auto head = generate_head(conv, 100.0, seed, o.head);
          const auto markers = generate_markers(head, seed);
          const std::string rec = "rec" + two_digits(r + 1);
          const std::string base = subject + "/" + rec;
          std::vector<std::string> files;
          write_wav16((root / (base + ".wav")).string(), record_channels(s0, s1, sr, seed, 3, o.speech), sr);
          files.push_back(base + ".wav");
          {
            const auto names = marker_names();
            const int64_t T = markers.positions.size(0);
            const double* x = markers.positions.data_ptr<double>();
            Text t;
            t.str("time");
            for (const auto& n : names) t.ch(',').str(n).str("_x,").str(n).str("_y,").str(n).str("_z");
            t.ch('\n');
            t.raw().reserve(static_cast<size_t>(T) * 120);
            for (int64_t f = 0; f < T; ++f) {
              t.num(f / 100.0, 2);
              for (int64_t k = 0; k < 12; ++k) t.ch(',').num(x[f * 12 + k], 3);
              t.ch('\n');
            }
            t.save((root / (base + "_markers.csv")).string());
            files.push_back(base + "_markers.csv");
          }
          {
            const int64_t T = markers.relative.size(0);
            const double* r3 = markers.relative.data_ptr<double>();
            Text t;
            t.str("time,rx,ry,rz\n");
            for (int64_t f = 0; f < T; ++f)
              t.num(f / 100.0, 2).ch(',').num(r3[3 * f], 7).ch(',').num(r3[3 * f + 1], 7).ch(',').num(r3[3 * f + 2], 7).ch('\n');
            t.save((root / (base + "_head.csv")).string());
            files.push_back(base + "_head.csv");
          }
          write_turns((root / (base + "_turns.csv")).string(), conv.turns);
          files.push_back(base + "_turns.csv");
          if (o.truth) {
            write_truth((root / (base + "_prosody.csv")).string(), conv.prosody[0], D);
            files.push_back(base + "_prosody.csv");
          }
          return files;
        }});
      }
    }
  } else if (o.layout == Layout::kIemocap) {
    for (int64_t s = 0; s < o.subjects; ++s) {
      const std::string session = "Session" + std::to_string(s + 1);
      const fs::path dialog = root / session / "dialog";
      for (const char* sub : {"wav", "MOCAP_head", "transcriptions"}) make_dir(dialog / sub);
      if (o.truth) make_dir(dialog / "truth");
      for (int64_t r = 0; r < o.recordings; ++r) {
        tasks.push_back({[=, &o]() {
          const uint64_t seed = recording_seed(o, s, r);
          const bool wearer_female = r % 2 == 0;
          const auto female = make_subject(o.seed, 2 * s, 1), male = make_subject(o.seed, 2 * s + 1, 0);
          const auto& target = wearer_female ? female : male;
          const auto& partner = wearer_female ? male : female;
          const char wl = wearer_female ? 'F' : 'M', pl = wearer_female ? 'M' : 'F';
          const std::string name = "Ses" + two_digits(s + 1) + wl + "_impro" + two_digits(r + 1);
          const auto conv = generate_conversation(target, partner, D, seed, o.prosody);
          const auto s0 = synthesize_speech(conv.prosody[0], D, sr, derive_seed(seed, {20}), o.speech);
          const auto s1 = synthesize_speech(conv.prosody[1], D, sr, derive_seed(seed, {21}), o.speech);
          auto mics = record_channels(s0, s1, sr, seed, 2, o.speech);
          if (!wearer_female) mics = mics.flip(0).contiguous();  // channel 0 is always the F actor
          std::vector<std::string> files;
          const std::string rel = session + "/dialog/";
          write_wav16((dialog / "wav" / (name + ".wav")).string(), mics, sr);
          files.push_back(rel + "wav/" + name + ".wav");
          {
            const double fps = 120.0;
            const auto head = generate_head(conv, fps, seed, o.head);
            const int64_t T = head.rotvec.size(0);
            // (pitch, roll, yaw) in degrees: the extrinsic "xzy" sequence that
            // motion::read_iemocap_head assumes (R = Ry(yaw) Rz(roll) Rx(pitch)).
            const auto angles = motion::matrix_to_euler(motion::rotvec_to_matrix(head.rotvec), "xzy", true)
                                    .contiguous();
            const double* an = angles.data_ptr<double>();
            const double* tr = head.translation.data_ptr<double>();
            Text t;
            t.str("Frame# Time pitch roll yaw tra_x tra_y tra_z\n");
            t.raw().reserve(static_cast<size_t>(T) * 70);
            // Frame# from 1 with Time = Frame# / fps, as in the corpus: the row of Frame# f
            // carries the generated pose at time f / fps (generated frame 0, at time 0, has no row).
            for (int64_t f = 1; f < T; ++f) {
              t.integer(f).ch(' ').num(f / fps, 4);
              for (int a = 0; a < 3; ++a) t.ch(' ').num(an[3 * f + a], 4);
              for (int a = 0; a < 3; ++a) t.ch(' ').num(tr[3 * f + a], 3);
              t.ch('\n');
            }
            t.save((dialog / "MOCAP_head" / (name + ".txt")).string());
            files.push_back(rel + "MOCAP_head/" + name + ".txt");
          }
          {
            Rng rng(derive_seed(seed, {30}));
            int count[2] = {0, 0};
            Text t;
            for (const auto& turn : conv.turns) {
              std::vector<bool> ends;
              auto words = words_in(conv.prosody[turn.speaker], turn.start, turn.end, rng, &ends);
              if (words.empty()) continue;
              std::string text;
              for (size_t i = 0; i < words.size(); ++i) {
                std::string w = words[i].text;
                if (i == 0) w[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(w[0])));
                text += (i ? " " : "") + w + (i + 1 == words.size() ? "." : ends[i] ? "," : "");
              }
              char head[96];
              std::snprintf(head, sizeof head, "%s_%c%03d [%08.4f-%08.4f]: ", name.c_str(),
                            turn.speaker == 0 ? wl : pl, count[turn.speaker]++, turn.start, turn.end);
              t.str(head).str(text).ch('\n');
            }
            t.save((dialog / "transcriptions" / (name + ".txt")).string());
            files.push_back(rel + "transcriptions/" + name + ".txt");
          }
          if (o.truth) {
            write_truth((dialog / "truth" / (name + "_prosody.csv")).string(), conv.prosody[0], D);
            files.push_back(rel + "truth/" + name + "_prosody.csv");
          }
          return files;
        }});
      }
    }
  } else {
    for (const char* sub : {"Audio", "Motion", "Transcripts"}) make_dir(root / sub);
    if (o.truth) make_dir(root / "Truth");
    for (int64_t s = 0; s < o.subjects; ++s) {
      for (int64_t r = 0; r < o.recordings; ++r) {
        const int64_t take = s * o.recordings + r + 1;
        tasks.push_back({[=, &o]() {
          const uint64_t seed = recording_seed(o, s, r);
          const auto actor = make_subject(o.seed, s, 0);
          const auto partner = make_subject(o.seed, 5000 + take);
          char nb[32];
          std::snprintf(nb, sizeof nb, "Recording_%03lld", static_cast<long long>(take));
          const std::string name = nb;
          const auto conv = generate_conversation(actor, partner, D, seed, o.prosody);
          const auto s0 = synthesize_speech(conv.prosody[0], D, sr, derive_seed(seed, {20}), o.speech);
          const auto s1 = synthesize_speech(conv.prosody[1], D, sr, derive_seed(seed, {21}), o.speech);
          std::vector<std::string> files;
          write_wav16((root / "Audio" / (name + ".wav")).string(), record_channels(s0, s1, sr, seed, 1, o.speech), sr);
          files.push_back("Audio/" + name + ".wav");
          const auto head = generate_head(conv, 60.0, seed, o.head);
          {
            const std::string text = format_body_bvh(generate_body(conv, head, seed));
            core::write_file_atomic((root / "Motion" / (name + ".bvh")).string(),
                                    [&](std::ostream& os) { os.write(text.data(), static_cast<std::streamsize>(text.size())); }, true);
          }
          files.push_back("Motion/" + name + ".bvh");
          {
            Rng rng(derive_seed(seed, {30}));
            nlohmann::json results = nlohmann::json::array();
            for (const auto& turn : conv.turns) {
              if (turn.speaker != 0) continue;
              std::vector<bool> ends;
              const auto words = words_in(conv.prosody[0], turn.start, turn.end, rng, &ends);
              size_t i = 0;
              while (i < words.size()) {  // one result per phrase
                nlohmann::json ws = nlohmann::json::array();
                std::string transcript;
                for (; i < words.size(); ++i) {
                  ws.push_back({{"start_time", seconds_string(words[i].start)},
                                {"end_time", seconds_string(words[i].end)},
                                {"word", words[i].text}});
                  transcript += (transcript.empty() ? "" : " ") + words[i].text;
                  if (ends[i]) {
                    ++i;
                    break;
                  }
                }
                results.push_back({{"alternatives",
                                    nlohmann::json::array({{{"transcript", transcript},
                                                            {"confidence", 0.9},
                                                            {"words", ws}}})}});
              }
            }
            const std::string text = results.dump(2) + "\n";
            core::write_file_atomic((root / "Transcripts" / (name + ".json")).string(),
                                    [&](std::ostream& os) { os << text; });
            files.push_back("Transcripts/" + name + ".json");
          }
          if (o.truth) {
            write_truth((root / "Truth" / (name + "_prosody.csv")).string(), conv.prosody[0], D);
            files.push_back("Truth/" + name + "_prosody.csv");
          }
          return files;
        }});
      }
    }
  }

  std::vector<std::vector<std::string>> files;
  run_tasks(tasks, o.jobs, files);
  CorpusSummary summary;
  for (auto& f : files) summary.files.insert(summary.files.end(), f.begin(), f.end());
  summary.recordings = static_cast<int64_t>(tasks.size());
  summary.seconds = D * static_cast<double>(tasks.size());
  return summary;
}

}  // namespace motion::data::synth
