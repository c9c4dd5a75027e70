#include "recipes/common/models.h"

#include <filesystem>

namespace motion::recipes {
namespace fs = std::filesystem;

std::string data_root() {
  static const std::string root = [] {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      const fs::path installed = exe.parent_path().parent_path() / "share" / "libmotion";
      if (fs::is_directory(installed / "models", ec)) return installed.string();
    }
    return fs::path(MOTION_RECIPE_SOURCE_DIR).parent_path().string();
  }();
  return root;
}

std::string models_dir() { return data_root() + "/models"; }

core::ConfigNode model_node(const core::ConfigNode& section) {
  std::string file = section.required<std::string>("model");
  if (!fs::path(file).is_absolute()) file = models_dir() + "/" + file;
  return core::ConfigNode::load_file(file);
}

std::string list_text(const std::vector<std::string>& items) {
  std::string s = "[";
  for (size_t i = 0; i < items.size(); ++i) s += (i ? "," : "") + items[i];
  return s + "]";
}

std::string list_text(const std::vector<int64_t>& items) {
  std::vector<std::string> v;
  for (auto i : items) v.push_back(std::to_string(i));
  return list_text(v);
}

}  // namespace motion::recipes
