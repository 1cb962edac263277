"""The nozzle ordering of Fig. 1: with the same nozzle and slanted plate, the 50:50 honey-mayo mixture blended with
the paper's nonlinear model flows farther in the same time than pure honey, pure mayo, and the 'linear' and
'labels' 50:50 mixtures (paper section 6.1.1)."""

import numpy as np
import pytest

from saucepan.sim import Simulation

THETA = np.radians(55)  # plate slope
IMPACT = np.array([0.012, 0.008, 0.012])  # where the nozzle's axis meets the plate [m]
DOWNHILL = np.array([np.cos(THETA), 0, -np.sin(THETA)])
T = 1.2  # [s]


def front(mixture, blending):
    sim = Simulation({
        "domain": {"min": [0, 0, 0], "max": [0.08, 0.016, 0.04], "cell_size": 0.001},
        "blending": blending,
        "solver": {"moduli_scale": 0.1},  # Fig. 7: x0.1 moduli flow alike
        "emitters": [{"center": [0.012, 0.008, 0.03], "direction": [0, 0, -1], "radius": 0.0025, "speed": 0.15,
                      "stop": 0.4, "mixture": mixture}],
        "colliders": [{"shape": "plane", "point": list(IMPACT), "normal": [np.sin(THETA), 0, np.cos(THETA)],
                       "boundary": "sticky"}],
    })
    sim.advance(T)
    d = (sim.positions - IMPACT) @ DOWNHILL
    return float(np.percentile(d, 99))  # how far down the plate the front has come [m]


@pytest.mark.slow
def test_nonlinear_mixture_flows_farthest():
    fronts = {
        "honey": front({"Ho": 1}, "nonlinear"),
        "mayo": front({"My": 1}, "nonlinear"),
        "nonlinear 50:50": front({"Ho": 1, "My": 1}, "nonlinear"),
        "linear 50:50": front({"Ho": 1, "My": 1}, "linear"),
        "labels 50:50": front({"Ho": 1, "My": 1}, "labels"),
    }
    print({k: round(v * 1000, 1) for k, v in fronts.items()})
    best = fronts.pop("nonlinear 50:50")
    for name, f in fronts.items():
        assert best > 1.03 * f, (name, fronts, best)
    assert fronts["mayo"] < min(fronts["honey"], fronts["linear 50:50"], fronts["labels 50:50"])  # mayo stacks
