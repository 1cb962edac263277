/// @file io.h
/// @brief Internal helpers shared by the OpenVDB translation units of vdb/ (defined in io.cpp); the one header of the
///        core that includes OpenVDB's, so only those translation units include it.
#pragma once

#include "../errors.h"

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <functional>
#include <ostream>
#include <string>

namespace saucepan {
namespace vdb {
namespace internal {

/// @brief openvdb::initialize(), once per process.
void ensureInitialized();

/// @brief OpenVDB's interrupter (polled by the tools that take one: Filter, LevelSetTracker, meshToVolume) on our
///        CancelToken; a tool that sees it returns early with a partial result, which the caller throws away by
///        calling checkCancel right after.
struct Interrupter final : openvdb::util::NullInterrupter {
    explicit Interrupter(const CancelToken* t) : token(t) {}
    bool wasInterrupted(int /*percent*/ = -1) override { return stopRequested(token); }
    const CancelToken* token;
};

/// @brief Write the bytes @a write puts on a stream to @a path through a temporary file (`path.tmp`) renamed into
///        place; the stream's state is checked after the last byte and after close, so a full disk or a size limit
///        is an IoError naming the file, and only a complete file is ever renamed into place. openvdb::Exception
///        thrown by @a write becomes an IoError too. @a cancel (may be null) is polled at every write to the stream,
///        at most every MiB: a stop throws Cancelled and deletes the temporary file.
void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write,
                         const CancelToken* cancel = nullptr);

/// @brief Write @a grids to @a path through a temporary file renamed into place; throws IoError (or Cancelled, as
///        writeFileAtomically).
void writeAtomically(const std::string& path, const openvdb::GridCPtrVec& grids,
                     const openvdb::MetaMap& meta = openvdb::MetaMap(), const CancelToken* cancel = nullptr);

/// @brief FloatGrid @a gridName of the file at @a path; throws IoError if it cannot be read, lacks the grid or the
///        grid is not a FloatGrid.
openvdb::FloatGrid::Ptr readFloatGrid(const std::string& path, const std::string& gridName);

} // namespace internal
} // namespace vdb
} // namespace saucepan
