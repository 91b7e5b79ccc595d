// The experiment runner's own behaviour: experiment.* overrides, results files and their
// provenance.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "aislib/config/reader.h"
#include "aislib/train/claims.h"
#include "aislib/train/experiment.h"
#include "support.h"  // torch, then Catch2 (their CHECK macros collide)

namespace fs = std::filesystem;
using namespace aislib;

namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

/// A two-variant experiment on the Quaternius curves with tiny models.
std::string write_sweep(const std::string& dir, const std::string& experiment_extra = "") {
  const std::string exp = dir + "/sweep.yaml";
  std::ofstream(exp)
      << "experiment:\n  name: sweep\n  seeds: [0]\n  scale: quick\n" + experiment_extra +
             "  scales: {quick: [], medium: [train.steps=6]}\n"
             "  variants: {a: [model.head.name=ais], random_0.8: [schedule.name=random, "
             "schedule.ratio=0.8]}\n" +
             testing::tiny_curves_sections() +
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
    auto spec =
        train::read_experiment(exp, {"experiment.seeds=[0,1,2]", "experiment.scale=medium"});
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
      CHECK_THAT(what,
                 Catch::Contains("experiment.bogus") && Catch::Contains("unknown key 'bogus'"));
      CHECK_THAT(what, Catch::Contains("did you mean 'seeds'"));
    }
  }
  SECTION(
      "a scale sets its own seeds; the command line still wins; no other experiment key in a "
      "scale") {
    const auto scaled = write_sweep(testing::temp_dir("aislib_exp", "scale_seeds"));
    std::string text = read_text(scaled);
    const std::string from = "medium: [train.steps=6]";
    text.replace(text.find(from), from.size(),
                 "medium: [\"experiment.seeds=[3, 4]\", train.steps=6]");
    std::ofstream(scaled) << text;
    CHECK(train::read_experiment(scaled, {}).seeds == std::vector<uint64_t>{0});
    auto spec = train::read_experiment(scaled, {"scale=medium"});
    CHECK(spec.seeds == std::vector<uint64_t>{3, 4});
    REQUIRE(spec.runs.size() == 4);
    CHECK(spec.runs[1].second.train.seed == 4);
    CHECK(spec.runs[1].second.train.steps == 6);
    CHECK(train::read_experiment(scaled, {"scale=medium", "experiment.seeds=[7]"}).seeds ==
          std::vector<uint64_t>{7});
    text.replace(text.find("experiment.seeds"), 16, "experiment.name");
    std::ofstream(scaled) << text;
    CHECK_THROWS_WITH(
        train::read_experiment(scaled, {"scale=medium"}),
        Catch::Contains("experiment.scales.medium") && Catch::Contains("no other experiment key"));
  }
  SECTION("a scale-qualified variant override applies at its scale only") {
    auto spec = train::read_experiment(exp, {"experiment.variants.a=[medium:train.steps=9, "
                                             "model.head.name=interp_only]"});
    REQUIRE(spec.runs.size() == 2);
    CHECK(spec.runs[0].second.train.steps == 4);  // quick: the medium-only override is dropped
    CHECK(spec.runs[0].second.model.head.name == "interp_only");
    auto medium = train::read_experiment(
        exp, {"scale=medium", "experiment.variants.a=[medium:train.steps=9]"});
    CHECK(medium.runs[0].second.train.steps == 9);  // the variant beats the scale's 6
    CHECK(medium.runs[1].second.train.steps == 6);
    CHECK_THROWS_WITH(
        train::read_experiment(exp, {"experiment.variants.a=[mediun:train.steps=9]"}),
        Catch::Contains("unknown scale 'mediun'") && Catch::Contains("known: quick, medium"));
  }
  SECTION("a command-line override beats a variant that sets the same key") {
    auto spec = train::read_experiment(exp, {"schedule.ratio=0.7", "train.steps=3"});
    REQUIRE(spec.runs.size() == 2);
    CHECK(spec.runs[1].first == "random_0.8");
    CHECK(spec.runs[1].second.schedule.name == "random");  // the variant's, not overridden
    CHECK(spec.runs[1].second.schedule.ratio == Approx(0.7));
    CHECK(spec.runs[0].second.schedule.ratio == Approx(0.7));
    CHECK(spec.runs[0].second.train.steps == 3);
  }
  SECTION("a bad value in a variant override is reported") {
    CHECK_THROWS_WITH(train::read_experiment(exp, {"experiment.variants.a=[model.head.name=nope]"}),
                      Catch::Contains("variant 'a'") && Catch::Contains("nope"));
  }
  fs::remove_all(dir);
}

TEST_CASE("ais run --list applies experiment.seeds; an unknown experiment key exits 4",
          "[experiment]") {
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
  const int rc = std::system(
      (testing::ais_binary() + " run " + exp + " experiment.bogus=1 --list 2> " + err).c_str());
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 4);
  CHECK_THAT(read_text(err), Catch::Contains("experiment.bogus"));
  fs::remove_all(dir);
}

TEST_CASE("ais run writes results NAME-SCALE with their provenance, and provenance.json per run",
          "[experiment]") {
  const auto dir = testing::temp_dir("aislib_exp", "provenance");
  const auto exp = write_sweep(dir);
  REQUIRE(testing::run_ais({"run", exp, "--runs-dir", dir + "/runs", "--results-dir",
                            dir + "/results", "experiment.variants.random_0.8=[]", "--quiet"}) ==
          0);
  const std::string md = read_text(dir + "/results/sweep-quick.md");
  const std::string csv = read_text(dir + "/results/sweep-quick.csv");
  for (const auto& text : {md, csv}) {
    CHECK_THAT(text, Catch::Contains("revision: ") && Catch::Contains("wall time: ") &&
                         Catch::Contains("machine: ") && Catch::Contains("started: 20"));
    CHECK_THAT(
        text, Catch::Contains(" run " + exp) && Catch::Contains("experiment.variants.random_0.8="));
  }
  CHECK_THAT(csv, Catch::StartsWith("# written by: `ais run "));
  CHECK_THAT(md, Catch::Contains("\n- runs: 2 runs, all trained by this command; trained at "));
  CHECK_THAT(csv, Catch::Contains("\n# runs: 2 runs, all trained by this command; trained at "));
  CHECK_THAT(csv, Catch::Contains("\nmodel,set,metric,mean,std,seeds\n"));
  for (const char* v : {"a", "random_0.8"}) {
    const auto p =
        nlohmann::json::parse(read_text(dir + "/runs/sweep/quick/" + v + "/seed0/provenance.json"));
    CHECK(p.at("train_wall_seconds").get<double>() > 0);
    CHECK(!p.at("git_revision").get<std::string>().empty());
    CHECK_THAT(p.at("command").get<std::string>(), Catch::StartsWith("ais run "));
  }
  // The same experiment again reuses the finished runs (--jobs changes only train.threads) ...
  const std::vector<std::string> again = {"run",
                                          exp,
                                          "--runs-dir",
                                          dir + "/runs",
                                          "--results-dir",
                                          dir + "/results",
                                          "experiment.variants.random_0.8=[]",
                                          "--quiet",
                                          "--jobs",
                                          "2"};
  CHECK(testing::run_ais(again) == 0);
  // ... and says so: its wall time is not the table's cost.
  CHECK_THAT(read_text(dir + "/results/sweep-quick.md"),
             Catch::Contains("\n- runs: 2 runs, all reused from earlier commands; trained at "));
  // ... but never runs trained with another config: exit 4, naming the runs and the keys.
  auto changed = again;
  changed.push_back("train.batch_size=3");
  testing::StderrCapture err;
  CHECK(testing::run_ais(changed) == 4);
  const std::string text = err.text();
  CHECK_THAT(text, Catch::Contains("cannot reuse 2 run directories") &&
                       Catch::Contains("sweep/quick/a/seed0: it was trained with another config") &&
                       Catch::Contains("train.batch_size: 2 -> 3") &&
                       Catch::Contains("delete them, or pass another --runs-dir"));
  fs::remove_all(dir);
}

TEST_CASE("describe_run_origins counts the reused runs and each revision's runs and time",
          "[experiment]") {
  using train::RunOrigin;
  const std::string a = "0123456789abcdef0123456789abcdef01234567";
  const std::string b = "fedcba9876543210fedcba9876543210fedcba98-dirty";
  CHECK(train::describe_run_origins({}).empty());
  CHECK(train::describe_run_origins({RunOrigin{a, 30.0, false}}) ==
        "1 run, trained by this command; trained at 0123456 (1 run, 30.0 s of training)");
  CHECK(train::describe_run_origins(
            {RunOrigin{a, 100.0, true}, RunOrigin{b, 50.0, false}, RunOrigin{a, 200.0, true}}) ==
        "3 runs: 1 trained by this command, 2 reused; trained at 0123456 (2 runs, 5 min 00 s of "
        "training), fedcba9-dirty (1 run, 50.0 s of training)");
  CHECK(train::describe_run_origins({RunOrigin{"unknown", -1, true}, RunOrigin{a, 5, true}}) ==
        "2 runs, all reused from earlier commands; trained at unknown (1 run, training time not "
        "recorded for some), 0123456 (1 run, 5.0 s of training)");
}

TEST_CASE("compare_pair: the mean paired difference, its bootstrap interval and the verdict",
          "[experiment][claims]") {
  using train::compare_pair;
  // A constant difference: every resample has the same mean, so the interval is that point.
  const train::SeedSequenceScores a = {{1.0, 2.0, 3.0}, {1.5, 2.5, 3.5}};
  const train::SeedSequenceScores b = {{1.2, 2.2, 3.2}, {1.7, 2.7, 3.7}};
  auto p = compare_pair(a, b, 7);
  CHECK(p.mean_difference == Approx(-0.2));
  CHECK(p.low == Approx(-0.2));
  CHECK(p.high == Approx(-0.2));
  CHECK(p.verdict == "reproduced");
  CHECK(p.seeds == 2);
  CHECK(p.sequences == 3);
  CHECK(compare_pair(b, a, 7).verdict == "not reproduced");
  // A one-entry row (a classical baseline) is paired with every seed of the other row.
  const train::SeedSequenceScores baseline = {{1.0, 2.0, 3.0}};
  auto q = compare_pair(a, baseline, 7);
  CHECK(q.mean_difference == Approx(0.25));  // (0 + 0.5) / 2
  CHECK(q.seeds == 2);
  // Differences of both signs: the interval holds 0 and the mean lies inside it.
  const train::SeedSequenceScores c = {{0.0, 1.0, 0.0, 1.0, 0.0, 1.0}};
  const train::SeedSequenceScores d = {{0.5, 0.5, 0.5, 0.5, 0.5, 0.5}};
  auto u = compare_pair(c, d, 7);
  CHECK(u.mean_difference == Approx(0.0).margin(1e-12));
  CHECK(u.low < 0);
  CHECK(u.high > 0);
  CHECK(u.verdict == "undecided");
  // The interval is the 2.5 and 97.5 percentiles of the resampled means: with d = +-0.5 on 6
  // sequences the mean of a resample is (k - 3) / 6 for k ~ Binomial(6, 1/2); P(k <= 1) = 7/64 >
  // 2.5 %, P(k = 0) = 1/64 < 2.5 %, so the low end lies in [-0.5, -1/3].
  CHECK(u.low >= -0.5 - 1e-12);
  CHECK(u.low <= -1.0 / 3.0 + 1e-12);
  // Same seed, same draws.
  CHECK(compare_pair(c, d, 7).low == u.low);
  CHECK_THROWS_WITH(compare_pair(a, {{1.0, 2.0}}, 0), Catch::Contains("sequences"));
  CHECK_THROWS_WITH(compare_pair(a, {{1.0}, {2.0}, {3.0}}, 0), Catch::Contains("seeds"));
}

TEST_CASE("experiment.claims: unknown rows and empty lists are config errors with their paths",
          "[experiment][claims]") {
  const auto dir = testing::temp_dir("aislib_exp", "claims_bad");
  const auto exp = write_sweep(dir, "  claims:\n    bad: {text: t, better: [nope], than: []}\n");
  try {
    train::read_experiment(exp, {});
    FAIL("no error");
  } catch (const config::ConfigError& e) {
    const std::string what = e.what();
    CHECK_THAT(
        what, Catch::Contains("experiment.claims.bad.than") && Catch::Contains("at least one row"));
    CHECK_THAT(what, Catch::Contains("unknown row 'nope'"));
  }
  fs::remove_all(dir);
}

TEST_CASE("ais run checks the experiment's claims on per-sequence STL1 and reports them",
          "[experiment][claims]") {
  const auto dir = testing::temp_dir("aislib_exp", "claims");
  const auto exp = write_sweep(dir,
                               "  baselines: [linear]\n  claims:\n    a_beats_linear:\n"
                               "      text: The model beats linear interpolation\n"
                               "      better: [a]\n      than: [linear]\n      sets: [algo]\n");
  REQUIRE(testing::run_ais({"run", exp, "--runs-dir", dir + "/runs", "--results-dir",
                            dir + "/results", "experiment.variants.random_0.8=[]", "--quiet"}) ==
          0);
  const std::string md = read_text(dir + "/results/sweep-quick.md");
  CHECK_THAT(md, Catch::Contains("The paper's claims") &&
                     Catch::Contains(
                         "**The model beats linear interpolation** (`a_beats_linear`): Algo."));
  CHECK_THAT(md, Catch::Contains("| a | linear | Algo. |"));
  const auto ev = nlohmann::json::parse(read_text(dir + "/runs/sweep/quick/a/seed0/eval.json"));
  const auto& algo = ev.at("algo");
  CHECK(algo.at("stl1_sequences").size() == algo.at("sequences").get<size_t>());
  double mean = 0;
  for (const auto& v : algo.at("stl1_sequences")) mean += v.get<double>();
  mean /= static_cast<double>(algo.at("stl1_sequences").size());
  // STL1 is the mean over sequences of their own STL1.
  CHECK(mean == Approx(algo.at("stl1").get<double>()).epsilon(1e-6));
  fs::remove_all(dir);
}

TEST_CASE("every shipped experiment file reads at every one of its scales", "[experiment]") {
  const auto dir = fs::path(testing::source_dir()) / "experiments";
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    auto doc = config::Document::from_file(entry.path().string());
    config::Diagnostics diag;
    auto root = doc.root(diag);
    const auto top = root.keys();
    if (std::find(top.begin(), top.end(), "experiment") == top.end()) continue;
    ++files;
    for (const auto& scale : root.section("experiment").section("scales").keys()) {
      INFO(entry.path().filename().string() << " scale=" << scale);
      CHECK_NOTHROW(train::read_experiment(entry.path().string(), {"scale=" + scale}));
    }
  }
  CHECK(files >= 6);
}

TEST_CASE(
    "data paths resolve against the config's folder to absolute paths, so a run directory's "
    "config.yaml reads back",
    "[experiment]") {
  // `ais run --jobs 2` writes the resolved config into the run directory and `ais train` reads it
  // from there: a path left relative to the working directory would then point below the run.
  const auto dir = testing::temp_dir("aislib_exp", "paths");
  fs::create_directories(dir + "/cfg/clips");
  std::ofstream(dir + "/cfg/run.yaml") << "data: {source: files, paths: [clips, ../cfg/clips/]}\n";
  const auto cwd = fs::current_path();
  fs::current_path(dir);
  const auto c = train::load_run_config("cfg/run.yaml");
  fs::current_path(cwd);
  REQUIRE(c.data.paths.size() == 2);
  for (const auto& p : c.data.paths) {
    CHECK(fs::path(p).is_absolute());
    CHECK(fs::equivalent(p, dir + "/cfg/clips"));
  }
  CHECK(fs::path(c.eval.lafan1_folder).is_absolute());
  // Written into a run directory two levels down and read back, the paths are the same.
  fs::create_directories(dir + "/runs/a/seed0");
  std::ofstream(dir + "/runs/a/seed0/config.yaml")
      << config::Document::from_string(train::to_json(c).dump()).dump() << "\n";
  CHECK(train::load_run_config(dir + "/runs/a/seed0/config.yaml").data.paths == c.data.paths);
  fs::remove_all(dir);
}

TEST_CASE("the LaFAN1 table gives mean ± std over seeds, and a baseline's single score alone",
          "[experiment]") {
  train::ExperimentResult r;
  r.rows = {"model", "slerp"};
  r.lafan1["model"][5] = {{0.2, 0.1, 0.001}, {0.4, 0.3, 0.003}};  // two seeds
  r.lafan1["slerp"][5] = {{0.5, 0.25, 0.0025}};
  r.lafan1_windows = 7;
  const auto md = train::format_markdown(r, "t");
  // mean 0.3, sample std sqrt(0.02) = 0.141; the best mean is bold.
  CHECK_THAT(md, Catch::Contains(
                     "| model | **0.300 ± 0.141** | **0.200 ± 0.141** | **0.0020 ± 0.0014** |"));
  CHECK_THAT(md, Catch::Contains("| slerp | 0.500 | 0.250 | 0.0025 |"));
  CHECK_THAT(md, Catch::Contains("### LaFAN1 (7 subject-5 windows)"));
}

TEST_CASE("a row scored on several folds gives mean ± std over the folds' seed means",
          "[experiment]") {
  train::ExperimentResult r;
  r.rows = {"model", "plain"};
  r.sets = {"prod"};
  const auto score = [](double stl1) {
    train::SetScore s;
    s.stl1 = stl1;
    s.npss = 0.0;
    return s;
  };
  // Fold A: seeds 1 and 3 (mean 2); fold B: seeds 5 and 7 (mean 6). Over the folds: 4 ± 2.828
  // (sample std of {2, 6}); pooled over the four runs it would be 4 ± 2.582.
  r.scores["model"]["prod"] = {score(1), score(3), score(5), score(7)};
  r.columns["model"]["prod"] = {"A", "A", "B", "B"};
  // A row with one column stays over its seeds: 1, 3 -> 2 ± 1.414.
  r.scores["plain"]["prod"] = {score(1), score(3)};
  r.columns["plain"]["prod"] = {"", ""};
  const auto md = train::format_markdown(r, "t");
  CHECK_THAT(md, Catch::Contains("| model | 4.000 ± 2.828 |"));
  CHECK_THAT(md, Catch::Contains("| plain | **2.000 ± 1.414** |"));
  CHECK_THAT(md, Catch::Contains("mean ± std over its folds"));
  const auto csv = train::format_csv(r);
  CHECK_THAT(csv, Catch::Contains("model,prod,stl1,4.000000,2.828427,2\n"));
  CHECK_THAT(csv, Catch::Contains("plain,prod,stl1,2.000000,1.414214,2\n"));
  // Without columns (results written before they were kept) every run counts once.
  r.columns.clear();
  CHECK_THAT(train::format_markdown(r, "t"), Catch::Contains("| model | 4.000 ± 2.582 |"));
}
