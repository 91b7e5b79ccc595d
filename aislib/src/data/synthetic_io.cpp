// Synthetic datasets on disk: one curve file per clip plus a manifest with the true block keys.
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "aislib/core/error.h"
#include "aislib/core/threads.h"
#include "aislib/data/synthetic.h"

namespace aislib::data {

namespace {

constexpr const char* kManifest = "synthetic.json";
constexpr const char* kFormat = "aislib-synthetic";
constexpr int kVersion = 1;

}  // namespace

void write_synthetic_dataset(const std::string& dir, const std::vector<SyntheticClip>& clips,
                             const SyntheticOptions& options, uint64_t seed, int num_threads) {
  namespace fs = std::filesystem;
  if (clips.empty()) throw core::DataError("no synthetic clips to write");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw core::IoError(fmt::format("cannot create '{}': {}", dir, ec.message()));
  nlohmann::json entries = nlohmann::json::array();
  for (const auto& c : clips) {
    entries.push_back({{"name", c.clip.name},
                       {"file", c.clip.name + ".keys.json"},
                       {"frames", c.clip.num_frames()},
                       {"block_keys", c.block_keys}});
  }
  core::parallel_for(clips.size(), num_threads, [&](size_t i) {
    io::write_curves(clips[i].curves,
                     (fs::path(dir) / (clips[i].clip.name + ".keys.json")).string());
  });
  nlohmann::json manifest = {{"format", kFormat},
                             {"version", kVersion},
                             {"seed", seed},
                             {"options", options.to_json()},
                             {"schema", clips.front().clip.schema.to_json()},
                             {"clips", entries}};
  const std::string path = (fs::path(dir) / kManifest).string();
  std::ofstream out(path);
  out << manifest.dump(1) << "\n";
  if (!out) throw core::IoError(fmt::format("cannot write '{}'", path));
}

SyntheticDataset read_synthetic_dataset(const std::string& dir, int num_threads) {
  namespace fs = std::filesystem;
  const std::string path = (fs::path(dir) / kManifest).string();
  SyntheticDataset ds;
  nlohmann::json manifest;
  std::vector<std::string> files;
  std::vector<int64_t> frames;
  std::vector<std::vector<int64_t>> block_keys;
  try {
    manifest = nlohmann::json::parse(core::read_text_file(path));
    if (manifest.value("format", std::string()) != kFormat) {
      throw core::DataError(fmt::format("{}: not a synthetic dataset manifest (format '{}')", path,
                                        manifest.value("format", std::string())));
    }
    if (manifest.at("version").get<int>() != kVersion) {
      throw core::DataError(fmt::format("{}: unsupported version {} (expected {})", path,
                                        manifest.at("version").get<int>(), kVersion));
    }
    ds.seed = manifest.at("seed").get<uint64_t>();
    ds.options = SyntheticOptions::from_json(manifest.at("options"));
    ds.schema = rig::RigSchema::from_json(manifest.at("schema"));
    for (const auto& e : manifest.at("clips")) {
      files.push_back((fs::path(dir) / e.at("file").get<std::string>()).string());
      frames.push_back(e.at("frames").get<int64_t>());
      block_keys.push_back(e.at("block_keys").get<std::vector<int64_t>>());
    }
  } catch (const nlohmann::json::exception& e) {
    throw core::DataError(fmt::format("{}: malformed manifest: {}", path, e.what()));
  }
  ds.clips.resize(files.size());
  ds.all_keys.resize(files.size());
  core::parallel_for(files.size(), num_threads, [&](size_t i) {
    const io::CurveClip curves = io::read_curves(files[i]);
    rig::Clip clip = synthetic_clip_from_curves(curves, ds.schema);
    if (clip.num_frames() != frames[i]) {
      throw core::DataError(fmt::format("{}: {} frames, the manifest says {}", files[i],
                                        clip.num_frames(), frames[i]));
    }
    for (int64_t k : block_keys[i]) {
      if (k < 0 || k >= frames[i]) {
        throw core::DataError(
            fmt::format("{}: block key {} outside 0..{}", path, k, frames[i] - 1));
      }
    }
    ds.all_keys[i] = clip.production_keys;
    clip.production_keys = block_keys[i];
    ds.clips[i] = std::move(clip);
  });
  return ds;
}

}  // namespace aislib::data
