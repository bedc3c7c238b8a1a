// emtc::fitting: the hand-eye registration's functions (emtc/detail/compiled.hpp), compiled once
// here rather than in every translation unit that includes calibration/hand_eye.hpp. The header
// comes first and alone, so that this also checks its definitions compile on their own.
#define EMTC_FITTING_COMPILED
#define EMTC_DEFINE_HAND_EYE
#include "emtc/calibration/hand_eye.hpp"
