#include "common.h"

#include <sstream>

namespace aislib::bindings {

void raise(PyObject* type, const std::string& message) {
  PyErr_SetString(type, message.c_str());
  throw py::error_already_set();
}

std::string shape_string(at::IntArrayRef sizes) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < sizes.size(); ++i) s << (i ? ", " : "") << sizes[i];
  s << "]";
  return s.str();
}

void check_cpu(const at::Tensor& t, const std::string& arg) {
  if (t.defined() && !t.device().is_cpu()) {
    raise(PyExc_ValueError, "argument '" + arg + "': the tensor is on " + t.device().str() +
                                "; this aislib build runs on the CPU only (move it with .cpu())");
  }
}

ShapeCheck& ShapeCheck::bind(const std::string& name, int64_t size, const std::string& why) {
  sizes_[name] = size;
  if (!why.empty()) why_[name] = why;
  return *this;
}

std::optional<int64_t> ShapeCheck::size(const std::string& name) const {
  auto it = sizes_.find(name);
  if (it == sizes_.end()) return std::nullopt;
  return it->second;
}

std::string ShapeCheck::expected(const std::vector<std::string>& dims) const {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) {
    s += (i ? ", " : "") + dims[i];
    auto it = sizes_.find(dims[i]);
    if (it != sizes_.end()) s += "=" + std::to_string(it->second);
  }
  return s + "]";
}

namespace {

bool is_number(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

/// torch's Python name of a dtype ("float64", not c10's "Double").
std::string dtype_name(at::ScalarType st) {
  switch (st) {
    case at::kFloat:
      return "float32";
    case at::kDouble:
      return "float64";
    case at::kHalf:
      return "float16";
    case at::kBFloat16:
      return "bfloat16";
    case at::kBool:
      return "bool";
    case at::kByte:
      return "uint8";
    case at::kChar:
      return "int8";
    case at::kShort:
      return "int16";
    case at::kInt:
      return "int32";
    case at::kLong:
      return "int64";
    default:
      return c10::toString(st);
  }
}

const char* kind_name(DtypeKind kind) {
  switch (kind) {
    case DtypeKind::kFloat:
      return "a float32 or float64";
    case DtypeKind::kFloat32:
      return "a float32";
    case DtypeKind::kBool:
      return "a bool";
    case DtypeKind::kInteger:
      return "an integer";
    case DtypeKind::kAny:
      return "a";
  }
  return "a";
}

}  // namespace

at::Tensor ShapeCheck::operator()(const at::Tensor& t, const std::string& arg,
                                  const std::vector<std::string>& dims, DtypeKind kind) {
  const std::string want = expected(dims);
  if (!t.defined()) {
    raise(PyExc_ValueError, "argument '" + arg + "': expected " + std::string(kind_name(kind)) +
                                " tensor of shape " + want + ", got an undefined tensor");
  }
  check_cpu(t, arg);
  const auto st = t.scalar_type();
  bool ok = true;
  switch (kind) {
    case DtypeKind::kFloat:
      ok = st == at::kFloat || st == at::kDouble;
      break;
    case DtypeKind::kFloat32:
      ok = st == at::kFloat;
      break;
    case DtypeKind::kBool:
      ok = st == at::kBool;
      break;
    case DtypeKind::kInteger:
      ok = at::isIntegralType(st, /*includeBool=*/false);
      break;
    case DtypeKind::kAny:
      break;
  }
  if (!ok) {
    raise(PyExc_TypeError, "argument '" + arg + "': expected " + std::string(kind_name(kind)) +
                               " tensor of shape " + want + ", got " + dtype_name(st) + " " +
                               shape_string(t.sizes()));
  }
  const bool ellipsis = !dims.empty() && dims.front() == "...";
  const size_t fixed = dims.size() - (ellipsis ? 1 : 0);
  const auto rank = static_cast<size_t>(t.dim());
  auto fail = [&](const std::string& detail) {
    raise(PyExc_ValueError, "argument '" + arg + "': expected shape " + want + ", got " +
                                shape_string(t.sizes()) + detail);
  };
  if (ellipsis ? rank < fixed : rank != fixed) {
    fail(" (rank " + std::to_string(rank) + " instead of " + (ellipsis ? "at least " : "") +
         std::to_string(fixed) + ")");
  }
  const size_t lead = rank - fixed;
  for (size_t i = 0; i < fixed; ++i) {
    const std::string& d = dims[i + (ellipsis ? 1 : 0)];
    const int64_t n = t.size(static_cast<int64_t>(lead + i));
    if (is_number(d)) {
      if (n != std::stoll(d)) fail("");
      continue;
    }
    auto it = sizes_.find(d);
    if (it == sizes_.end()) {
      sizes_[d] = n;
    } else if (it->second != n) {
      auto why = why_.find(d);
      fail(" (" + d + " = " + std::to_string(n) + " instead of " + std::to_string(it->second) +
           (why != why_.end() ? ", " + why->second : std::string()) + ")");
    }
  }
  if (kind == DtypeKind::kInteger && st != at::kLong) return t.to(at::kLong);
  return t;
}

rig::MaskedBatch masked_batch(ShapeCheck& check, const at::Tensor& poses,
                              const std::optional<at::Tensor>& keymask,
                              const std::optional<at::Tensor>& lengths,
                              const std::optional<std::vector<std::vector<int64_t>>>& keys) {
  check(poses, "poses", {"B", "N", "D"}, DtypeKind::kFloat);
  const int64_t b = poses.size(0), n = poses.size(1);
  at::Tensor mask;
  if (keymask && keys) raise(PyExc_ValueError, "give either keymask or keys, not both");
  if (keymask) {
    mask = check(*keymask, "keymask", {"B", "N"}, DtypeKind::kBool);
  } else if (keys) {
    if (static_cast<int64_t>(keys->size()) != b) {
      raise(PyExc_ValueError, "argument 'keys': expected B=" + std::to_string(b) +
                                  " index lists (one per sequence), got " +
                                  std::to_string(keys->size()));
    }
    mask = torch::zeros({b, n}, at::kBool);
    auto acc = mask.accessor<bool, 2>();
    for (int64_t i = 0; i < b; ++i) {
      for (int64_t k : (*keys)[i]) {
        if (k < 0 || k >= n) {
          raise(PyExc_ValueError, "argument 'keys': index " + std::to_string(k) + " of sequence " +
                                      std::to_string(i) +
                                      " is outside [0, N-1] with N=" + std::to_string(n));
        }
        acc[i][k] = true;
      }
    }
  } else {
    raise(PyExc_ValueError, "give the keyposes: keymask [B, N] bool or keys (index lists)");
  }
  at::Tensor len;
  if (lengths) {
    len = check(*lengths, "lengths", {"B"}, DtypeKind::kInteger);
    if (b > 0 && (len.min().item<int64_t>() < 1 || len.max().item<int64_t>() > n)) {
      raise(PyExc_ValueError, "argument 'lengths': every length must be in [1, N] with N=" +
                                  std::to_string(n) + ", got " + shape_string(len.sizes()) +
                                  " values in [" + std::to_string(len.min().item<int64_t>()) +
                                  ", " + std::to_string(len.max().item<int64_t>()) + "]");
    }
  } else {
    len = torch::full({b}, n, at::kLong);
  }
  py::gil_scoped_release release;
  return rig::make_masked_batch(poses, mask, len);
}

py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

nlohmann::json from_python(const py::handle& obj) {
  const std::string text = py::str(py::module_::import("json").attr("dumps")(obj));
  return nlohmann::json::parse(text);
}

std::vector<std::string> overrides_from_python(const py::handle& obj) {
  std::vector<std::string> out;
  if (obj.is_none()) return out;
  if (py::isinstance<py::dict>(obj)) {
    for (auto item : py::reinterpret_borrow<py::dict>(obj)) {
      const std::string key = py::str(item.first);
      const py::handle v = item.second;
      std::string value;
      if (py::isinstance<py::str>(v)) {
        value = py::str(v);
      } else {
        value = from_python(v).dump();  // true/false, numbers, [lists] are valid YAML
      }
      out.push_back(key + "=" + value);
    }
    return out;
  }
  if (py::isinstance<py::str>(obj)) return {py::str(obj)};
  for (auto item : obj) out.push_back(py::str(item));
  return out;
}

}  // namespace aislib::bindings
