#pragma once
// Shared by every register_<area>.cpp: the torch.Tensor caster, argument checks that raise
// Python exceptions naming the argument and the expected shape, and JSON <-> Python conversion.

#include <torch/csrc/utils/pybind.h>
#include <torch/types.h>

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "aislib/rig/masking.h"
#include "aislib/schedules/schedule.h"

namespace aislib::bindings {

namespace py = pybind11;

/// What an argument's dtype may be.
enum class DtypeKind {
  kFloat,    ///< float32 or float64, kept as given
  kFloat32,  ///< float32 (the models' dtype)
  kBool,     ///< bool
  kInteger,  ///< any integer dtype; converted to int64
  kAny,
};

/// Checks tensor arguments against named shapes, e.g. {"B", "N", "D"}. A dimension is a name
/// (its size is fixed by the first tensor that has it, or in advance by bind()), a number (that
/// size exactly) or "..." (any number of leading dims, first entry only). Problems raise
/// TypeError (dtype, not a tensor) or ValueError (undefined, device, rank, size), whose message
/// names the argument and the expected shape with every known size, e.g.
/// "argument 'poses': expected shape [B, N, D=12], got [2, 5, 7]".
class ShapeCheck {
 public:
  /// Fixes a dimension in advance; `why` is said in messages ("D of the model").
  ShapeCheck& bind(const std::string& name, int64_t size, const std::string& why = "");
  /// Checks `t` and returns it, converted for kInteger (int64), otherwise as given (no copy).
  at::Tensor operator()(const at::Tensor& t, const std::string& arg,
                        const std::vector<std::string>& dims, DtypeKind kind);
  /// Size of a named dimension once known.
  std::optional<int64_t> size(const std::string& name) const;

 private:
  std::string expected(const std::vector<std::string>& dims) const;
  std::map<std::string, int64_t> sizes_;
  std::map<std::string, std::string> why_;
};

/// A non-CPU tensor (this build runs on the CPU) raises ValueError naming the argument.
void check_cpu(const at::Tensor& t, const std::string& arg);

/// "[2, 5, 7]".
std::string shape_string(at::IntArrayRef sizes);

/// nlohmann::json <-> Python objects (dict, list, str, int, float, bool, None) via the json module.
py::object to_python(const nlohmann::json& j);
nlohmann::json from_python(const py::handle& obj);

/// "a.b=value" overrides from a dict {"a.b": value} (values written as YAML/JSON scalars) or a
/// list of strings.
std::vector<std::string> overrides_from_python(const py::handle& obj);

/// The masked batch of poses [B, N, D] (float) with keyposes given either as keymask [B, N] bool
/// or as keys (one sorted index list per sequence); lengths [B] (integer) defaults to N for every
/// sequence. Frames 0 and lengths[b]-1 are always keyposes. `check` may have D bound already.
rig::MaskedBatch masked_batch(ShapeCheck& check, const at::Tensor& poses,
                              const std::optional<at::Tensor>& keymask,
                              const std::optional<at::Tensor>& lengths,
                              const std::optional<std::vector<std::vector<int64_t>>>& keys);

/// A built schedule (the registry hands out shared_ptr<const Schedule>).
struct PySchedule {
  schedules::SchedulePtr ptr;
};

/// Raises a Python exception of the given type with the message.
[[noreturn]] void raise(PyObject* type, const std::string& message);

}  // namespace aislib::bindings
