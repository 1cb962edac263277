"""The virtual rheometer: planar Couette flow through the full MPM solver.

A layer of sauce fills the gap between a fixed bottom plate (y = 0) and a top plate (y = H) moving at gamma_dot H
along x, periodic along x and z. The velocity starts at the linear profile, the solver runs until the mean shear
stress is steady, and the wall shear stress is read as the mean particle Cauchy stress sigma_xy (in steady Couette
flow the shear stress is uniform across the gap, so it equals the wall stress). With calibration "measured" the
result reproduces the measured flow curve sigma_Y + eta rate^h of the (blended) material.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import _core
from .blending import blend, get_model
from .errors import InputError
from .materials import Material
from .sim import Simulation


@dataclass
class Reading:
    rate: float       # shear rate [1/s]
    stress: float     # measured wall shear stress [Pa]
    expected: float   # sigma_Y + eta rate^h of the (blended) material [Pa]
    simulated_time: float  # [s]
    substeps: int

    def to_json(self) -> dict:
        return {"rate": self.rate, "stress": self.stress, "expected": self.expected,
                "relative_error": self.stress / self.expected - 1, "simulated_time": self.simulated_time,
                "substeps": self.substeps}


def measure(materials: Sequence[Material], weights: Sequence[float], rates: Sequence[float],
            model: str = "nonlinear", cell_size: float = 5e-4, cells: int = 8, tolerance: float = 2e-3,
            max_strain: float = 2.0, calibration: str = "measured", threads: int | None = None,
            integrator: str = "projection") -> list[Reading]:
    """Shear the mixture at each rate [1/s]; return the steady wall shear stress [Pa] per rate. ``integrator``: the
    scene's solver.integrator (docs/solver.md)."""
    if not rates:
        raise InputError("--rates: give at least one shear rate [1/s]")
    for r in rates:
        if not (r > 0 and np.isfinite(r)):
            raise InputError(f"--rates: every rate must be a number > 0 [1/s], got {r}")
    b = blend(materials, weights, model if model != "labels" else "linear")
    expected_curve = b.herschel_bulkley
    mixture = {m.label: float(w) for m, w in zip(materials, weights)}
    out = []
    for rate in rates:
        H = cells * cell_size                    # gap [m]
        L = 8 * cell_size                        # periodic extent [m]
        # a stiffness with tau/mu ~ 0.02 [-], where the finite-strain deviation from the flow curve is 0.03%
        # (docs/physics.md, Simple shear). The projection: the shear modulus rule at the measured rate itself
        # (mu = (sigma_y + eta rate^h) / 0.02 per constituent) and the paper's kappa; explicit: one factor on both
        # moduli, which bounds its substep
        tau = float(expected_curve.stress(rate))  # [Pa]
        if integrator == "projection":
            stiffness = {"moduli_scale": 1.0, "elastic_strain": 0.02, "reference_rate": rate}
        else:
            mu = max(m.mu for m in materials)
            stiffness = {"moduli_scale": min(1.0, 50 * tau / mu), "elastic_strain": 0.0}
        scene = {
            "domain": {"min": [0, 0, 0], "max": [L, H, L], "cell_size": cell_size, "gravity": [0, 0, 0],
                       "walls": {"default": "periodic", "y-": "sticky",
                                 "y+": {"boundary": "sticky", "velocity": [rate * H, 0, 0]}}},
            "materials": [m.label for m in materials],
            "blending": model,
            "calibration": calibration,
            "solver": {**stiffness, "threads": threads, "seed": 7, "integrator": integrator},
            "fills": [{"shape": "box", "min": [0, 0, 0], "max": [L, H, L], "mixture": mixture, "jitter": 0.0}],
        }
        from .presets import Library

        lib = Library({m.label: m for m in materials}, {})
        sim = Simulation(scene, lib)
        sim.velocities[:, 0] = rate * sim.positions[:, 1]  # start at the steady profile
        chunk = 0.01 / rate  # 1% strain per reading [s]
        prev = None
        steady = 0
        while True:
            sim.advance(chunk)
            s = float(np.mean(sim.kirchhoff_stress[:, 0, 1] / sim.J))
            if prev is not None and abs(s - prev) <= tolerance * abs(s):
                steady += 1
                if steady >= 2:
                    break
            else:
                steady = 0
            prev = s
            if sim.time * rate > max_strain:
                break
        out.append(Reading(rate, s, tau, sim.time, sim.substeps))
    return out
