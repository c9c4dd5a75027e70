#include <catch2/catch.hpp>

#include "libmotion/core/config.h"

using motion::ConfigError;
using motion::core::ConfigNode;

namespace {
struct EncoderCfg {
  int width = 30;
  double dropout = 0.0;
  std::vector<int> hidden{512, 256};
  static EncoderCfg from(const ConfigNode& n) {
    EncoderCfg c;
    n.check_keys({"width", "dropout", "hidden"});
    n.get("width", c.width);
    n.get("dropout", c.dropout);
    n.get("hidden", c.hidden);
    return c;
  }
};

std::string error_of(const std::string& yaml) {
  try {
    auto root = ConfigNode::load_string(yaml, "recipe.yaml");
    root.check_keys({"model"});
    auto model = root.child("model");
    model.check_keys({"encoder"});
    EncoderCfg::from(model.child("encoder"));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("config reads values and keeps defaults", "[config]") {
  auto root = ConfigNode::load_string("model:\n  encoder:\n    width: 60\n    hidden: [100, 50]\n");
  auto c = EncoderCfg::from(root.child("model").child("encoder"));
  CHECK(c.width == 60);
  CHECK(c.dropout == 0.0);
  CHECK(c.hidden == std::vector<int>{100, 50});
}

TEST_CASE("unknown keys name the key path and file:line", "[config]") {
  const std::string yaml = "model:\n  encoder:\n    width: 30\n    widht: 31\n";
  CHECK(error_of(yaml).rfind("recipe.yaml:4: model.encoder.widht: unknown key", 0) == 0);
  CHECK(error_of("modle: {}\n").rfind("recipe.yaml:1: modle: unknown key", 0) == 0);
}

TEST_CASE("wrong types name expected and got", "[config]") {
  CHECK(error_of("model:\n  encoder:\n    width: thirty\n") ==
        "recipe.yaml:3: model.encoder.width: expected an integer, got 'thirty'");
  CHECK(error_of("model:\n  encoder:\n    width: 1.5\n") ==
        "recipe.yaml:3: model.encoder.width: expected an integer, got '1.5'");
  CHECK(error_of("model:\n  encoder:\n    dropout: [1]\n") ==
        "recipe.yaml:3: model.encoder.dropout: expected a scalar, got a sequence");
  CHECK(error_of("model:\n  encoder:\n    hidden: [1, x]\n") ==
        "recipe.yaml:3: model.encoder.hidden[1]: expected an integer, got 'x'");
  CHECK(error_of("model: 3\n").find("model: expected a map, got '3'") != std::string::npos);
}

TEST_CASE("YAML syntax errors carry the line", "[config]") {
  try {
    ConfigNode::load_string("a: 1\nb: [1, 2\n", "bad.yaml");
    FAIL("no error");
  } catch (const ConfigError& e) {
    CHECK(std::string(e.what()).rfind("bad.yaml:", 0) == 0);
    CHECK(e.line() >= 2);
  }
}

TEST_CASE("a key longer than YAML's 1024 characters as written is refused with its line", "[config]") {
  // YAML 1.2 section 7.4.2 limits an implicit key to 1024 characters. yaml-cpp's parser counts
  // the characters of the text, its emitter (ConfigNode::dump) writes a control byte as a
  // four-character escape: 300 raw NUL bytes in a quoted key are 302 characters to read but
  // "\x00" 300 times in double quotes, 1202 characters, to write, which would not load again.
  const std::string nuls = "a: 1\n'" + std::string(300, '\0') + "': 2\n";
  CHECK_THROWS_WITH(ConfigNode::load_string(nuls, "nul.yaml"),
                    "nul.yaml:2: a map key of 1202 characters as YAML writes it (a key is a name; "
                    "YAML allows at most 1024)");
  // 256 NULs: 256 x 4 + 2 = 1026 characters double-quoted, the first length past the limit.
  CHECK_THROWS_WITH(ConfigNode::load_string("a: 1\n'" + std::string(256, '\0') + "': 2\n", "n256.yaml"),
                    Catch::StartsWith("n256.yaml:2: a map key of 1026 characters"));
  // dump() may double-quote every string (a document marker, below): 1022 plain characters
  // and two quotes are the longest key accepted.
  const std::string longest(1022, 'k');
  const auto root = ConfigNode::load_string("a: 1\n" + longest + ": 2\n", "ok.yaml");
  const auto again = ConfigNode::load_string(root.dump(), "dumped.yaml");
  CHECK(again.required<int>(longest) == 2);
  CHECK_THROWS_WITH(ConfigNode::load_string(std::string(1023, 'k') + ": 2\n", "k1023.yaml"),
                    Catch::StartsWith("k1023.yaml:1: a map key of 1025 characters"));
  // 600 single quotes in a double-quoted key, 602 characters to read: yaml-cpp writes the key
  // single-quoted, every quote doubled, 1 202 characters.
  CHECK_THROWS_WITH(ConfigNode::load_string("\"" + std::string(600, '\'') + "\": 1\n", "q.yaml"),
                    Catch::StartsWith("q.yaml:1: a map key of 1202 characters"));
  auto set = ConfigNode::load_string("a: 1\n", "set.yaml");
  CHECK_THROWS_AS(set.apply_override(std::string(1100, 'k') + "=1"), motion::ConfigError);
}

TEST_CASE("dump() quotes a root scalar or root key that reads as a document marker", "[config]") {
  // A plain "--- x" or "... x" at the start of a line is a document marker (YAML 1.2, section
  // 9.1.2); yaml-cpp's emitter writes such scalars plain unless told to quote.
  const auto scalar = ConfigNode::load_string("'--- &x [1, *x]'\n", "s.yaml");
  CHECK_NOTHROW(ConfigNode::load_string(scalar.dump(), "dumped.yaml"));
  REQUIRE(scalar.dump().front() == '"');
  const auto keys = ConfigNode::load_string("'--- k': 1\n'... j': [2, 3]\nplain: 4\n", "k.yaml");
  const auto again = ConfigNode::load_string(keys.dump(), "dumped.yaml");
  CHECK(again.required<int>("--- k") == 1);
  CHECK(again.required<std::vector<int>>("... j") == std::vector<int>{2, 3});
  CHECK(again.required<int>("plain") == 4);
  // Anything else is dumped as before, unquoted.
  CHECK(ConfigNode::load_string("a: x\nb: [1, 2]\n", "p.yaml").dump() == "a: x\nb: [1, 2]");
}

TEST_CASE("null and collection keys and text that is not UTF-8 are refused at load", "[config]") {
  CHECK_THROWS_WITH(ConfigNode::load_string("a: 1\n~: 2\n", "n.yaml"),
                    "n.yaml:2: a map key must be a plain name, not a null");
  CHECK_THROWS_WITH(ConfigNode::load_string("a:\n  ? [x]\n  : 2\n", "c.yaml"),
                    "c.yaml:2: a map key must be a plain name, not a collection");
  // 0xD9 opens a two-byte sequence; '[' cannot continue it (RFC 3629).
  CHECK_THROWS_WITH(ConfigNode::load_string("a: 1\nb: \"2\xd9[\"\n", "u.yaml"),
                    "u.yaml:2: text that is not UTF-8 (YAML is Unicode)");
  CHECK_THROWS_WITH(ConfigNode::load_string("\"\xff\"\n", "r.yaml"), "r.yaml:1: text that is not UTF-8 (YAML is Unicode)");
  const auto ok = ConfigNode::load_string("name: \"Jos\xc3\xa9 \xe2\x86\x92 \xf0\x9f\x99\x82\"\n", "ok.yaml");
  CHECK(ok.required<std::string>("name") == "Jos\xc3\xa9 \xe2\x86\x92 \xf0\x9f\x99\x82");
  CHECK_NOTHROW(ConfigNode::load_string(ok.dump(), "dumped.yaml"));
}

TEST_CASE("missing required key and missing file", "[config]") {
  auto root = ConfigNode::load_string("a: 1\n", "x.yaml");
  CHECK_THROWS_WITH(root.required<int>("b"), "x.yaml:1: b: required key is missing");
  CHECK_THROWS_AS(ConfigNode::load_file("/nonexistent/recipe.yaml"), motion::IoError);
}

TEST_CASE("overrides create and replace nested keys", "[config]") {
  auto root = ConfigNode::load_string("model:\n  encoder:\n    width: 30\n");
  root.apply_override("model.encoder.width=15");
  root.apply_override("train.lr=0.001");
  CHECK(root.child("model").child("encoder").required<int>("width") == 15);
  CHECK(root.child("train").required<double>("lr") == Approx(0.001));
  CHECK_THROWS_AS(root.apply_override("noequals"), motion::UsageError);
  root.apply_override("model.encoder.widht=3");
  CHECK_THROWS_WITH(EncoderCfg::from(root.child("model").child("encoder")),
                    Catch::Contains("model.encoder.widht: unknown key"));
}
