// emtc::fitting: the reference tracker's pairing and clock offset (emtc/detail/compiled.hpp),
// compiled once here rather than in every translation unit that includes them. The headers come
// first and alone, so that this also checks their definitions compile on their own.
#define EMTC_FITTING_COMPILED
#define EMTC_DEFINE_REFERENCE
#include "emtc/reference/time_alignment.hpp"
#include "emtc/reference/pairing.hpp"
