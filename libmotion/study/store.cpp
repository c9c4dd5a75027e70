#include "libmotion/study/store.h"

#include <sqlite3.h>

#include <cmath>
#include <random>
#include <sstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/line_reader.h"

namespace motion::study {
namespace {

// A prepared statement, finalised on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const std::string& sql, const std::string& file) : db_(db), file_(file) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s_, nullptr) != SQLITE_OK)
      throw IoError(file, std::string("SQLite: ") + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.c_str(), -1, SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, int64_t v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  // true while a row is available
  bool step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw IoError(file_, std::string("SQLite: ") + sqlite3_errmsg(db_));
  }
  std::string text(int i) const {
    const auto* p = sqlite3_column_text(s_, i);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  int64_t integer(int i) const { return sqlite3_column_int64(s_, i); }
  double real(int i) const { return sqlite3_column_double(s_, i); }

 private:
  sqlite3* db_;
  std::string file_;
  sqlite3_stmt* s_ = nullptr;
};


std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + v[i];
  return out;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : s) {
    if (ch == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  out.push_back(cur);
  return out;
}

}  // namespace

std::string random_hex(int bytes) {
  std::random_device rd;
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (int i = 0; i < bytes; ++i) {
    const unsigned v = rd() & 0xffu;
    out += digits[v >> 4];
    out += digits[v & 15];
  }
  return out;
}

Store::Store(const std::string& path) : path_(path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "cannot open";
    sqlite3_close(db_);
    throw IoError(path, "SQLite: " + msg);
  }
  sqlite3_busy_timeout(db_, 5000);
  exec("PRAGMA journal_mode=WAL");
  exec("PRAGMA synchronous=FULL");
  exec("CREATE TABLE IF NOT EXISTS raters(token TEXT PRIMARY KEY, created TEXT NOT NULL, code TEXT)");
  exec("CREATE TABLE IF NOT EXISTS pages(token TEXT NOT NULL, idx INTEGER NOT NULL, kind TEXT NOT NULL, "
       "clip TEXT NOT NULL, shown TEXT NOT NULL, pair_a TEXT, pair_b TEXT, PRIMARY KEY(token, idx))");
  exec("CREATE TABLE IF NOT EXISTS submitted(token TEXT NOT NULL, idx INTEGER NOT NULL, at TEXT NOT NULL, "
       "PRIMARY KEY(token, idx))");
  exec("CREATE TABLE IF NOT EXISTS ratings(token TEXT NOT NULL, idx INTEGER NOT NULL, clip TEXT NOT NULL, "
       "condition TEXT NOT NULL, score REAL NOT NULL)");
  exec("CREATE TABLE IF NOT EXISTS choices(token TEXT NOT NULL, idx INTEGER NOT NULL, clip TEXT NOT NULL, "
       "condition_a TEXT NOT NULL, condition_b TEXT NOT NULL, left TEXT NOT NULL, choice TEXT NOT NULL)");
}

Store::~Store() { sqlite3_close(db_); }

void Store::in_transaction(const std::function<void()>& work) {
  exec("BEGIN IMMEDIATE");
  try {
    work();
    exec("COMMIT");
  } catch (...) {
    exec("ROLLBACK");
    throw;
  }
}

void Store::exec(const std::string& sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "error";
    sqlite3_free(err);
    throw IoError(path_, "SQLite: " + msg + " (in: " + sql.substr(0, 60) + ")");
  }
}

std::string Store::new_rater(const Study& study) {
  const std::string token = random_hex(16);
  const auto pages = plan_pages(study, token);
  in_transaction([&] {
    Stmt(db_, "INSERT INTO raters(token, created) VALUES(?, datetime('now'))", path_).bind(1, token).step();
    for (size_t i = 0; i < pages.size(); ++i) {
      const auto& p = pages[i];
      Stmt s(db_, "INSERT INTO pages VALUES(?, ?, ?, ?, ?, ?, ?)", path_);
      s.bind(1, token).bind(2, static_cast<int64_t>(i)).bind(3, std::string(p.kind == PagePlan::Kind::kMushra ? "mushra" : "ab"));
      s.bind(4, p.clip).bind(5, join(p.shown)).bind(6, p.pair.first).bind(7, p.pair.second).step();
    }
  });
  return token;
}

bool Store::has_rater(const std::string& token) const {
  Stmt s(db_, "SELECT 1 FROM raters WHERE token = ?", path_);
  return s.bind(1, token).step();
}

std::vector<PagePlan> Store::plan(const std::string& token) const {
  Stmt s(db_, "SELECT kind, clip, shown, pair_a, pair_b FROM pages WHERE token = ? ORDER BY idx", path_);
  s.bind(1, token);
  std::vector<PagePlan> out;
  while (s.step()) {
    PagePlan p;
    p.kind = s.text(0) == "mushra" ? PagePlan::Kind::kMushra : PagePlan::Kind::kAb;
    p.clip = s.text(1);
    p.shown = split(s.text(2), ',');
    p.pair = {s.text(3), s.text(4)};
    out.push_back(std::move(p));
  }
  return out;
}

int64_t Store::next_page(const std::string& token) const {
  const auto n = static_cast<int64_t>(plan(token).size());
  for (int64_t i = 0; i < n; ++i)
    if (!submitted(token, i)) return i;
  return n;
}

bool Store::submitted(const std::string& token, int64_t page) const {
  Stmt s(db_, "SELECT 1 FROM submitted WHERE token = ? AND idx = ?", path_);
  return s.bind(1, token).bind(2, page).step();
}

namespace {
void check_page(const std::vector<PagePlan>& plan, int64_t page, const std::string& token, PagePlan::Kind kind) {
  if (plan.empty()) throw UsageError("unknown rater token");
  if (page < 0 || page >= static_cast<int64_t>(plan.size()))
    throw UsageError("rater " + token.substr(0, 8) + "…: no page " + std::to_string(page));
  if (plan[static_cast<size_t>(page)].kind != kind)
    throw UsageError("page " + std::to_string(page) + " is not a " +
                     (kind == PagePlan::Kind::kMushra ? "MUSHRA" : "A/B") + " page");
}
}  // namespace

void Store::submit_mushra(const std::string& token, int64_t page, const std::vector<double>& scores) {
  const auto pl = plan(token);
  check_page(pl, page, token, PagePlan::Kind::kMushra);
  const auto& p = pl[static_cast<size_t>(page)];
  if (scores.size() != p.shown.size())
    throw UsageError("page " + std::to_string(page) + ": expected " + std::to_string(p.shown.size()) +
                     " ratings, got " + std::to_string(scores.size()));
  for (double v : scores)
    if (!(v >= 0 && v <= 100) || std::floor(v) != v)
      throw UsageError("page " + std::to_string(page) + ": a rating must be a whole number in 0..100");
  in_transaction([&] {
    if (submitted(token, page)) throw UsageError("page " + std::to_string(page) + " was already submitted");
    Stmt(db_, "INSERT INTO submitted VALUES(?, ?, datetime('now'))", path_).bind(1, token).bind(2, page).step();
    for (size_t i = 0; i < scores.size(); ++i)
      Stmt(db_, "INSERT INTO ratings VALUES(?, ?, ?, ?, ?)", path_)
          .bind(1, token).bind(2, page).bind(3, p.clip).bind(4, p.shown[i]).bind(5, scores[i]).step();
  });
}

void Store::submit_ab(const std::string& token, int64_t page, const std::string& choice, bool no_preference_allowed) {
  const auto pl = plan(token);
  check_page(pl, page, token, PagePlan::Kind::kAb);
  const auto& p = pl[static_cast<size_t>(page)];
  std::string c;
  if (choice == "left" || choice == "right") {
    const std::string& chosen = choice == "left" ? p.shown[0] : p.shown[1];
    c = chosen == p.pair.first ? "a" : "b";
  } else if (choice == "none" && no_preference_allowed) {
    c = "none";
  } else {
    throw UsageError("page " + std::to_string(page) + ": choice must be left or right" +
                     (no_preference_allowed ? " or none" : ""));
  }
  in_transaction([&] {
    if (submitted(token, page)) throw UsageError("page " + std::to_string(page) + " was already submitted");
    Stmt(db_, "INSERT INTO submitted VALUES(?, ?, datetime('now'))", path_).bind(1, token).bind(2, page).step();
    Stmt(db_, "INSERT INTO choices VALUES(?, ?, ?, ?, ?, ?, ?)", path_)
        .bind(1, token).bind(2, page).bind(3, p.clip).bind(4, p.pair.first).bind(5, p.pair.second)
        .bind(6, p.shown[0]).bind(7, c).step();
  });
}

std::string Store::completion_code(const std::string& token) {
  const auto n = static_cast<int64_t>(plan(token).size());
  if (n == 0) throw UsageError("unknown rater token");
  if (next_page(token) < n) throw UsageError("the study is not finished yet");
  {
    Stmt s(db_, "SELECT code FROM raters WHERE token = ?", path_);
    if (s.bind(1, token).step() && !s.text(0).empty()) return s.text(0);
  }
  const std::string code = random_hex(4);
  Stmt(db_, "UPDATE raters SET code = ? WHERE token = ? AND code IS NULL", path_).bind(1, code).bind(2, token).step();
  Stmt s(db_, "SELECT code FROM raters WHERE token = ?", path_);
  s.bind(1, token).step();
  return s.text(0);
}

std::vector<AnswerRow> Store::answers() const {
  std::vector<AnswerRow> out;
  {
    Stmt s(db_, "SELECT token, idx, clip, condition, score FROM ratings ORDER BY token, idx, rowid", path_);
    while (s.step()) {
      AnswerRow r;
      r.rater = s.text(0);
      r.kind = "mushra";
      r.page = s.integer(1);
      r.clip = s.text(2);
      r.condition = s.text(3);
      r.score = s.real(4);
      out.push_back(r);
    }
  }
  Stmt s(db_, "SELECT token, idx, clip, condition_a, condition_b, left, choice FROM choices ORDER BY token, idx", path_);
  while (s.step()) {
    AnswerRow r;
    r.rater = s.text(0);
    r.kind = "ab";
    r.page = s.integer(1);
    r.clip = s.text(2);
    r.condition = s.text(3);
    r.condition_b = s.text(4);
    r.left = s.text(5);
    r.choice = s.text(6);
    out.push_back(r);
  }
  return out;
}

void write_answers_csv(const std::string& path, const std::vector<AnswerRow>& rows) {
  core::write_file_atomic(path, [&](std::ostream& o) {
    o << "rater,kind,page,clip,condition,score,condition_b,left,choice\n";
    for (const auto& r : rows) {
      o << r.rater << ',' << r.kind << ',' << r.page << ',' << r.clip << ',' << r.condition << ',';
      if (r.kind == "mushra") o << r.score;
      o << ',' << r.condition_b << ',' << r.left << ',' << r.choice << '\n';
    }
  });
}

std::vector<AnswerRow> read_answers_csv(const std::string& path) {
  core::LineReader in(path);  // lines bounded by the input limits (docs/limits.md)
  std::string line;
  int64_t ln = 0;
  const std::string header = "rater,kind,page,clip,condition,score,condition_b,left,choice";
  if (!in.next(line)) throw ParseError(path, 1, "empty file; expected the header " + header);
  ++ln;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != header) throw ParseError(path, 1, "expected the header " + header);
  std::vector<AnswerRow> out;
  while (in.next(line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto f = split(line, ',');
    if (f.size() != 9) throw ParseError(path, ln, "expected 9 fields, got " + std::to_string(f.size()));
    AnswerRow r;
    r.rater = f[0];
    r.kind = f[1];
    r.clip = f[3];
    r.condition = f[4];
    r.condition_b = f[6];
    r.left = f[7];
    r.choice = f[8];
    try {
      size_t pos = 0;
      r.page = std::stoll(f[2], &pos);
      if (pos != f[2].size()) throw std::invalid_argument("page");
    } catch (const std::exception&) {
      throw ParseError(path, ln, "page '" + f[2] + "' is not an integer");
    }
    if (r.rater.empty() || r.clip.empty() || r.condition.empty())
      throw ParseError(path, ln, "rater, clip and condition must not be empty");
    if (r.kind == "mushra") {
      try {
        size_t pos = 0;
        r.score = std::stod(f[5], &pos);
        if (pos != f[5].size()) throw std::invalid_argument("score");
      } catch (const std::exception&) {
        throw ParseError(path, ln, "score '" + f[5] + "' is not a number");
      }
      if (!(r.score >= 0 && r.score <= 100)) throw ParseError(path, ln, "score " + f[5] + " is outside 0..100");
    } else if (r.kind == "ab") {
      if (r.condition_b.empty() || r.condition_b == r.condition)
        throw ParseError(path, ln, "an ab row needs two different conditions");
      if (r.choice != "a" && r.choice != "b" && r.choice != "none")
        throw ParseError(path, ln, "choice '" + r.choice + "' is not a, b or none");
      if (r.left != r.condition && r.left != r.condition_b)
        throw ParseError(path, ln, "left '" + r.left + "' is neither of the pair");
    } else {
      throw ParseError(path, ln, "kind '" + r.kind + "' is not mushra or ab");
    }
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace motion::study
