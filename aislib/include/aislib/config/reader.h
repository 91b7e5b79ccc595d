#pragma once
// A small, generic YAML config reader that validates while it reads and reports every problem at
// once. Torch-free and yaml-cpp-free in its interface (yaml-cpp stays private to the .cpp).
//
// Usage: parse a Document, take its root Section, read each key with a typed getter (giving the
// default and the allowed range), call finish() on each section once all its keys are read, then
// diag.throw_if_any(). Every getter marks its key as known; finish() reports every key present in
// the file but never asked for, with a did-you-mean suggestion. Problems are recorded with their
// YAML path (e.g. "model.head.name") and source line; nothing throws until throw_if_any().

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aislib/core/error.h"

namespace aislib::config {

/// One problem found in a config.
struct Issue {
  std::string path;  ///< YAML path of the offending key, e.g. "model.head.name"
  int line = 0;      ///< 1-based line in the source; 0 when unknown (overrides, JSON)
  std::string message;
};

/// Every issue of one config, thrown once. what() is "invalid config <source> (N problems):"
/// followed by one "  <source>:<line>: <path>: <message>" line per issue.
class ConfigError : public core::Error {
 public:
  ConfigError(std::string source, std::vector<Issue> issues);
  const std::string& source() const { return source_; }
  const std::vector<Issue>& issues() const { return issues_; }

 private:
  std::string source_;
  std::vector<Issue> issues_;
};

/// Collects the issues found while reading.
class Diagnostics {
 public:
  void add(Issue issue) { issues_.push_back(std::move(issue)); }
  const std::vector<Issue>& issues() const { return issues_; }
  bool ok() const { return issues_.empty(); }
  /// Throws ConfigError(source, issues) when any issue was added.
  void throw_if_any(const std::string& source) const;

 private:
  std::vector<Issue> issues_;
};

/// Allowed values of a number: [min, max], either end optional; max may be exclusive.
template <typename T>
struct Bounds {
  std::optional<T> min;
  std::optional<T> max;
  bool max_exclusive = false;

  static Bounds any() { return {}; }
  static Bounds at_least(T lo) { return {lo, std::nullopt, false}; }
  static Bounds between(T lo, T hi) { return {lo, hi, false}; }
  /// [lo, hi)
  static Bounds half_open(T lo, T hi) { return {lo, hi, true}; }
};

class Document;

/// A YAML mapping being read. Cheap to copy; copies share the set of known keys.
class Section {
 public:
  /// Each getter marks `key` known and returns `fallback` when the key is absent; on a wrong
  /// type or an out-of-range value it records an issue and returns `fallback`.
  bool boolean(const std::string& key, bool fallback);
  int64_t integer(const std::string& key, int64_t fallback,
                  Bounds<int64_t> bounds = Bounds<int64_t>::any());
  double number(const std::string& key, double fallback,
                Bounds<double> bounds = Bounds<double>::any());
  std::string string(const std::string& key, const std::string& fallback);
  /// One of `known`, compared case-insensitively; returns the spelling in `known`. An unknown
  /// value is reported as "unknown <what> 'x'; did you mean 'y'? (known: a, b, c)".
  std::string choice(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& known, const std::string& what = "value");
  /// A list of scalars (a single scalar counts as a one-element list).
  std::vector<std::string> strings(const std::string& key, const std::vector<std::string>& fallback);
  /// A nested mapping; absent gives an empty section, a non-mapping value an issue.
  Section section(const std::string& key);

  /// Marks `key` known without reading it (for keys another reader handles).
  void allow(const std::string& key);
  /// The value of `key` as YAML text ("" when absent), for readers of lists and free-form values.
  std::string raw(const std::string& key) const;
  /// The keys present in this mapping, in file order.
  std::vector<std::string> keys() const;
  bool has(const std::string& key) const;
  /// Records an issue on `key` (for checks across several keys).
  void report(const std::string& key, const std::string& message);
  /// Reports every present key that no getter asked for. Call once, after all getters.
  void finish();

  /// "model.head" for this section; "" for the root.
  const std::string& path() const;
  std::string path_of(const std::string& key) const;
  /// Directory of the source file ("" for strings), to resolve relative paths in values.
  const std::string& base_dir() const;

 private:
  friend class Document;
  struct State;
  explicit Section(std::shared_ptr<State> state) : state_(std::move(state)) {}
  std::shared_ptr<State> state_;
};

/// A parsed YAML document (a mapping at the top level).
class Document {
 public:
  /// Throws core::IoError if unreadable, core::ParseError(path, line, what) on malformed YAML or
  /// a top level that is not a mapping.
  static Document from_file(const std::string& path);
  /// `source` names the text in messages. JSON text is accepted (JSON is YAML).
  static Document from_string(const std::string& text, const std::string& source = "<string>");
  /// As from_string, with relative paths in values resolved against `base_dir`.
  static Document from_string(const std::string& text, const std::string& source,
                              const std::string& base_dir);

  /// Applies an override "a.b.c=value" (value parsed as YAML; intermediate maps are created).
  /// Throws ConfigError on a malformed assignment.
  void set(const std::string& assignment);

  /// The root mapping; issues go to `diag`, which must outlive the section.
  Section root(Diagnostics& diag) const;
  const std::string& source() const;
  /// The document as YAML text.
  std::string dump() const;

 private:
  struct Impl;
  static std::shared_ptr<Impl> parse(const std::string& text, const std::string& source);
  std::shared_ptr<Impl> impl_;
};

/// Edit distance with adjacent transpositions (optimal string alignment), for suggestions.
int edit_distance(const std::string& a, const std::string& b);
/// The candidate closest to `word` (case-insensitive) if it is close enough to be a plausible
/// typo (distance <= max(1, |word| / 3), or one is a prefix of the other); "" otherwise.
std::string closest_match(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace aislib::config
