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

/// @brief A grid that frees its nodes without allocating. OpenVDB's ~Tree calls Tree::clear, which first gathers
///        the tree's nodes into a std::vector: destroying a grid allocates, and a std::bad_alloc there leaves a
///        noexcept destructor, so the process dies of SIGABRT ("terminate called after throwing an instance of
///        'std::bad_alloc'"). Seen when surfacing ran out of memory just as boxMaximum dropped a copy, or while the
///        grids of a failed surfacing unwound. This deleter first frees the nodes by RootNode::clear, which only
///        deletes, so that ~Tree then finds nothing to gather; a tree shared with another grid is left to ~Tree.
struct FreeNodesFirst {
    template <typename GridT> void operator()(GridT* grid) const noexcept
    {
        // the grid's own pointer and this copy: no other grid shares the tree
        if (grid->constTreePtr().use_count() == 2) grid->tree().root().clear();
        delete grid;
    }
};

/// @brief An empty grid of background @a background whose destruction cannot throw (FreeNodesFirst).
template <typename GridT>
typename GridT::Ptr makeOwnedGrid(const typename GridT::ValueType& background = typename GridT::ValueType())
{
    return typename GridT::Ptr(new GridT(background), FreeNodesFirst{});
}

/// @brief A deep copy of @a grid whose destruction cannot throw (FreeNodesFirst).
template <typename GridT> typename GridT::Ptr ownedCopy(const GridT& grid)
{
    return typename GridT::Ptr(new GridT(grid), FreeNodesFirst{});
}

} // namespace internal
} // namespace vdb
} // namespace saucepan
