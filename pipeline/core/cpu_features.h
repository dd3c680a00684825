#pragma once
// What the running x86-64 CPU offers, for the loops and kernels that are
// built for more than the baseline and chosen at run time.

#include <string>

namespace lenslet {

// AVX2 with FMA and BMI2: what code built for AVX2 + FMA (our decoder's
// loops, Embree's avx2 kernels) needs. False off x86-64.
bool cpuHasAvx2Fma();

// The CPU's name as the kernel reports it (/proc/cpuinfo's "model name"),
// for the record beside measured figures; "unknown" if it says none.
std::string cpuModelName();

}  // namespace lenslet
