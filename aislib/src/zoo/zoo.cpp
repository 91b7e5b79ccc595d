#include "aislib/zoo/zoo.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "aislib/config/reader.h"
#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/core/provenance.h"
#include "aislib/core/sha256.h"
#include "aislib/models/checkpoint.h"

namespace fs = std::filesystem;

namespace aislib::zoo {
namespace {

const char* kIndex = "index.yaml";

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::string(v) : std::string();
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

core::Error index_error(const std::string& where, const std::string& what) {
  return core::Error(core::ErrorClass::kConfig, where + ": " + what);
}

/// A required scalar field of an index entry.
template <typename T>
T field(const YAML::Node& node, const std::string& key, const std::string& where) {
  const auto v = node[key];
  if (!v) throw index_error(where, "missing field '" + key + "'");
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    throw index_error(where + "." + key,
                      "wrong type (line " + std::to_string(v.Mark().line + 1) + ")");
  }
}

template <typename T>
T optional_field(const YAML::Node& node, const std::string& key, const std::string& where,
                 T fallback) {
  return node[key] ? field<T>(node, key, where) : fallback;
}

Entry entry_from_yaml(const YAML::Node& n, const std::string& where) {
  if (!n.IsMap()) throw index_error(where, "an entry must be a mapping");
  static const std::set<std::string> known{
      "name",    "file",     "sha256", "bytes",         "description",    "rig", "data", "licence",
      "trained", "held_out", "scores", "score_command", "prepare_command"};
  for (const auto& kv : n) {
    const auto key = kv.first.as<std::string>();
    if (!known.count(key)) {
      const auto guess = config::closest_match(key, {known.begin(), known.end()});
      throw index_error(where, "unknown field '" + key + "'" +
                                   (guess.empty() ? "" : " (did you mean '" + guess + "'?)"));
    }
  }
  Entry e;
  e.name = field<std::string>(n, "name", where);
  const std::string at = where + " (" + e.name + ")";
  e.file = field<std::string>(n, "file", at);
  e.sha256 = field<std::string>(n, "sha256", at);
  if (!std::regex_match(e.sha256, std::regex("[0-9a-f]{64}"))) {
    throw index_error(at + ".sha256", "must be 64 lowercase hex digits");
  }
  e.bytes = field<int64_t>(n, "bytes", at);
  e.description = optional_field<std::string>(n, "description", at, "");
  const auto rig = n["rig"];
  if (!rig || !rig.IsMap()) throw index_error(at, "missing mapping 'rig'");
  e.rig.schema_hash = field<std::string>(rig, "schema_hash", at + ".rig");
  e.rig.controllers = field<int>(rig, "controllers", at + ".rig");
  e.rig.pose_dim = field<int>(rig, "pose_dim", at + ".rig");
  e.data = field<std::string>(n, "data", at);
  e.licence = field<std::string>(n, "licence", at);
  const auto trained = n["trained"];
  if (!trained || !trained.IsMap()) throw index_error(at, "missing mapping 'trained'");
  e.trained_command = field<std::string>(trained, "command", at + ".trained");
  e.trained_revision = field<std::string>(trained, "revision", at + ".trained");
  e.held_out = optional_field<std::string>(n, "held_out", at, "");
  if (const auto scores = n["scores"]) {
    if (!scores.IsMap()) throw index_error(at + ".scores", "must be a mapping");
    for (const auto& kv : scores) {
      e.scores[kv.first.as<std::string>()] =
          field<double>(scores, kv.first.as<std::string>(), at + ".scores");
    }
  }
  e.score_command = optional_field<std::string>(n, "score_command", at, "");
  e.prepare_command = optional_field<std::string>(n, "prepare_command", at, "");
  return e;
}

/// Doubles as the shortest text that reads back to the same double.
std::string exact(double v) {
  char buf[32];
  for (int digits = 9; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

void emit(YAML::Emitter& out, const Entry& e) {
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << e.name;
  out << YAML::Key << "description" << YAML::Value << e.description;
  out << YAML::Key << "file" << YAML::Value << e.file;
  out << YAML::Key << "sha256" << YAML::Value << e.sha256;
  out << YAML::Key << "bytes" << YAML::Value << e.bytes;
  out << YAML::Key << "rig" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key
      << "schema_hash" << YAML::Value << e.rig.schema_hash << YAML::Key << "controllers"
      << YAML::Value << e.rig.controllers << YAML::Key << "pose_dim" << YAML::Value
      << e.rig.pose_dim << YAML::EndMap;
  out << YAML::Key << "data" << YAML::Value << e.data;
  out << YAML::Key << "licence" << YAML::Value << e.licence;
  out << YAML::Key << "trained" << YAML::Value << YAML::BeginMap << YAML::Key << "command"
      << YAML::Value << e.trained_command << YAML::Key << "revision" << YAML::Value
      << e.trained_revision << YAML::EndMap;
  out << YAML::Key << "held_out" << YAML::Value << e.held_out;
  out << YAML::Key << "scores" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : e.scores) out << YAML::Key << k << YAML::Value << exact(v);
  out << YAML::EndMap;
  out << YAML::Key << "score_command" << YAML::Value << e.score_command;
  if (!e.prepare_command.empty()) {
    out << YAML::Key << "prepare_command" << YAML::Value << e.prepare_command;
  }
  out << YAML::EndMap;
}

}  // namespace

std::optional<std::string> run_folder(const std::string& checkpoint) {
  auto dir = fs::absolute(checkpoint).parent_path();
  for (int up = 0; up < 3 && !dir.empty(); ++up, dir = dir.parent_path()) {
    if (fs::is_regular_file(dir / "config.json")) return dir.string();
  }
  return std::nullopt;
}

std::string Entry::path() const { return (fs::path(folder) / file).string(); }

std::optional<std::string> zoo_name(const std::string& spec) {
  const std::string prefix = "zoo:";
  if (spec.rfind(prefix, 0) != 0) return std::nullopt;
  return spec.substr(prefix.size());
}

std::string user_dir() {
  if (auto d = env("AISLIB_MODELS"); !d.empty()) return d;
  if (auto d = env("XDG_DATA_HOME"); !d.empty()) return d + "/aislib/models";
  return env("HOME") + "/.local/share/aislib/models";
}

std::string shipped_dir() { return core::source_root() + "/models"; }

std::vector<std::string> search_dirs() { return {user_dir(), shipped_dir()}; }

std::vector<Entry> read_index(const std::string& folder) {
  const auto path = (fs::path(folder) / kIndex).string();
  if (!fs::is_regular_file(path)) return {};
  YAML::Node root;
  try {
    root = YAML::Load(core::read_text_file(path));
  } catch (const YAML::Exception& e) {
    throw core::ParseError(path, e.mark.line + 1, e.msg);
  }
  std::vector<Entry> out;
  if (!root || root.IsNull()) return out;
  const auto models = root["models"];
  if (!root.IsMap() || !models || !models.IsSequence()) {
    throw index_error(path, "expected a top-level 'models' list");
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < models.size(); ++i) {
    auto e = entry_from_yaml(models[i], path + ": models[" + std::to_string(i) + "]");
    if (!seen.insert(e.name).second) {
      throw index_error(path, "model '" + e.name + "' is listed twice");
    }
    e.folder = fs::absolute(folder).lexically_normal().string();
    out.push_back(std::move(e));
  }
  return out;
}

void write_index(const std::string& folder, std::vector<Entry> entries) {
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.name < b.name; });
  YAML::Emitter out;
  out << YAML::Comment(
             "The model zoo's index (docs/models.md, \"Model zoo\"): written by `ais model "
             "register` and `ais model scores`.")
      << YAML::Newline;
  out << YAML::BeginMap << YAML::Key << "models" << YAML::Value << YAML::BeginSeq;
  for (const auto& e : entries) emit(out, e);
  out << YAML::EndSeq << YAML::EndMap;
  fs::create_directories(folder);
  core::write_file_atomic((fs::path(folder) / kIndex).string(), std::string(out.c_str()) + "\n");
}

std::vector<Entry> list() {
  std::vector<Entry> out;
  std::set<std::string> names;
  for (const auto& dir : search_dirs()) {
    for (auto& e : read_index(dir)) {
      if (names.insert(e.name).second) out.push_back(std::move(e));
    }
  }
  return out;
}

Entry find(const std::string& name) {
  auto all = list();
  std::vector<std::string> known;
  for (auto& e : all) {
    if (e.name == name) return e;
    known.push_back(e.name);
  }
  const auto guess = config::closest_match(name, known);
  throw core::Error(core::ErrorClass::kUsage,
                    "unknown zoo model '" + name +
                        "' (known: " + (known.empty() ? std::string("none") : join(known)) + ")" +
                        (guess.empty() ? "" : "; did you mean '" + guess + "'?") +
                        "; zoo folders searched: " + join(search_dirs()));
}

void verify(const Entry& entry) {
  const auto path = entry.path();
  if (!fs::is_regular_file(path)) {
    throw core::Error(core::ErrorClass::kCheckpoint,
                      "zoo model '" + entry.name + "': checkpoint '" + path + "' is missing");
  }
  const auto digest = core::sha256_file(path);
  if (digest != entry.sha256) {
    throw core::Error(core::ErrorClass::kCheckpoint, "zoo model '" + entry.name +
                                                         "': checkpoint '" + path +
                                                         "' is corrupt: its sha256 is " + digest +
                                                         ", the index says " + entry.sha256);
  }
}

std::string resolve(const std::string& spec) {
  const auto name = zoo_name(spec);
  if (!name) return spec;
  const auto entry = find(*name);
  verify(entry);
  return entry.path();
}

std::string schema_hash(const rig::RigSchema& schema) {
  return core::sha256_hex(schema.to_json().dump()).substr(0, 16);
}

rig::RigSchema entry_schema(const Entry& entry) {
  verify(entry);
  return rig::RigSchema::from_json(models::read_checkpoint_header(entry.path()).at("schema"));
}

bool rig_covers(const rig::RigSchema& schema, const std::vector<std::string>& controllers) {
  if (controllers.empty()) return false;
  for (const auto& c : controllers) {
    if (schema.find_controller(c) < 0) return false;
  }
  return true;
}

std::map<std::string, double> flatten_scores(const std::string& eval_report_json) {
  const auto j = nlohmann::json::parse(eval_report_json);
  std::map<std::string, double> out;
  if (j.contains("sets")) {
    for (const auto& [set, s] : j["sets"].items()) {
      out[set + ".stl1"] = s.at("stl1").get<double>();
      out[set + ".npss"] = s.at("npss").get<double>();
    }
  }
  if (j.contains("lafan1")) {
    for (const auto& g : j["lafan1"].at("gaps")) {
      const auto gap = std::to_string(g.at("gap").get<int64_t>());
      for (const char* m : {"l2p", "l2q", "npss"}) {
        out[std::string("lafan1.") + m + "." + gap] = g.at(m).get<double>();
      }
    }
  }
  if (out.empty()) throw core::DataError("the evaluation report has no scores (sets or lafan1)");
  return out;
}

Entry register_model(const std::string& checkpoint, const RegisterOptions& o) {
  if (!std::regex_match(o.name, std::regex("[A-Za-z0-9_.-]+"))) {
    throw core::Error(
        core::ErrorClass::kUsage,
        "a zoo model's name must be letters, digits, '_', '.' or '-': '" + o.name + "'");
  }
  // Loading proves the file is a whole, consistent checkpoint before it enters a zoo.
  const auto ck = models::load_checkpoint(checkpoint);
  const std::string folder = o.folder.empty() ? user_dir() : o.folder;
  auto entries = read_index(folder);
  auto same = std::find_if(entries.begin(), entries.end(),
                           [&](const Entry& e) { return e.name == o.name; });
  if (same != entries.end() && !o.replace) {
    throw core::Error(core::ErrorClass::kUsage, "zoo model '" + o.name + "' already exists in " +
                                                    folder + " (--replace to overwrite it)");
  }
  const fs::path target = fs::path(folder) / o.name;
  fs::create_directories(target);
  core::write_file_atomic((target / "model.ckpt").string(), core::read_text_file(checkpoint));
  Entry e;
  e.name = o.name;
  e.file = o.name + "/model.ckpt";
  e.folder = fs::absolute(folder).lexically_normal().string();
  e.sha256 = core::sha256_file(e.path());
  e.bytes = static_cast<int64_t>(fs::file_size(e.path()));
  e.description = o.description;
  e.rig = {schema_hash(ck.schema), static_cast<int>(ck.schema.controllers().size()),
           ck.schema.pose_dim()};
  e.data = o.data;
  e.licence = o.licence;
  e.held_out = o.held_out;
  e.trained_command = o.trained_command;
  e.prepare_command = o.prepare_command;
  e.trained_revision = "unknown";
  if (const auto found = run_folder(checkpoint)) {
    const fs::path run(*found);
    for (const char* f : {"config.json", "meta.json"}) {
      if (fs::is_regular_file(run / f)) {
        core::write_file_atomic((target / f).string(), core::read_text_file((run / f).string()));
      }
    }
    if (fs::is_regular_file(run / "meta.json")) {
      const auto meta = nlohmann::json::parse(core::read_text_file((run / "meta.json").string()));
      e.trained_revision = meta.value("git_revision", "unknown");
    }
  }
  if (same != entries.end()) {
    *same = e;
  } else {
    entries.push_back(e);
  }
  write_index(folder, entries);
  return e;
}

Entry set_scores(const std::string& folder, const std::string& name,
                 const std::string& eval_report_json) {
  auto entries = read_index(folder);
  auto it =
      std::find_if(entries.begin(), entries.end(), [&](const Entry& e) { return e.name == name; });
  if (it == entries.end()) {
    throw core::Error(core::ErrorClass::kUsage,
                      "no zoo model '" + name + "' in " + folder + " to set scores on");
  }
  it->scores = flatten_scores(eval_report_json);
  const auto j = nlohmann::json::parse(eval_report_json);
  // The command without its output files: what a reader runs to see the scores.
  it->score_command = std::regex_replace(j.at("provenance").at("command").get<std::string>(),
                                         std::regex(R"( --(json|csv|markdown)(=| +)\S+)"), "");
  Entry out = *it;
  write_index(folder, entries);
  return out;
}

}  // namespace aislib::zoo
