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
std::string models_dir();  // the repository's models/ folder

// "[a,b,c]" for a config override of a list.
std::string list_text(const std::vector<std::string>& items);
std::string list_text(const std::vector<int64_t>& items);

}  // namespace motion::recipes
