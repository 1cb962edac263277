/// @file ehb.h
/// @brief The elastic Herschel-Bulkley model of Yue et al. 2015 (paper section 5.3, eqs. 39-42): state (J, b̄^e),
///        Kirchhoff stress (40), von Mises yield (41), Herschel-Bulkley flow rule (42), and its return mapping.
#pragma once

#include "../material.h"
#include "types.h"

#include <cmath>
#include <type_traits>

namespace saucepan {
namespace mpm {

/// @brief The parameters of the 3D model, in model space (not rheometer values: toModel converts those). The one
///        form parameters take in the solver: per constituent, per particle (Simulation::parameters, viewed from
///        Python as an N by 5 array in this order) and in the return mapping.
struct EhbParams {
    double kappa;   ///< bulk modulus [Pa]
    double mu;      ///< shear modulus [Pa]
    double sigmaY;  ///< yield stress of eq. (41) [Pa]
    double eta;     ///< consistency of eq. (42) [Pa s^h]
    double h;       ///< Herschel-Bulkley power [-]
};
// Five doubles and nothing else: the bindings view a std::vector<EhbParams> as an (n, 5) array of doubles, and
// checkpoints store it as raw bytes.
static_assert(std::is_standard_layout_v<EhbParams> && std::is_trivially_copyable_v<EhbParams>);
static_assert(sizeof(EhbParams) == 5 * sizeof(double));

/// @brief What the Herschel-Bulkley values given to the solver are: rheometer (simple-shear) measurements, converted
///        by toModel, or the 3D model's values already, as the paper's simulations may have used them.
enum class Calibration { Measured, Paper };

/// @brief The particle's elastic state.
struct EhbState {
    double J = 1.0;                  ///< det F [-]
    Mat3 bbar = Mat3::Identity();    ///< volume-preserving elastic left Cauchy-Green tensor b̄^e, det = 1 [-]
    double excess = 0.0;             ///< x = ||s|| - sqrt(2/3) sigma_Y after the last plastic step [Pa] (a warm start)
};

/// @brief Kirchhoff stress of eq. (40): tau = kappa/2 (J^2 - 1) I + mu dev(b̄^e) [Pa].
Mat3 kirchhoff(const EhbState& s, const EhbParams& p);

/// @brief The plastic relaxation of x = ||s|| - sqrt(2/3) sigma_Y over one step: dx/dt = -2 mû (x/eta)^(1/h)
///        (eq. 42 with the flow rule L_v b^e = -2/3 tr(b^e) gammȧ ŝ, Nagasawa 2019), integrated by backward Euler:
///        x + a (x/eta)^(1/h) = x0 (docs/physics.md, "Return mapping"), solved by a monotone Newton iteration (in x
///        for h < 1, in the flow rate for h > 1).
/// @param x0 the trial excess [Pa]; @param a = 2 mû dt [Pa s]; @param eta consistency [Pa s^h]; @param h power [-]
/// @param guess a previous solution [Pa] (<= 0: none). Newton starts there when it lies above the root (the
///        residual is >= 0), so the iteration stays monotone; in steady flow that saves several iterations.
/// @return x >= 0 [Pa]
double relaxExcessStress(double x0, double a, double eta, double h, double guess = -1.0);

/// @brief One step of the return mapping (Yue et al. 2015; docs/physics.md, "Return mapping") for the velocity
///        gradient @a gradV [1/s] over @a dt [s], with the model-space parameters @a p.
///
/// Choices, and why:
/// - f = I + dt grad v, J <- det(f) J, f̄ = det(f)^(-1/3) f: consistent with the force (which uses grad w).
/// - Backward Euler for the flow rule: unconditionally stable, and exact in steady flow for any dt: in steady shear
///   the elastic load added per step, L, is removed when a (x/eta)^(1/h) = L, which is the flow rule itself, so the
///   simulated flow curve does not depend on the time step. The exact integration of the relaxation alone
///   under-relaxes by O(dt / relaxation time): it measured 4-5% low stresses at 100 /s here. Newton is started above
///   the root of a convex increasing function, so it is monotone for every h > 0, across the blending model's domain
///   (h from 0.037 to 1.148) and beyond.
/// - Determinant fix "shift" (Simo & Hughes 1998): b̄ = s/mu + t I with det b̄ = 1. It keeps the deviatoric stress
///   exactly equal to the returned s, so the steady-shear flow curve deviates less from the small-strain law than
///   "scale" (docs/physics.md, "Analytic flows"); "none" drifts without bound.
/// @return false if det(f) <= 0 (the step inverted the particle: the caller reports an instability)
bool returnMap(EhbState& s, const Mat3& gradV, double dt, const EhbParams& p);

/// @brief The one conversion of measured values to model values: steady simple shear of the 3D model then
///        reproduces the measured flow curve (docs/physics.md, "Calibration: rheometer to model"):
///        sigma_Y,model = sqrt(3) tau_0 and eta_model = 2^((h+1)/2) K, h unchanged.
/// @param measured h [-], eta = K [Pa s^h] and sigmaY = tau_0 [Pa] as a rheometer measures them (Calibration::Paper:
///        the model's own values, passed through)
/// @param kappa bulk modulus [Pa] and @param mu shear modulus [Pa], model values either way
inline EhbParams toModel(const HerschelBulkley& measured, double kappa, double mu, Calibration calibration)
{
    EhbParams p{kappa, mu, measured.sigmaY, measured.eta, measured.h};
    if (calibration == Calibration::Measured) {
        p.sigmaY *= std::sqrt(3.0);                  // [Pa]
        p.eta *= std::pow(2.0, 0.5 * (p.h + 1.0));   // [Pa s^h]
    }
    return p;
}

} // namespace mpm
} // namespace saucepan
