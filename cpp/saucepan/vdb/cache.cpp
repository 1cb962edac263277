#include "cache.h"
#include "io.h"
#include "../errors.h"

#include <openvdb/openvdb.h>
#include <openvdb/points/AttributeArray.h>
#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/LevelSetFilter.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#include <openvdb/tools/PointIndexGrid.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <cstdio>
#include <mutex>

namespace saucepan {
namespace vdb {

using saucepan::internal::fmt;

namespace {

using internal::ensureInitialized;
using internal::writeAtomically;

/// The ParticleList interface of tools::ParticlesToLevelSet over our arrays; the attribute is the particle index.
struct ParticleList {
    using PosType = openvdb::Vec3R;
    const double* x;
    std::size_t n;
    double radius;
    std::size_t size() const { return n; }
    void getPos(std::size_t i, openvdb::Vec3R& p) const { p = openvdb::Vec3R(x[3 * i], x[3 * i + 1], x[3 * i + 2]); }
    void getPosRad(std::size_t i, openvdb::Vec3R& p, openvdb::Real& r) const
    {
        getPos(i, p);
        r = radius;
    }
    void getAtt(std::size_t i, openvdb::Index32& att) const { att = static_cast<openvdb::Index32>(i); }
};

} // namespace

SurfaceResult writeSurface(const std::string& path, const double* x, const double* v, const float* mix,
                           std::size_t n, const std::vector<std::string>& labels, const SurfaceSettings& s)
{
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    ensureInitialized();
    if (!(s.voxelSize > 0)) throw DomainError("surface.voxel_size: must be > 0 [m], got " + fmt(s.voxelSize));
    if (!(s.erode >= 0 && s.erode < s.halfWidth * s.voxelSize))
        throw DomainError("surface.erode: must be >= 0 and less than the narrow band (" +
                          fmt(s.halfWidth * s.voxelSize) + " m), got " + fmt(s.erode));
    if (!(s.particleRadius > 0))
        throw DomainError("surface.particle_radius: must be > 0 [m], got " + fmt(s.particleRadius));
    const std::size_t k = labels.size();
    auto xform = openvdb::math::Transform::createLinearTransform(s.voxelSize);
    const float background = static_cast<float>(s.halfWidth * s.voxelSize);
    auto surface = openvdb::FloatGrid::create(background);
    surface->setTransform(xform);
    surface->setGridClass(openvdb::GRID_LEVEL_SET);
    surface->setName("surface");

    openvdb::GridCPtrVec grids{surface};
    if (n > 0) {
        openvdb::tools::ParticlesToLevelSet<openvdb::FloatGrid, openvdb::Index32> raster(*surface);
        raster.setRmin(0.0); // keep every particle, however small its sphere is in voxels
        ParticleList list{x, n, s.particleRadius};
        raster.rasterizeSpheres(list);
        raster.finalize(/*prune=*/true);
        auto closest = raster.attributeGrid(); // index of the closest particle per voxel

        // Inside a union of spheres the CSG distance is shallow (to the nearest sphere's own boundary, not to the
        // union's outside), so rebuild a true signed distance band first; only then can it be offset.
        if (s.erode != 0.0) {
            surface = openvdb::tools::levelSetRebuild(*surface, 0.0f, static_cast<float>(s.halfWidth));
            surface->setName("surface");
            surface->setGridClass(openvdb::GRID_LEVEL_SET);
            grids[0] = surface;
        }
        if (s.erode != 0.0 || s.smoothing > 0) {
            openvdb::tools::LevelSetFilter<openvdb::FloatGrid> filter(*surface);
            if (s.erode != 0.0) filter.offset(static_cast<float>(s.erode)); // positive: moves the surface inwards
            for (int i = 0; i < s.smoothing; ++i) filter.meanCurvature();
        }
        auto velocity = openvdb::Vec3fGrid::create(openvdb::Vec3f(0));
        velocity->setTransform(xform);
        velocity->setName("velocity");
        velocity->setVectorType(openvdb::VEC_CONTRAVARIANT_RELATIVE);
        velocity->topologyUnion(*surface);
        std::vector<openvdb::FloatGrid::Ptr> mixes;
        for (const auto& label : labels) {
            auto g = openvdb::FloatGrid::create(0.0f);
            g->setTransform(xform);
            g->setName("mix_" + label);
            g->topologyUnion(*surface);
            mixes.push_back(g);
        }
        auto ca = closest->getConstAccessor();
        auto va = velocity->getAccessor();
        std::vector<openvdb::FloatGrid::Accessor> ma;
        for (auto& g : mixes) ma.push_back(g->getAccessor());
        for (auto it = surface->cbeginValueOn(); it; ++it) {
            const openvdb::Coord c = it.getCoord();
            const openvdb::Index32 idx = ca.getValue(c);
            if (idx >= n) continue; // background: no particle recorded here
            va.setValue(c, openvdb::Vec3f(v[3 * idx], v[3 * idx + 1], v[3 * idx + 2]));
            for (std::size_t j = 0; j < k; ++j) ma[j].setValue(c, mix[idx * k + j]);
        }
        grids.push_back(velocity);
        for (auto& g : mixes) grids.push_back(g);
    }
    openvdb::MetaMap meta;
    meta.insertMeta("creator", openvdb::StringMetadata("saucepan"));
    const auto t1 = Clock::now();
    writeAtomically(path, grids, meta);
    SurfaceResult r;
    r.activeVoxels = surface->activeVoxelCount();
    r.buildSeconds = std::chrono::duration<double>(t1 - t0).count();
    r.writeSeconds = std::chrono::duration<double>(Clock::now() - t1).count();
    return r;
}

std::uint64_t writePoints(const std::string& path, const double* x, const double* v, const float* mix,
                          const std::uint64_t* ids, std::size_t n, const std::vector<std::string>& labels,
                          double voxelSize)
{
    ensureInitialized();
    using namespace openvdb::points;
    if (!(voxelSize > 0)) throw DomainError("points voxel size: must be > 0 [m]");
    const std::size_t k = labels.size();
    auto xform = openvdb::math::Transform::createLinearTransform(voxelSize);
    std::vector<openvdb::Vec3R> pos(n);
    std::vector<openvdb::Vec3f> vel(n);
    std::vector<openvdb::Int64> id(n);
    for (std::size_t i = 0; i < n; ++i) {
        pos[i] = openvdb::Vec3R(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
        vel[i] = openvdb::Vec3f(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
        id[i] = static_cast<openvdb::Int64>(ids[i]);
    }
    PointAttributeVector<openvdb::Vec3R> P(pos);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(P, *xform);
    auto grid = createPointDataGrid<NullCodec, PointDataGrid>(*index, P, *xform);
    grid->setName("particles");
    auto& tree = grid->tree();
    appendAttribute<openvdb::Vec3f>(tree, "v");
    populateAttribute<PointDataTree, openvdb::tools::PointIndexTree, PointAttributeVector<openvdb::Vec3f>>(
        tree, index->tree(), "v", PointAttributeVector<openvdb::Vec3f>(vel));
    appendAttribute<openvdb::Int64>(tree, "id");
    populateAttribute<PointDataTree, openvdb::tools::PointIndexTree, PointAttributeVector<openvdb::Int64>>(
        tree, index->tree(), "id", PointAttributeVector<openvdb::Int64>(id));
    for (std::size_t j = 0; j < k; ++j) {
        std::vector<float> m(n);
        for (std::size_t i = 0; i < n; ++i) m[i] = mix[i * k + j];
        const std::string name = "mix_" + labels[j];
        appendAttribute<float>(tree, name);
        populateAttribute<PointDataTree, openvdb::tools::PointIndexTree, PointAttributeVector<float>>(
            tree, index->tree(), name, PointAttributeVector<float>(m));
    }
    openvdb::MetaMap meta;
    meta.insertMeta("creator", openvdb::StringMetadata("saucepan"));
    writeAtomically(path, {grid}, meta);
    return pointCount(tree);
}

PointsData readPoints(const std::string& path, const std::string& gridName)
{
    ensureInitialized();
    using namespace openvdb::points;
    PointDataGrid::Ptr grid;
    try {
        openvdb::io::File file(path);
        file.open();
        auto base = file.readGrid(gridName);
        file.close();
        grid = openvdb::GridBase::grid<PointDataGrid>(base);
    } catch (const openvdb::Exception& e) {
        throw IoError("cannot read '" + path + "': " + e.what());
    }
    if (!grid) throw IoError("'" + path + "': grid '" + gridName + "' is not a PointDataGrid");
    PointsData out;
    auto leaf0 = grid->tree().cbeginLeaf();
    if (!leaf0) return out;
    const AttributeSet::Descriptor& desc = leaf0->attributeSet().descriptor();
    std::vector<std::pair<std::string, std::size_t>> mixAttrs;
    for (const auto& [name, index] : desc.map())
        if (name.rfind("mix_", 0) == 0) mixAttrs.emplace_back(name, index);
    std::sort(mixAttrs.begin(), mixAttrs.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    for (const auto& m : mixAttrs) out.labels.push_back(m.first.substr(4));
    const std::size_t k = mixAttrs.size();
    const std::size_t iv = desc.find("v"), iid = desc.find("id");
    const auto& xform = grid->transform();
    for (auto leaf = grid->tree().cbeginLeaf(); leaf; ++leaf) {
        AttributeHandle<openvdb::Vec3f> P(leaf->constAttributeArray("P"));
        std::unique_ptr<AttributeHandle<openvdb::Vec3f>> V;
        std::unique_ptr<AttributeHandle<openvdb::Int64>> I;
        if (iv != AttributeSet::INVALID_POS)
            V = std::make_unique<AttributeHandle<openvdb::Vec3f>>(leaf->constAttributeArray(iv));
        if (iid != AttributeSet::INVALID_POS)
            I = std::make_unique<AttributeHandle<openvdb::Int64>>(leaf->constAttributeArray(iid));
        std::vector<std::unique_ptr<AttributeHandle<float>>> M;
        for (const auto& m : mixAttrs)
            M.push_back(std::make_unique<AttributeHandle<float>>(leaf->constAttributeArray(m.second)));
        for (auto it = leaf->beginIndexOn(); it; ++it) {
            const openvdb::Vec3d w = xform.indexToWorld(P.get(*it) + it.getCoord().asVec3d());
            out.x.insert(out.x.end(), {w[0], w[1], w[2]});
            const openvdb::Vec3f vel = V ? V->get(*it) : openvdb::Vec3f(0);
            out.v.insert(out.v.end(), {vel[0], vel[1], vel[2]});
            out.id.push_back(I ? I->get(*it) : -1);
            for (std::size_t j = 0; j < k; ++j) out.mix.push_back(M[j]->get(*it));
        }
    }
    return out;
}

LevelSetData readLevelSet(const std::string& path, const std::string& gridName, bool insideOnly)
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
        auto base = file.readGrid(gridName);
        file.close();
        grid = openvdb::GridBase::grid<openvdb::FloatGrid>(base);
    } catch (const openvdb::Exception& e) {
        throw IoError("cannot read '" + path + "': " + e.what());
    }
    if (!grid) throw IoError("'" + path + "': grid '" + gridName + "' is not a FloatGrid");
    LevelSetData out;
    out.voxelSize = grid->voxelSize()[0];
    out.isLevelSet = grid->getGridClass() == openvdb::GRID_LEVEL_SET;
    const auto& xform = grid->transform();
    const std::size_t n = grid->activeVoxelCount();
    out.x.reserve(3 * n);
    out.phi.reserve(n);
    for (auto it = grid->cbeginValueOn(); it; ++it) {
        const float value = *it;
        if (insideOnly && !(value < 0.0f)) continue;
        if (it.isVoxelValue()) {
            const openvdb::Vec3d w = xform.indexToWorld(it.getCoord());
            out.x.insert(out.x.end(), {w[0], w[1], w[2]});
            out.phi.push_back(value);
        } else { // an active tile: every voxel of it
            const openvdb::CoordBBox box = it.getBoundingBox();
            for (auto c = box.begin(); c; ++c) {
                const openvdb::Vec3d w = xform.indexToWorld(*c);
                out.x.insert(out.x.end(), {w[0], w[1], w[2]});
                out.phi.push_back(value);
            }
        }
    }
    return out;
}

} // namespace vdb
} // namespace saucepan
