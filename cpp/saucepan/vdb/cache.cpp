#include "cache.h"
#include "io.h"
#include "../errors.h"

#include <openvdb/openvdb.h>
#include <openvdb/points/AttributeArray.h>
#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/Filter.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetMeasure.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/PointIndexGrid.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <unordered_map>
#ifdef _OPENMP
#include <omp.h>
#else
inline int omp_get_num_threads() { return 1; }
inline int omp_get_thread_num() { return 0; }
#endif
#include <memory>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace saucepan {
namespace vdb {

using saucepan::internal::fmt;

namespace {

using internal::ensureInitialized;
using internal::Interrupter;
using internal::writeAtomically;

/// Adds @a value times the trilinear weights of index-space point @a u to the 8 voxels around it (voxel centres at
/// integer index coordinates).
template <typename Accessor, typename T> void splatTrilinear(Accessor& acc, const openvdb::Vec3d& u, const T& value)
{
    const openvdb::Coord base(static_cast<int>(std::floor(u[0])), static_cast<int>(std::floor(u[1])),
                              static_cast<int>(std::floor(u[2])));
    const openvdb::Vec3d f = u - base.asVec3d();
    for (int c = 0; c < 8; ++c) {
        const double w = ((c & 1) ? f[0] : 1 - f[0]) * ((c & 2) ? f[1] : 1 - f[1]) * ((c & 4) ? f[2] : 1 - f[2]);
        const openvdb::Coord q = base.offsetBy(c & 1, (c >> 1) & 1, (c >> 2) & 1);
        acc.setValue(q, acc.getValue(q) + T(value * static_cast<float>(w)));
    }
}

/// Passes of a 3-tap box filter (tools::Filter::mean, width 1) whose combined variance is closest to a Gaussian of
/// standard deviation @a sigma voxels: each pass adds 2/3 voxel^2.
int boxPasses(double sigma) { return std::max(0, static_cast<int>(std::lround(sigma * sigma / (2.0 / 3.0)))); }

/// The level t of the smoothed volume fraction at which the region {fog > t} holds as many voxels as the fog
/// sums to (the particles' volume in voxels); bounded to [lo, hi].
float volumeLevel(const openvdb::FloatGrid& fog, double total, float lo, float hi)
{
    std::vector<float> values;
    values.reserve(fog.activeVoxelCount());
    for (auto it = fog.cbeginValueOn(); it; ++it) values.push_back(*it);
    const std::size_t want = static_cast<std::size_t>(std::llround(total));
    if (values.empty() || want == 0) return 0.5f;
    if (want >= values.size()) return lo;
    std::nth_element(values.begin(), values.begin() + want, values.end(), std::greater<float>());
    return std::clamp(values[want], lo, hi);
}

/// The largest (or, with @a smallest, the smallest) value within @a r voxels along each axis (a separable box
/// maximum or minimum), on @a in's active voxels; inactive neighbours count with the background value.
openvdb::FloatGrid::Ptr boxMaximum(const openvdb::FloatGrid& in, int r, bool smallest = false,
                                   const CancelToken* cancel = nullptr)
{
    auto cur = in.deepCopy();
    for (int a = 0; a < 3; ++a) {
        auto next = cur->deepCopy();
        openvdb::tree::LeafManager<openvdb::FloatTree> leaves(next->tree());
        leaves.foreach([&](openvdb::FloatTree::LeafNodeType& leaf, std::size_t) {
            if (stopRequested(cancel)) return; // the caller checks after: the result is thrown away
            auto acc = cur->getConstAccessor();
            for (auto it = leaf.beginValueOn(); it; ++it) {
                openvdb::Coord c = it.getCoord();
                float m = *it;
                for (int o = -r; o <= r; ++o) {
                    openvdb::Coord q = c;
                    q[a] += o;
                    m = smallest ? std::min(m, acc.getValue(q)) : std::max(m, acc.getValue(q));
                }
                it.setValue(m);
            }
        });
        checkCancel(cancel, "surfacing");
        cur = next;
    }
    return cur;
}

/// FloatGrid @a gridName of the file at @a path; throws IoError if it cannot be read or is not a FloatGrid.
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

template <typename GridT> typename GridT::Ptr makeGrid(const openvdb::math::Transform::Ptr& xform,
                                                       const std::string& name)
{
    auto g = GridT::create();
    g->setTransform(xform);
    g->setName(name);
    return g;
}

} // namespace

SurfaceResult writeSurface(const std::string& path, const double* x, const double* v, const float* mix,
                           std::size_t n, const std::vector<std::string>& labels, const SurfaceSettings& s,
                           const CancelToken* cancel)
{
    using Clock = std::chrono::steady_clock;
    using openvdb::Coord;
    using openvdb::FloatGrid;
    using openvdb::Vec3d;
    using openvdb::Vec3f;
    const auto t0 = Clock::now();
    ensureInitialized();
    if (!(s.voxelSize > 0)) throw DomainError("surfacing.voxel_size: must be > 0 [m], got " + fmt(s.voxelSize));
    if (!(s.particleSpacing > 0))
        throw DomainError("surfacing: the particle spacing must be > 0 [m], got " + fmt(s.particleSpacing));
    if (!(s.smoothingRadius >= 0))
        throw DomainError("surfacing.smoothing_radius: must be >= 0 [m], got " + fmt(s.smoothingRadius));
    if (!(s.halfWidth >= 1)) throw DomainError("surfacing.half_width: must be >= 1 [voxels], got " + fmt(s.halfWidth));
    const std::size_t k = labels.size();
    const double vs = s.voxelSize;
    auto xform = openvdb::math::Transform::createLinearTransform(vs);
    const float background = static_cast<float>(s.halfWidth * vs);
    auto surface = FloatGrid::create(background);
    surface->setTransform(xform);
    surface->setGridClass(openvdb::GRID_LEVEL_SET);
    surface->setName("surface");
    SurfaceResult r;
    r.particleVolume = static_cast<double>(n) * std::pow(s.particleSpacing, 3);

    // 1. The particles' volume fraction and their density-weighted velocity and mixture, on a grid of twice the
    //    voxel size (the smoothing is wider than a voxel, so the coarse grid loses nothing and is 8 times smaller).
    const double h = 2 * vs; // [m]
    auto coarseXform = openvdb::math::Transform::createLinearTransform(h);
    auto fog = makeGrid<FloatGrid>(coarseXform, "fog");
    auto momentum = makeGrid<openvdb::Vec3fGrid>(coarseXform, "momentum");
    std::vector<FloatGrid::Ptr> mixSums;
    for (std::size_t j = 0; j < k; ++j) mixSums.push_back(makeGrid<FloatGrid>(coarseXform, "m"));
    const float cellVolume = static_cast<float>(std::pow(s.particleSpacing / h, 3)); // a particle, in voxels of h
    {
        auto fa = fog->getAccessor();
        auto ma = momentum->getAccessor();
        std::vector<FloatGrid::Accessor> xa;
        for (auto& g : mixSums) xa.push_back(g->getAccessor());
        for (std::size_t i = 0; i < n; ++i) {
            if (i % 65536 == 0) checkCancel(cancel, "surfacing");
            const Vec3d u(x[3 * i] / h, x[3 * i + 1] / h, x[3 * i + 2] / h);
            splatTrilinear(fa, u, cellVolume);
            splatTrilinear(ma, u, Vec3f(v[3 * i], v[3 * i + 1], v[3 * i + 2]) * cellVolume);
            for (std::size_t j = 0; j < k; ++j) splatTrilinear(xa[j], u, mix[i * k + j] * cellVolume);
        }
    }
    const double total = n * static_cast<double>(cellVolume);

    // 2. Gaussian smoothing (iterated box filters) over the region it reaches.
    const int passes = boxPasses(s.smoothingRadius / h);
    const int reach = std::max(passes, 1) + static_cast<int>(std::ceil(s.halfWidth * vs / h)) + 1; // [coarse voxels]
    Interrupter interrupter(cancel); // OpenVDB's filters and tracker poll it
    using FloatFilter = openvdb::tools::Filter<FloatGrid, FloatGrid, Interrupter>;
    openvdb::tools::dilateActiveValues(fog->tree(), reach, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::EXPAND_TILES);
    checkCancel(cancel, "surfacing");
    momentum->tree().topologyUnion(fog->tree());
    for (auto& g : mixSums) g->tree().topologyUnion(fog->tree());
    checkCancel(cancel, "surfacing");
    if (passes > 0) {
        FloatFilter(*fog, &interrupter).mean(1, passes);
        checkCancel(cancel, "surfacing");
        openvdb::tools::Filter<openvdb::Vec3fGrid, FloatGrid, Interrupter>(*momentum, &interrupter).mean(1, passes);
        checkCancel(cancel, "surfacing");
        for (auto& g : mixSums) {
            FloatFilter(*g, &interrupter).mean(1, passes);
            checkCancel(cancel, "surfacing");
        }
    }

    // 3. The level whose region holds the particles' volume (or 1/2, where a flat filled face lies).
    const float level = s.keepVolume ? volumeLevel(*fog, total, 0.2f, 0.8f) : 0.5f;
    r.level = level;
    // Thin parts (a sheet or strand a particle or two thick) never reach the bulk's level once smoothed: there the
    // level is a fixed fraction of the largest smoothed fraction nearby (within two smoothing radii), so that they
    // show, at about their own thickness. That local level is then eroded (its smallest value within two
    // smoothing radii), so that a sheet joining a thick body keeps its low level up to the body's own surface:
    // without it, a sheet one spacing thick overhanging a block was cut off by a 2 mm crack along the block's
    // edge (12% of its columns empty; docs/surfacing.md).
    const int peakReach = std::max(1, static_cast<int>(std::ceil(2 * s.smoothingRadius / h - 1e-9)));
    const int erodeReach = std::max(1, static_cast<int>(std::ceil(2 * s.smoothingRadius / h - 1e-9)));
    constexpr float kThinLevel = 0.8f;    // of the nearby peak [-]
    constexpr float kPassOn = 0.25f;      // of the local level: where the fog is below it, no thin part [-]
    constexpr float kLowestLevel = 0.05f; // below it (a lone particle's peak is ~0.04), nothing shows [-]
    auto localLevel = boxMaximum(*fog, peakReach, /*smallest=*/false, cancel);
    localLevel->tree().root().setBackground(level, /*updateChildNodes=*/true);
    {
        auto fa = fog->getConstAccessor();
        for (auto it = localLevel->beginValueOn(); it; ++it) {
            const float l = std::max(kLowestLevel, std::min(level, kThinLevel * *it));
            // only a thin part and its near outside (fog above a quarter of its level) pass their low level on:
            // elsewhere the bulk's level stays, so that the low levels of the faint fringe far outside a thick
            // body do not creep onto its faces (they moved a flat face out by 0.2 spacings)
            it.setValue(fa.getValue(it.getCoord()) >= kPassOn * l ? l : level);
        }
    }
    localLevel = boxMaximum(*localLevel, erodeReach, /*smallest=*/true, cancel);
    FloatFilter(*localLevel, &interrupter).mean(1, std::max(passes, 1));
    checkCancel(cancel, "surfacing");
    std::uint64_t insideCount = 0;
    for (auto it = fog->cbeginValueOn(); it; ++it) insideCount += *it > level;
    r.enclosedVolume = static_cast<double>(insideCount) * h * h * h;

    // 4. A first signed distance, (level - fog) / |grad fog|, on the fine voxels near the level, then the exact
    //    distance by LevelSetTracker normalisation, and the inside's sign by flood fill.
    if (n > 0 && fog->activeVoxelCount() > 0) {
        std::vector<Coord> coarse;
        coarse.reserve(fog->activeVoxelCount());
        for (auto it = fog->cbeginValueOn(); it; ++it)
            if (it.isVoxelValue()) coarse.push_back(it.getCoord());
        const double bandWorld = (s.halfWidth + 1) * vs; // [m]
        std::vector<std::vector<std::pair<Coord, float>>> found(1);
#pragma omp parallel
        {
#pragma omp single
            found.resize(static_cast<std::size_t>(omp_get_num_threads()));
            auto& mine = found[static_cast<std::size_t>(omp_get_thread_num())];
            auto fa = fog->getConstAccessor();
            auto pa = localLevel->getConstAccessor();
#pragma omp for schedule(dynamic, 1024)
            for (long long c = 0; c < static_cast<long long>(coarse.size()); ++c) {
                if (stopRequested(cancel)) continue; // (no break out of an OpenMP loop) checked after it
                const Coord cc = coarse[static_cast<std::size_t>(c)];
                const float f0 = fa.getValue(cc);
                // the gradient of fog [1/m] at the coarse voxel bounds how far away the level can be
                const Vec3d g((fa.getValue(cc.offsetBy(1, 0, 0)) - fa.getValue(cc.offsetBy(-1, 0, 0))) / (2 * h),
                              (fa.getValue(cc.offsetBy(0, 1, 0)) - fa.getValue(cc.offsetBy(0, -1, 0))) / (2 * h),
                              (fa.getValue(cc.offsetBy(0, 0, 1)) - fa.getValue(cc.offsetBy(0, 0, -1))) / (2 * h));
                const double gl = g.length();
                const float l0 = pa.getValue(cc);
                if (std::abs(f0 - l0) > gl * (bandWorld + 2 * h) + 1e-6) continue; // no level nearby
                for (int q = 0; q < 8; ++q) {
                    const Coord fc(2 * cc[0] + (q & 1), 2 * cc[1] + ((q >> 1) & 1), 2 * cc[2] + ((q >> 2) & 1));
                    const Vec3d u = fc.asVec3d() * 0.5; // the fine voxel's centre in coarse index space
                    const float ff = openvdb::tools::BoxSampler::sample(fa, u);
                    const float lf = openvdb::tools::BoxSampler::sample(pa, u);
                    const double phi = (lf - ff) / std::max(gl, 1e-3 / h);
                    if (std::abs(phi) <= bandWorld) mine.emplace_back(fc, static_cast<float>(phi));
                }
            }
        }
        checkCancel(cancel, "surfacing");
        {
            auto sa = surface->getAccessor();
            for (const auto& list : found)
                for (const auto& [c, phi] : list) sa.setValue(c, phi);
        }
        checkCancel(cancel, "surfacing");
        if (surface->activeVoxelCount() > 0) {
            // (level - fog) / |grad fog| is a distance to first order; three normalisation passes of
            // LevelSetTracker make |grad phi| = 1 across the band (fast sweeping, tools::sdfToSdf, measured worse:
            // faceted spheres from the coarse first guess)
            openvdb::tools::LevelSetTracker<FloatGrid, Interrupter> tracker(*surface, &interrupter);
            tracker.setNormCount(3);
            tracker.normalize();
            checkCancel(cancel, "surfacing");
            for (auto it = surface->beginValueOn(); it; ++it) // the band: halfWidth voxels each side
                if (!(std::abs(*it) <= background)) {
                    it.setValue(*it > 0 ? background : -background);
                    it.setValueOff();
                }
            openvdb::tools::signedFloodFill(surface->tree());
            openvdb::tools::pruneLevelSet(surface->tree());
            checkCancel(cancel, "surfacing");
            surface->setName("surface");
            surface->setGridClass(openvdb::GRID_LEVEL_SET);
        }
    }
    openvdb::GridCPtrVec grids{surface};

    // 5. Velocity and mixture: the smoothed sums over the smoothed fraction, sampled at every voxel of the band.
    //    Written without particles too (then empty), so that every surface file has the same grids.
    {
        auto velocity = makeGrid<openvdb::Vec3fGrid>(xform, "velocity");
        velocity->setVectorType(openvdb::VEC_CONTRAVARIANT_RELATIVE);
        velocity->tree().topologyUnion(surface->tree());
        std::vector<FloatGrid::Ptr> mixes;
        for (const auto& label : labels) {
            auto g = makeGrid<FloatGrid>(xform, "mix_" + label);
            g->tree().topologyUnion(surface->tree());
            mixes.push_back(g);
        }
        openvdb::tree::LeafManager<openvdb::FloatTree> leaves(surface->tree());
        const float floor = 1e-4f; // fractions below this carry no average
        leaves.foreach([&](const openvdb::FloatTree::LeafNodeType& leaf, std::size_t) {
            if (stopRequested(cancel)) return; // checked after
            auto fa = fog->getConstAccessor();
            auto ma = momentum->getConstAccessor();
            std::vector<FloatGrid::ConstAccessor> xa;
            for (auto& g : mixSums) xa.push_back(g->getConstAccessor());
            auto* vl = velocity->tree().probeLeaf(leaf.origin());
            std::vector<openvdb::FloatTree::LeafNodeType*> ml;
            for (auto& g : mixes) ml.push_back(g->tree().probeLeaf(leaf.origin()));
            for (auto it = leaf.cbeginValueOn(); it; ++it) {
                const Vec3d u = it.getCoord().asVec3d() * 0.5;
                const float w = std::max(openvdb::tools::BoxSampler::sample(fa, u), floor);
                if (vl) vl->setValueOnly(it.pos(), openvdb::tools::BoxSampler::sample(ma, u) / w);
                for (std::size_t j = 0; j < k; ++j)
                    if (ml[j]) ml[j]->setValueOnly(it.pos(), openvdb::tools::BoxSampler::sample(xa[j], u) / w);
            }
        }, /*threaded=*/true, /*grainSize=*/8);
        checkCancel(cancel, "surfacing");
        grids.push_back(velocity);
        for (auto& g : mixes) grids.push_back(g);
    }
    openvdb::MetaMap meta;
    meta.insertMeta("creator", openvdb::StringMetadata("saucepan"));
    meta.insertMeta("saucepan_level", openvdb::FloatMetadata(level));
    const auto t1 = Clock::now();
    writeAtomically(path, grids, meta, cancel);
    r.activeVoxels = surface->activeVoxelCount();
    r.buildSeconds = std::chrono::duration<double>(t1 - t0).count();
    r.writeSeconds = std::chrono::duration<double>(Clock::now() - t1).count();
    return r;
}

NormalDeviation normalDeviation(const std::string& path, const std::string& gridName, double radius)
{
    const openvdb::FloatGrid::Ptr grid = readFloatGrid(path, gridName);
    using openvdb::Coord;
    const double vs = grid->voxelSize()[0];
    auto acc = grid->getConstAccessor();
    std::vector<Coord> band;
    std::vector<openvdb::Vec3d> normal;
    for (auto it = grid->cbeginValueOn(); it; ++it) {
        if (!it.isVoxelValue() || std::abs(*it) > vs / 2) continue;
        const Coord c = it.getCoord();
        const openvdb::Vec3d g(acc.getValue(c.offsetBy(1, 0, 0)) - acc.getValue(c.offsetBy(-1, 0, 0)),
                               acc.getValue(c.offsetBy(0, 1, 0)) - acc.getValue(c.offsetBy(0, -1, 0)),
                               acc.getValue(c.offsetBy(0, 0, 1)) - acc.getValue(c.offsetBy(0, 0, -1)));
        if (!(g.length() > 0)) continue;
        band.push_back(c);
        normal.push_back(g.unit());
    }
    NormalDeviation out;
    out.count = band.size();
    out.volume = openvdb::tools::levelSetVolume(*grid);
    if (band.empty()) return out;
    std::unordered_map<Coord, std::size_t> index;
    index.reserve(band.size());
    for (std::size_t i = 0; i < band.size(); ++i) index.emplace(band[i], i);
    const int R = static_cast<int>(std::floor(radius / vs + 1e-9));
    std::vector<double> angle(band.size());
#pragma omp parallel for schedule(dynamic, 256)
    for (long long i = 0; i < static_cast<long long>(band.size()); ++i) {
        openvdb::Vec3d mean(0);
        for (int a = -R; a <= R; ++a)
            for (int b = -R; b <= R; ++b)
                for (int c = -R; c <= R; ++c) {
                    if (a * a + b * b + c * c > R * R) continue;
                    const auto f = index.find(band[static_cast<std::size_t>(i)].offsetBy(a, b, c));
                    if (f != index.end()) mean += normal[f->second];
                }
        const double len = mean.length(); // opposite faces within the radius can cancel (no exceptions here)
        const double cosine =
            len > 0 ? std::clamp(mean.dot(normal[static_cast<std::size_t>(i)]) / len, -1.0, 1.0) : 0.0;
        angle[static_cast<std::size_t>(i)] = std::acos(cosine) * 180.0 / M_PI;
    }
    std::sort(angle.begin(), angle.end());
    out.median = angle[angle.size() / 2];
    out.p90 = angle[angle.size() * 9 / 10];
    return out;
}

std::uint64_t writePoints(const std::string& path, const double* x, const double* v, const float* mix,
                          const std::uint64_t* ids, std::size_t n, const std::vector<std::string>& labels,
                          double voxelSize, const CancelToken* cancel)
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
    checkCancel(cancel, "writing points");
    PointAttributeVector<openvdb::Vec3R> P(pos);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(P, *xform);
    checkCancel(cancel, "writing points");
    auto grid = createPointDataGrid<NullCodec, PointDataGrid>(*index, P, *xform);
    checkCancel(cancel, "writing points");
    grid->setName("particles");
    auto& tree = grid->tree();
    appendAttribute<openvdb::Vec3f>(tree, "v");
    populateAttribute<PointDataTree, openvdb::tools::PointIndexTree, PointAttributeVector<openvdb::Vec3f>>(
        tree, index->tree(), "v", PointAttributeVector<openvdb::Vec3f>(vel));
    appendAttribute<openvdb::Int64>(tree, "id");
    populateAttribute<PointDataTree, openvdb::tools::PointIndexTree, PointAttributeVector<openvdb::Int64>>(
        tree, index->tree(), "id", PointAttributeVector<openvdb::Int64>(id));
    for (std::size_t j = 0; j < k; ++j) {
        checkCancel(cancel, "writing points");
        std::vector<float> m(n);
        for (std::size_t i = 0; i < n; ++i) m[i] = mix[i * k + j];
        const std::string name = "mix_" + labels[j];
        appendAttribute<float>(tree, name);
        populateAttribute<PointDataTree, openvdb::tools::PointIndexTree, PointAttributeVector<float>>(
            tree, index->tree(), name, PointAttributeVector<float>(m));
    }
    openvdb::MetaMap meta;
    meta.insertMeta("creator", openvdb::StringMetadata("saucepan"));
    checkCancel(cancel, "writing points");
    writeAtomically(path, {grid}, meta, cancel);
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
    const openvdb::FloatGrid::Ptr grid = readFloatGrid(path, gridName);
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

namespace {

/// Appends @a u to @a out as 4 little-endian bytes (PLY's binary_little_endian, whatever this machine's order).
inline void putLittleEndian(char*& out, std::uint32_t u)
{
    for (int b = 0; b < 4; ++b) *out++ = static_cast<char>((u >> (8 * b)) & 0xffu);
}

/// Trilinear interpolation at index-space point @a u (voxel centres at integer coordinates) over the active voxels
/// of the 8 around it, the weights renormalised: tools::BoxSampler's value where all 8 are active (inside the narrow
/// band, where a surface vertex lies for a half width of 2 or more), and no pull towards the inactive background
/// (zero) where the band is thinner. Zero if none is active.
template <typename Accessor> typename Accessor::ValueType sampleActive(const Accessor& acc, const openvdb::Vec3d& u)
{
    using T = typename Accessor::ValueType;
    const openvdb::Coord base(static_cast<int>(std::floor(u[0])), static_cast<int>(std::floor(u[1])),
                              static_cast<int>(std::floor(u[2])));
    const openvdb::Vec3d f = u - base.asVec3d();
    T sum = openvdb::zeroVal<T>();
    double weight = 0;
    for (int c = 0; c < 8; ++c) {
        T value;
        if (!acc.probeValue(base.offsetBy(c & 1, (c >> 1) & 1, (c >> 2) & 1), value)) continue;
        const double w = ((c & 1) ? f[0] : 1 - f[0]) * ((c & 2) ? f[1] : 1 - f[1]) * ((c & 4) ? f[2] : 1 - f[2]);
        sum = sum + value * static_cast<float>(w);
        weight += w;
    }
    return weight > 0 ? T(sum * static_cast<float>(1.0 / weight)) : openvdb::zeroVal<T>();
}

inline void putFloat(char*& out, float f)
{
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    putLittleEndian(out, u);
}

} // namespace

MeshResult writeSurfaceMesh(const std::string& vdbPath, const std::string& plyPath, double adaptivity,
                            const std::string& gridName, const std::vector<std::string>& mixLabels,
                            const CancelToken* cancel)
{
    using Clock = std::chrono::steady_clock;
    using openvdb::FloatGrid;
    using openvdb::Vec3d;
    using openvdb::Vec3fGrid;
    if (!(adaptivity >= 0 && adaptivity <= 1))
        throw DomainError("mesh adaptivity: must be 0 to 1 [-], got " + fmt(adaptivity));
    const auto t0 = Clock::now();
    ensureInitialized();
    MeshResult r;

    // 1. The level set, and the grids sampled at the vertices: `velocity` and every `mix_<label>`.
    FloatGrid::Ptr surface;
    Vec3fGrid::Ptr velocity;
    std::vector<FloatGrid::Ptr> mixes;
    std::vector<std::string> labels;
    try {
        openvdb::io::File file(vdbPath);
        file.open();
        std::vector<std::string> names; // sorted: the file keeps no order of its grids
        for (auto it = file.beginName(); it != file.endName(); ++it) names.push_back(it.gridName());
        const auto has = [&](const std::string& name) {
            return std::find(names.begin(), names.end(), name) != names.end();
        };
        if (!has(gridName)) {
            file.close();
            throw IoError("'" + vdbPath + "': has no grid '" + gridName + "'");
        }
        for (const auto& l : mixLabels)
            if (!has("mix_" + l)) {
                file.close();
                throw IoError("'" + vdbPath + "': has no grid 'mix_" + l + "'");
            }
        surface = openvdb::GridBase::grid<FloatGrid>(file.readGrid(gridName));
        if (has("velocity")) velocity = openvdb::GridBase::grid<Vec3fGrid>(file.readGrid("velocity"));
        if (mixLabels.empty()) {
            for (const auto& name : names)
                if (name.rfind("mix_", 0) == 0 && name != gridName) labels.push_back(name.substr(4));
        } else {
            labels = mixLabels;
        }
        for (const auto& l : labels) {
            auto g = openvdb::GridBase::grid<FloatGrid>(file.readGrid("mix_" + l));
            if (!g) {
                file.close();
                throw IoError("'" + vdbPath + "': grid 'mix_" + l + "' is not a FloatGrid");
            }
            mixes.push_back(g);
        }
        file.close();
    } catch (const openvdb::Exception& e) {
        throw IoError("cannot read '" + vdbPath + "': " + e.what());
    }
    if (!surface) throw IoError("'" + vdbPath + "': grid '" + gridName + "' is not a FloatGrid");
    if (velocity) r.properties = {"vx", "vy", "vz"};
    for (const auto& l : labels) r.properties.push_back("mix_" + l);
    checkCancel(cancel, "meshing");
    const auto t1 = Clock::now();

    // 2. Polygons of the zero isosurface, in world coordinates [m]. volumeToMesh winds them clockwise seen from
    //    outside (Houdini's convention); the PLY's readers (Blender among them) take counter-clockwise as the front,
    //    so each polygon is reversed. A quad is split along its shorter diagonal (the better-shaped pair).
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*surface, points, tris, quads, /*isovalue=*/0.0, adaptivity); // no interrupter
    checkCancel(cancel, "meshing");
    std::vector<openvdb::Vec3I> faces;
    faces.reserve(tris.size() + 2 * quads.size());
    for (const auto& t : tris) faces.emplace_back(t[0], t[2], t[1]);
    for (const auto& q : quads) {
        if ((points[q[0]] - points[q[2]]).lengthSqr() <= (points[q[1]] - points[q[3]]).lengthSqr()) {
            faces.emplace_back(q[0], q[2], q[1]);
            faces.emplace_back(q[0], q[3], q[2]);
        } else {
            faces.emplace_back(q[1], q[3], q[2]);
            faces.emplace_back(q[1], q[0], q[3]);
        }
    }
    r.vertices = points.size();
    r.triangles = faces.size();
    const auto t2 = Clock::now();

    // 3. Per vertex: position [m], then the trilinear samples of velocity [m/s] and of the mixing ratios [-].
    const std::size_t nv = points.size(), k = mixes.size();
    const std::size_t stride = 3 + (velocity ? 3 : 0) + k; // floats per vertex
    std::vector<float> data(nv * stride);
#pragma omp parallel if (nv >= 20000) // a small mesh samples faster than a thread team starts on a busy machine
    {
        std::unique_ptr<Vec3fGrid::ConstAccessor> va;
        if (velocity) va = std::make_unique<Vec3fGrid::ConstAccessor>(velocity->getConstAccessor());
        std::vector<FloatGrid::ConstAccessor> ma;
        for (auto& g : mixes) ma.push_back(g->getConstAccessor());
#pragma omp for schedule(static)
        for (long long i = 0; i < static_cast<long long>(nv); ++i) {
            if (stopRequested(cancel)) continue; // checked after the loop
            const Vec3d p(points[static_cast<std::size_t>(i)]);
            float* row = data.data() + static_cast<std::size_t>(i) * stride;
            row[0] = static_cast<float>(p[0]), row[1] = static_cast<float>(p[1]), row[2] = static_cast<float>(p[2]);
            std::size_t c = 3;
            if (va) {
                const openvdb::Vec3f u = sampleActive(*va, velocity->transform().worldToIndex(p));
                row[c++] = u[0], row[c++] = u[1], row[c++] = u[2];
            }
            for (std::size_t j = 0; j < k; ++j) row[c++] = sampleActive(ma[j], mixes[j]->transform().worldToIndex(p));
        }
    }
    checkCancel(cancel, "meshing");
    const auto t3 = Clock::now();

    // 4. The file: a binary little-endian PLY (Turk, "The PLY polygon file format", 1994).
    std::string header = "ply\nformat binary_little_endian 1.0\n"
                         "comment saucepan surface mesh: x y z [m], vx vy vz [m/s], mix_<label> mixing ratio [-]\n"
                         "comment from grid '" + gridName + "', isovalue 0, adaptivity " + fmt(adaptivity) + "\n"
                         "element vertex " + std::to_string(nv) + "\n"
                         "property float x\nproperty float y\nproperty float z\n";
    for (const auto& name : r.properties) header += "property float " + name + "\n";
    header += "element face " + std::to_string(faces.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
    std::string body(data.size() * 4 + faces.size() * 13, '\0');
    char* w = body.data();
    for (float f : data) putFloat(w, f);
    for (const auto& f : faces) {
        *w++ = 3;
        for (int a = 0; a < 3; ++a) putLittleEndian(w, static_cast<std::uint32_t>(f[a]));
    }
    internal::writeFileAtomically(plyPath, [&](std::ostream& os) {
        os.write(header.data(), static_cast<std::streamsize>(header.size()));
        os.write(body.data(), static_cast<std::streamsize>(body.size()));
    }, cancel);
    const auto t4 = Clock::now();
    r.readSeconds = std::chrono::duration<double>(t1 - t0).count();
    r.meshSeconds = std::chrono::duration<double>(t2 - t1).count();
    r.sampleSeconds = std::chrono::duration<double>(t3 - t2).count();
    r.writeSeconds = std::chrono::duration<double>(t4 - t3).count();
    return r;
}

} // namespace vdb
} // namespace saucepan
