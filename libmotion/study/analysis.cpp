#include "libmotion/study/analysis.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/eval/svg.h"

namespace motion::study {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

std::string fmt(double v, int digits = 3) {
  if (std::isnan(v)) return "n/a";
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

std::string fmt_p(double p) {
  if (std::isnan(p)) return "n/a";
  if (p < 0.001) {
    std::ostringstream o;
    o.precision(2);
    o << std::scientific << p;
    return o.str();
  }
  return fmt(p, 3);
}

json num(double v) { return std::isnan(v) ? json(nullptr) : json(v); }

json test_json(const TestResult& t) {
  return {{"statistic", num(t.statistic)}, {"p", num(t.p)}, {"n", t.n}, {"method", t.method}};
}

}  // namespace

Analysis analyse(const Study& study, const std::vector<AnswerRow>& rows) {
  Analysis a;
  a.study = study.name;
  std::set<std::string> raters;
  for (const auto& r : rows) raters.insert(r.rater);
  a.raters.assign(raters.begin(), raters.end());
  // Attention: on every MUSHRA page with the hidden duplicate, the two ratings of the same motion
  // may differ by at most max_difference.
  std::map<std::pair<std::string, int64_t>, std::map<std::string, double>> pages;  // (rater, page) -> scores
  for (const auto& r : rows)
    if (r.kind == "mushra") pages[{r.rater, r.page}][r.condition] = r.score;
  for (const auto& rt : a.raters) a.failures[rt] = 0;
  if (!study.mushra.duplicate.empty()) {
    const std::string dup = duplicate_name(study.mushra.duplicate);
    for (const auto& [key, scores] : pages) {
      const auto x = scores.find(study.mushra.duplicate), y = scores.find(dup);
      if (x == scores.end() || y == scores.end()) continue;
      if (std::fabs(x->second - y->second) > study.mushra.max_difference) ++a.failures[key.first];
    }
  }
  std::set<std::string> excluded;
  for (const auto& [rt, n] : a.failures)
    if (n > study.mushra.max_failures) excluded.insert(rt);
  a.excluded.assign(excluded.begin(), excluded.end());
  if (excluded.size() == raters.size() && !raters.empty())
    throw ShapeError("study analysis: every rater is excluded by the attention check");

  // Per-condition statistics over every kept (rater, page) rating; the duplicate is not a condition.
  std::map<std::string, std::vector<double>> by_condition;
  for (const auto& [key, scores] : pages) {
    if (excluded.count(key.first)) continue;
    for (const auto& [cond, v] : scores)
      if (study.mushra.duplicate.empty() || cond != duplicate_name(study.mushra.duplicate))
        by_condition[cond].push_back(v);
  }
  std::vector<std::string> order = study.mushra.conditions;
  for (const auto& [cond, v] : by_condition)
    if (std::find(order.begin(), order.end(), cond) == order.end()) order.push_back(cond);
  for (const auto& cond : order)
    if (by_condition.count(cond)) a.conditions.push_back({cond, describe(by_condition[cond]), by_condition[cond]});

  for (const auto& [ca, cb] : study.mushra.pairs) {
    PairComparison c;
    c.a = ca;
    c.b = cb;
    std::vector<double> xa, xb;
    for (const auto& [key, scores] : pages) {
      if (excluded.count(key.first)) continue;
      const auto i = scores.find(ca), j = scores.find(cb);
      if (i != scores.end() && j != scores.end()) {
        xa.push_back(i->second);
        xb.push_back(j->second);
      }
    }
    c.n = static_cast<int64_t>(xa.size());
    if (c.n < 2)
      throw ShapeError("study analysis: pair [" + ca + ", " + cb + "] has " + std::to_string(c.n) +
                       " complete pairs of ratings; at least 2 are needed");
    double sum = 0;
    for (size_t i = 0; i < xa.size(); ++i) sum += xa[i] - xb[i];
    c.mean_difference = sum / static_cast<double>(c.n);
    c.t = paired_t_test(xa, xb);
    bool any_difference = false;
    for (size_t i = 0; i < xa.size(); ++i) any_difference = any_difference || xa[i] != xb[i];
    if (any_difference) {
      c.wilcoxon = wilcoxon_signed_rank(xa, xb);
    } else {
      c.wilcoxon.p = std::numeric_limits<double>::quiet_NaN();
      c.wilcoxon.method = "wilcoxon (no difference)";
    }
    a.pairs.push_back(std::move(c));
  }
  std::vector<double> tp, wp;
  for (const auto& c : a.pairs) {
    tp.push_back(c.t.p);
    wp.push_back(c.wilcoxon.p);
  }
  const auto th = holm(tp), wh = holm(wp);
  for (size_t i = 0; i < a.pairs.size(); ++i) {
    a.pairs[i].t_holm = th[i];
    a.pairs[i].wilcoxon_holm = wh[i];
  }

  for (const auto& [ca, cb] : study.ab.pairs) {
    Preference p;
    p.a = ca;
    p.b = cb;
    for (const auto& r : rows) {
      if (r.kind != "ab" || excluded.count(r.rater)) continue;
      if (r.condition == ca && r.condition_b == cb) {
        if (r.choice == "a") ++p.prefer_a;
        else if (r.choice == "b") ++p.prefer_b;
        else ++p.no_preference;
      }
    }
    if (p.prefer_a + p.prefer_b > 0) {
      p.binomial = binomial_test(p.prefer_a, p.prefer_a + p.prefer_b, 0.5);
    } else {
      p.binomial.p = std::numeric_limits<double>::quiet_NaN();
      p.binomial.method = "binomial (no preferences)";
    }
    a.preferences.push_back(std::move(p));
  }
  std::vector<double> bp;
  for (const auto& p : a.preferences) bp.push_back(p.binomial.p);
  const auto bh = holm(bp);
  for (size_t i = 0; i < a.preferences.size(); ++i) a.preferences[i].holm = bh[i];
  return a;
}

namespace {

// Fig. 4.6's layout: a boxplot per condition (box: quartiles, line: median, diamond: mean,
// whiskers to the furthest rating within 1.5 IQR, dots beyond), brackets between the tested
// pairs with their Holm-corrected t-test p-values.
std::string mushra_svg(const Analysis& a, const Study& study) {
  const double w = 120.0 * static_cast<double>(a.conditions.size()) + 120, plot_top = 60 + 28.0 * a.pairs.size();
  const double h = plot_top + 360, x0 = 70, y_lo = plot_top + 300, y_hi = plot_top;
  eval::Svg svg(w, h);
  auto y = [&](double v) { return y_lo - (y_lo - y_hi) * v / 100.0; };
  svg.text(w / 2, 24, study.mushra.question.empty() ? "MUSHRA ratings" : study.mushra.question, 14, "middle");
  for (double t = 0; t <= 100; t += 20) {
    svg.line(x0 - 5, y(t), w - 20, y(t), "#dddddd");
    svg.text(x0 - 8, y(t) + 4, fmt(t, 0), 11, "end");
  }
  svg.text(18, (y_lo + y_hi) / 2, "rating", 12, "middle", -90);
  std::map<std::string, double> cx;
  const auto& colors = eval::palette();
  for (size_t i = 0; i < a.conditions.size(); ++i) {
    const auto& c = a.conditions[i];
    const double x = x0 + 60 + 120.0 * static_cast<double>(i);
    cx[c.condition] = x;
    const auto& s = c.stats;
    const double iqr = s.q3 - s.q1;
    double lo = s.q1, hi = s.q3;
    for (double v : c.values) {
      if (v >= s.q1 - 1.5 * iqr) lo = std::min(lo, v);
      if (v <= s.q3 + 1.5 * iqr) hi = std::max(hi, v);
    }
    for (double v : c.values)
      if (v < lo || v > hi) svg.circle(x, y(v), 2.5, "#666666");
    const std::string col = colors[i % colors.size()];
    svg.line(x, y(lo), x, y(s.q1), "#333333");
    svg.line(x, y(s.q3), x, y(hi), "#333333");
    svg.line(x - 15, y(lo), x + 15, y(lo), "#333333");
    svg.line(x - 15, y(hi), x + 15, y(hi), "#333333");
    svg.rect(x - 35, y(s.q3), 70, std::max(1.0, y(s.q1) - y(s.q3)), col, 0.45, "#333333");
    svg.line(x - 35, y(s.median), x + 35, y(s.median), "#000000", 2);
    svg.circle(x, y(s.mean), 4, "#000000");
    svg.text(x, y_lo + 20, c.condition, 12, "middle");
    svg.text(x, y_lo + 36, "n=" + std::to_string(s.n), 10, "middle");
  }
  for (size_t k = 0; k < a.pairs.size(); ++k) {
    const auto& p = a.pairs[k];
    if (!cx.count(p.a) || !cx.count(p.b)) continue;
    const double ya = 50 + 28.0 * static_cast<double>(k);
    svg.line(cx[p.a], ya + 8, cx[p.a], ya, "#333333");
    svg.line(cx[p.a], ya, cx[p.b], ya, "#333333");
    svg.line(cx[p.b], ya, cx[p.b], ya + 8, "#333333");
    svg.text((cx[p.a] + cx[p.b]) / 2, ya - 3, "p = " + fmt_p(p.t_holm), 10, "middle");
  }
  return svg.str();
}

// Fig. 4.9's layout: one horizontal bar per A/B pair split into "prefer a", "no preference" and
// "prefer b" shares, the 50 % line dashed, the binomial test's Holm-corrected p-value beside it.
std::string ab_svg(const Analysis& a, const Study& study) {
  const double w = 900, h = 80 + 50.0 * static_cast<double>(a.preferences.size()), x0 = 180, x1 = 760;
  eval::Svg svg(w, h);
  svg.text(w / 2, 24, study.ab.question.empty() ? "A/B preferences" : study.ab.question, 14, "middle");
  auto x = [&](double f) { return x0 + (x1 - x0) * f; };
  for (size_t k = 0; k < a.preferences.size(); ++k) {
    const auto& p = a.preferences[k];
    const double total = static_cast<double>(p.prefer_a + p.prefer_b + p.no_preference);
    const double y = 50 + 50.0 * static_cast<double>(k);
    if (total > 0) {
      const double fa = static_cast<double>(p.prefer_a) / total, fn = static_cast<double>(p.no_preference) / total;
      svg.rect(x(0), y, x(fa) - x(0), 30, "#1f77b4", 0.8);
      svg.rect(x(fa), y, x(fa + fn) - x(fa), 30, "#bbbbbb", 0.8);
      svg.rect(x(fa + fn), y, x(1) - x(fa + fn), 30, "#ff7f0e", 0.8);
      svg.text(x(0) + 4, y + 20, fmt(100 * fa, 0) + " %", 11);
      svg.text(x(1) - 4, y + 20, fmt(100 * (1 - fa - fn), 0) + " %", 11, "end");
    }
    svg.text(x0 - 8, y + 20, p.a, 12, "end");
    svg.text(x1 + 8, y + 12, p.b, 12);
    svg.text(x1 + 8, y + 27, "p = " + fmt_p(p.holm), 10);
  }
  svg.line(x(0.5), 40, x(0.5), h - 20, "#000000", 1.5, "6,4");
  svg.text(x(0.5), h - 6, "50 %", 11, "middle");
  return svg.str();
}

}  // namespace

void write_analysis(const Analysis& a, const Study& study, const std::string& folder) {
  fs::create_directories(folder);
  json j;
  j["study"] = a.study;
  j["raters"] = a.raters;
  j["excluded"] = a.excluded;
  j["attention_failures"] = a.failures;
  j["attention"] = {{"duplicate", study.mushra.duplicate},
                    {"max_difference", study.mushra.max_difference},
                    {"max_failures", study.mushra.max_failures}};
  for (const auto& c : a.conditions)
    j["conditions"].push_back({{"condition", c.condition}, {"n", c.stats.n}, {"mean", c.stats.mean},
                               {"median", c.stats.median}, {"sd", num(c.stats.sd)},
                               {"ci95", {num(c.stats.ci_low), num(c.stats.ci_high)}},
                               {"quartiles", {c.stats.q1, c.stats.q3}}});
  for (const auto& p : a.pairs)
    j["pairs"].push_back({{"a", p.a}, {"b", p.b}, {"n", p.n}, {"mean_difference", p.mean_difference},
                          {"t", test_json(p.t)}, {"t_holm", num(p.t_holm)},
                          {"wilcoxon", test_json(p.wilcoxon)}, {"wilcoxon_holm", num(p.wilcoxon_holm)}});
  for (const auto& p : a.preferences)
    j["preferences"].push_back({{"a", p.a}, {"b", p.b}, {"prefer_a", p.prefer_a}, {"prefer_b", p.prefer_b},
                                {"no_preference", p.no_preference}, {"binomial", test_json(p.binomial)},
                                {"holm", num(p.holm)}});
  std::ostringstream md;
  md << "# " << study.title << ": results\n\n";
  md << a.raters.size() << " raters, " << a.excluded.size() << " excluded";
  if (!study.mushra.duplicate.empty())
    md << " (hidden duplicate of " << study.mushra.duplicate << " rated more than "
       << fmt(study.mushra.max_difference, 0) << " apart on more than " << study.mushra.max_failures << " page(s))";
  md << ".\n\n";
  if (!a.conditions.empty()) {
    md << "## MUSHRA: " << study.mushra.question << "\n\n![ratings](mushra.svg)\n\n"
       << "| condition | n | mean | median | 95 % CI of the mean |\n|---|---|---|---|---|\n";
    for (const auto& c : a.conditions)
      md << "| " << c.condition << " | " << c.stats.n << " | " << fmt(c.stats.mean, 1) << " | " << fmt(c.stats.median, 1)
         << " | " << fmt(c.stats.ci_low, 1) << " – " << fmt(c.stats.ci_high, 1) << " |\n";
    if (!a.pairs.empty()) {
      md << "\nPaired tests (Holm-corrected over " << a.pairs.size() << " pairs):\n\n"
         << "| a | b | n | mean a − b | t | p (t) | p Holm (t) | p (Wilcoxon) | p Holm (Wilcoxon) |\n"
         << "|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& p : a.pairs)
        md << "| " << p.a << " | " << p.b << " | " << p.n << " | " << fmt(p.mean_difference, 2) << " | "
           << fmt(p.t.statistic, 3) << " | " << fmt_p(p.t.p) << " | " << fmt_p(p.t_holm) << " | " << fmt_p(p.wilcoxon.p)
           << " | " << fmt_p(p.wilcoxon_holm) << " |\n";
    }
    core::write_file_atomic(folder + "/mushra.svg", [&](std::ostream& o) { o << mushra_svg(a, study); });
  }
  if (!a.preferences.empty()) {
    md << "\n## A/B: " << study.ab.question << "\n\n![preferences](ab.svg)\n\n"
       << "| a | b | prefer a | no preference | prefer b | p (binomial) | p Holm |\n|---|---|---|---|---|---|---|\n";
    for (const auto& p : a.preferences)
      md << "| " << p.a << " | " << p.b << " | " << p.prefer_a << " | " << p.no_preference << " | " << p.prefer_b
         << " | " << fmt_p(p.binomial.p) << " | " << fmt_p(p.holm) << " |\n";
    core::write_file_atomic(folder + "/ab.svg", [&](std::ostream& o) { o << ab_svg(a, study); });
  }
  core::write_file_atomic(folder + "/results.json", [&](std::ostream& o) { o << j.dump(2) << "\n"; });
  core::write_file_atomic(folder + "/results.md", [&](std::ostream& o) { o << md.str(); });
}

}  // namespace motion::study
