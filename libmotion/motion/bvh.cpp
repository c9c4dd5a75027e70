#include "libmotion/motion/bvh.h"

#include <torch/torch.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>
#include <unordered_set>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"
#include "libmotion/motion/rotations.h"

namespace motion::motion {

namespace {

using torch::indexing::Slice;

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

bool parse_double(std::string_view tok, double& out) {
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  auto res = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return res.ec == std::errc() && res.ptr == tok.data() + tok.size() && std::isfinite(out);
}

// Whitespace tokenizer that knows the line of each token.
class Lexer {
 public:
  Lexer(const std::string& text, std::string name) : text_(text), name_(std::move(name)) {}

  // Next token; empty at the end of the text.
  std::string_view next() {
    skip_space();
    size_t b = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    token_line_ = line_;
    return std::string_view(text_).substr(b, pos_ - b);
  }
  std::string_view expect_token(const char* what) {
    auto t = next();
    if (t.empty()) fail("unexpected end of file, expected " + std::string(what));
    return t;
  }
  void expect(const char* word) {
    auto t = next();
    if (!iequals(t, word))
      fail("expected '" + std::string(word) + "', found " +
           (t.empty() ? std::string("end of file") : "'" + std::string(t) + "'"));
  }
  double number(const char* what) {
    auto t = expect_token(what);
    double v;
    if (!parse_double(t, v)) fail("expected a number (" + std::string(what) + "), found '" + std::string(t) + "'");
    return v;
  }
  // The rest of the current line (trimmed), e.g. a joint name that may contain spaces.
  std::string rest_of_line() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t')) ++pos_;
    size_t b = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    size_t e = pos_;
    while (e > b && std::isspace(static_cast<unsigned char>(text_[e - 1]))) --e;
    token_line_ = line_;
    return text_.substr(b, e - b);
  }
  [[noreturn]] void fail(const std::string& msg) const { throw ParseError(name_, token_line_, msg); }
  int64_t line() const { return token_line_; }
  size_t pos() const { return pos_; }
  int64_t current_line() const { return line_; }
  void skip_space() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }

 private:
  const std::string& text_;
  std::string name_;
  size_t pos_ = 0;
  int64_t line_ = 1;
  int64_t token_line_ = 1;
};

BvhChannel parse_channel(Lexer& lx) {
  auto t = lx.expect_token("a channel name");
  static const char* names[] = {"Xposition", "Yposition", "Zposition",
                                "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (iequals(t, names[i])) return static_cast<BvhChannel>(i);
  lx.fail("unknown channel '" + std::string(t) + "' (expected X/Y/Z position or rotation)");
}

// What the hierarchy parse carries from joint to joint.
struct HierarchyState {
  int64_t column = 0;                     // first motion column of the next joint
  std::unordered_set<std::string> names;  // joint names so far (they must be unique)
  const core::InputLimits& limits = core::input_limits();
};

// One JOINT/ROOT block and, recursively, its children; `depth` bounds the recursion
// (docs/limits.md) so that a file nesting 10^6 joints fails instead of exhausting the stack.
void parse_joint(Lexer& lx, Bvh& bvh, int64_t parent, HierarchyState& st, int64_t depth) {
  if (static_cast<int64_t>(bvh.joints.size()) >= st.limits.bvh_joints)
    lx.fail(core::limit_message("joint count", static_cast<int64_t>(bvh.joints.size()) + 1,
                                st.limits.bvh_joints, "MOTION_MAX_BVH_JOINTS"));
  if (depth > st.limits.bvh_depth)
    lx.fail(core::limit_message("joint nesting depth", depth, st.limits.bvh_depth, "MOTION_MAX_BVH_DEPTH"));
  BvhJoint j;
  j.parent = parent;
  j.name = lx.rest_of_line();
  // "JOINT name {" on one line.
  bool brace = false;
  if (!j.name.empty() && j.name.back() == '{') {
    brace = true;
    j.name.pop_back();
    while (!j.name.empty() && std::isspace(static_cast<unsigned char>(j.name.back()))) j.name.pop_back();
  }
  if (j.name.empty()) lx.fail("joint without a name");
  // A brace in a name would be read as the block's opening brace when the file is written
  // and read again ("ROOT Hip{ {" names the joint "Hip{").
  if (j.name.find_first_of("{}") != std::string::npos) lx.fail("joint name '" + j.name + "' contains a brace");
  if (!st.names.insert(j.name).second) lx.fail("duplicate joint name '" + j.name + "'");
  if (!brace) lx.expect("{");
  lx.expect("OFFSET");
  for (int i = 0; i < 3; ++i) j.offset[i] = lx.number("OFFSET value");
  const int64_t index = static_cast<int64_t>(bvh.joints.size());
  auto t = lx.expect_token("CHANNELS, JOINT, End Site or '}'");
  if (iequals(t, "CHANNELS")) {
    auto nt = lx.expect_token("a channel count");
    int64_t n = -1;
    auto res = std::from_chars(nt.data(), nt.data() + nt.size(), n);
    if (res.ec != std::errc() || res.ptr != nt.data() + nt.size() || n < 0 || n > 6)
      lx.fail("bad channel count '" + std::string(nt) + "' (0 to 6)");
    for (int64_t i = 0; i < n; ++i) {
      auto c = parse_channel(lx);
      for (auto prev : j.channels)
        if (prev == c) lx.fail("channel " + to_string(c) + " listed twice for joint '" + j.name + "'");
      j.channels.push_back(c);
    }
    t = lx.expect_token("JOINT, End Site or '}'");
  }
  j.first_channel = st.column;
  st.column += static_cast<int64_t>(j.channels.size());
  bvh.joints.push_back(j);
  while (true) {
    if (t == "}") return;
    if (iequals(t, "JOINT")) {
      parse_joint(lx, bvh, index, st, depth + 1);
    } else if (iequals(t, "End")) {
      lx.expect("Site");
      if (bvh.joints[index].has_end_site) lx.fail("joint '" + j.name + "' has two End Sites");
      lx.expect("{");
      lx.expect("OFFSET");
      bvh.joints[index].has_end_site = true;
      for (int i = 0; i < 3; ++i) bvh.joints[index].end_site[i] = lx.number("OFFSET value");
      lx.expect("}");
    } else {
      lx.fail("expected JOINT, End Site or '}', found '" + std::string(t) + "'");
    }
    t = lx.expect_token(("JOINT, End Site or '}' (unclosed joint '" + j.name + "')").c_str());
  }
}

}  // namespace

std::string to_string(BvhChannel c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition",
                                "Xrotation", "Yrotation", "Zrotation"};
  return names[static_cast<int>(c)];
}

std::ostream& operator<<(std::ostream& os, BvhChannel c) { return os << to_string(c); }

std::string BvhJoint::rotation_order() const {
  std::string s;
  for (auto c : channels)
    if (is_rotation(c)) s += static_cast<char>('X' + channel_axis(c));
  return s;
}

int64_t Bvh::channel_count() const {
  int64_t n = 0;
  for (const auto& j : joints) n += static_cast<int64_t>(j.channels.size());
  return n;
}

int64_t Bvh::joint_index(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int64_t>(i);
  std::string list;
  for (const auto& j : joints) list += (list.empty() ? "" : ", ") + j.name;
  throw ShapeError("BVH has no joint named '" + name + "' (joints: " + list + ")");
}

std::vector<std::string> Bvh::joint_names() const {
  std::vector<std::string> out;
  for (const auto& j : joints) out.push_back(j.name);
  return out;
}

std::vector<std::string> Bvh::channel_names() const {
  std::vector<std::string> out;
  for (const auto& j : joints)
    for (auto c : j.channels) out.push_back(j.name + "_" + to_string(c));
  return out;
}

Clip Bvh::to_clip() const {
  Clip c;
  c.data = motion;
  c.fps = fps();
  c.channels = channel_names();
  c.representation = Representation::kMixed;
  return c;
}

void Bvh::validate() const {
  if (joints.empty()) throw ShapeError("BVH without joints");
  int64_t col = 0;
  for (size_t i = 0; i < joints.size(); ++i) {
    const auto& j = joints[i];
    if (j.parent >= static_cast<int64_t>(i) || j.parent < -1)
      throw ShapeError("BVH joint '" + j.name + "': parent must come before it");
    if (j.first_channel != col) throw ShapeError("BVH joint '" + j.name + "': channel columns out of order");
    col += static_cast<int64_t>(j.channels.size());
  }
  if (!motion.defined() || motion.dim() != 2 || motion.size(1) != col)
    throw ShapeError("BVH motion must be [T, " + std::to_string(col) + "], got " +
                     (motion.defined() ? c10::str(motion.sizes()) : std::string("undefined")));
  if (!(frame_time > 0) || !std::isfinite(frame_time)) throw ShapeError("BVH frame time must be > 0");
}

Bvh parse_bvh(const std::string& text, const std::string& name) {
  Lexer lx(text, name);
  Bvh bvh;
  lx.expect("HIERARCHY");
  HierarchyState st;
  auto t = lx.expect_token("ROOT");
  while (iequals(t, "ROOT")) {
    parse_joint(lx, bvh, -1, st, 1);
    t = lx.expect_token("MOTION");
  }
  if (bvh.joints.empty()) lx.fail("expected ROOT, found '" + std::string(t) + "'");
  if (!iequals(t, "MOTION")) lx.fail("expected ROOT or MOTION, found '" + std::string(t) + "'");
  lx.expect("Frames:");
  auto ft = lx.expect_token("the frame count");
  int64_t frames = -1;
  auto res = std::from_chars(ft.data(), ft.data() + ft.size(), frames);
  if (res.ec != std::errc() || res.ptr != ft.data() + ft.size() || frames < 0)
    lx.fail("bad frame count '" + std::string(ft) + "'");
  if (frames > st.limits.bvh_frames)
    lx.fail("Frames: " + core::limit_message("frame count", frames, st.limits.bvh_frames, "MOTION_MAX_BVH_FRAMES"));
  const int64_t column = st.column;
  // Without channels, frame lines would be empty and any count would "fit" the file: a header
  // of a few bytes could declare millions of frames (found by the bvh harness, docs/fuzzing.md).
  if (column == 0 && frames > 0)
    lx.fail("Frames: " + std::to_string(frames) + " frames, but no joint declares CHANNELS: the file holds no motion");
  lx.expect("Frame");
  lx.expect("Time:");
  bvh.frame_time = lx.number("the frame time");
  if (!(bvh.frame_time > 0)) lx.fail("frame time must be > 0");
  const int64_t header_line = lx.line();

  // Frame lines: one per frame, exactly `column` values each.
  // Reserve no more than the text could hold (2 characters a value), so that an absurd
  // "Frames:" is reported as a truncated file rather than exhausting memory.
  std::vector<double> values;
  const int64_t room = static_cast<int64_t>(text.size() / 2 + 1);
  values.reserve(static_cast<size_t>(column > 0 && frames > room / column ? room : frames * column));
  size_t pos = lx.pos();
  // Skip the rest of the "Frame Time" line.
  while (pos < text.size() && text[pos] != '\n') {
    if (!std::isspace(static_cast<unsigned char>(text[pos])))
      throw ParseError(name, header_line, "unexpected text after the frame time");
    ++pos;
  }
  int64_t line = header_line;
  int64_t frame = 0;
  while (pos < text.size()) {
    ++pos;  // past '\n'
    if (pos >= text.size()) break;
    ++line;
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view row = std::string_view(text).substr(pos, end - pos);
    pos = end;
    size_t b = 0;
    int64_t count = 0;
    while (true) {
      while (b < row.size() && std::isspace(static_cast<unsigned char>(row[b]))) ++b;
      if (b >= row.size()) break;
      size_t e = b;
      while (e < row.size() && !std::isspace(static_cast<unsigned char>(row[e]))) ++e;
      auto tok = row.substr(b, e - b);
      double v;
      if (!parse_double(tok, v))
        throw ParseError(name, line, "non-numeric or non-finite value '" + std::string(tok) +
                                         "' (frame " + std::to_string(frame + 1) + ", value " +
                                         std::to_string(count + 1) + ")");
      if (frame < frames && count < column) values.push_back(v);
      ++count;
      b = e;
    }
    if (count == 0) continue;  // blank line
    if (frame >= frames)
      throw ParseError(name, line, "more frame lines than the " + std::to_string(frames) + " declared by Frames:");
    if (count != column)
      throw ParseError(name, line, "frame " + std::to_string(frame + 1) + " has " + std::to_string(count) +
                                       " values, the hierarchy declares " + std::to_string(column) + " channels");
    ++frame;
  }
  if (frame < frames)
    throw ParseError(name, line, "truncated at the end of the file: " + std::to_string(frame) + " frame lines, Frames: declares " +
                                     std::to_string(frames));
  bvh.motion = torch::from_blob(values.data(), {frames, column}, torch::kFloat64).clone();
  return bvh;
}

Bvh read_bvh(const std::string& path) { return parse_bvh(core::read_file(path), path); }

std::string format_bvh(const Bvh& bvh, int precision) {
  bvh.validate();
  std::ostringstream os;
  char buf[64];
  auto num = [&](double v) {
    if (v == 0) v = 0;  // no "-0"
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    return std::string(buf);
  };
  auto offset = [&](const std::array<double, 3>& o) {
    return "OFFSET " + num(o[0]) + " " + num(o[1]) + " " + num(o[2]);
  };
  os << "HIERARCHY\n";
  // Children lists to write the tree depth-first in file order.
  std::vector<std::vector<int64_t>> children(bvh.joints.size());
  for (size_t i = 0; i < bvh.joints.size(); ++i)
    if (bvh.joints[i].parent >= 0) children[bvh.joints[i].parent].push_back(static_cast<int64_t>(i));
  std::function<void(int64_t, int)> write = [&](int64_t idx, int depth) {
    const auto& j = bvh.joints[idx];
    std::string ind(depth, '\t');
    os << ind << (j.parent < 0 ? "ROOT " : "JOINT ") << j.name << "\n" << ind << "{\n";
    os << ind << "\t" << offset(j.offset) << "\n";
    os << ind << "\tCHANNELS " << j.channels.size();
    for (auto c : j.channels) os << " " << to_string(c);
    os << "\n";
    for (auto c : children[idx]) write(c, depth + 1);
    if (j.has_end_site) {
      os << ind << "\tEnd Site\n" << ind << "\t{\n" << ind << "\t\t" << offset(j.end_site) << "\n"
         << ind << "\t}\n";
    }
    os << ind << "}\n";
  };
  for (size_t i = 0; i < bvh.joints.size(); ++i)
    if (bvh.joints[i].parent < 0) write(static_cast<int64_t>(i), 0);
  os << "MOTION\nFrames: " << bvh.frames() << "\n";
  std::snprintf(buf, sizeof buf, "%.9g", bvh.frame_time);
  os << "Frame Time: " << buf << "\n";
  auto m = bvh.motion.to(torch::kFloat64).contiguous();
  const double* p = m.data_ptr<double>();
  const int64_t C = m.size(1);
  for (int64_t t = 0; t < m.size(0); ++t) {
    for (int64_t c = 0; c < C; ++c) {
      if (c) os << ' ';
      os << num(p[t * C + c]);
    }
    os << '\n';
  }
  return os.str();
}

void write_bvh(const std::string& path, const Bvh& bvh, int precision) {
  const std::string text = format_bvh(bvh, precision);
  core::write_file_atomic(path, [&](std::ostream& os) { os << text; });
}

torch::Tensor local_rotations(const Bvh& bvh) {
  bvh.validate();
  const int64_t T = bvh.frames();
  auto m = bvh.motion.to(torch::kFloat64);
  auto eye = torch::eye(3, torch::kFloat64).expand({T, 3, 3});
  std::vector<torch::Tensor> out;
  for (const auto& j : bvh.joints) {
    torch::Tensor r = eye;
    bool any = false;
    for (size_t k = 0; k < j.channels.size(); ++k) {
      if (!is_rotation(j.channels[k])) continue;
      auto angle = m.select(1, j.first_channel + static_cast<int64_t>(k)) * (M_PI / 180.0);
      auto e = axis_rotation(channel_axis(j.channels[k]), angle);
      r = any ? r.matmul(e) : e;
      any = true;
    }
    out.push_back(r.contiguous());
  }
  return torch::stack(out, 1);
}

torch::Tensor local_translations(const Bvh& bvh) {
  bvh.validate();
  const int64_t T = bvh.frames();
  auto m = bvh.motion.to(torch::kFloat64);
  std::vector<torch::Tensor> out;
  for (const auto& j : bvh.joints) {
    std::vector<torch::Tensor> xyz;
    for (int a = 0; a < 3; ++a) xyz.push_back(torch::full({T}, j.offset[a], torch::kFloat64));
    for (size_t k = 0; k < j.channels.size(); ++k)
      if (!is_rotation(j.channels[k])) xyz[channel_axis(j.channels[k])] = m.select(1, j.first_channel + static_cast<int64_t>(k));
    out.push_back(torch::stack(xyz, -1));
  }
  return torch::stack(out, 1);
}

namespace {

void fk(const Bvh& bvh, torch::Tensor* positions, torch::Tensor* rotations) {
  auto L = local_rotations(bvh);
  auto t = local_translations(bvh);
  const size_t J = bvh.joints.size();
  std::vector<torch::Tensor> G(J), P(J);
  for (size_t j = 0; j < J; ++j) {
    const int64_t p = bvh.joints[j].parent;
    auto lj = L.select(1, static_cast<int64_t>(j));
    auto tj = t.select(1, static_cast<int64_t>(j));
    if (p < 0) {
      G[j] = lj;
      P[j] = tj;
    } else {
      G[j] = G[p].matmul(lj);
      P[j] = P[p] + G[p].matmul(tj.unsqueeze(-1)).squeeze(-1);
    }
  }
  if (positions) *positions = torch::stack(P, 1);
  if (rotations) *rotations = torch::stack(G, 1);
}

}  // namespace

torch::Tensor forward_kinematics(const Bvh& bvh) {
  torch::Tensor p;
  fk(bvh, &p, nullptr);
  return p;
}

torch::Tensor global_rotations(const Bvh& bvh) {
  torch::Tensor g;
  fk(bvh, nullptr, &g);
  return g;
}

std::vector<int64_t> select_joints(const Bvh& bvh, const std::vector<std::string>& names) {
  std::vector<int64_t> out;
  for (const auto& n : names) out.push_back(bvh.joint_index(n));
  return out;
}

const std::vector<std::string>& genea_upper_body_joints() {
  static const std::vector<std::string> joints = {
      "Spine",        "Spine1",        "Spine2",       "Spine3",   "Neck",
      "Neck1",        "Head",          "RightShoulder", "RightArm", "RightForeArm",
      "RightHand",    "LeftShoulder",  "LeftArm",      "LeftForeArm", "LeftHand"};
  return joints;
}

Clip positions_clip(const Bvh& bvh, const std::vector<std::string>& joints) {
  auto names = joints.empty() ? bvh.joint_names() : joints;
  auto idx = select_joints(bvh, names);
  auto p = forward_kinematics(bvh);
  auto sel = p.index_select(1, torch::tensor(idx, torch::kInt64));
  Clip c;
  c.data = sel.reshape({bvh.frames(), -1}).contiguous();
  c.fps = bvh.fps();
  c.representation = Representation::kPosition;
  for (const auto& n : names)
    for (const char* a : {"_X", "_Y", "_Z"}) c.channels.push_back(n + a);
  return c;
}

Clip rotvec_clip(const Bvh& bvh, const std::vector<std::string>& joints) {
  std::vector<std::string> names = joints;
  if (names.empty())
    for (const auto& j : bvh.joints)
      if (!j.rotation_order().empty()) names.push_back(j.name);
  auto idx = select_joints(bvh, names);
  auto L = local_rotations(bvh).index_select(1, torch::tensor(idx, torch::kInt64));
  Clip c;
  c.data = matrix_to_rotvec(L).reshape({bvh.frames(), -1}).contiguous();
  c.fps = bvh.fps();
  c.representation = Representation::kRotvec;
  for (const auto& n : names)
    for (const char* a : {"_rx", "_ry", "_rz"}) c.channels.push_back(n + a);
  return c;
}

namespace {

// Euler channel values (degrees, the joint's own order) of rotation matrices [T,3,3].
std::vector<torch::Tensor> rotation_channels(const BvhJoint& j, const torch::Tensor& R) {
  const std::string order = j.rotation_order();
  std::vector<torch::Tensor> out;
  if (order.size() == 3) {
    auto e = matrix_to_euler(R, order, true);
    for (int k = 0; k < 3; ++k) out.push_back(e.select(-1, k));
  } else if (order.size() == 1) {
    const int64_t a = order[0] - 'X', b = (a + 1) % 3, c = (a + 2) % 3;
    // R = R_a(theta): R[c][b] = sin, R[b][b] = cos.
    out.push_back(torch::atan2(R.select(-2, c).select(-1, b), R.select(-2, b).select(-1, b)) * (180.0 / M_PI));
  } else if (order.size() == 2) {
    throw ShapeError("BVH joint '" + j.name + "' has two rotation channels: a general rotation cannot be written to it");
  }
  return out;
}

}  // namespace

Bvh bvh_from_rotations(const Bvh& skeleton, const torch::Tensor& rotations,
                       const torch::Tensor& translations, double fps) {
  const int64_t J = static_cast<int64_t>(skeleton.joints.size());
  if (!rotations.defined() || rotations.dim() != 4 || rotations.size(1) != J || rotations.size(2) != 3 ||
      rotations.size(3) != 3)
    throw ShapeError("bvh_from_rotations: rotations must be [T, " + std::to_string(J) + ", 3, 3], got " +
                     (rotations.defined() ? c10::str(rotations.sizes()) : std::string("undefined")));
  const int64_t T = rotations.size(0);
  if (translations.defined() &&
      (translations.dim() != 3 || translations.size(0) != T || translations.size(1) != J || translations.size(2) != 3))
    throw ShapeError("bvh_from_rotations: translations must be [T, J, 3] like the rotations, got " +
                     c10::str(translations.sizes()));
  if (!(fps > 0) || !std::isfinite(fps)) throw ShapeError("bvh_from_rotations: fps must be > 0");
  auto R = rotations.to(torch::kFloat64);
  Bvh out;
  out.joints = skeleton.joints;
  out.frame_time = 1.0 / fps;
  std::vector<torch::Tensor> cols;
  for (int64_t ji = 0; ji < J; ++ji) {
    const auto& j = out.joints[ji];
    auto rot = rotation_channels(j, R.select(1, ji));
    size_t r = 0;
    for (auto c : j.channels) {
      if (is_rotation(c)) {
        cols.push_back(rot[r++]);
      } else if (translations.defined()) {
        cols.push_back(translations.select(1, ji).select(-1, channel_axis(c)).to(torch::kFloat64));
      } else {
        cols.push_back(torch::full({T}, j.offset[channel_axis(c)], torch::kFloat64));
      }
    }
  }
  out.motion = cols.empty() ? torch::zeros({T, 0}, torch::kFloat64) : torch::stack(cols, 1).contiguous();
  return out;
}

Bvh bvh_from_rotvec_clip(const Bvh& skeleton, const Clip& clip, const torch::Tensor& root_positions) {
  clip.validate();
  if (clip.representation != Representation::kRotvec || clip.dims() % 3 != 0)
    throw ShapeError("bvh_from_rotvec_clip: expected a rotvec clip with 3 columns per joint");
  const int64_t T = clip.frames();
  const int64_t J = static_cast<int64_t>(skeleton.joints.size());
  torch::Tensor base_rot, base_tr;
  if (skeleton.frames() > 0) {
    Bvh first = skeleton;
    first.motion = skeleton.motion.index({Slice(0, 1)});
    base_rot = local_rotations(first).expand({T, J, 3, 3}).clone();
    base_tr = local_translations(first).expand({T, J, 3}).clone();
  } else {
    Bvh rest = skeleton;
    rest.motion = torch::zeros({1, skeleton.channel_count()}, torch::kFloat64);
    base_rot = torch::eye(3, torch::kFloat64).expand({T, J, 3, 3}).clone();
    base_tr = local_translations(rest).expand({T, J, 3}).clone();
  }
  for (int64_t k = 0; k < clip.dims() / 3; ++k) {
    const std::string& ch = clip.channels[3 * k];
    if (ch.size() < 4 || ch.compare(ch.size() - 3, 3, "_rx") != 0)
      throw ShapeError("bvh_from_rotvec_clip: column '" + ch + "' is not named <joint>_rx");
    const int64_t ji = skeleton.joint_index(ch.substr(0, ch.size() - 3));
    auto r = clip.data.index({Slice(), Slice(3 * k, 3 * k + 3)}).to(torch::kFloat64);
    base_rot.select(1, ji).copy_(rotvec_to_matrix(r));
  }
  if (root_positions.defined()) {
    if (root_positions.dim() != 2 || root_positions.size(0) != T || root_positions.size(1) != 3)
      throw ShapeError("bvh_from_rotvec_clip: root positions must be [T, 3], got " + c10::str(root_positions.sizes()));
    for (int64_t ji = 0; ji < J; ++ji)
      if (skeleton.joints[ji].parent < 0) base_tr.select(1, ji).copy_(root_positions.to(torch::kFloat64));
  }
  return bvh_from_rotations(skeleton, base_rot, base_tr, clip.fps);
}

Bvh resample(const Bvh& bvh, double fps) {
  bvh.validate();
  auto clip = bvh.to_clip();
  clip.representation = Representation::kEuler;  // positions stay linear: names say which is which
  auto r = resample(clip, fps);
  Bvh out = bvh;
  out.motion = r.data;
  out.frame_time = 1.0 / fps;
  return out;
}

}  // namespace motion::motion
