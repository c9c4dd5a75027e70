#pragma once
// Network architectures for the recipes: the YAML named by a config section's `model` key
// (a file in models/, or an absolute path), and list values for config overrides.
#include <cstdint>
#include <string>
#include <vector>

#include "libmotion/core/config.h"

namespace motion::recipes {

// The model architecture named by `section.model`: a file in models/ (or an absolute path).
core::ConfigNode model_node(const core::ConfigNode& section);
// The folder holding models/ and recipes/: PREFIX/share/libmotion for an installed recipe
// (PREFIX/bin/<recipe> after `cmake --install`), else the source tree the recipe was built from.
std::string data_root();
std::string models_dir();  // data_root()/models

// "[a,b,c]" for a config override of a list.
std::string list_text(const std::vector<std::string>& items);
std::string list_text(const std::vector<int64_t>& items);

}  // namespace motion::recipes
