#include "aislib/infer/plot.h"

#include <sys/wait.h>
#include <torch/torch.h>
#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "aislib/core/error.h"
#include "aislib/models/checkpoint.h"
#include "aislib/rig/masking.h"

namespace fs = std::filesystem;

namespace aislib::infer {
namespace {

std::vector<double> values(const torch::Tensor& t) {
  auto c = t.to(torch::kDouble).contiguous();
  return {c.data_ptr<double>(), c.data_ptr<double>() + c.numel()};
}

std::string self_dir() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return "";
  buf[n] = 0;
  return fs::path(buf).parent_path().string();
}

}  // namespace

nlohmann::json curve_plot_data(const torch::Tensor& gt, const torch::Tensor& pred,
                               const torch::Tensor& alpha, const torch::Tensor& beta,
                               const std::vector<int64_t>& keys,
                               const std::vector<std::string>& names,
                               const std::vector<int64_t>& dims, const std::string& title) {
  nlohmann::json out = {{"title", title}, {"keys", keys}, {"dims", nlohmann::json::array()}};
  for (int64_t d : dims) {
    nlohmann::json dim = {
        {"name", d < static_cast<int64_t>(names.size()) ? names[d] : std::to_string(d)},
        {"pred", values(pred.select(1, d))}};
    dim["gt"] = gt.defined() ? nlohmann::json(values(gt.select(1, d))) : nlohmann::json(nullptr);
    dim["alpha"] =
        alpha.defined() ? nlohmann::json(values(alpha.select(1, d))) : nlohmann::json(nullptr);
    dim["beta"] =
        beta.defined() ? nlohmann::json(values(beta.select(1, d))) : nlohmann::json(nullptr);
    out["dims"].push_back(dim);
  }
  return out;
}

std::vector<int64_t> most_moving_dims(const torch::Tensor& gt, int64_t count) {
  auto spread = gt.to(torch::kDouble).std(0);
  count = std::min<int64_t>(count, spread.size(0));
  auto top = std::get<0>(std::get<1>(spread.topk(count)).sort()).contiguous();
  return {top.data_ptr<int64_t>(), top.data_ptr<int64_t>() + top.numel()};
}

nlohmann::json strip_plot_data(const rig::Clip& ground_truth, const InferResult& result,
                               int64_t count, int up_axis, const std::string& title) {
  auto gt = rig::joint_positions(ground_truth), pred = rig::joint_positions(result.clip);
  const int64_t a = result.keys.front(), b = result.keys.back();
  std::vector<int64_t> frames;
  count = std::max<int64_t>(2, std::min(count, b - a + 1));
  for (int64_t i = 0; i < count; ++i) frames.push_back(a + (b - a) * i / (count - 1));
  const int64_t N = gt.size(0), J = gt.size(1);
  auto nested = [&](const torch::Tensor& p) {
    auto c = p.contiguous();
    const double* v = c.data_ptr<double>();
    nlohmann::json arr = nlohmann::json::array();
    for (int64_t t = 0; t < N; ++t) {
      nlohmann::json frame = nlohmann::json::array();
      for (int64_t j = 0; j < J; ++j)
        frame.push_back({v[(t * J + j) * 3], v[(t * J + j) * 3 + 1], v[(t * J + j) * 3 + 2]});
      arr.push_back(frame);
    }
    return arr;
  };
  const int side = up_axis == 0 ? 1 : 0;
  return {{"title", title},   {"parents", ground_truth.skeleton->parents},
          {"frames", frames}, {"keys", result.keys},
          {"gt", nested(gt)}, {"pred", nested(pred)},
          {"up", up_axis},    {"side", side}};
}

std::string find_plot_script() {
  std::vector<std::string> tried;
  if (const char* env = std::getenv("AISLIB_PLOT_SCRIPT")) {
    if (fs::is_regular_file(env)) return env;
    tried.push_back(env);
  }
  const auto dir = self_dir();
  for (const char* rel : {"../python/aislib/plot.py", "../../python/aislib/plot.py"}) {
    const auto p = (fs::path(dir) / rel).lexically_normal();
    if (fs::is_regular_file(p)) return p.string();
    tried.push_back(p.string());
  }
  std::string list;
  for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t;
  throw core::IoError("cannot find python/aislib/plot.py (tried " + list +
                      "; set AISLIB_PLOT_SCRIPT)");
}

void run_plot_file(const std::string& kind, const std::string& data_path, const std::string& png) {
  const std::string script = find_plot_script();
  const char* env_python = std::getenv("AISLIB_PYTHON");
  const std::string python = env_python ? env_python : "/usr/bin/python3";
  std::error_code ec;
  fs::remove(png, ec);
  const pid_t pid = ::fork();
  if (pid < 0) throw core::Error(core::ErrorClass::kGeneric, "cannot start " + python);
  if (pid == 0) {
    ::setenv("MPLBACKEND", "Agg", 1);
    ::execl(python.c_str(), python.c_str(), script.c_str(), kind.c_str(), data_path.c_str(),
            png.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !fs::is_regular_file(png)) {
    throw core::Error(core::ErrorClass::kGeneric,
                      python + " " + script + " " + kind + " failed (exit status " +
                          std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + "); no " +
                          png + " written");
  }
}

void run_plot(const std::string& kind, const nlohmann::json& data, const std::string& png) {
  const std::string data_path = png + ".json";
  {
    std::ofstream out(data_path);
    if (!out) throw core::IoError("cannot write '" + data_path + "'");
    out << data.dump() << "\n";
  }
  run_plot_file(kind, data_path, png);
}

}  // namespace aislib::infer

namespace aislib::infer {

void plot_sequence_curves(const std::string& checkpoint, const torch::Tensor& pose,
                          const std::vector<int64_t>& keys, const std::string& title,
                          const std::string& png, int64_t dims) {
  auto ck = models::load_checkpoint(checkpoint);
  ck.model->eval();
  const int64_t N = pose.size(0);
  auto keymask = rig::keymask_from_indices(keys, N);
  auto batch = rig::make_masked_batch(pose.to(torch::kFloat).unsqueeze(0), keymask.unsqueeze(0),
                                      torch::tensor({N}, torch::kLong));
  torch::NoGradGuard no_grad;
  auto out = ck.model->forward(batch);
  auto first = [](const torch::Tensor& t) { return t.defined() ? t[0] : torch::Tensor(); };
  run_plot("curves",
           curve_plot_data(pose, first(out.p_pred), first(out.alpha), first(out.beta), keys,
                           ck.schema.dimension_names(), most_moving_dims(pose, dims), title),
           png);
}

}  // namespace aislib::infer
