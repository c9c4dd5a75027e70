#pragma once
// The answers of a study in SQLite (Debian's libsqlite3): WAL journal, synchronous FULL, each
// submitted page committed in one transaction before the server answers, so that killing the
// server loses no submitted page. Raters are random tokens; nothing personal is stored.
//
// Tables: raters(token, created, code, finished), pages(token, idx, kind, clip, shown, pair_a,
// pair_b) — the plan of each rater, fixed when the rater starts —, submitted(token, idx, at),
// ratings(token, idx, clip, condition, score), choices(token, idx, clip, condition_a, condition_b,
// left, choice). No LibTorch.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "libmotion/study/definition.h"

struct sqlite3;

namespace motion::study {

// One row of the results CSV (`motion study export`), the input of the analysis.
struct AnswerRow {
  std::string rater, kind;  // kind: "mushra" or "ab"
  int64_t page = 0;
  std::string clip;
  std::string condition;    // mushra: the condition rated; ab: the pair's first condition
  double score = 0;         // mushra: 0..100
  std::string condition_b;  // ab: the pair's second condition
  std::string left;         // ab: the condition shown on the left
  std::string choice;       // ab: "a", "b" or "none"
};

class Store {
 public:
  // Opens (creating if needed) the database; IoError naming the file if it cannot.
  explicit Store(const std::string& path);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // A new rater with a fresh random token (128 bits from std::random_device) and its plan.
  std::string new_rater(const Study& study);
  bool has_rater(const std::string& token) const;
  std::vector<PagePlan> plan(const std::string& token) const;
  // The first page not yet submitted (== plan size when all are).
  int64_t next_page(const std::string& token) const;
  bool submitted(const std::string& token, int64_t page) const;

  // Stores a page's answers in one transaction. MUSHRA: one score per shown condition, in shown
  // order; A/B: choice "left", "right" or "none". UsageError (nothing stored) for an unknown token
  // or page, a page already submitted, a score outside [0, 100] or of the wrong count, a choice
  // not allowed.
  void submit_mushra(const std::string& token, int64_t page, const std::vector<double>& scores);
  void submit_ab(const std::string& token, int64_t page, const std::string& choice, bool no_preference_allowed);

  // The completion code of a rater who has submitted every page (created once, then the same).
  std::string completion_code(const std::string& token);

  std::vector<AnswerRow> answers() const;

 private:
  void exec(const std::string& sql) const;
  // Runs `work` in one IMMEDIATE transaction: committed when it returns, rolled back if it throws.
  void in_transaction(const std::function<void()>& work);
  std::string path_;
  sqlite3* db_ = nullptr;
};

// `bytes` random bytes from std::random_device as lower-case hex (rater tokens, codes, page names).
std::string random_hex(int bytes);

// Writes rows as CSV (header rater,kind,page,clip,condition,score,condition_b,left,choice),
// atomically; reads them back with a ParseError naming the file and line for a malformed row.
void write_answers_csv(const std::string& path, const std::vector<AnswerRow>& rows);
std::vector<AnswerRow> read_answers_csv(const std::string& path);

}  // namespace motion::study
