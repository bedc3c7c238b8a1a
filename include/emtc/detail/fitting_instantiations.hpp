// emtc: the double instantiations of the fitting templates, for builds that compile them once.
//
// The library stays header-only. A program built from many translation units that each fit or
// select models (emtc's own tools and tests) instantiates the whole model selection in every one
// of them (about 100 s of compile each); linking the target emtc::fitting (src/fitting/*.cpp)
// defines EMTC_FITTING_COMPILED, under which the headers that define them declare them extern.
#pragma once

#include "emtc/fitting.hpp"

// Four groups, one translation unit each (so that they compile side by side): `GROUP()` defines a
// group's instantiations. Each is declared extern (EMTC_FITTING_COMPILED) by the header that
// defines its template, so that a translation unit including only that header skips it too.
#define EMTC_FITTING_LOCAL_MODELS(EXTERN) \
  EMTC_FIT_POLYNOMIAL_INSTANTIATION(EXTERN) EMTC_FIT_GRID_INSTANTIATION(EXTERN) EMTC_FIT_LOOKUP_INSTANTIATION(EXTERN)
#define EMTC_FITTING_KERNEL_MODELS(EXTERN) EMTC_FIT_RBF_INSTANTIATION(EXTERN) EMTC_FIT_GP_INSTANTIATION(EXTERN)
#define EMTC_FITTING_ANY_MODEL(EXTERN) EMTC_FIT_MODEL_INSTANTIATION(EXTERN)
#define EMTC_FITTING_SELECTION(EXTERN) \
  EMTC_FIT_REQUESTED_INSTANTIATION(EXTERN) EMTC_CROSS_VALIDATION_INSTANTIATIONS(EXTERN) EMTC_LEARNING_CURVE_INSTANTIATION(EXTERN)
