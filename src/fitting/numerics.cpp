// emtc::fitting: the dense product and the in-place Cholesky factorisation (emtc/detail/compiled.hpp),
// compiled once here rather than in every translation unit that includes the fits' headers. The
// headers come first and alone, so that this also checks their definitions compile on their own.
#define EMTC_FITTING_COMPILED
#define EMTC_DEFINE_NUMERICS
#include "emtc/numerics/cholesky.hpp"
#include "emtc/numerics/gemm.hpp"
