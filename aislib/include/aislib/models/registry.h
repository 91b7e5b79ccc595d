#pragma once
// Name -> builder registries for encoders and heads. Each is filled once, explicitly (under
// std::call_once, no static self-registration) with the built-in components; names are
// case-insensitive, a duplicate name throws, and an unknown name fails listing the known ones.

#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "aislib/config/model_config.h"
#include "aislib/models/encoder.h"
#include "aislib/models/head.h"

namespace aislib::models {

/// Thrown for an unknown name; what() lists the known names.
class UnknownNameError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

template <typename Builder>
class Registry {
 public:
  /// `kind` names the components in messages ("head", "encoder").
  explicit Registry(std::string kind) : kind_(std::move(kind)) {}

  /// Throws std::invalid_argument if `name` (case-insensitively) is already registered.
  void add(const std::string& name, std::string description, Builder builder);
  /// Throws UnknownNameError "unknown <kind> 'x' (known: a, b, ...)".
  const Builder& get(const std::string& name) const;
  bool contains(const std::string& name) const;
  /// Registered names (lower case), sorted.
  std::vector<std::string> names() const;
  const std::string& description(const std::string& name) const;

 private:
  struct Entry {
    std::string description;
    Builder builder;
  };
  const Entry& entry(const std::string& name) const;
  std::string kind_;
  std::map<std::string, Entry> entries_;  // key: lower-case name
};

/// Builds an encoder from the model config; input_dim = D + 1.
using EncoderBuilder =
    std::function<std::shared_ptr<Encoder>(const config::EncoderConfig&, int64_t input_dim)>;
/// Builds a head; every head takes the same options.
using HeadBuilder = std::function<std::shared_ptr<Head>(const HeadOptions&)>;

using EncoderRegistry = Registry<EncoderBuilder>;
using HeadRegistry = Registry<HeadBuilder>;

/// The process-wide registries, filled with the built-ins on first use. Further components may be
/// added (e.g. by an application) with add().
EncoderRegistry& encoder_registry();
HeadRegistry& head_registry();

std::string to_lower(std::string s);

// --- implementation -----------------------------------------------------------------------------

template <typename Builder>
void Registry<Builder>::add(const std::string& name, std::string description, Builder builder) {
  const std::string key = to_lower(name);
  if (key.empty()) throw std::invalid_argument(kind_ + " registry: empty name");
  if (entries_.count(key)) {
    throw std::invalid_argument(kind_ + " '" + name + "' is already registered");
  }
  entries_.emplace(key, Entry{std::move(description), std::move(builder)});
}

template <typename Builder>
const typename Registry<Builder>::Entry& Registry<Builder>::entry(const std::string& name) const {
  auto it = entries_.find(to_lower(name));
  if (it == entries_.end()) {
    std::string known;
    for (const auto& [k, v] : entries_) known += (known.empty() ? "" : ", ") + k;
    throw UnknownNameError("unknown " + kind_ + " '" + name + "' (known: " + known + ")");
  }
  return it->second;
}

template <typename Builder>
const Builder& Registry<Builder>::get(const std::string& name) const {
  return entry(name).builder;
}

template <typename Builder>
bool Registry<Builder>::contains(const std::string& name) const {
  return entries_.count(to_lower(name)) > 0;
}

template <typename Builder>
std::vector<std::string> Registry<Builder>::names() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : entries_) out.push_back(k);
  return out;
}

template <typename Builder>
const std::string& Registry<Builder>::description(const std::string& name) const {
  return entry(name).description;
}

}  // namespace aislib::models
