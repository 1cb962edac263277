/// @file kernel.h
/// @brief The uGIMP shape functions (Bardenhagen & Kober 2004, "unchanged" GIMP): the hat function N_i integrated
///        over an axis-aligned particle box of fixed half-width l_p (docs/physics.md, "Kernel (uGIMP)"; Nagasawa
///        2019, section 5), and the 3x3x3 stencil both transfers visit.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

namespace saucepan {
namespace mpm {

/// @brief One axis of the uGIMP weights for a particle: 3 nodes starting at @a base.
///
/// With xi = (x_p - x_i)/dx and l = l_p/dx (0 < l <= 1/2), as in docs/physics.md, "Kernel (uGIMP)":
///   |xi| < l          : S = 1 - (xi^2 + l^2)/(2l),      S' = -xi/l
///   l <= |xi| < 1 - l : S = 1 - |xi|,                   S' = -sgn xi
///   1-l <= |xi| < 1+l : S = (1 + l - |xi|)^2/(4l),     S' = -sgn xi (1 + l - |xi|)/(2l)
/// The support |xi| < 1 + l <= 1.5 touches at most 3 nodes: base = floor(x/dx + l) - 1 ... base + 2 (for l <= 1/2).
struct AxisWeights {
    int base;       ///< index of the first of the 3 nodes
    double w[3];    ///< S(xi) [-]
    double dw[3];   ///< dS/dx = S'(xi)/dx [1/m]
    double d;       ///< sum_i S_i (x_i - x_p)^2, this axis' entry of the APIC D_p [m^2]
};

/// @brief S(xi) and S'(xi) of the uGIMP kernel for half-width @a l (in cells).
inline void ugimp(double xi, double l, double& S, double& dS)
{
    const double a = std::abs(xi);
    const double sgn = xi < 0 ? -1.0 : 1.0;
    if (a < l) {
        S = 1.0 - (xi * xi + l * l) / (2.0 * l);
        dS = -xi / l;
    } else if (a < 1.0 - l) {
        S = 1.0 - a;
        dS = -sgn;
    } else if (a < 1.0 + l) {
        const double r = 1.0 + l - a;
        S = r * r / (4.0 * l);
        dS = -sgn * r / (2.0 * l);
    } else {
        S = 0.0;
        dS = 0.0;
    }
}

/// @brief The constants of axisWeights for one grid and half-width, computed once (no division on the hot path).
struct KernelScale {
    double l;     ///< half-width l_p / dx [cells]
    double invL;  ///< 1 / l [1/cells]
    double inv4L; ///< 1 / (4 l) [1/cells]
    double dx;    ///< cell width [m]
    double invDx; ///< 1 / dx [1/m]
    KernelScale(double l_, double dx_) : l(l_), invL(1.0 / l_), inv4L(0.25 / l_), dx(dx_), invDx(1.0 / dx_) {}
};

/// @brief The weights of one axis: @a xr is the particle coordinate relative to node 0, in cells (x - x_0)/dx.
///
/// With t = xr - base in [1 - l, 2 - l), the three nodes fall in one of two cases (the same kernel as ugimp(),
/// written out so that it compiles to a few selects and no loop of branches; the tests compare the two):
/// - the box straddles node 1 (t < 1 + l): r = 1 + l - t in (0, 2l], S = (r^2/(4l), 1 - ((l - r)^2 + l^2)/(2l),
///   (2l - r)^2/(4l)), S' = (-r/(2l), (r - l)/l, (2l - r)/(2l));
/// - the box lies between nodes 1 and 2 (linear zone): S = (0, 2 - t, t - 1), S' = (0, -1, 1).
inline AxisWeights axisWeights(double xr, const KernelScale& k)
{
    const double l = k.l, inv4l = k.inv4L;
    AxisWeights a;
    a.base = static_cast<int>(std::floor(xr + l)) - 1;
    const double t = xr - a.base;
    const bool straddle = t < 1.0 + l;
    const double r = 1.0 + l - t, q = 2.0 * l - r, x1 = l - r;
    const double s0 = straddle ? r * r * inv4l : 0.0;
    const double s1 = straddle ? 1.0 - (x1 * x1 + l * l) * 2.0 * inv4l : 2.0 - t;
    const double s2 = straddle ? q * q * inv4l : t - 1.0;
    const double g0 = straddle ? -r * 2.0 * inv4l : 0.0;
    const double g1 = straddle ? -x1 * k.invL : -1.0;
    const double g2 = straddle ? q * 2.0 * inv4l : 1.0;
    const double invdx = k.invDx, dx = k.dx;
    a.w[0] = s0, a.w[1] = s1, a.w[2] = s2;
    a.dw[0] = g0 * invdx, a.dw[1] = g1 * invdx, a.dw[2] = g2 * invdx;
    const double e0 = t, e1 = t - 1.0, e2 = t - 2.0; // xi per node
    a.d = (s0 * e0 * e0 + s1 * e1 * e1 + s2 * e2 * e2) * dx * dx;
    return a;
}

/// @brief axisWeights for half-width @a l [cells] and cell width @a dx [m] (the tests' entry point).
inline AxisWeights axisWeights(double xr, double l, double dx) { return axisWeights(xr, KernelScale(l, dx)); }

/// @brief One row of a particle's 3x3x3 stencil along x (fixed y node j and z node k), as Stencil::forEachRow hands
///        it over. Node i of the row has w_ip = w[0][i] wyz and grad w_ip = (dw[0][i] wyz, w[0][i] gy, w[0][i] gz),
///        so a transfer sums over the row's 3 nodes with the x factors alone and applies the row's factors once.
struct StencilRow {
    std::size_t index[3]; ///< storage indices of the row's nodes i = 0, 1, 2
    double wyz;           ///< S(xi_y) S(xi_z) [-]
    double gy;            ///< dS/dy S(xi_z) [1/m]
    double gz;            ///< S(xi_y) dS/dz [1/m]
    double d1, d2;        ///< y_j - y_p and z_k - z_p [m]
};

/// @brief The 3x3x3 uGIMP stencil of one particle, per axis: weights, gradients, node offsets and storage indices
///        (filled by Simulation::stencilOf, which knows the grid's storage).
///
/// The grid is sparse, in blocks of 4 x 4 x 4 nodes (solver.h): a node's index is the base of its block plus its
/// index inside the block. Per axis the 3 nodes span the particle's block and at most the next, so a node is
/// named by which of the 8 blocks (the particle's and its +1 neighbours) holds it, the bits of sel, and its local
/// offset, the sum of loc.
struct Stencil {
    double w[3][3];        ///< S per axis and node [-]
    double dw[3][3];       ///< dS/dx per axis and node [1/m]
    double d[3][3];        ///< x_i - x_p per axis and node [m]
    unsigned sel[3][3];    ///< per axis and node: 1 << axis if the node is in the next block along it, else 0
    unsigned loc[3][3];    ///< per axis and node: its local coordinate times the block's stride (1, 4, 16)
    const std::uint32_t* base; ///< the 8 blocks' first node indices, by their sel bits
    /// per x node, its offset from its row's first node in the particle's block: the next block along x is the
    /// next slot (64 nodes on) unless it wraps around a periodic x axis (xWrap), when each row looks it up
    unsigned xo[3];
    bool xWrap;
    double D[3];           ///< the diagonal of the APIC D_p [m^2]

    /// @brief Calls @a row (const StencilRow&) for every row along x whose y and z weights are nonzero, z outer, y
    ///        inner. A row's x nodes of zero weight (one, in the kernel's linear zone) are part of it: their
    ///        weight and gradient are exact zeros, so they add nothing. P2G and G2P both visit the stencil through
    ///        here, so their sums run in one fixed order.
    template <typename Row> void forEachRow(Row&& row) const
    {
        if (xWrap) visit<true>(row);
        else visit<false>(row);
    }

private:
    /// forEachRow; @a Wrap: the next block along x is looked up per row (xWrap)
    template <bool Wrap, typename Row> void visit(Row& row) const
    {
        StencilRow r;
        for (int k = 0; k < 3; ++k) {
            const double wz = w[2][k];
            if (wz == 0.0) continue;
            const double dwz = dw[2][k];
            r.d2 = d[2][k];
            for (int j = 0; j < 3; ++j) {
                const double wy = w[1][j];
                if (wy == 0.0) continue;
                r.wyz = wy * wz;
                r.gy = dw[1][j] * wz;
                r.gz = wy * dwz;
                r.d1 = d[1][j];
                const unsigned rowSel = sel[1][j] | sel[2][k], rowLoc = loc[1][j] + loc[2][k];
                // the row's first node index in the particle's x block; with Wrap, the step to the next
                const std::size_t rowIndex = static_cast<std::size_t>(base[rowSel]) + rowLoc;
                if (Wrap) {
                    const std::size_t rowStep = static_cast<std::size_t>(base[rowSel | 1u]) - base[rowSel];
                    for (int i = 0; i < 3; ++i) r.index[i] = rowIndex + loc[0][i] + (sel[0][i] ? rowStep : 0);
                } else {
                    for (int i = 0; i < 3; ++i) r.index[i] = rowIndex + xo[i];
                }
                row(static_cast<const StencilRow&>(r));
            }
        }
    }
};

} // namespace mpm
} // namespace saucepan
