#include "libmotion/core/config.h"

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "libmotion/core/limits.h"

namespace motion::core {

// yaml-cpp's lookup of an absent key in a const map gives an invalid node, whose type queries
// (and assignment to it) throw YAML::InvalidNode; held as an undefined node, it is simply absent.
// The handle is chosen at construction: YAML::Node's operator= assigns content, not the handle.
ConfigNode::ConfigNode(YAML::Node node, std::string file, std::string path)
    : node_(node.IsDefined() ? std::move(node) : YAML::Node(YAML::NodeType::Undefined)),
      file_(std::move(file)),
      path_(std::move(path)) {}

ConfigNode ConfigNode::load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path, "cannot open configuration file");
  std::stringstream ss;
  ss << in.rdbuf();
  return load_string(ss.str(), path);
}

namespace {

// YAML allows an implicit key of at most 1024 characters (YAML 1.2, section 7.4.2), and
// yaml-cpp's emitter writes every block-map key implicitly, escaping control bytes (a NUL takes
// four characters): a key over the limit as written, which its parser takes as a quoted scalar
// over several lines, would make `dump()` write a document that does not load again. A
// configuration key is a name, so such a key is refused.
void check_key_length(const YAML::Node& key, const std::string& name) {
  const auto m = key.Mark();
  // Configuration keys are names: a null or collection key ("~: x", "? [a]: x") is refused at
  // load, before a reader looks it up as a string it is not, and before dump() writes it as an
  // explicit key ("? ..."), which yaml-cpp's emitter does not always write loadably.
  if (!key.IsScalar())
    throw ConfigError(name, m.is_null() ? 0 : m.line + 1, "",
                      "a map key must be a plain name, not a " + std::string(key.IsNull() ? "null" : "collection"));
  // A byte takes at most four characters in any style ("\x00"), plus two quotes.
  if (key.Scalar().size() <= 255) return;
  // As dump() may write it: plain or as yaml-cpp chooses, single-quoted (in a flow map), or
  // double-quoted (every string, when dump() quotes a document marker).
  size_t longest = 0;
  for (auto style : {YAML::Auto, YAML::SingleQuoted, YAML::DoubleQuoted}) {
    YAML::Emitter e;
    if (style != YAML::Auto) e << style;
    e << key.Scalar();
    longest = std::max(longest, e.size());
  }
  if (longest <= 1024) return;
  throw ConfigError(name, m.is_null() ? 0 : m.line + 1, "",
                    "a map key of " + std::to_string(longest) +
                        " characters as YAML writes it (a key is a name; YAML allows at most 1024)");
}

// Counts the nodes of `root` as a reader walking it sees them, each alias expanded, and
// throws once there are more than the limit: aliases make a 1 kB "billion laughs" document
// expand to 10^9 nodes, and an anchor referring to itself to infinitely many (docs/limits.md).
// Every scalar and key is checked on the way. Iterative, so a cyclic or deep document cannot
// exhaust the stack.
void check_expanded_size(const YAML::Node& root, const std::string& name) {
  const int64_t limit = input_limits().yaml_nodes;
  int64_t count = 1;
  // Nodes are counted when they are met; only maps and sequences wait on the stack, so that
  // its size follows the text's nesting and width, not the expansion.
  std::vector<YAML::Node> todo;
  if (root.IsMap() || root.IsSequence()) todo.push_back(root);
  // YAML text is Unicode (YAML 1.2, section 5.2); yaml-cpp passes bytes that are not UTF-8
  // through into scalars, and its emitter then writes documents that do not load again.
  auto check_text = [&](const YAML::Node& n) {
    if (!n.IsScalar()) return;
    try {
      (void)nlohmann::json(n.Scalar()).dump();  // RFC 3629 validation (strict by default)
    } catch (const nlohmann::json::type_error&) {
      const auto m = n.Mark();
      throw ConfigError(name, m.is_null() ? 0 : m.line + 1, "", "text that is not UTF-8 (YAML is Unicode)");
    }
  };
  check_text(root);
  auto meet = [&](const YAML::Node& n) {
    check_text(n);
    if (++count > limit) {
      const auto m = n.Mark();
      throw ConfigError(name, m.is_null() ? 0 : m.line + 1, "",
                        "the YAML document, its aliases expanded, has more than " + std::to_string(limit) +
                            " nodes, the limit (set MOTION_MAX_YAML_NODES to allow more)");
    }
    if ((n.IsMap() || n.IsSequence()) && n.size() > 0) todo.push_back(n);
  };
  while (!todo.empty()) {
    const YAML::Node n = todo.back();
    todo.pop_back();
    if (n.IsSequence()) {
      for (const auto& e : n) meet(e);
    } else {
      for (const auto& kv : n) {
        check_key_length(kv.first, name);
        meet(kv.first);
        meet(kv.second);
      }
    }
  }
}

}  // namespace

ConfigNode ConfigNode::load_string(const std::string& text, const std::string& name) {
  try {
    YAML::Node n = YAML::Load(text);
    if (!n.IsDefined() || n.IsNull()) n = YAML::Node(YAML::NodeType::Map);
    check_expanded_size(n, name);
    return ConfigNode(n, name, "");
  } catch (const YAML::Exception& e) {
    throw ConfigError(name, e.mark.is_null() ? 0 : e.mark.line + 1, "", "YAML syntax error: " + e.msg);
  }
}

void ConfigNode::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw UsageError("--set expects key.path=value, got '" + assignment + "'");
  const std::string key = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw UsageError("--set " + key + ": value is not valid YAML: " + e.msg);
  }
  check_expanded_size(value, "--set " + key);
  if (!node_.IsMap()) node_ = YAML::Node(YAML::NodeType::Map);
  // yaml-cpp nodes are handles: walk with copies that share the tree.
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) {
    if (p.empty()) throw UsageError("--set: empty component in key '" + key + "'");
    check_key_length(YAML::Node(p), "--set");
    parts.push_back(p);
  }
  std::vector<YAML::Node> chain{node_};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (!next.IsMap()) {
      if (next.IsDefined() && !next.IsNull())
        throw UsageError("--set " + key + ": '" + parts[i] + "' is not a map");
      chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[parts[i]];
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
}

bool ConfigNode::has(const std::string& key) const {
  if (!node_.IsMap()) return false;
  const YAML::Node c = node_[key];
  return c.IsDefined() && !c.IsNull();
}

ConfigNode ConfigNode::child(const std::string& key) const {
  if (!node_.IsDefined() || node_.IsNull()) return ConfigNode(YAML::Node(), file_, key_path(key));
  if (!node_.IsMap()) type_error("a map");
  return ConfigNode(node_[key], file_, key_path(key));
}

std::vector<ConfigNode> ConfigNode::elements() const {
  std::vector<ConfigNode> out;
  if (!node_.IsDefined() || node_.IsNull()) return out;
  if (!node_.IsSequence()) type_error("a sequence");
  for (size_t i = 0; i < node_.size(); ++i)
    out.emplace_back(node_[i], file_, path_ + "[" + std::to_string(i) + "]");
  return out;
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  if (!node_.IsMap()) return out;
  for (const auto& kv : node_) {
    // Configuration keys are names: a null, sequence or map key ("~: x", "? [a]: x") is
    // rejected here rather than looked up as a string it is not (docs/limits.md).
    if (!kv.first.IsScalar()) {
      const auto m = kv.first.Mark();
      throw ConfigError(file_, m.is_null() ? 0 : m.line + 1, path_, "a map key must be a plain name, not a " +
                                                                        std::string(kv.first.IsNull() ? "null" : "collection"));
    }
    out.push_back(kv.first.Scalar());
  }
  return out;
}

void ConfigNode::check_keys(std::initializer_list<const char*> allowed) const {
  check_keys(std::vector<std::string>(allowed.begin(), allowed.end()));
}

void ConfigNode::check_keys(const std::vector<std::string>& allowed) const {
  if (!node_.IsDefined() || node_.IsNull()) return;
  if (!node_.IsMap()) type_error("a map");
  (void)keys();  // a null or collection key is an error of its own
  for (const auto& kv : node_) {
    const std::string k = kv.first.Scalar();
    if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
      const auto m = kv.first.Mark();
      std::string hint;
      for (const auto& a : allowed) hint += (hint.empty() ? "" : ", ") + a;
      throw ConfigError(file_, m.is_null() ? 0 : m.line + 1, key_path(k),
                        "unknown key (expected one of: " + hint + ")");
    }
  }
}

void ConfigNode::fail(const std::string& key, const std::string& message) const {
  int64_t ln = line();
  if (!key.empty() && node_.IsMap()) {
    for (const auto& kv : node_) {
      // Only plain-name keys can be `key` (a collection key, "? [a]: x", is skipped; found
      // by the manifest harness, docs/fuzzing.md).
      if (kv.first.IsScalar() && kv.first.Scalar() == key) {
        const auto m = kv.first.Mark();
        if (!m.is_null()) ln = m.line + 1;
      }
    }
  }
  throw ConfigError(file_, ln, key.empty() ? path_ : key_path(key), message);
}

int64_t ConfigNode::line() const {
  if (!node_.IsDefined()) return 0;
  const auto m = node_.Mark();
  return m.is_null() ? 0 : m.line + 1;
}

std::string ConfigNode::key_path(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

namespace {

// yaml-cpp's emitter writes a scalar that begins with "---" or "..." plain; at the start of a
// line, where a root scalar or a key of the root map stands, that reads as a document marker
// (YAML 1.2, section 9.1.2) and the dump would not load again.
bool marker_at_line_start(const YAML::Node& root) {
  auto marker = [](const YAML::Node& n) {
    if (!n.IsScalar()) return false;
    const std::string& s = n.Scalar();
    return s.rfind("---", 0) == 0 || s.rfind("...", 0) == 0;
  };
  if (marker(root)) return true;
  if (root.IsMap())
    for (const auto& kv : root)
      if (marker(kv.first)) return true;
  return false;
}

}  // namespace

std::string ConfigNode::dump() const {
  YAML::Emitter e;
  // Such a document is written with every string double-quoted (it loads to the same values).
  if (marker_at_line_start(node_)) e.SetStringFormat(YAML::DoubleQuoted);
  e << node_;
  return e.c_str();
}

void ConfigNode::type_error(const std::string& expected) const {
  std::string got;
  if (node_.IsScalar()) got = "'" + node_.Scalar() + "'";
  else if (node_.IsMap()) got = "a map";
  else if (node_.IsSequence()) got = "a sequence";
  else got = "nothing";
  throw ConfigError(file_, line(), path_, "expected " + expected + ", got " + got);
}

}  // namespace motion::core
