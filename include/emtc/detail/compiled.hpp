// emtc: where a heavy non-template function is compiled.
//
// A function that instantiates Eigen's decompositions (SVD, QR, complete orthogonal
// decomposition) costs seconds of compiling in every translation unit that includes its header,
// used or not. Header-only (the default), such a function is `inline` in its header. Under
// EMTC_FITTING_COMPILED (a target linking emtc::fitting, as emtc's own tools, tests and nodes do)
// the header declares it only, and one translation unit of src/fitting, defining
// EMTC_DEFINE_<HEADER> before including that header alone, defines it once.
#pragma once

#ifdef EMTC_FITTING_COMPILED
#define EMTC_COMPILED_INLINE
#else
#define EMTC_COMPILED_INLINE inline
#endif
