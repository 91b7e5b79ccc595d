#include "aislib/config/reader.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

namespace aislib::config {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

int line_of(const YAML::Node& node) {
  const auto mark = node.Mark();
  return mark.line >= 0 ? mark.line + 1 : 0;
}

std::string describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return "nothing";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
  }
  return "?";
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

template <typename T>
std::string format_number(T v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

template <typename T>
std::string describe_bounds(const Bounds<T>& b) {
  if (b.min && b.max) {
    return "in [" + format_number(*b.min) + ", " + format_number(*b.max) +
           (b.max_exclusive ? ")" : "]");
  }
  if (b.min) return ">= " + format_number(*b.min);
  if (b.max) return (b.max_exclusive ? "< " : "<= ") + format_number(*b.max);
  return "";
}

template <typename T>
bool in_bounds(T v, const Bounds<T>& b) {
  if (b.min && v < *b.min) return false;
  if (b.max && (b.max_exclusive ? v >= *b.max : v > *b.max)) return false;
  return true;
}

}  // namespace

// --- errors -------------------------------------------------------------------------------------

namespace {
std::string format_issues(const std::string& source, const std::vector<Issue>& issues) {
  std::string out = "invalid config " + source + " (" + std::to_string(issues.size()) +
                    (issues.size() == 1 ? " problem):" : " problems):");
  for (const auto& i : issues) {
    out += "\n  " + source + (i.line > 0 ? ":" + std::to_string(i.line) : "") + ": " +
           (i.path.empty() ? "" : i.path + ": ") + i.message;
  }
  return out;
}
}  // namespace

ConfigError::ConfigError(std::string source, std::vector<Issue> issues)
    : core::Error(core::ErrorClass::kConfig, format_issues(source, issues)),
      source_(std::move(source)),
      issues_(std::move(issues)) {}

void Diagnostics::throw_if_any(const std::string& source) const {
  if (!issues_.empty()) throw ConfigError(source, issues_);
}

// --- suggestions --------------------------------------------------------------------------------

int edit_distance(const std::string& a, const std::string& b) {
  // Optimal string alignment: like Levenshtein, plus swapping two neighbours costs 1 ("setps").
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
  for (size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
  for (size_t i = 1; i <= n; ++i) {
    for (size_t j = 1; j <= m; ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

std::string closest_match(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string w = lower(word);
  std::string best;
  int best_distance = 1 << 30;
  for (const auto& c : candidates) {
    const std::string lc = lower(c);
    int d = edit_distance(w, lc);
    // A prefix ("trans" for "transformer") is a plausible abbreviation whatever its length.
    const bool prefix = !w.empty() && (lc.rfind(w, 0) == 0 || w.rfind(lc, 0) == 0);
    const int limit = std::max<int>(1, static_cast<int>(w.size()) / 3);
    if (d > limit && !prefix) continue;
    if (prefix) d = std::min(d, limit);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best;
}

// --- sections -----------------------------------------------------------------------------------

struct Section::State {
  YAML::Node node;  // a mapping, or undefined/null for an absent section
  std::string path;
  std::string base_dir;
  Diagnostics* diag = nullptr;
  std::vector<std::string> known;  // in the order the getters asked

  void mark(const std::string& key) {
    if (std::find(known.begin(), known.end(), key) == known.end()) known.push_back(key);
  }
  YAML::Node get(const std::string& key) const {
    if (!node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& cnode = node;  // the const operator[] never inserts
    YAML::Node value = cnode[key];
    // An absent key gives an invalid ("zombie") node whose type queries throw.
    if (!value.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
    return value;
  }
  std::string path_of(const std::string& key) const {
    return path.empty() ? key : path + "." + key;
  }
  void issue(const std::string& key, const YAML::Node& at, const std::string& message) {
    diag->add({path_of(key), at ? line_of(at) : line_of(node), message});
  }
};

namespace {
bool absent(const YAML::Node& n) { return !n.IsDefined(); }
}  // namespace

bool Section::boolean(const std::string& key, bool fallback) {
  state_->mark(key);
  const YAML::Node n = state_->get(key);
  if (absent(n)) return fallback;
  bool v = fallback;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) {
    state_->issue(key, n, "expected true or false, got " + describe(n));
    return fallback;
  }
  return v;
}

int64_t Section::integer(const std::string& key, int64_t fallback, Bounds<int64_t> bounds) {
  state_->mark(key);
  const YAML::Node n = state_->get(key);
  if (absent(n)) return fallback;
  int64_t v = 0;
  if (!n.IsScalar() || !YAML::convert<int64_t>::decode(n, v)) {
    state_->issue(key, n, "expected an integer, got " + describe(n));
    return fallback;
  }
  if (!in_bounds(v, bounds)) {
    state_->issue(key, n, "must be " + describe_bounds(bounds) + ", got " + std::to_string(v));
    return fallback;
  }
  return v;
}

double Section::number(const std::string& key, double fallback, Bounds<double> bounds) {
  state_->mark(key);
  const YAML::Node n = state_->get(key);
  if (absent(n)) return fallback;
  double v = 0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v)) {
    state_->issue(key, n, "expected a finite number, got " + describe(n));
    return fallback;
  }
  if (!in_bounds(v, bounds)) {
    state_->issue(key, n, "must be " + describe_bounds(bounds) + ", got " + format_number(v));
    return fallback;
  }
  return v;
}

std::string Section::string(const std::string& key, const std::string& fallback) {
  state_->mark(key);
  const YAML::Node n = state_->get(key);
  if (absent(n)) return fallback;
  if (!n.IsScalar()) {
    state_->issue(key, n, "expected a string, got " + describe(n));
    return fallback;
  }
  return n.Scalar();
}

std::string Section::choice(const std::string& key, const std::string& fallback,
                            const std::vector<std::string>& known, const std::string& what) {
  state_->mark(key);
  const YAML::Node n = state_->get(key);
  if (absent(n)) return fallback;
  if (!n.IsScalar()) {
    state_->issue(key, n, "expected a " + what + " name, got " + describe(n));
    return fallback;
  }
  const std::string value = n.Scalar();
  for (const auto& k : known) {
    if (lower(k) == lower(value)) return k;
  }
  std::string message = "unknown " + what + " '" + value + "'";
  const std::string suggestion = closest_match(value, known);
  if (!suggestion.empty()) message += "; did you mean '" + suggestion + "'?";
  message += " (known: " + join(known) + ")";
  state_->issue(key, n, message);
  return fallback;
}

std::vector<std::string> Section::strings(const std::string& key,
                                          const std::vector<std::string>& fallback) {
  state_->mark(key);
  const YAML::Node n = state_->get(key);
  if (absent(n)) return fallback;
  if (n.IsScalar()) return {n.Scalar()};
  if (!n.IsSequence()) {
    state_->issue(key, n, "expected a list of strings, got " + describe(n));
    return fallback;
  }
  std::vector<std::string> out;
  for (const auto& item : n) {
    if (!item.IsScalar()) {
      state_->issue(key, item, "expected a list of strings, got an item that is " + describe(item));
      return fallback;
    }
    out.push_back(item.Scalar());
  }
  return out;
}

Section Section::section(const std::string& key) {
  state_->mark(key);
  auto child = std::make_shared<State>();
  child->path = state_->path_of(key);
  child->base_dir = state_->base_dir;
  child->diag = state_->diag;
  const YAML::Node n = state_->get(key);
  if (!absent(n) && !n.IsNull() && !n.IsMap()) {
    state_->issue(key, n, "expected a mapping, got " + describe(n));
  } else if (n.IsMap()) {
    child->node = n;
  }
  return Section(child);
}

void Section::allow(const std::string& key) { state_->mark(key); }

std::string Section::raw(const std::string& key) const {
  const YAML::Node n = state_->get(key);
  if (absent(n)) return "";
  YAML::Emitter out;
  out << n;
  return out.c_str();
}

std::vector<std::string> Section::keys() const {
  std::vector<std::string> out;
  if (!state_->node.IsMap()) return out;
  for (const auto& kv : state_->node) out.push_back(kv.first.Scalar());
  return out;
}

bool Section::has(const std::string& key) const { return !absent(state_->get(key)); }

void Section::report(const std::string& key, const std::string& message) {
  state_->issue(key, state_->get(key), message);
}

void Section::finish() {
  if (!state_->node.IsMap()) return;
  const auto& known = state_->known;
  for (auto it = state_->node.begin(); it != state_->node.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : describe(it->first);
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    std::string message = "unknown key '" + key + "'";
    const std::string suggestion = closest_match(key, known);
    if (!suggestion.empty()) message += "; did you mean '" + suggestion + "'?";
    message += " (known here: " + join(known) + ")";
    state_->diag->add({state_->path_of(key), line_of(it->first), message});
  }
}

const std::string& Section::path() const { return state_->path; }
std::string Section::path_of(const std::string& key) const { return state_->path_of(key); }
const std::string& Section::base_dir() const { return state_->base_dir; }

// --- documents ----------------------------------------------------------------------------------

struct Document::Impl {
  YAML::Node root;
  std::string source;
  std::string base_dir;
};

namespace {
/// 1-based line of the first byte that is not well-formed UTF-8, or 0 if all are. YAML is UTF-8,
/// and a config's strings end up in JSON (config.json, checkpoints), which must be UTF-8 too.
int first_bad_utf8_line(const std::string& text) {
  int line = 1;
  const auto* p = reinterpret_cast<const unsigned char*>(text.data());
  const auto* end = p + text.size();
  while (p < end) {
    const unsigned char c = *p;
    if (c == '\n') ++line;
    if (c < 0x80) {
      ++p;
      continue;
    }
    int n = 0;
    uint32_t cp = 0;
    if ((c & 0xE0) == 0xC0) {
      n = 1;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      n = 2;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      n = 3;
      cp = c & 0x07;
    } else {
      return line;
    }
    if (end - p <= n) return line;
    for (int k = 1; k <= n; ++k) {
      if ((p[k] & 0xC0) != 0x80) return line;
      cp = (cp << 6) | (p[k] & 0x3F);
    }
    // Overlong forms, surrogates and values past U+10FFFF are not UTF-8.
    if ((n == 1 && cp < 0x80) || (n == 2 && cp < 0x800) || (n == 3 && cp < 0x10000) ||
        cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
      return line;
    }
    p += n + 1;
  }
  return 0;
}
}  // namespace

std::shared_ptr<Document::Impl> Document::parse(const std::string& text,
                                                const std::string& source) {
  auto out = std::make_shared<Impl>();
  Impl& impl = *out;
  impl.source = source;
  if (const int line = first_bad_utf8_line(text)) {
    throw core::ParseError(source, line, "not valid UTF-8 text");
  }
  try {
    impl.root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw core::ParseError(source, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
  if (impl.root.IsNull()) impl.root = YAML::Node(YAML::NodeType::Map);  // empty file
  if (!impl.root.IsMap()) {
    throw core::ParseError(source, line_of(impl.root),
                           "the top level must be a mapping, got " + describe(impl.root));
  }
  return out;
}

Document Document::from_file(const std::string& path) {
  Document doc;
  doc.impl_ = parse(core::read_text_file(path), path);
  doc.impl_->base_dir = std::filesystem::path(path).parent_path().string();
  return doc;
}

Document Document::from_string(const std::string& text, const std::string& source) {
  Document doc;
  doc.impl_ = parse(text, source);
  return doc;
}

Document Document::from_string(const std::string& text, const std::string& source,
                               const std::string& base_dir) {
  Document doc = from_string(text, source);
  doc.impl_->base_dir = base_dir;
  return doc;
}

void Document::set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  auto fail = [&](const std::string& why) {
    throw ConfigError(impl_->source, {{"", 0, "override '" + assignment + "': " + why}});
  };
  if (eq == std::string::npos) fail("expected key.path=value");
  if (first_bad_utf8_line(assignment) != 0) fail("not valid UTF-8 text");
  const std::string path = assignment.substr(0, eq);
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string part; std::getline(ss, part, '.');) parts.push_back(part);
  if (parts.empty() ||
      std::any_of(parts.begin(), parts.end(), [](const std::string& p) { return p.empty(); })) {
    fail("empty key in '" + path + "'");
  }
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    fail(e.msg);
  }
  YAML::Node cur = impl_->root;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = cur[parts[i]];
    if (!next.IsMap()) {
      cur[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = cur[parts[i]];
    }
    cur.reset(next);  // rebind; plain assignment would overwrite the referenced node
  }
  cur[parts.back()] = value;
}

Section Document::root(Diagnostics& diag) const {
  auto state = std::make_shared<Section::State>();
  state->node = impl_->root;
  state->base_dir = impl_->base_dir;
  state->diag = &diag;
  return Section(state);
}

const std::string& Document::source() const { return impl_->source; }

std::string Document::dump() const {
  YAML::Emitter out;
  out << impl_->root;
  return out.c_str();
}

}  // namespace aislib::config
