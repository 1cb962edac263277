#include "ehb.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace saucepan {
namespace mpm {

Mat3 kirchhoff(const EhbState& s, const EhbParams& p)
{
    const Mat3 I = Mat3::Identity();
    const Mat3 dev = s.bbar - (s.bbar.trace() / 3.0) * I;
    return 0.5 * p.kappa * (s.J * s.J - 1.0) * I + p.mu * dev; // eq. (40)
}

namespace {
/// Newton stops after a step below kNewtonStep times the iterate. Newton converges quadratically: the error after
/// that step is about (g'' / 2 g') step^2, relative (max(h, 1/h) - 1) 1e-18 / 2 or less for the convex g of either
/// branch (1e-17 at h = 0.04), far below double precision; a stop at 1e-13 cost one pow more and bought nothing.
constexpr double kNewtonStep = 1e-9;
} // namespace

double relaxExcessStress(double x0, double a, double eta, double h, double guess)
{
    if (x0 <= 0.0) return 0.0;
    if (eta <= 0.0) return 0.0; // no dashpot: the stress returns to the yield surface at once
    if (a <= 0.0) return x0;
    // Backward Euler (docs/physics.md, "Return mapping"): x + a (x/eta)^(1/h) = x0.
    if (h == 1.0) return x0 / (1.0 + a / eta);
    if (h < 1.0) {
        // g(x) = x + a (x/eta)^(1/h) - x0 is convex and increasing, so Newton from any start above the root (g >= 0)
        // decreases monotonically to it; from below, the first step of a steep g (small h) could overshoot far to the
        // right. The start: the warm start (the last substep's root) if it lies above the root; if it lies below,
        // the Newton step from it, which lands above the root (g is convex), capped by x0 (g(x0) >= 0); without a
        // warm start min(x0, eta (x0/a)^h), which bounds the root from above too. r = (x/eta)^(1/h) is carried from
        // the start into the first step and from each step into the next: one pow per Newton step.
        const double invH = 1.0 / h;
        double x, r;
        if (guess > 0.0 && guess < x0) {
            const double rg = std::pow(guess / eta, invH);
            const double gg = guess + a * rg - x0;
            if (gg >= 0.0) {
                x = guess, r = rg;
            } else {
                x = std::min(x0, guess - gg / (1.0 + a * rg * invH / guess));
                r = std::pow(x / eta, invH);
            }
        } else {
            x = std::min(x0, eta * std::pow(x0 / a, h));
            r = std::pow(x / eta, invH);
        }
        for (int it = 0; it < 100; ++it) {
            const double g = x + a * r - x0;
            const double dg = 1.0 + a * r * invH / x;
            const double step = g / dg;
            x -= step;
            if (!(x > 0)) return 0.0;
            if (std::abs(step) <= kNewtonStep * x) break;
            r = std::pow(x / eta, invH);
        }
        return x;
    }
    // h > 1: solve G(y) = eta y^h + a y - x0 = 0 for the flow rate y (convex, increasing), x = eta y^h, by the same
    // rule: the warm start's flow rate yg (eta yg^h = guess) if it lies above the root, the Newton step from it if
    // below, capped by x0/a; else min(x0/a, (x0/eta)^(1/h)). ey = eta y^h is carried into each step.
    double y, ey;
    if (guess > 0.0 && guess < x0) {
        const double yg = std::pow(guess / eta, 1.0 / h);
        const double Gg = guess + a * yg - x0;
        if (Gg >= 0.0) {
            y = yg, ey = guess;
        } else {
            y = std::min(x0 / a, yg - Gg / (h * guess / yg + a));
            ey = eta * std::pow(y, h);
        }
    } else {
        y = std::min(x0 / a, std::pow(x0 / eta, 1.0 / h));
        ey = eta * std::pow(y, h);
    }
    for (int it = 0; it < 100; ++it) {
        const double G = ey + a * y - x0;
        const double dG = h * ey / y + a;
        const double step = G / dG;
        y -= step;
        if (!(y > 0)) return 0.0;
        ey = eta * std::pow(y, h);
        if (std::abs(step) <= kNewtonStep * y) break;
    }
    return ey;
}

namespace {
/// x^(1/3) for x near 1 (|x - 1| < 1e-4: the determinants of one substep), by its series to the 4th order (error
/// below 1e-17); otherwise std::cbrt.
inline double cbrtNearOne(double x)
{
    const double e = x - 1.0;
    if (std::abs(e) > 1e-4) return std::cbrt(x);
    return 1.0 + e * (1.0 / 3.0 + e * (-1.0 / 9.0 + e * (5.0 / 81.0 - e * (10.0 / 243.0))));
}

/// t with det(A + t I) = 1, A symmetric and traceless: t^3 - (1/2) tr(A^2) t + det(A) = 1 (Newton from t0 ~ 1).
double shiftToUnitDeterminant(const Mat3& A, double t0)
{
    const double c1 = -0.5 * A.squaredNorm(); // tr(A^2) = ||A||_F^2 for a symmetric A
    const double c0 = A.determinant() - 1.0;
    double t = t0;
    for (int it = 0; it < 20; ++it) {
        const double g = (t * t + c1) * t + c0;
        const double dg = 3.0 * t * t + c1;
        const double step = g / dg;
        t -= step;
        if (std::abs(step) < 1e-15 * std::abs(t)) break;
    }
    return t;
}
} // namespace

bool returnMap(EhbState& s, const Mat3& gradV, double dt, const EhbParams& p)
{
    const Mat3 I = Mat3::Identity();
    const Mat3 f = I + dt * gradV;
    const double detf = f.determinant();
    if (!(detf > 0.0)) return false;
    s.J *= detf;
    const Mat3 fbar = (1.0 / cbrtNearOne(detf)) * f;
    Mat3 btr = fbar * s.bbar * fbar.transpose();
    btr = 0.5 * (btr + btr.transpose());
    btr *= 1.0 / cbrtNearOne(btr.determinant()); // keep det b̄ = 1 against round-off

    const double Ibar = btr.trace() / 3.0;
    const Mat3 devB = btr - Ibar * I;
    const double sNorm = p.mu * devB.norm();     // ||s||_F of the trial s = mu dev(b̄) [Pa]
    const double yieldS = std::sqrt(2.0 / 3.0) * p.sigmaY;
    const double x0 = sNorm - yieldS;           // eq. (41): Phi(s) = ||s|| - sqrt(2/3) sigma_Y
    if (x0 <= 0.0 || sNorm <= 0.0) {
        s.bbar = btr;
        s.excess = 0.0;
        return true;
    }
    const double muHat = p.mu * Ibar;            // [Pa]
    const double x = relaxExcessStress(x0, 2.0 * muHat * dt, p.eta, p.h, s.excess); // eq. (42), backward Euler
    s.excess = x;
    // s_new = ((sqrt(2/3) sigma_Y + x) / ||s||) s_trial, and b̄ = s_new / mu + t I, s_trial / mu = dev b̄_trial
    const Mat3 A = ((yieldS + x) / sNorm) * devB;
    s.bbar = A + shiftToUnitDeterminant(A, Ibar) * I;
    return true;
}

} // namespace mpm
} // namespace saucepan
