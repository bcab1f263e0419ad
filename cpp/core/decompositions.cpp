// The one instantiation of Eigen's decompositions of MatrixXd (core/decompositions.hpp).
#include "core/decompositions.hpp"

PDCAL_EIGEN_DECOMPOSITIONS()
