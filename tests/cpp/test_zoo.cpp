// The model zoo: SHA-256 against FIPS 180-4's published vectors, the index's round trip and
// validation, registration, resolution of zoo:NAME, integrity (a corrupt file is refused),
// unknown names, and rig matching.
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/core/sha256.h"
#include "aislib/data/synthetic.h"
#include "aislib/infer/inbetween.h"
#include "aislib/models/builder.h"
#include "aislib/zoo/zoo.h"
#include "model_checks.h"
#include "support.h"

using namespace aislib;
namespace fs = std::filesystem;

namespace {

/// Points the user zoo at a fresh folder for one test and puts $AISLIB_MODELS back afterwards.
struct UserZoo {
  std::string folder;
  std::string previous;
  bool had = false;
  explicit UserZoo(const std::string& name)
      : folder((fs::temp_directory_path() / ("aislib_test_zoo_" + name)).string()) {
    fs::remove_all(folder);
    if (const char* v = std::getenv("AISLIB_MODELS")) {
      had = true;
      previous = v;
    }
    ::setenv("AISLIB_MODELS", folder.c_str(), 1);
  }
  UserZoo(const UserZoo&) = delete;
  UserZoo& operator=(const UserZoo&) = delete;
  ~UserZoo() {
    if (had) {
      ::setenv("AISLIB_MODELS", previous.c_str(), 1);
    } else {
      ::unsetenv("AISLIB_MODELS");
    }
    fs::remove_all(folder);
  }
};

rig::Clip synthetic_clip() {
  data::SyntheticOptions so;
  so.pose_dim = 48;
  so.min_frames = 30;
  so.max_frames = 40;
  data::SyntheticCharacter character(so);
  return character.generate_clip("c", 1).clip;
}

/// An untrained tiny checkpoint on the clip's rig, in a run folder with a config.json and
/// meta.json.
std::string tiny_run(const rig::Clip& clip, const std::string& name) {
  torch::manual_seed(3);
  const auto c = testing::tiny_model_config();
  auto model = models::build_model(c, clip.schema);
  const auto run = fs::temp_directory_path() / ("aislib_test_zoo_run_" + name);
  fs::remove_all(run);
  fs::create_directories(run / "checkpoints");
  core::write_file_atomic((run / "config.json").string(), R"({"data": {"window": 17}})");
  core::write_file_atomic((run / "meta.json").string(), R"({"git_revision": "abc123", "seed": 0})");
  const auto path = (run / "checkpoints" / "best.ckpt").string();
  models::save_checkpoint(path, *model, c, clip.schema);
  return path;
}

}  // namespace

TEST_CASE("sha256 matches the FIPS 180-4 example vectors", "[zoo]") {
  CHECK(core::sha256_hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(core::sha256_hex("abc") ==
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(core::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq") ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // One million 'a', fed in pieces that straddle the 64-byte blocks.
  core::Sha256 s;
  const std::string piece(997, 'a');
  size_t left = 1000000;
  while (left > 0) {
    const size_t n = std::min(left, piece.size());
    s.update(piece.data(), n);
    left -= n;
  }
  CHECK(s.hex() == "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  const auto file = (fs::temp_directory_path() / "aislib_test_sha256.txt").string();
  core::write_file_atomic(file, "abc");
  CHECK(core::sha256_file(file) == core::sha256_hex("abc"));
  CHECK_THROWS_AS(core::sha256_file(file + ".missing"), core::IoError);
}

TEST_CASE("a registered model resolves by name, loads, and keeps its run's window", "[zoo]") {
  UserZoo zoo("register");
  const auto clip = synthetic_clip();
  const auto ckpt = tiny_run(clip, "register");
  zoo::RegisterOptions o;
  o.name = "tiny";
  o.licence = "CC0 1.0";
  o.data = "one generated clip";
  o.description = "a test model";
  o.trained_command = "ais train --config x.yaml";
  const auto e = zoo::register_model(ckpt, o);
  CHECK(e.folder == fs::absolute(zoo.folder).lexically_normal().string());
  CHECK(e.sha256 == core::sha256_file(ckpt));
  CHECK(e.bytes == static_cast<int64_t>(fs::file_size(ckpt)));
  CHECK(e.rig.controllers == static_cast<int>(clip.schema.controllers().size()));
  CHECK(e.rig.pose_dim == clip.schema.pose_dim());
  CHECK(e.rig.schema_hash == zoo::schema_hash(clip.schema));
  CHECK(e.trained_revision == "abc123");  // from the run's meta.json

  // The index reads back field for field.
  const auto back = zoo::read_index(zoo.folder);
  REQUIRE(back.size() == 1);
  CHECK(back[0].name == "tiny");
  CHECK(back[0].sha256 == e.sha256);
  CHECK(back[0].licence == "CC0 1.0");
  CHECK(back[0].trained_command == o.trained_command);

  // zoo:NAME resolves to the copy, which loads as the original; plain paths pass through.
  const auto path = zoo::resolve("zoo:tiny");
  CHECK(path == (fs::path(zoo.folder).lexically_normal() / "tiny" / "model.ckpt").string());
  CHECK(zoo::resolve(ckpt) == ckpt);
  infer::Inbetweener model("zoo:tiny");
  CHECK(model.schema() == clip.schema);
  CHECK(infer::run_training_window(path) == 17);  // the run's config.json travelled with it
  CHECK(zoo::entry_schema(zoo::find("tiny")) == clip.schema);

  // A second registration of the name is refused unless replaced.
  CHECK_THROWS_WITH(zoo::register_model(ckpt, o),
                    Catch::Contains("zoo model 'tiny' already exists in"));
  o.replace = true;
  o.description = "replaced";
  zoo::register_model(ckpt, o);
  CHECK(zoo::find("tiny").description == "replaced");
  o.name = "bad name";
  CHECK_THROWS_WITH(zoo::register_model(ckpt, o), Catch::Contains("a zoo model's name must be"));
}

TEST_CASE("scores come from ais eval's report and round-trip exactly", "[zoo]") {
  UserZoo zoo("scores");
  const auto ckpt = tiny_run(synthetic_clip(), "scores");
  zoo::RegisterOptions o;
  o.name = "m";
  o.licence = "CC0 1.0";
  zoo::register_model(ckpt, o);
  const std::string report = R"({
    "sets": {"prod": {"stl1": 0.123456789012345, "npss": 1e-3}},
    "lafan1": {"gaps": [{"gap": 5, "l2p": 0.25, "l2q": 0.125, "npss": 0.0625}]},
    "provenance": {"command": "ais eval --model zoo:m --json /tmp/s.json --set prod --csv=x.csv"}})";
  const auto e = zoo::set_scores(zoo.folder, "m", report);
  const auto back = zoo::find("m");
  CHECK(back.score_command == "ais eval --model zoo:m --set prod");
  REQUIRE(back.scores.size() == 5);
  CHECK(back.scores.at("prod.stl1") == 0.123456789012345);  // bit for bit
  CHECK(back.scores.at("prod.npss") == 1e-3);
  CHECK(back.scores.at("lafan1.l2p.5") == 0.25);
  CHECK(back.scores.at("lafan1.npss.5") == 0.0625);
  CHECK(e.scores == back.scores);
  CHECK_THROWS_WITH(zoo::flatten_scores("{}"), Catch::Contains("has no scores"));
  CHECK_THROWS_WITH(zoo::set_scores(zoo.folder, "other", report),
                    Catch::Contains("no zoo model 'other'"));
}

TEST_CASE("an unknown zoo name fails and lists the known ones", "[zoo]") {
  UserZoo zoo("unknown");
  zoo::RegisterOptions o;
  o.name = "quaternius_demo";
  o.licence = "CC0 1.0";
  zoo::register_model(tiny_run(synthetic_clip(), "unknown"), o);
  try {
    zoo::resolve("zoo:quaternius_dmeo");
    FAIL("an unknown name resolved");
  } catch (const core::Error& e) {
    CHECK(e.error_class() == core::ErrorClass::kUsage);
    const std::string msg = e.what();
    CHECK_THAT(msg, Catch::StartsWith("unknown zoo model 'quaternius_dmeo' (known: "));
    CHECK_THAT(msg, Catch::Contains("quaternius_demo"));
    CHECK_THAT(msg, Catch::Contains("did you mean 'quaternius_demo'?"));
    CHECK_THAT(msg, Catch::Contains(zoo.folder));
  }
}

TEST_CASE("a corrupt zoo checkpoint is refused before it is loaded, naming the file", "[zoo]") {
  UserZoo zoo("corrupt");
  zoo::RegisterOptions o;
  o.name = "m";
  o.licence = "CC0 1.0";
  const auto e = zoo::register_model(tiny_run(synthetic_clip(), "corrupt"), o);
  {
    // One flipped byte in the tensor data.
    std::fstream f(e.path(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(e.bytes - 100));
    char c = 0;
    f.read(&c, 1);
    f.seekp(static_cast<std::streamoff>(e.bytes - 100));
    c = static_cast<char>(c ^ 0x10);
    f.write(&c, 1);
  }
  for (auto* call : {+[] { zoo::resolve("zoo:m"); }, +[] { infer::Inbetweener("zoo:m"); }}) {
    try {
      call();
      FAIL("a corrupt zoo checkpoint loaded");
    } catch (const core::Error& err) {
      CHECK(err.error_class() == core::ErrorClass::kCheckpoint);
      CHECK_THAT(std::string(err.what()), Catch::Contains("'" + e.path() + "' is corrupt"));
    }
  }
  fs::remove(e.path());
  CHECK_THROWS_WITH(zoo::resolve("zoo:m"), Catch::Contains("'" + e.path() + "' is missing"));
}

TEST_CASE("a malformed index is reported with its entry and field", "[zoo]") {
  UserZoo zoo("index");
  fs::create_directories(zoo.folder);
  const auto index = zoo.folder + "/index.yaml";
  const std::string sha(64, 'a');
  auto entry = [&](const std::string& extra) {
    return "models:\n  - name: m\n    file: m/model.ckpt\n    sha256: " + sha +
           "\n    bytes: 10\n    rig: {schema_hash: x, controllers: 2, pose_dim: 9}\n"
           "    data: d\n    licence: l\n    trained: {command: c, revision: r}\n" +
           extra;
  };
  core::write_file_atomic(index, entry(""));
  CHECK(zoo::read_index(zoo.folder).size() == 1);
  core::write_file_atomic(index, entry("    licnce: x\n"));
  CHECK_THROWS_WITH(zoo::read_index(zoo.folder),
                    Catch::Contains("models[0]: unknown field 'licnce' (did you mean 'licence'?)"));
  core::write_file_atomic(index, entry("    scores: {prod.stl1: high}\n"));
  CHECK_THROWS_WITH(zoo::read_index(zoo.folder),
                    Catch::Contains("models[0] (m).scores.prod.stl1: wrong type"));
  auto no_sha = entry("");
  no_sha.replace(no_sha.find("sha256"), 6, "sha");
  core::write_file_atomic(index, no_sha);
  CHECK_THROWS_WITH(zoo::read_index(zoo.folder), Catch::Contains("unknown field 'sha'"));
  core::write_file_atomic(index, "models: [\n");
  CHECK_THROWS_AS(zoo::read_index(zoo.folder), core::ParseError);
}

TEST_CASE("the schema hash and the controller cover follow the rig", "[zoo]") {
  rig::RigSchema a({{"object", {{"location", rig::AttributeKind::kTranslation}}},
                    {"Hips", {{"rotation", rig::AttributeKind::kRotation}}}});
  rig::RigSchema b({{"object", {{"location", rig::AttributeKind::kTranslation}}},
                    {"Hips", {{"rotation", rig::AttributeKind::kScale}}}});
  CHECK(zoo::schema_hash(a) == zoo::schema_hash(rig::RigSchema::from_json(a.to_json())));
  CHECK(zoo::schema_hash(a).size() == 16);
  CHECK(zoo::schema_hash(a) != zoo::schema_hash(b));
  CHECK(zoo::rig_covers(a, {"Hips"}));  // an action keying some of the rig's controllers
  CHECK(zoo::rig_covers(a, {"object", "Hips"}));
  CHECK_FALSE(zoo::rig_covers(a, {"Hips", "Spine"}));  // one the model does not know
  CHECK_FALSE(zoo::rig_covers(a, {}));
}

TEST_CASE("a rig mismatch names both rigs' controller counts and the first that differs",
          "[zoo][infer]") {
  rig::RigSchema model({{"root", {{"t", rig::AttributeKind::kTranslation}}},
                        {"a", {{"r", rig::AttributeKind::kRotation}}},
                        {"b", {{"r", rig::AttributeKind::kRotation}}}});
  rig::RigSchema renamed({{"root", {{"t", rig::AttributeKind::kTranslation}}},
                          {"a", {{"r", rig::AttributeKind::kRotation}}},
                          {"c", {{"r", rig::AttributeKind::kRotation}}}});
  rig::RigSchema shorter({{"root", {{"t", rig::AttributeKind::kTranslation}}},
                          {"a", {{"r", rig::AttributeKind::kRotation}}}});
  rig::RigSchema other_kind({{"root", {{"t", rig::AttributeKind::kTranslation}}},
                             {"a", {{"r", rig::AttributeKind::kScale}}},
                             {"b", {{"r", rig::AttributeKind::kRotation}}}});
  CHECK_THROWS_WITH(infer::check_rig(renamed, model),
                    "the rig does not match the checkpoint's schema: missing controllers: b; extra "
                    "controllers: c (the input has 3 controllers, the checkpoint 3; the first that "
                    "differs: 'c', the input's controller 2, which the checkpoint's rig lacks)");
  CHECK(infer::rig_counts(shorter, model) ==
        "the input has 2 controllers, the checkpoint 3; the first that differs: 'b', the "
        "checkpoint's controller 2, which the input lacks");
  CHECK(infer::rig_counts(other_kind, model) ==
        "the input has 3 controllers, the checkpoint 3; the first that differs: 'a', whose "
        "attributes differ");
  CHECK(infer::rig_counts(model, model) == "the input has 3 controllers, the checkpoint 3");
}
