#include "aislib/models/precision.h"

#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "aislib/core/logging.h"

namespace aislib::models {
namespace {

thread_local Precision current_precision = Precision::kFp32;

bool disabled_by_env() {
  const char* disable = std::getenv("AISLIB_DISABLE_BF16");
  return disable != nullptr && *disable != '\0' && std::strcmp(disable, "0") != 0;
}

bool cpu_has_avx512_bf16() {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
  return __builtin_cpu_supports("avx512bf16") != 0;
#else
  return false;
#endif
}

}  // namespace

const std::vector<std::string>& precision_names() {
  static const std::vector<std::string> names = {"fp32", "bf16"};
  return names;
}

std::string precision_name(Precision precision) {
  return precision == Precision::kBf16 ? "bf16" : "fp32";
}

Precision parse_precision(const std::string& name) {
  if (name == "fp32") return Precision::kFp32;
  if (name == "bf16") return Precision::kBf16;
  std::string known;
  for (const auto& n : precision_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown precision '" + name + "' (known: " + known + ")");
}

bool bf16_supported() { return !disabled_by_env() && cpu_has_avx512_bf16(); }

Precision resolve_precision(Precision requested, std::string* warning) {
  if (warning != nullptr) warning->clear();
  if (requested != Precision::kBf16 || bf16_supported()) return requested;
  const std::string message =
      std::string("bf16 was requested, but ") +
      (disabled_by_env() ? "AISLIB_DISABLE_BF16 is set" : "this CPU does not report avx512_bf16") +
      ": running in fp32";
  core::log_warn("{}", message);
  if (warning != nullptr) *warning = message;
  return Precision::kFp32;
}

Precision resolve_precision(const std::string& name) {
  return resolve_precision(parse_precision(name));
}

Precision gemm_precision() { return current_precision; }

PrecisionGuard::PrecisionGuard(Precision precision) : previous_(current_precision) {
  current_precision = precision;
}

PrecisionGuard::~PrecisionGuard() { current_precision = previous_; }

}  // namespace aislib::models
