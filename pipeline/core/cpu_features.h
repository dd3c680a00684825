#pragma once
// What the running x86-64 CPU offers, for the loops and kernels that are
// built for more than the baseline and chosen at run time.

namespace lenslet {

// AVX2 with FMA and BMI2: what code built for AVX2 + FMA (our decoder's
// loops, Embree's avx2 kernels) needs. False off x86-64.
bool cpuHasAvx2Fma();

}  // namespace lenslet
