// The generic YAML reader and the model config (every shipped experiments/model_*.yaml included).
#include <filesystem>
#include <nlohmann/json.hpp>

#include "aislib/config/model_config.h"
#include "aislib/config/reader.h"
#include "aislib/models/builder.h"
#include "aislib/models/model.h"
#include "support.h"

using namespace aislib;
using config::Bounds;

namespace {
config::ModelConfig read(const std::string& yaml, config::Diagnostics& diag) {
  auto doc = config::Document::from_string(yaml, "test.yaml");
  return models::read_model_config(doc.root(diag).section("model"));
}

std::vector<std::string> paths(const config::Diagnostics& diag) {
  std::vector<std::string> out;
  for (const auto& i : diag.issues()) out.push_back(i.path);
  return out;
}
}  // namespace

TEST_CASE("edit distance and suggestions", "[config]") {
  CHECK(config::edit_distance("kitten", "sitting") == 3);
  CHECK(config::edit_distance("", "abc") == 3);
  CHECK(config::edit_distance("same", "same") == 0);
  CHECK(config::closest_match("hiden", {"layers", "hidden", "dropout"}) == "hidden");
  CHECK(config::closest_match("AIS", {"ais", "direct"}) == "ais");
  CHECK(config::closest_match("trans", {"bilstm", "transformer"}) == "transformer");
  CHECK(config::closest_match("zzzzzz", {"ais", "direct"}).empty());
}

TEST_CASE("typed getters validate type and range and report every problem at once", "[config]") {
  auto doc = config::Document::from_string(
      "a: 3\nb: 1.5\nc: yes\nd: [1, 2]\ne: hello\nf: 7\nsub: {x: 1}\ntypo_key: 1\n", "t.yaml");
  config::Diagnostics diag;
  auto root = doc.root(diag);
  CHECK(root.integer("a", 0, Bounds<int64_t>::at_least(1)) == 3);
  CHECK(root.integer("b", -1) == -1);  // 1.5 is not an integer
  CHECK(root.number("b", 0, Bounds<double>::half_open(0, 1)) == 0);
  CHECK(root.boolean("c", false) == true);
  CHECK(root.string("d", "none") == "none");
  CHECK(root.choice("e", "x", {"Hello", "world"}) == "Hello");
  CHECK(root.integer("f", 0, Bounds<int64_t>::between(0, 5)) == 0);
  CHECK(root.integer("absent", 9) == 9);
  auto sub = root.section("sub");
  CHECK(sub.integer("x", 0) == 1);
  sub.finish();
  root.allow("typo_ky");
  root.finish();
  REQUIRE(diag.issues().size() == 5);
  try {
    diag.throw_if_any("t.yaml");
    FAIL("no throw");
  } catch (const config::ConfigError& e) {
    CHECK(e.error_class() == core::ErrorClass::kConfig);
    CHECK(std::string(e.what()) ==
          "invalid config t.yaml (5 problems):\n"
          "  t.yaml:2: b: expected an integer, got '1.5'\n"
          "  t.yaml:2: b: must be in [0, 1), got 1.5\n"
          "  t.yaml:4: d: expected a string, got a list\n"
          "  t.yaml:6: f: must be in [0, 5], got 7\n"
          "  t.yaml:8: typo_key: unknown key 'typo_key'; did you mean 'typo_ky'? (known here: a, "
          "b, c, d, e, f, absent, sub, typo_ky)");
  }
}

TEST_CASE("model config defaults follow the paper", "[config]") {
  config::Diagnostics diag;
  auto c = read("model: {}\n", diag);
  CHECK(diag.ok());
  CHECK(c.encoder.name == "bilstm");
  CHECK(c.encoder.bilstm.layers == 2);
  CHECK(c.encoder.bilstm.hidden == 256);
  CHECK(c.head.name == "ais");
  CHECK(c.head.synthesis == "absolute");
  CHECK(c.head.interpolation == "linear");
  CHECK(c.enforce_keyposes);
  CHECK(c.rig.empty());
}

TEST_CASE("model config errors are all collected, with paths, lines and suggestions", "[config]") {
  config::Diagnostics diag;
  read(R"(model:
  encoder:
    name: bilstm
    bilstm:
      hiden: 128
      layers: two
      dropout: 1.5
  head:
    name: aiss
    mlp: {activation: relu6}
  enforce_keypose: false
)",
       diag);
  CHECK(paths(diag) ==
        std::vector<std::string>{"model.encoder.bilstm.layers", "model.encoder.bilstm.dropout",
                                 "model.encoder.bilstm.hiden", "model.head.name",
                                 "model.head.mlp.activation", "model.enforce_keypose"});
  const auto& i = diag.issues();
  CHECK(i[0].line == 6);
  CHECK(i[0].message == "expected an integer, got 'two'");
  CHECK(i[1].message == "must be in [0, 1), got 1.5");
  CHECK(i[2].line == 5);
  CHECK(i[2].message ==
        "unknown key 'hiden'; did you mean 'hidden'? (known here: layers, hidden, dropout, "
        "input_projection)");
  CHECK(i[3].message ==
        "unknown head 'aiss'; did you mean 'ais'? (known: ais, condmdi, direct, fixed_gate, "
        "interp_offset, interp_only, linear6d_offset, previous_offset, slerp_offset)");
  CHECK(i[4].message ==
        "unknown activation 'relu6'; did you mean 'relu'? (known: relu, gelu, leaky_relu, silu, "
        "tanh, elu)");
  CHECK(i[5].message.rfind("unknown key 'enforce_keypose'; did you mean 'enforce_keyposes'?", 0) ==
        0);
}

TEST_CASE("cross-key checks: transformer width and heads, rig sources", "[config]") {
  config::Diagnostics diag;
  read(
      "model:\n  encoder: {transformer: {width: 30, heads: 4}}\n"
      "  rig: {schema: rig.json, rotations: 3}\n",
      diag);
  CHECK(paths(diag) ==
        std::vector<std::string>{"model.rig.schema", "model.encoder.transformer.heads"});
  CHECK(diag.issues()[1].message == "must divide the width (30), got 4");
  config::Diagnostics synthesis;
  read("model:\n  head: {name: interp_offset, synthesis: residual}\n", synthesis);
  REQUIRE(paths(synthesis) == std::vector<std::string>{"model.head.synthesis"});
  CHECK(synthesis.issues()[0].message == "residual synthesis is for the ais head only, not 'interp_offset'");
  config::Diagnostics residual;
  CHECK(read("model:\n  head: {synthesis: residual}\n", residual).head.synthesis == "residual");
  CHECK(residual.ok());
  config::Diagnostics spline;
  read("model:\n  head: {name: direct, interpolation: spline}\n", spline);
  REQUIRE(paths(spline) == std::vector<std::string>{"model.head.interpolation"});
  CHECK(spline.issues()[0].message ==
        "the spline path is for heads with a learned interpolation (ais, interp_only, interp_offset), not 'direct'");
  config::Diagnostics gate;
  read("model:\n  head: {name: ais, spline_gate: true}\n", gate);
  REQUIRE(paths(gate) == std::vector<std::string>{"model.head.spline_gate"});
  CHECK_THAT(gate.issues()[0].message, Catch::Contains("with interpolation 'linear'"));
  config::Diagnostics interp_only;
  CHECK(read("model:\n  head: {name: interp_only, interpolation: spline}\n", interp_only).head.interpolation == "spline");
  CHECK(interp_only.ok());
}

TEST_CASE("overrides, case-insensitive names and the JSON round trip", "[config]") {
  auto doc = config::Document::from_string("model:\n  head: {name: AIS}\n", "o.yaml");
  doc.set("model.head.name=Direct");
  doc.set("model.encoder.bilstm.hidden=64");
  doc.set("model.rig.rotations=4");
  config::Diagnostics diag;
  auto c = models::read_model_config(doc.root(diag).section("model"));
  REQUIRE(diag.ok());
  CHECK(c.head.name == "direct");
  CHECK(c.encoder.bilstm.hidden == 64);
  CHECK(c.rig.rotations == 4);
  auto back = models::model_config_from_json(config::to_json(c), "json");
  CHECK(config::to_json(back) == config::to_json(c));
  CHECK_THROWS_WITH(doc.set("model.head.name"),
                    Catch::Contains("override 'model.head.name': expected key.path=value"));
}

TEST_CASE("malformed YAML is a parse error with a line", "[config]") {
  try {
    config::Document::from_string("model:\n  head: [ais\n  x: 1\n", "bad.yaml");
    FAIL("no throw");
  } catch (const core::ParseError& e) {
    CHECK(e.file() == "bad.yaml");
    CHECK(e.line() >= 2);
  }
  CHECK_THROWS_WITH(config::Document::from_string("- a\n- b\n", "list.yaml"),
                    Catch::Contains("the top level must be a mapping"));
}

TEST_CASE("synthetic rigs give D and the rotation blocks", "[config]") {
  config::RigConfig rig;
  rig.rotations = 2;
  rig.translations = 1;
  rig.scalars = 2;
  auto schema = models::schema_from_config(rig);
  CHECK(schema.pose_dim() == 17);
  CHECK(schema.rotation_offsets() == std::vector<int>{0, 6});
  CHECK_THROWS_WITH(models::schema_from_config(config::RigConfig{}),
                    Catch::Contains("model.rig: no pose layout"));
}

TEST_CASE("every shipped experiments/model_*.yaml validates and builds", "[config]") {
  const auto dir = std::filesystem::path(testing::source_dir()) / "experiments";
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const auto name = entry.path().filename().string();
    if (name.rfind("model_", 0) != 0 || entry.path().extension() != ".yaml") continue;
    INFO(name);
    auto c = models::load_model_config(entry.path().string());
    auto schema = models::schema_from_config(c.rig);
    auto model = models::build_model(c, schema);
    CHECK(models::count_parameters(*model) > 0);
    ++count;
  }
  CHECK(count >= 3);
}
