// aislib_forward CHECKPOINT DIR: the C++ side of the Python parity tests. Reads DIR/input.json
// ({"B", "N", "D", "keys": [[...] per sequence]}) and DIR/poses.f32 (raw float32 [B, N, D]), runs
// the checkpoint's model in eval mode without the Python module, and writes DIR/<name>.f32 for
// p_pred and every diagnostic the head has (alpha, beta, p_interp, p_synth).
#include <torch/torch.h>

#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aislib/models/checkpoint.h"
#include "aislib/rig/masking.h"

namespace {

void write_raw(const torch::Tensor& t, const std::string& path) {
  auto c = t.contiguous().to(torch::kFloat);
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(c.data_ptr<float>()),
            static_cast<std::streamsize>(c.numel() * sizeof(float)));
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: aislib_forward CHECKPOINT DIR\n";
    return 2;
  }
  try {
    const std::string dir = argv[2];
    std::ifstream in(dir + "/input.json");
    const auto spec = nlohmann::json::parse(in);
    const int64_t b = spec.at("B"), n = spec.at("N"), d = spec.at("D");
    auto poses = torch::empty({b, n, d}, torch::kFloat);
    std::ifstream raw(dir + "/poses.f32", std::ios::binary);
    raw.read(reinterpret_cast<char*>(poses.data_ptr<float>()),
             static_cast<std::streamsize>(poses.numel() * sizeof(float)));
    if (!raw) throw std::runtime_error("cannot read " + dir + "/poses.f32");
    auto keymask = torch::zeros({b, n}, torch::kBool);
    const auto keys = spec.at("keys").get<std::vector<std::vector<int64_t>>>();
    for (int64_t i = 0; i < b; ++i) {
      for (int64_t k : keys.at(i)) keymask[i][k] = true;
    }
    auto ck = aislib::models::load_checkpoint(argv[1]);
    ck.model->eval();
    torch::NoGradGuard no_grad;
    const auto batch =
        aislib::rig::make_masked_batch(poses, keymask, torch::full({b}, n, torch::kLong));
    const auto out = ck.model->forward(batch);
    write_raw(out.p_pred, dir + "/p_pred.f32");
    if (out.alpha.defined()) write_raw(out.alpha, dir + "/alpha.f32");
    if (out.beta.defined()) write_raw(out.beta, dir + "/beta.f32");
    if (out.p_interp.defined()) write_raw(out.p_interp, dir + "/p_interp.f32");
    if (out.p_synth.defined()) write_raw(out.p_synth, dir + "/p_synth.f32");
  } catch (const std::exception& e) {
    std::cerr << "aislib_forward: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
