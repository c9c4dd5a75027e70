// `motion peaks --in X.csv [--column C]`: AMPD peaks of one column (docs/metrics.md) as JSON.
#include <torch/torch.h>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/peaks.h"

namespace {

struct Options {
  std::string in, column;
  int64_t max_scale = 0;
  bool no_detrend = false;
};

motion::app::Registrar reg(
    "peaks", "AMPD peak frames of one column of a CSV/NPY table, as JSON {\"peaks\": [...]}",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Options>();
      sub.add_option("--in", o->in, "Table (.csv with a header, or .npy)")->required();
      sub.add_option("--column", o->column, "Column name (or 0-based index); default the first data column");
      sub.add_option("--max-scale", o->max_scale, "Largest AMPD scale searched (default: the paper's ceil(N/2)-1)");
      sub.add_flag("--no-detrend", o->no_detrend, "Skip the linear detrending");
      return [o] {
        auto t = motion::core::read_table(o->in);
        int64_t col = -1;
        if (o->column.empty()) {
          // First column that is not a time or frame counter.
          for (int64_t c = 0; c < static_cast<int64_t>(t.columns.size()) && col < 0; ++c)
            if (t.columns[c] != "time" && t.columns[c] != "frame") col = c;
          if (col < 0) throw motion::ParseError(o->in, 1, "no data column");
        } else {
          auto it = std::find(t.columns.begin(), t.columns.end(), o->column);
          if (it != t.columns.end()) {
            col = it - t.columns.begin();
          } else if (!o->column.empty() && std::all_of(o->column.begin(), o->column.end(), ::isdigit)) {
            col = std::stoll(o->column);
            if (col >= static_cast<int64_t>(t.columns.size()))
              throw motion::UsageError(o->in + ": column index " + o->column + " out of range (" +
                                       std::to_string(t.columns.size()) + " columns)");
          } else {
            throw motion::UsageError(o->in + ": no column '" + o->column + "'");
          }
        }
        if (o->max_scale < 0) throw motion::UsageError("--max-scale must be >= 0");
        motion::eval::AmpdOptions ao;
        ao.detrend = !o->no_detrend;
        ao.max_scale = o->max_scale;
        auto r = motion::eval::ampd(t.data.select(1, col), ao);
        nlohmann::json j;
        j["peaks"] = r.peaks;
        j["column"] = t.columns[col];
        j["scale"] = r.scale;
        j["frames"] = t.rows();
        motion::app::print_json(j);
        return 0;
      };
    });

}  // namespace
