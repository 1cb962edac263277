/// @file io.h
/// @brief Internal helpers shared by the OpenVDB translation units (levelset.cpp, cache.cpp).
#pragma once

#include <openvdb/openvdb.h>

#include <string>

namespace saucepan {
namespace vdb {
namespace internal {

/// @brief openvdb::initialize(), once per process.
void ensureInitialized();

/// @brief Write @a grids to @a path through a temporary file renamed into place; throws IoError.
void writeAtomically(const std::string& path, const openvdb::GridCPtrVec& grids,
                     const openvdb::MetaMap& meta = openvdb::MetaMap());

} // namespace internal
} // namespace vdb
} // namespace saucepan
