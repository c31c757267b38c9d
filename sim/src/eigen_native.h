#pragma once
// Eigen for the sources built with -march=native (synthesis, hardware). Renaming the namespace gives
// these instantiations their own symbols, so they can never be merged with core's baseline-ISA copies
// (which would run AVX code with 16-byte alignment, or the reverse). Include this instead of <Eigen/...>.
#define Eigen r2s2_sim_native_eigen
#include <Eigen/Dense>
