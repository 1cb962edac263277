/// @file surface.cpp
/// @brief writeSurface (the particles' level set, velocity and mixture grids) and normalDeviation (how rough a
///        level set is), surface.h.
#include "surface.h"
#include "io.h"
#include "../errors.h"
#include "../parallel.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Filter.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetMeasure.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <unordered_map>
#ifdef _OPENMP
#include <omp.h>
#else
inline int omp_get_num_threads() { return 1; }
inline int omp_get_thread_num() { return 0; }
#endif

namespace saucepan {
namespace vdb {

using saucepan::internal::fmt;

namespace {

using internal::ensureInitialized;
using internal::Interrupter;
using internal::makeOwnedGrid;
using internal::ownedCopy;
using internal::readFloatGrid;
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
    auto cur = ownedCopy(in);
    for (int a = 0; a < 3; ++a) {
        auto next = ownedCopy(*cur);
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

/// An empty grid named @a name on @a xform (its destruction cannot throw: io.h, FreeNodesFirst).
template <typename GridT> typename GridT::Ptr makeGrid(const openvdb::math::Transform::Ptr& xform,
                                                       const std::string& name)
{
    auto g = makeOwnedGrid<GridT>();
    g->setTransform(xform);
    g->setName(name);
    return g;
}

} // namespace

SurfaceResult writeSurface(const std::string& path, const double* x, const double* v, const float* mix,
                           std::size_t n, const std::vector<std::string>& labels, const SurfaceSettings& s,
                           const CancelToken* cancel, const std::vector<std::string>& scalarNames)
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
    const std::size_t k = labels.size() + scalarNames.size(); // the channels: mixing ratios, then the scalars
    const double vs = s.voxelSize;
    auto xform = openvdb::math::Transform::createLinearTransform(vs);
    const float background = static_cast<float>(s.halfWidth * vs);
    auto surface = makeOwnedGrid<FloatGrid>(background);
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
        // one list per thread, merged in thread order; sized before the team starts (a team is never larger)
        std::vector<std::vector<std::pair<Coord, float>>> found(static_cast<std::size_t>(omp_get_max_threads()));
        saucepan::internal::FirstError errors; // std::bad_alloc from a list or an accessor (parallel.h)
#pragma omp parallel
        {
            auto& mine = found[static_cast<std::size_t>(omp_get_thread_num())];
            std::optional<FloatGrid::ConstAccessor> fa, pa;
            errors.guard([&] {
                fa.emplace(fog->getConstAccessor());
                pa.emplace(localLevel->getConstAccessor());
            });
#pragma omp for schedule(dynamic, 1024)
            for (long long c = 0; c < static_cast<long long>(coarse.size()); ++c)
                errors.guard([&] { // (returns at once after an error: then fa and pa may be empty)
                    if (stopRequested(cancel)) return; // (no break out of an OpenMP loop) checked after it
                    const Coord cc = coarse[static_cast<std::size_t>(c)];
                    const float f0 = fa->getValue(cc);
                    // the gradient of fog [1/m] at the coarse voxel bounds how far away the level can be
                    const Vec3d g((fa->getValue(cc.offsetBy(1, 0, 0)) - fa->getValue(cc.offsetBy(-1, 0, 0))) / (2 * h),
                                  (fa->getValue(cc.offsetBy(0, 1, 0)) - fa->getValue(cc.offsetBy(0, -1, 0))) / (2 * h),
                                  (fa->getValue(cc.offsetBy(0, 0, 1)) - fa->getValue(cc.offsetBy(0, 0, -1))) / (2 * h));
                    const double gl = g.length();
                    const float l0 = pa->getValue(cc);
                    if (std::abs(f0 - l0) > gl * (bandWorld + 2 * h) + 1e-6) return; // no level nearby
                    for (int q = 0; q < 8; ++q) {
                        const Coord fc(2 * cc[0] + (q & 1), 2 * cc[1] + ((q >> 1) & 1), 2 * cc[2] + ((q >> 2) & 1));
                        const Vec3d u = fc.asVec3d() * 0.5; // the fine voxel's centre in coarse index space
                        const float ff = openvdb::tools::BoxSampler::sample(*fa, u);
                        const float lf = openvdb::tools::BoxSampler::sample(*pa, u);
                        const double phi = (lf - ff) / std::max(gl, 1e-3 / h);
                        if (std::abs(phi) <= bandWorld) mine.emplace_back(fc, static_cast<float>(phi));
                    }
                });
        }
        errors.rethrow();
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
        for (std::size_t j = 0; j < k; ++j) {
            auto g = makeGrid<FloatGrid>(xform, j < labels.size() ? "mix_" + labels[j]
                                                                  : scalarNames[j - labels.size()]);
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

} // namespace vdb
} // namespace saucepan
