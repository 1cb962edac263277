/// @file io.cpp
/// @brief The internal helpers of io.h: OpenVDB's initialisation, atomic file writes that poll a CancelToken, and
///        reading one FloatGrid of a file.
#include "io.h"
#include "../errors.h"

#include <openvdb/io/Archive.h>
#include <openvdb/openvdb.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>

namespace saucepan {
namespace vdb {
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

openvdb::FloatGrid::Ptr readFloatGrid(const std::string& path, const std::string& gridName)
{
    ensureInitialized();
    openvdb::FloatGrid::Ptr grid;
    try {
        openvdb::io::File file(path);
        file.open();
        if (!file.hasGrid(gridName)) {
            file.close();
            throw IoError("'" + path + "': has no grid '" + gridName + "'");
        }
        grid = openvdb::GridBase::grid<openvdb::FloatGrid>(file.readGrid(gridName));
        file.close();
    } catch (const openvdb::Exception& e) {
        throw IoError("cannot read '" + path + "': " + e.what());
    }
    if (!grid) throw IoError("'" + path + "': grid '" + gridName + "' is not a FloatGrid");
    return grid;
}

} // namespace internal
} // namespace vdb
} // namespace saucepan
