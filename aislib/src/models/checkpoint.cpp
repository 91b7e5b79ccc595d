#include "aislib/models/checkpoint.h"

#include <ATen/CPUGeneratorImpl.h>
#include <c10/core/CPUAllocator.h>
#include <fcntl.h>
#include <torch/types.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <utility>
#include <vector>

#include "aislib/core/files.h"
#include "aislib/models/builder.h"

namespace aislib::models {
namespace {

constexpr char kMagic[8] = {'A', 'I', 'S', 'L', 'I', 'B', 'C', 'K'};
constexpr uint32_t kVersion = 1;
constexpr size_t kFixedHeader = 32;
constexpr size_t kAlign = 64;

const std::vector<std::pair<std::string, torch::ScalarType>>& dtype_table() {
  static const std::vector<std::pair<std::string, torch::ScalarType>> table = {
      {"float32", torch::kFloat32},   {"float64", torch::kFloat64}, {"float16", torch::kFloat16},
      {"bfloat16", torch::kBFloat16}, {"int64", torch::kInt64},     {"int32", torch::kInt32},
      {"int16", torch::kInt16},       {"int8", torch::kInt8},       {"uint8", torch::kUInt8},
      {"bool", torch::kBool}};
  return table;
}

std::string dtype_name(torch::ScalarType t) {
  for (const auto& [name, type] : dtype_table()) {
    if (type == t) return name;
  }
  throw CheckpointError(std::string("unsupported tensor dtype ") + c10::toString(t));
}

std::optional<torch::ScalarType> dtype_from_name(const std::string& n) {
  for (const auto& [name, type] : dtype_table()) {
    if (name == n) return type;
  }
  return std::nullopt;
}

bool little_endian() {
  const uint16_t x = 1;
  unsigned char b;
  std::memcpy(&b, &x, 1);
  return b == 1;
}

void put_u32(std::string& s, size_t at, uint32_t v) { std::memcpy(&s[at], &v, 4); }
void put_u64(std::string& s, size_t at, uint64_t v) { std::memcpy(&s[at], &v, 8); }
uint32_t get_u32(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, &s[at], 4);
  return v;
}
uint64_t get_u64(const std::string& s, size_t at) {
  uint64_t v;
  std::memcpy(&v, &s[at], 8);
  return v;
}

size_t align_up(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

std::string shape_string(c10::IntArrayRef shape) { return c10::str(shape); }

/// Parameters then buffers, in registration order: the tensors a checkpoint holds.
std::vector<std::pair<std::string, torch::Tensor>> model_tensors(const torch::nn::Module& m) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : m.named_parameters(/*recurse=*/true)) out.emplace_back(p.key(), p.value());
  for (const auto& b : m.named_buffers(/*recurse=*/true)) out.emplace_back(b.key(), b.value());
  return out;
}

struct Parsed {
  std::string bytes;
  nlohmann::json header;
  size_t data_start = 0;
  size_t data_end = 0;
};

Parsed parse_bytes(std::string bytes, const std::string& path) {
  Parsed p;
  p.bytes = std::move(bytes);
  const std::string& s = p.bytes;
  auto fail = [&](const std::string& why) -> CheckpointError {
    return CheckpointError("checkpoint " + path + ": " + why);
  };
  if (s.size() < kFixedHeader + 8) {
    if (s.size() >= 8 && std::memcmp(s.data(), kMagic, 8) != 0) {
      throw fail("not an aislib checkpoint (bad magic)");
    }
    throw fail("truncated (" + std::to_string(s.size()) + " bytes)");
  }
  if (std::memcmp(s.data(), kMagic, 8) != 0) throw fail("not an aislib checkpoint (bad magic)");
  if (!little_endian()) throw fail("big-endian hosts are not supported");
  const uint32_t version = get_u32(s, 8);
  if (version != kVersion) {
    throw fail("unsupported format version " + std::to_string(version) + " (this build reads " +
               std::to_string(kVersion) + ")");
  }
  const uint64_t header_bytes = get_u64(s, 16);
  const uint64_t total = get_u64(s, 24);
  if (total != s.size()) {
    throw fail(total > s.size() ? "truncated: expected " + std::to_string(total) +
                                      " bytes, found " + std::to_string(s.size())
                                : "has " + std::to_string(s.size() - total) +
                                      " trailing bytes after the declared end");
  }
  if (header_bytes > s.size() - kFixedHeader - 8) throw fail("header size exceeds the file");
  const uint64_t stored = get_u64(s, s.size() - 8);
  if (fnv1a64(s.data(), s.size() - 8) != stored) {
    throw fail("checksum mismatch: the file is corrupt");
  }
  try {
    p.header = nlohmann::json::parse(s.substr(kFixedHeader, header_bytes));
  } catch (const nlohmann::json::exception& e) {
    throw fail(std::string("malformed header: ") + e.what());
  }
  p.data_start = align_up(kFixedHeader + header_bytes);
  p.data_end = s.size() - 8;
  if (p.data_start > p.data_end) throw fail("header padding exceeds the file");
  if (!p.header.is_object()) throw fail("malformed header: not a JSON object");
  return p;
}

Parsed parse_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError("cannot open checkpoint " + path);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw CheckpointError("cannot read checkpoint " + path);
  return parse_bytes(std::move(bytes), path);
}

/// A JSON integer (not a float: converting 1e300 to an integer type is undefined behaviour).
int64_t table_integer(const nlohmann::json& j, const std::string& path, const std::string& what) {
  if (j.is_number_unsigned()) {
    const auto v = j.get<uint64_t>();
    if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      throw CheckpointError("checkpoint " + path + ": " + what + " is out of range");
    }
    return static_cast<int64_t>(v);
  }
  if (!j.is_number_integer()) {
    throw CheckpointError("checkpoint " + path + ": " + what + " is not an integer");
  }
  return j.get<int64_t>();
}

struct TableEntry {
  std::string name;
  torch::ScalarType dtype;
  std::vector<int64_t> shape;
  size_t offset;
  size_t bytes;
};

std::vector<TableEntry> tensor_table(const Parsed& p, const std::string& path) {
  std::vector<TableEntry> out;
  try {
    const auto& tensors = p.header.at("tensors");
    if (!tensors.is_array()) {
      throw CheckpointError("checkpoint " + path + ": malformed tensor table: not an array");
    }
    for (const auto& t : tensors) {
      TableEntry e;
      e.name = t.at("name").get<std::string>();
      const auto dtype = dtype_from_name(t.at("dtype").get<std::string>());
      if (!dtype) {
        throw CheckpointError("checkpoint " + path + ": tensor '" + e.name +
                              "' has unknown dtype " + t.at("dtype").get<std::string>());
      }
      e.dtype = *dtype;
      const std::string what = "tensor '" + e.name + "'";
      const auto& shape = t.at("shape");
      if (!shape.is_array() || shape.size() > 16) {
        throw CheckpointError("checkpoint " + path + ": " + what + " has a malformed shape");
      }
      const size_t available = p.data_end - p.data_start;
      // Every product stays below the data size, so it cannot overflow.
      size_t numel = 1;
      for (const auto& jd : shape) {
        const int64_t d = table_integer(jd, path, what + " shape");
        if (d < 0 || (d > 0 && numel > available / static_cast<size_t>(d))) {
          throw CheckpointError("checkpoint " + path + ": " + what + " has a shape " +
                                shape.dump() + " larger than the file");
        }
        e.shape.push_back(d);
        numel *= static_cast<size_t>(d);
      }
      const int64_t offset = table_integer(t.at("offset"), path, what + " offset");
      const int64_t bytes = table_integer(t.at("bytes"), path, what + " size");
      if (offset < 0 || bytes < 0 ||
          static_cast<size_t>(bytes) != numel * c10::elementSize(e.dtype) ||
          static_cast<size_t>(offset) > available ||
          static_cast<size_t>(bytes) > available - static_cast<size_t>(offset)) {
        throw CheckpointError("checkpoint " + path + ": " + what +
                              " has an inconsistent size or offset");
      }
      e.offset = static_cast<size_t>(offset);
      e.bytes = static_cast<size_t>(bytes);
      for (const auto& other : out) {
        if (other.name == e.name) {
          throw CheckpointError("checkpoint " + path + ": tensor '" + e.name +
                                "' appears twice in the tensor table");
        }
      }
      out.push_back(std::move(e));
    }
  } catch (const nlohmann::json::exception& e) {
    throw CheckpointError("checkpoint " + path + ": malformed tensor table: " + e.what());
  }
  return out;
}

void load_into(const Parsed& p, const std::string& path, torch::nn::Module& model) {
  auto table = tensor_table(p, path);
  std::vector<bool> used(table.size(), false);
  torch::NoGradGuard no_grad;
  for (auto& [name, target] : model_tensors(model)) {
    size_t i = 0;
    while (i < table.size() && table[i].name != name) ++i;
    if (i == table.size()) {
      throw CheckpointError("checkpoint " + path + " has no parameter '" + name +
                            "' (model shape " + shape_string(target.sizes()) + ")");
    }
    const auto& e = table[i];
    if (e.shape != target.sizes().vec()) {
      throw CheckpointError("checkpoint " + path + ": parameter '" + name + "' has shape " +
                            shape_string(e.shape) + " in the checkpoint but " +
                            shape_string(target.sizes()) + " in the model");
    }
    if (e.dtype != target.scalar_type()) {
      throw CheckpointError("checkpoint " + path + ": parameter '" + name + "' has dtype " +
                            dtype_name(e.dtype) + " in the checkpoint but " +
                            dtype_name(target.scalar_type()) + " in the model");
    }
    auto src = torch::empty(e.shape, torch::TensorOptions().dtype(e.dtype));
    std::memcpy(src.data_ptr(), p.bytes.data() + p.data_start + e.offset, e.bytes);
    target.copy_(src);
    used[i] = true;
  }
  for (size_t i = 0; i < table.size(); ++i) {
    if (!used[i]) {
      throw CheckpointError("checkpoint " + path + " has parameter '" + table[i].name +
                            "' that the model lacks");
    }
  }
}

/// Building a model from an untrusted config must not allocate without bound (hidden: 10^9 would
/// ask for terabytes before any tensor is compared). While a BuildBudget is alive on a thread,
/// every CPU tensor allocation of that thread is charged to it; the model a consistent checkpoint
/// describes needs about as many bytes as the file's tensor data.
struct BuildBudget;
thread_local BuildBudget* t_budget = nullptr;

struct BuildBudget {
  size_t left;
  std::string path;
  size_t limit;
  BuildBudget(size_t bytes, std::string file) : left(bytes), path(std::move(file)), limit(bytes) {
    t_budget = this;
  }
  ~BuildBudget() { t_budget = nullptr; }
  BuildBudget(const BuildBudget&) = delete;
  BuildBudget& operator=(const BuildBudget&) = delete;
};

class BudgetAllocator final : public c10::Allocator {
 public:
  explicit BudgetAllocator(c10::Allocator* base) : base_(base) {}
  c10::DataPtr allocate(size_t n) const override {
    if (BuildBudget* b = t_budget) {
      if (n > b->left) {
        const std::string path = b->path;
        const size_t limit = b->limit;
        t_budget = nullptr;  // the error message below allocates no tensors, but be safe
        throw CheckpointError("checkpoint " + path +
                              ": its model config describes a model larger than the " +
                              std::to_string(limit) +
                              " bytes its tensor data allows (inconsistent checkpoint)");
      }
      b->left -= n;
    }
    return base_->allocate(n);
  }
  c10::DeleterFnPtr raw_deleter() const override { return base_->raw_deleter(); }

 private:
  c10::Allocator* base_;
};

void install_budget_allocator() {
  static std::once_flag once;
  std::call_once(once, [] {
    static BudgetAllocator allocator(c10::GetCPUAllocator());
    c10::SetCPUAllocator(&allocator, /*priority=*/0);
  });
}

Checkpoint load_parsed(const Parsed& p, const std::string& path) {
  Checkpoint ck;
  try {
    ck.config = model_config_from_json(p.header.at("model"), path + " (model config)");
    ck.schema = rig::RigSchema::from_json(p.header.at("schema"));
    const auto& norm = p.header.at("normalizer");
    if (!norm.is_null()) ck.normalizer = rig::Normalizer::from_json(norm);
    ck.metadata = p.header.value("metadata", nlohmann::json());
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::exception& e) {
    // A stored config that does not validate is a broken checkpoint (exit code 6), not a
    // mistake in the user's own config.
    throw CheckpointError("checkpoint " + path + ": " + e.what());
  }
  if (ck.normalizer && ck.normalizer->mean().numel() != ck.schema.pose_dim()) {
    throw CheckpointError("checkpoint " + path + ": its normaliser has " +
                          std::to_string(ck.normalizer->mean().numel()) +
                          " values but its rig schema has D = " +
                          std::to_string(ck.schema.pose_dim()));
  }
  install_budget_allocator();
  {
    const size_t data = p.data_end - p.data_start;
    BuildBudget budget(2 * data + (size_t{64} << 20), path);
    try {
      ck.model = build_model(ck.config, ck.schema);
    } catch (const CheckpointError&) {
      throw;
    } catch (const std::exception& e) {
      throw CheckpointError("checkpoint " + path + ": cannot build its model: " + e.what());
    }
  }
  load_into(p, path, *ck.model);
  // Checkpoints written before models interpolated constant slots have no such key.
  if (p.header.contains("interpolated")) {
    std::vector<int64_t> slots;
    try {
      slots = p.header.at("interpolated").get<std::vector<int64_t>>();
    } catch (const nlohmann::json::exception& e) {
      throw CheckpointError("checkpoint " + path + ": interpolated: " + e.what());
    }
    const auto problem = rig::slot_list_problem(slots, ck.schema.pose_dim());
    if (!problem.empty()) throw CheckpointError("checkpoint " + path + ": interpolated " + problem);
    ck.model->options.interpolated(slots);
  }
  ck.model->eval();
  return ck;
}

}  // namespace

uint64_t fnv1a64(const void* data, size_t size, uint64_t seed) {
  uint64_t h = seed;
  const auto* b = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= b[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

void save_checkpoint(const std::string& path, const ModelImpl& model,
                     const config::ModelConfig& config, const rig::RigSchema& schema,
                     const rig::Normalizer* normalizer, const nlohmann::json& metadata) {
  if (!little_endian()) throw CheckpointError("big-endian hosts are not supported");
  // The file must rebuild this very model: compare with what the builder makes. Building draws
  // random initial weights, so the global generator is restored to keep training reproducible.
  {
    auto generator = at::detail::getDefaultCPUGenerator();
    torch::Tensor state;
    {
      std::lock_guard<std::mutex> lock(generator.mutex());
      state = generator.get_state();
    }
    auto restore = [&] {
      std::lock_guard<std::mutex> lock(generator.mutex());
      generator.set_state(state);
    };
    Model rebuilt{nullptr};
    try {
      rebuilt = build_model(config, schema);
    } catch (...) {
      restore();
      throw;
    }
    restore();
    auto mine = model_tensors(model);
    auto theirs = model_tensors(*rebuilt);
    for (size_t i = 0; i < std::max(mine.size(), theirs.size()); ++i) {
      if (i >= mine.size() || i >= theirs.size() || mine[i].first != theirs[i].first ||
          mine[i].second.sizes() != theirs[i].second.sizes()) {
        const std::string which = i < mine.size() ? mine[i].first : theirs[i].first;
        throw CheckpointError("cannot save " + path +
                              ": the model does not match its config (at '" + which + "')");
      }
    }
  }
  nlohmann::json tensors = nlohmann::json::array();
  std::vector<torch::Tensor> contiguous;
  size_t offset = 0;
  for (const auto& [name, t] : model_tensors(model)) {
    auto c = t.detach().to(torch::kCPU).contiguous();
    const size_t bytes = c.numel() * c.element_size();
    tensors.push_back({{"name", name},
                       {"dtype", dtype_name(c.scalar_type())},
                       {"shape", c.sizes().vec()},
                       {"offset", offset},
                       {"bytes", bytes}});
    contiguous.push_back(c);
    offset = align_up(offset + bytes);
  }
  nlohmann::json header = {{"format", "aislib.checkpoint"},
                           {"model", config::to_json(config)},
                           {"schema", schema.to_json()},
                           {"normalizer", normalizer ? normalizer->to_json() : nlohmann::json()},
                           {"metadata", metadata},
                           {"tensors", tensors}};
  // Only when there are some: other checkpoints keep their bytes.
  if (!model.options.interpolated().empty()) header["interpolated"] = model.options.interpolated();
  const std::string text = header.dump();
  const size_t data_start = align_up(kFixedHeader + text.size());
  std::string bytes(data_start + offset + 8, '\0');
  std::memcpy(&bytes[0], kMagic, 8);
  put_u32(bytes, 8, kVersion);
  put_u32(bytes, 12, 0);
  put_u64(bytes, 16, text.size());
  put_u64(bytes, 24, bytes.size());
  std::memcpy(&bytes[kFixedHeader], text.data(), text.size());
  for (size_t i = 0; i < contiguous.size(); ++i) {
    const auto& c = contiguous[i];
    std::memcpy(&bytes[data_start + tensors[i]["offset"].get<size_t>()], c.data_ptr(),
                c.numel() * c.element_size());
  }
  put_u64(bytes, bytes.size() - 8, fnv1a64(bytes.data(), bytes.size() - 8));
  core::write_file_atomic(path, bytes);
}

nlohmann::json read_checkpoint_header(const std::string& path) { return parse_file(path).header; }

Checkpoint load_checkpoint(const std::string& path) { return load_parsed(parse_file(path), path); }

Checkpoint load_checkpoint_bytes(std::string bytes, const std::string& source) {
  return load_parsed(parse_bytes(std::move(bytes), source), source);
}

void require_pose_dim(const Checkpoint& checkpoint, const std::string& source, int64_t data_dim,
                      const std::string& what) {
  if (data_dim == checkpoint.schema.pose_dim()) return;
  throw core::DataError("dimension mismatch: " + what + " has D = " + std::to_string(data_dim) +
                        " but checkpoint " + source + " was trained on D = " +
                        std::to_string(checkpoint.schema.pose_dim()));
}

void load_weights(const std::string& path, ModelImpl& model) {
  load_into(parse_file(path), path, model);
}

}  // namespace aislib::models
