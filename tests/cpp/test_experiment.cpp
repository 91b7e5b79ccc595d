// The experiment runner's own behaviour: experiment.* overrides, results files and their
// provenance.
#include "support.h"  // torch, then Catch2 (their CHECK macros collide)

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <nlohmann/json.hpp>

#include "aislib/config/reader.h"
#include "aislib/train/experiment.h"

namespace fs = std::filesystem;
using namespace aislib;

namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

/// A two-variant experiment on the Quaternius curves with tiny models.
std::string write_sweep(const std::string& dir) {
  const std::string exp = dir + "/sweep.yaml";
  std::ofstream(exp) << "experiment:\n  name: sweep\n  seeds: [0]\n  scale: quick\n"
                        "  scales: {quick: [], medium: [train.steps=6]}\n"
                        "  variants: {a: [model.head.name=ais], random_0.8: [schedule.name=random, "
                        "schedule.ratio=0.8]}\n"
                        "data:\n  source: files\n  paths: [" +
                            testing::data_dir() +
                            "/quaternius/Male_Casual]\n"
                            "  window: 24\n  eval_window: 24\n  eval_stride: 24\n  test_fraction: 0.2\n"
                            "model:\n  encoder: {name: bilstm, bilstm: {layers: 1, hidden: 8}}\n"
                            "  head: {name: ais, mlp: {depth: 2, width: 8}}\n"
                            "schedule: {name: dba}\n"
                            "train:\n  steps: 4\n  batch_size: 2\n  val_every: 4\n  log_every: 2\n"
                            "  threads: 1\n  workers: 1\n"
                            "eval: {sets: [algo, rand], batch_size: 8}\n";
  return exp;
}

}  // namespace

TEST_CASE("experiment.* overrides edit the experiment block", "[experiment]") {
  const auto dir = testing::temp_dir("aislib_exp", "overrides");
  const auto exp = write_sweep(dir);
  SECTION("seeds and scale") {
    auto spec = train::read_experiment(exp, {"experiment.seeds=[0,1,2]", "experiment.scale=medium"});
    CHECK(spec.seeds == std::vector<uint64_t>{0, 1, 2});
    CHECK(spec.scale == "medium");
    REQUIRE(spec.runs.size() == 6);
    for (const auto& [variant, cfg] : spec.runs) CHECK(cfg.train.steps == 6);
    CHECK(spec.runs[2].second.train.seed == 2);
  }
  SECTION("a variant's overrides, also for a name with a dot, and a new variant") {
    auto spec = train::read_experiment(
        exp, {"experiment.variants.random_0.8=[schedule.name=random, schedule.ratio=0.7]",
              "experiment.variants.c=[model.head.name=interp_only]"});
    REQUIRE(spec.runs.size() == 3);
    CHECK(spec.runs[1].first == "random_0.8");
    CHECK(spec.runs[1].second.schedule.ratio == Approx(0.7));
    CHECK(spec.runs[2].first == "c");
    CHECK(spec.runs[2].second.model.head.name == "interp_only");
  }
  SECTION("an unknown experiment key is a config error naming the key") {
    try {
      train::read_experiment(exp, {"experiment.bogus=1", "experiment.seedz=[1]"});
      FAIL("no error");
    } catch (const config::ConfigError& e) {
      const std::string what = e.what();
      CHECK_THAT(what, Catch::Contains("experiment.bogus") && Catch::Contains("unknown key 'bogus'"));
      CHECK_THAT(what, Catch::Contains("did you mean 'seeds'"));
    }
  }
  SECTION("a bad value in a variant override is reported") {
    CHECK_THROWS_WITH(train::read_experiment(exp, {"experiment.variants.a=[model.head.name=nope]"}),
                      Catch::Contains("variant 'a'") && Catch::Contains("nope"));
  }
  fs::remove_all(dir);
}

TEST_CASE("ais run --list applies experiment.seeds; an unknown experiment key exits 4", "[experiment]") {
  const auto dir = testing::temp_dir("aislib_exp", "list");
  const auto exp = write_sweep(dir);
  const std::string out = dir + "/list.txt";
  const std::string cmd = testing::ais_binary() + " run " + exp + " --runs-dir " + dir +
                          "/runs 'experiment.seeds=[0,1,2]' --list > " + out;
  REQUIRE(std::system(cmd.c_str()) == 0);
  std::ifstream in(out);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  REQUIRE(lines.size() == 6);  // 2 variants x 3 seeds
  CHECK(lines[2] == "2\ta\t2\t" + dir + "/runs/sweep/quick/a/seed2");
  CHECK(lines[5] == "5\trandom_0.8\t2\t" + dir + "/runs/sweep/quick/random_0.8/seed2");
  const std::string err = dir + "/err.txt";
  const int rc = std::system((testing::ais_binary() + " run " + exp + " experiment.bogus=1 --list 2> " + err).c_str());
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 4);
  CHECK_THAT(read_text(err), Catch::Contains("experiment.bogus"));
  fs::remove_all(dir);
}

TEST_CASE("ais run writes results NAME-SCALE with their provenance, and provenance.json per run",
          "[experiment]") {
  const auto dir = testing::temp_dir("aislib_exp", "provenance");
  const auto exp = write_sweep(dir);
  REQUIRE(testing::run_ais({"run", exp, "--runs-dir", dir + "/runs", "--results-dir", dir + "/results",
                            "experiment.variants.random_0.8=[]", "--quiet"}) == 0);
  const std::string md = read_text(dir + "/results/sweep-quick.md");
  const std::string csv = read_text(dir + "/results/sweep-quick.csv");
  for (const auto& text : {md, csv}) {
    CHECK_THAT(text, Catch::Contains("revision: ") && Catch::Contains("wall time: ") &&
                         Catch::Contains("machine: ") && Catch::Contains("started: 20"));
    CHECK_THAT(text, Catch::Contains(" run " + exp) && Catch::Contains("experiment.variants.random_0.8="));
  }
  CHECK_THAT(csv, Catch::StartsWith("# written by: `ais run "));
  CHECK_THAT(csv, Catch::Contains("\nmodel,set,metric,mean,std,seeds\n"));
  for (const char* v : {"a", "random_0.8"}) {
    const auto p = nlohmann::json::parse(read_text(dir + "/runs/sweep/quick/" + v + "/seed0/provenance.json"));
    CHECK(p.at("train_wall_seconds").get<double>() > 0);
    CHECK(!p.at("git_revision").get<std::string>().empty());
    CHECK_THAT(p.at("command").get<std::string>(), Catch::StartsWith("ais run "));
  }
  fs::remove_all(dir);
}
