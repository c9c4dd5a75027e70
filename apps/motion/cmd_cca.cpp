// `motion cca`: canonical correlations and local CCA (thesis eq. 3.7; docs/cca.md) of two CSV
// files with the same number of rows (frames), printed as JSON.
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/cca.h"

namespace {

struct Options {
  std::string x, y;
  int64_t k = 0;
  double reg = 0;  // analysis default: the plain (unregularised) CCA
  int64_t window = 300;
  int64_t hop = 150;
};

int run(const Options& o) {
  motion::eval::LocalCcaOptions lo;
  lo.window = o.window;
  lo.hop = o.hop;
  lo.k = o.k;
  lo.reg = o.reg;
  lo.validate();
  const motion::core::Table x = motion::core::read_csv(o.x);
  const motion::core::Table y = motion::core::read_csv(o.y);
  if (x.rows() == 0) throw motion::ParseError(o.x, 2, "no data rows after the header");
  if (y.rows() == 0) throw motion::ParseError(o.y, 2, "no data rows after the header");
  if (x.rows() != y.rows())
    throw motion::ShapeError("row counts differ: " + o.x + " has " + std::to_string(x.rows()) +
                             " rows, " + o.y + " has " + std::to_string(y.rows()));
  const int64_t n = x.rows(), dx = x.data.size(1), dy = y.data.size(1);
  if (n <= std::max(dx, dy))
    throw motion::ShapeError(std::to_string(n) + " rows are too few for CCA of " + o.x + " (" +
                             std::to_string(dx) + " columns) and " + o.y + " (" +
                             std::to_string(dy) + " columns): need more rows than columns");
  if (o.k > std::min(dx, dy))
    throw motion::UsageError("--k " + std::to_string(o.k) + " exceeds min(" + std::to_string(dx) +
                             ", " + std::to_string(dy) + ") columns of " + o.x + " and " + o.y);
  if (n < o.window)
    throw motion::ShapeError(o.x + " and " + o.y + " have " + std::to_string(n) +
                             " rows, fewer than one window of " + std::to_string(o.window) +
                             " (--window)");
  const auto r = motion::eval::local_cca(x.data, y.data, lo);
  const torch::Tensor rho = r.correlations.contiguous();
  nlohmann::json j;
  j["canonical_correlations"] =
      std::vector<double>(rho.data_ptr<double>(), rho.data_ptr<double>() + rho.numel());
  j["local_cca"] = r.score;
  j["windows"] = r.windows;
  motion::app::print_json(j);
  return 0;
}

motion::app::Registrar reg(
    "cca", "Canonical correlations and local CCA of two CSV files (JSON)",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Options>();
      sub.add_option("--x", o->x, "First view: CSV with a header row, one frame per row")
          ->required();
      sub.add_option("--y", o->y, "Second view: CSV with the same number of rows")->required();
      sub.add_option("--k", o->k, "Canonical pairs (0 = min of the column counts)")
          ->capture_default_str();
      sub.add_option("--reg", o->reg,
                     "Ridge added to both covariances (0 = plain CCA, the analysis default)")
          ->capture_default_str();
      sub.add_option("--window", o->window, "Local CCA window, frames")
          ->capture_default_str();
      sub.add_option("--hop", o->hop, "Local CCA hop between window starts, frames")
          ->capture_default_str();
      return [o]() { return run(*o); };
    });

}  // namespace
