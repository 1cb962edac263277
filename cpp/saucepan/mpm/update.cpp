/// @file update.cpp
/// @brief The particle update, the last phase of a substep: advection with the gathered v_p, the parameters blended
///        from the dynamic mixing ratios (blend.h), the return mapping and the Kirchhoff stress (ehb.h), and the
///        instability check.
#include "solver.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace saucepan {
namespace mpm {

using internal::fmt;

void Simulation::updateParameters(std::size_t p)
{
    EhbParams& out = mParams[p];
    const float* ah = &mAlphaHat[p * mK];
    if (mK == 1 || mSettings.mixing == Mixing::Labels) {
        std::size_t i = 0;
        for (std::size_t c = 1; c < mK; ++c)
            if (mAlpha[p * mK + c] > mAlpha[p * mK + i]) i = c;
        out = mPure[i];
        return;
    }
    float* cached = &mAlphaCached[p * mK];
    float change = 0;
    for (std::size_t i = 0; i < mK; ++i) change = std::max(change, std::abs(ah[i] - cached[i]));
    if (change <= mSettings.mixTolerance) return; // the mixture has not changed: keep the blended parameters
    double a[kMaxConstituents], sum = 0;
    for (std::size_t i = 0; i < mK; ++i) sum += (a[i] = std::max(0.0f, ah[i]));
    double kappa = 0, mu = 0;
    for (std::size_t i = 0; i < mK; ++i) {
        a[i] /= sum;
        kappa += a[i] * mPure[i].kappa; // elasticity is not blended by the paper (section 4.6): linear
        mu += a[i] * mPure[i].mu;
        cached[i] = ah[i];
    }
    out = toModel(mBlender->blendNormalized(a), kappa, mu, mSettings.calibration);
}

Simulation::ParticleCheck Simulation::updateParticle(std::size_t p, const Mat3& gradV, double dt)
{
    const Vec3& v = mV[p];
    Vec3 x = mX[p] + dt * v;
    for (int a = 0; a < 3; ++a) {
        if (mPeriodic[a]) {
            const double len = mDomain.hi[a] - mDomain.lo[a];
            x[a] = mDomain.lo[a] + std::fmod(std::fmod(x[a] - mDomain.lo[a], len) + len, len);
        } else {
            x[a] = std::clamp(x[a], mDomain.lo[a], mDomain.hi[a]);
        }
    }
    mX[p] = x;
    updateParameters(p);
    const EhbParams& ep = mParams[p];
    EhbState s{mJ[p], mBbar[p], mExcess[p]};
    const bool ok = returnMap(s, gradV, dt, ep);
    mJ[p] = s.J;
    mExcess[p] = s.excess;
    mBbar[p] = s.bbar;
    mTau[p] = kirchhoff(s, ep);
    const double speed = v.norm();
    const bool stable =
        ok && std::isfinite(speed) && x.allFinite() && !(speed > mSettings.maxSpeed) && mTau[p].allFinite();
    return {speed, s.J, stable};
}

void Simulation::checkStability(double dt, double maxSpeed, double maxJ, long long unstable)
{
    mStats.maxSpeed = maxSpeed;
    mMaxJ = maxJ;
    if (unstable > 0) {
        std::ostringstream os;
        os << "simulation became unstable at t = " << fmt(mTime + dt) << " s: " << unstable << " of " << mX.size()
           << " particles have a non-finite or runaway velocity (> " << fmt(mSettings.maxSpeed)
           << " m/s) or an inverted deformation; try a smaller cell size (domain.cell_size), lower stiffness "
              "(solver.moduli_scale) or a smaller time step (solver.cfl)";
        throw InstabilityError(os.str());
    }
}

} // namespace mpm
} // namespace saucepan
