#include "levelset.h"
#include "io.h"
#include "../errors.h"

#include <openvdb/io/Archive.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Interpolation.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>

namespace saucepan {
namespace vdb {

using saucepan::internal::fmt;

namespace internal {

void ensureInitialized()
{
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

namespace {
/// io::File's format exactly (seekable: grid offsets are written, so readers can load one grid lazily), but into a
/// stream we own. io::Stream would write the stream variant without offsets.
class SeekableWriter : public openvdb::io::Archive {
public:
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) const
    {
        openvdb::io::Archive::write(os, grids, /*seekable=*/true, meta);
    }
};

/// A stream buffer that polls a CancelToken before passing each write (at most a MiB at a time) to @a inner, and
/// every seek straight on.
class PollingBuffer : public std::streambuf {
public:
    PollingBuffer(std::streambuf* inner, const CancelToken* cancel) : mInner(inner), mCancel(cancel) {}

protected:
    std::streamsize xsputn(const char* s, std::streamsize n) override
    {
        constexpr std::streamsize kChunk = 1 << 20;
        std::streamsize done = 0;
        while (done < n) {
            checkCancel(mCancel, "writing");
            const std::streamsize chunk = std::min(kChunk, n - done);
            const std::streamsize wrote = mInner->sputn(s + done, chunk);
            done += wrote;
            if (wrote < chunk) break; // a failed write: the stream's state says so
        }
        return done;
    }
    int_type overflow(int_type c) override
    {
        if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
        checkCancel(mCancel, "writing");
        return mInner->sputc(traits_type::to_char_type(c));
    }
    int sync() override { return mInner->pubsync(); }
    // OpenVDB's seekable format goes back to write each grid's offsets (tellp, seekp): passed on, as this buffer
    // holds nothing of its own
    pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode which) override
    {
        return mInner->pubseekoff(off, dir, which);
    }
    pos_type seekpos(pos_type pos, std::ios_base::openmode which) override { return mInner->pubseekpos(pos, which); }

private:
    std::streambuf* mInner;
    const CancelToken* mCancel;
};

std::string writeErrorText(int err)
{
    return err == EFBIG ? "file too large (a size limit or a full disk)"
           : err == ENOSPC ? "no space left on the disk" : std::strerror(err);
}
} // namespace

void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write,
                         const CancelToken* cancel)
{
    // Our own stream, not io::File's hidden one, so that a failed write (a full disk, a size limit) is seen: the
    // stream throws on a failed write (badbit), and only a complete file is renamed into place. A stop (Cancelled,
    // from the polling buffer, through OpenVDB's writer) deletes the temporary file too.
    const std::string tmp = path + ".tmp";
    auto fail = [&](const std::string& why) {
        std::remove(tmp.c_str());
        throw IoError("cannot write '" + path + "': " + why);
    };
    {
        std::filebuf file;
        if (!file.open(tmp, std::ios::out | std::ios::binary | std::ios::trunc)) fail(std::strerror(errno));
        PollingBuffer polling(&file, cancel);
        std::ostream os(&polling);
        os.exceptions(std::ios::badbit); // a failed write throws, and so does a stop, through OpenVDB's writer
        try {
            write(os);
            os.flush();
            errno = 0;
            if (!file.close()) fail(writeErrorText(errno ? errno : EIO));
        } catch (const std::ios_base::failure&) {
            const int err = errno ? errno : EIO;
            file.close();
            fail(writeErrorText(err));
        } catch (const openvdb::Exception& e) {
            file.close();
            fail(e.what());
        } catch (...) { // Cancelled, or anything else: no half-written file is left
            file.close();
            std::remove(tmp.c_str());
            throw;
        }
    }
    if (stopRequested(cancel)) { // a stop that came during the last write: the file is complete but not kept
        std::remove(tmp.c_str());
        checkCancel(cancel, "writing");
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        std::remove(tmp.c_str());
        throw IoError("cannot rename '" + tmp + "' to '" + path + "': " + why);
    }
}

void writeAtomically(const std::string& path, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta,
                     const CancelToken* cancel)
{
    writeFileAtomically(path, [&](std::ostream& os) { SeekableWriter().writeTo(os, grids, meta); }, cancel);
}

} // namespace internal

using internal::ensureInitialized;

std::uint64_t writeSphereLevelSet(const std::string& path, const std::string& gridName, const double center[3],
                                  double radius, double voxelSize, double halfWidth)
{
    ensureInitialized();
    if (!(radius > 0)) throw DomainError("sphere: radius must be > 0 [m], got " + fmt(radius));
    if (!(voxelSize > 0)) throw DomainError("sphere: voxel size must be > 0 [m], got " + fmt(voxelSize));
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        static_cast<float>(radius), openvdb::Vec3f(center[0], center[1], center[2]), static_cast<float>(voxelSize),
        static_cast<float>(halfWidth));
    grid->setName(gridName);
    internal::writeAtomically(path, {grid});
    return grid->activeVoxelCount();
}

std::vector<std::string> gridNames(const std::string& path)
{
    ensureInitialized();
    std::vector<std::string> names;
    try {
        openvdb::io::File file(path);
        file.open();
        for (auto it = file.beginName(); it != file.endName(); ++it) names.push_back(it.gridName());
        file.close();
    } catch (const openvdb::Exception& e) {
        throw IoError("cannot read '" + path + "': " + e.what());
    }
    return names;
}

std::string libraryVersion() { return openvdb::getLibraryVersionString(); }

std::shared_ptr<mpm::GridSdf> meshToSdf(const std::vector<double>& vertices, const std::vector<int>& triangles,
                                        double voxel, const CancelToken* cancel)
{
    ensureInitialized();
    if (!(voxel > 0)) throw DomainError("mesh: voxel size must be > 0 [m], got " + fmt(voxel));
    if (vertices.size() % 3 != 0 || vertices.empty()) throw DomainError("mesh: vertices must be an (n, 3) array");
    if (triangles.size() % 3 != 0 || triangles.empty()) throw DomainError("mesh: triangles must be an (n, 3) array");
    const int nv = static_cast<int>(vertices.size() / 3);
    auto xform = openvdb::math::Transform::createLinearTransform(voxel);
    std::vector<openvdb::Vec3s> pts(nv);
    mpm::Vec3 lo = mpm::Vec3::Constant(1e300), hi = -lo;
    for (int i = 0; i < nv; ++i) {
        const mpm::Vec3 p(vertices[3 * i], vertices[3 * i + 1], vertices[3 * i + 2]);
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
        pts[i] = openvdb::Vec3s(p[0], p[1], p[2]); // world space, as the function takes them
    }
    std::vector<openvdb::Vec3I> tris(triangles.size() / 3);
    for (std::size_t t = 0; t < tris.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            const int v = triangles[3 * t + k];
            if (v < 0 || v >= nv)
                throw DomainError("mesh: triangle " + std::to_string(t) + " names vertex " + std::to_string(v) +
                                  ", but there are " + std::to_string(nv));
        }
        tris[t] = openvdb::Vec3I(triangles[3 * t], triangles[3 * t + 1], triangles[3 * t + 2]);
    }
    const std::vector<openvdb::Vec4I> quads;
    const float exterior = 4.0f; // [voxels]
    const float interior = static_cast<float>((hi - lo).maxCoeff() / voxel + 2); // fill the whole inside
    internal::Interrupter interrupter(cancel); // meshToVolume polls it through its passes and the inside's fill
    auto grid = openvdb::tools::meshToSignedDistanceField<openvdb::FloatGrid>(interrupter, *xform, pts, tris, quads,
                                                                                exterior, interior);
    checkCancel(cancel, "mesh voxelisation");
    const double margin = 3 * voxel;
    const mpm::Vec3 origin = lo - mpm::Vec3::Constant(margin);
    int n[3];
    for (int a = 0; a < 3; ++a) n[a] = static_cast<int>(std::ceil((hi[a] - lo[a] + 2 * margin) / voxel)) + 1;
    std::vector<float> values(static_cast<std::size_t>(n[0]) * n[1] * n[2]);
    auto acc = grid->getConstAccessor();
    for (int k = 0; k < n[2]; ++k) {
        checkCancel(cancel, "mesh voxelisation");
        for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i) {
                const openvdb::Vec3d w(origin[0] + i * voxel, origin[1] + j * voxel, origin[2] + k * voxel);
                values[(static_cast<std::size_t>(k) * n[1] + j) * n[0] + i] =
                    openvdb::tools::BoxSampler::sample(acc, xform->worldToIndex(w));
            }
    }
    return std::make_shared<mpm::GridSdf>(origin, voxel, n[0], n[1], n[2], std::move(values),
                                          static_cast<double>(grid->background()));
}

} // namespace vdb
} // namespace saucepan
