// emtc: which instruction set a kernel runs on. Kernels are written once with the GCC/Clang vector
// extensions (SSE2 at any -O, no -march needed) and compiled a second time for AVX2 + FMA under
// __attribute__((target)), which is chosen at run time when the CPU has it.
#pragma once

#include <cstdlib>
#include <cstring>

#if (defined(__GNUC__) || defined(__clang__)) && !defined(EMTC_NO_VECTOR_EXTENSIONS)
#define EMTC_VECTOR_EXTENSIONS 1
#if (defined(__x86_64__) || defined(__i386__)) && !defined(EMTC_NO_AVX2_DISPATCH)
#define EMTC_AVX2_DISPATCH 1
#endif
#endif

namespace emtc {
namespace detail {

#if EMTC_AVX2_DISPATCH
/// Whether the CPU has AVX2 and FMA, and EMTC_NO_AVX2 is unset (or 0): with EMTC_NO_AVX2=1 every
/// correction and fit takes the portable code, whose results are the same bits on every x86-64
/// CPU (the golden outputs are checked that way; the AVX2 kernels are held to them by tests).
inline bool cpuHasAvx2Fma() {
  static const bool has = [] {
    const char* off = std::getenv("EMTC_NO_AVX2");
    if (off && *off && std::strcmp(off, "0") != 0) return false;
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return has;
}

/// Whether the CPU also has AVX-512F (the block kernels' widest form), and EMTC_NO_AVX512 is unset
/// (or 0); never without cpuHasAvx2Fma().
inline bool cpuHasAvx512() {
  static const bool has = [] {
    const char* off = std::getenv("EMTC_NO_AVX512");
    if (off && *off && std::strcmp(off, "0") != 0) return false;
    __builtin_cpu_init();
    return cpuHasAvx2Fma() && __builtin_cpu_supports("avx512f");
  }();
  return has;
}
#endif

}  // namespace detail
}  // namespace emtc
