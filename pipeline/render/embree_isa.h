#pragma once
// Which of Embree's kernel families (its "isa" device setting) the ray
// scene runs on. `Auto` lets Embree take the best one the CPU offers; the
// others pin a family, so that every dispatch path can be tested on one
// machine and a unit can be held to the kernels it was qualified with.

#include <optional>
#include <string_view>
#include <vector>

namespace lenslet {

enum class EmbreeIsa { Auto, Sse42, Avx, Avx2, Avx512 };

// "auto", "sse4.2", "avx", "avx2", "avx512": the names of the
// configuration key, which are also Embree's own.
std::string_view embreeIsaName(EmbreeIsa isa);
std::optional<EmbreeIsa> embreeIsaFromName(std::string_view name);

// Whether this CPU can run the family (Auto: always). avx512 means Embree's
// AVX-512 "SKX" kernels: AVX512F, CD, DQ, BW and VL.
bool cpuOffersEmbreeIsa(EmbreeIsa isa);

// The pinned families this CPU offers, from the oldest to the newest.
std::vector<EmbreeIsa> embreeIsasOfThisCpu();

}  // namespace lenslet
