#include "pipeline/render/embree_isa.h"

#include <array>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <utility>

#include "pipeline/core/cpu_features.h"

namespace lenslet {

namespace {

constexpr std::array<std::pair<EmbreeIsa, std::string_view>, 5> kNames{{
    {EmbreeIsa::Auto, "auto"},
    {EmbreeIsa::Sse42, "sse4.2"},
    {EmbreeIsa::Avx, "avx"},
    {EmbreeIsa::Avx2, "avx2"},
    {EmbreeIsa::Avx512, "avx512"},
}};

}  // namespace

std::string_view embreeIsaName(EmbreeIsa isa) {
  for (const auto& [value, name] : kNames) {
    if (value == isa) {
      return name;
    }
  }
  return "auto";
}

std::optional<EmbreeIsa> embreeIsaFromName(std::string_view name) {
  for (const auto& [value, known] : kNames) {
    if (known == name) {
      return value;
    }
  }
  return std::nullopt;
}

bool cpuOffersEmbreeIsa(EmbreeIsa isa) {
  // Embree's families require what its own CPU check requires for them:
  // AVX2 comes with FMA, BMI1/2 and LZCNT on every CPU that has it, and
  // Embree enables its AVX2 kernels only with all of them.
  switch (isa) {
    case EmbreeIsa::Auto:
      return true;
    case EmbreeIsa::Sse42:
      return __builtin_cpu_supports("sse4.2") != 0;
    case EmbreeIsa::Avx:
      return __builtin_cpu_supports("avx") != 0;
    case EmbreeIsa::Avx2:
      return cpuHasAvx2Fma();
    case EmbreeIsa::Avx512:
      return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512cd") != 0 &&
             __builtin_cpu_supports("avx512dq") != 0 && __builtin_cpu_supports("avx512bw") != 0 &&
             __builtin_cpu_supports("avx512vl") != 0;
  }
  return false;
}

std::vector<EmbreeIsa> embreeIsasOfThisCpu() {
  std::vector<EmbreeIsa> out;
  for (EmbreeIsa isa : {EmbreeIsa::Sse42, EmbreeIsa::Avx, EmbreeIsa::Avx2, EmbreeIsa::Avx512}) {
    if (cpuOffersEmbreeIsa(isa)) {
      out.push_back(isa);
    }
  }
  return out;
}

EmbreeIsa resolveAutoEmbreeIsa() {
  const char* pinned = std::getenv("LENSLET_EMBREE_ISA");
  if (pinned == nullptr || *pinned == '\0') {
    return EmbreeIsa::Auto;
  }
  const std::optional<EmbreeIsa> isa = embreeIsaFromName(pinned);
  if (!isa) {
    throw std::runtime_error(std::string("LENSLET_EMBREE_ISA=") + pinned +
                             ": not one of auto, sse4.2, avx, avx2, avx512");
  }
  return *isa;
}

}  // namespace lenslet
