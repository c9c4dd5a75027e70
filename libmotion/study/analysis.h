#pragma once
// The analysis of a study's answers (thesis §4.5.2, Figs. 4.6 and 4.9): raters excluded by the
// hidden duplicate, per-condition mean, median and 95 % interval, paired t-tests and Wilcoxon
// signed-rank tests with Holm's correction for the MUSHRA pairs the study names, and A/B
// preferences with binomial tests against 50 % (Holm over the A/B pairs). Written as results.md,
// results.json, mushra.svg (boxplots with the pairs' p-values) and ab.svg (preference bars with
// the 50 % line). docs/study.md defines each figure. No LibTorch.
#include <map>
#include <string>
#include <vector>

#include "libmotion/study/definition.h"
#include "libmotion/study/stats.h"
#include "libmotion/study/store.h"

namespace motion::study {

struct ConditionSummary {
  std::string condition;
  Describe stats;
  std::vector<double> values;  // the ratings summarised
};

struct PairComparison {
  std::string a, b;
  int64_t n = 0;            // (rater, page) pairs rated for both
  double mean_difference = 0;  // mean of a - b
  TestResult t, wilcoxon;
  double t_holm = 0, wilcoxon_holm = 0;
};

struct Preference {
  std::string a, b;
  int64_t prefer_a = 0, prefer_b = 0, no_preference = 0;
  TestResult binomial;  // prefer_a of prefer_a + prefer_b against p = 0.5
  double holm = 0;
};

struct Analysis {
  std::string study;
  std::vector<std::string> raters;             // every rater in the answers
  std::map<std::string, int64_t> failures;     // failing attention pages per rater
  std::vector<std::string> excluded;           // raters left out of everything below
  std::vector<ConditionSummary> conditions;    // in the study's order (then any others, sorted)
  std::vector<PairComparison> pairs;
  std::vector<Preference> preferences;
};

// ShapeError when a named pair has fewer than 2 complete pairs of ratings, or nothing is left
// after the exclusions.
Analysis analyse(const Study& study, const std::vector<AnswerRow>& rows);

// results.md, results.json, mushra.svg (when MUSHRA answers exist) and ab.svg (when A/B answers
// exist) in `folder` (created), each written atomically.
void write_analysis(const Analysis& analysis, const Study& study, const std::string& folder);

}  // namespace motion::study
