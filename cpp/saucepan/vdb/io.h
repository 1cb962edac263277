/// @file io.h
/// @brief Internal helpers shared by the OpenVDB translation units (levelset.cpp, cache.cpp).
#pragma once

#include <openvdb/openvdb.h>

#include <functional>
#include <ostream>
#include <string>

namespace saucepan {
namespace vdb {
namespace internal {

/// @brief openvdb::initialize(), once per process.
void ensureInitialized();

/// @brief Write the bytes @a write puts on a stream to @a path through a temporary file (`path.tmp`) renamed into
///        place; the stream's state is checked after the last byte and after close, so a full disk or a size limit
///        is an IoError naming the file, and only a complete file is ever renamed into place. openvdb::Exception
///        thrown by @a write becomes an IoError too.
void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write);

/// @brief Write @a grids to @a path through a temporary file renamed into place; throws IoError.
void writeAtomically(const std::string& path, const openvdb::GridCPtrVec& grids,
                     const openvdb::MetaMap& meta = openvdb::MetaMap());

} // namespace internal
} // namespace vdb
} // namespace saucepan
