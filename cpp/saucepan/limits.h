/// @file limits.h
/// @brief Limits of the core that the Python layer checks too (bound as saucepan._core.MAX_CONSTITUENTS), so that
///        both sides enforce one number.
#pragma once

#include <cstddef>

namespace saucepan {

/// @brief The most constituents one scene may hold. The solver keeps each particle's mixing ratios in fixed-size
///        stack arrays of this length on its hot paths (G2P's eq. 44 gather, the blend of the parameters), so the
///        limit is checked once, when a Simulation is built.
constexpr std::size_t kMaxConstituents = 8;

} // namespace saucepan
