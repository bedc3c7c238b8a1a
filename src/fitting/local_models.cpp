// emtc::fitting, one group of the double instantiations (emtc/detail/fitting_instantiations.hpp):
// the other groups stay extern here, so that each is compiled in one translation unit only.
#define EMTC_FITTING_COMPILED
#include "emtc/fitting.hpp"

namespace emtc {
EMTC_FITTING_LOCAL_MODELS()
template PhysicsField<double> tabulatePhysics<PhysicsForward>(const PhysicsParameters&, const CalibratedVolume<double>&, BoxNormalization<double>*);
}  // namespace emtc
