#include "libmotion/data/recording.h"

#include <cmath>

#include "libmotion/core/error.h"

namespace motion::data {

void Recording::validate() const {
  const std::string who = "recording " + subject + "/" + id + ": ";
  // fps 0: not known (NPY/CSV arrays carry no time base); nothing that cuts items uses it.
  if (!(fps >= 0) || !std::isfinite(fps)) throw ShapeError(who + "fps must be >= 0 (0: not known)");
  if (!motion.defined() || motion.dim() != 2) throw ShapeError(who + "motion must be [T, D]");
  const int64_t T = motion.size(0);
  if (!features.defined() || features.dim() != 2 || features.size(0) != T)
    throw ShapeError(who + "features must be [T, F] with T = " + std::to_string(T));
  if (!speaking.defined() || speaking.dim() != 1 || speaking.size(0) != T ||
      speaking.scalar_type() != torch::kBool)
    throw ShapeError(who + "speaking must be a [T] bool mask");
  if (!valid.defined() || valid.dim() != 1 || valid.size(0) != T ||
      valid.scalar_type() != torch::kBool)
    throw ShapeError(who + "valid must be a [T] bool mask");
  if (static_cast<int64_t>(motion_channels.size()) != motion.size(1))
    throw ShapeError(who + "one motion channel name per column needed");
}

}  // namespace motion::data
