"""Blending materials: a thin layer over the one C++ implementation (``saucepan._core``), section 4 of the paper.

Python never evaluates the blending formulas itself; it resolves presets, parses user input and names things.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

from . import _core
from .errors import InputError
from .materials import Material

#: The paper's model, eqs. (28)-(31).
DEFAULT_MODEL = "nonlinear"

MODEL_HELP = {
    "nonlinear": "the paper's model, eqs. (28)-(31): F = (h^1.4, eta^(0.116 - 3.2h + 2.7h^2), ln sigma_Y)",
    "linear": "linear blending of all three parameters, eq. (16)",
    "multiplicative": "component-wise logarithmic blending, eq. (17); Arrhenius, eq. (20), for Newtonian fluids",
    "bingham": "Bingham, eq. (21), in the section 4.5 frame: F = (h^1.4, eta^-1, ln sigma_Y)",
    "kendall-monroe": "Kendall-Monroe, eq. (22), in the section 4.5 frame: F = (h^1.4, eta^(1/3), ln sigma_Y)",
    "refutas": "Refutas, eq. (23), exact, in the section 4.5 frame (needs eta > 0.2 Pa s^h)",
    "refutas-approx": "Refutas approximated by eta^-0.384 (section 4.4), in the section 4.5 frame",
    "general": "the section 4.5 family: general:q=Q,p=P,f=POLY, e.g. general:q=0.6,p=0,f=0.116-3.2h+2.7h^2 "
               "(POLY in h and 1/h, e.g. 1.2/h-0.4+0.1h; q = 0 or p = 0 mean ln)",
}

_TERM = re.compile(
    r"""([+-])?                                   # sign
        (\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)?   # coefficient
        (?:(\*?h(?:\^(-?\d+))?)|(/h(?:\^(\d+))?))? # h, h^k, /h, /h^k
    """,
    re.VERBOSE,
)


def parse_polynomial(text: str, where: str = "f") -> list[tuple[int, float]]:
    """Parse a Laurent polynomial in h such as ``0.116-3.2h+2.7h^2`` or ``1.2/h-0.4+0.1h`` into (power, coef) terms."""
    s = text.replace(" ", "")
    if not s:
        raise InputError(f"{where}: empty polynomial; write e.g. 0.116-3.2h+2.7h^2")
    terms: dict[int, float] = {}
    pos = 0
    while pos < len(s):
        m = _TERM.match(s, pos)
        if not m or m.end() == pos or (m.group(2) is None and m.group(3) is None and m.group(5) is None):
            raise InputError(f"{where}: cannot read '{text}' at '{s[pos:]}'; write terms like 0.116, -3.2h, "
                             "2.7h^2, 1.5/h")
        sign = -1.0 if m.group(1) == "-" else 1.0
        if pos > 0 and m.group(1) is None:
            raise InputError(f"{where}: cannot read '{text}' at '{s[pos:]}': terms are joined by + or -")
        coef = float(m.group(2)) if m.group(2) else 1.0
        if m.group(3):
            k = int(m.group(4)) if m.group(4) else 1
        elif m.group(5):
            k = -(int(m.group(6)) if m.group(6) else 1)
        else:
            k = 0
        terms[k] = terms.get(k, 0.0) + sign * coef
        pos = m.end()
    return sorted(terms.items())


def get_model(spec: str | _core.Model) -> _core.Model:
    """A model by name (see :data:`MODEL_HELP`), or ``general:q=...,p=...,f=...``."""
    if isinstance(spec, _core.Model):
        return spec
    if spec.startswith("general"):
        rest = spec[len("general"):]
        if not rest.startswith(":"):
            raise InputError(f"--model {spec}: the general model needs parameters, e.g. "
                             "general:q=0.6,p=0,f=0.116-3.2h+2.7h^2")
        params = {"q": "1.4", "p": "0"}
        for item in rest[1:].split(","):
            if "=" not in item:
                raise InputError(f"--model {spec}: '{item}' is not KEY=VALUE; keys: q, p, f")
            k, v = item.split("=", 1)
            if k not in ("q", "p", "f"):
                raise InputError(f"--model {spec}: unknown key '{k}'; allowed: q, p, f")
            params[k] = v
        if "f" not in params:
            raise InputError(f"--model {spec}: f is required, e.g. f=0.116-3.2h+2.7h^2")
        try:
            q, p = float(params["q"]), float(params["p"])
        except ValueError:
            raise InputError(f"--model {spec}: q and p must be numbers, got q={params['q']}, p={params['p']}") from None
        return _core.Model.general(q, p, parse_polynomial(params["f"], f"--model {spec}: f"))
    if spec not in _core.Model.names() and spec != "arrhenius":
        raise InputError(f"--model {spec}: unknown model; allowed: {', '.join(_core.Model.names())}, "
                         "general:q=Q,p=P,f=POLY")
    return _core.Model.by_name(spec)


@dataclass(frozen=True)
class Blend:
    """A blended material. Units: h [-], eta [Pa s^h], sigma_y [Pa], density [kg/m^3], surface_tension [N/m]."""

    h: float
    eta: float
    sigma_y: float
    density: float
    model: str
    constituents: tuple[tuple[Material, float], ...]  # (material, mass fraction)
    surface_tension: float = 0.0  # gamma [N/m], the mass-fraction mean (blend())

    @property
    def herschel_bulkley(self) -> _core.HerschelBulkley:
        return _core.HerschelBulkley(self.h, self.eta, self.sigma_y)

    def stress(self, rate):
        """Shear stress [Pa] at shear rate ``rate`` [1/s], eq. (1)."""
        return self.herschel_bulkley.stress(rate)

    def to_json(self) -> dict:
        return {
            "h": self.h, "eta": self.eta, "sigma_y": self.sigma_y, "density": self.density,
            "surface_tension": self.surface_tension, "model": self.model,
            "constituents": [{"label": m.label, "mass_fraction": a} for m, a in self.constituents],
            "units": {"h": "-", "eta": "Pa s^h", "sigma_y": "Pa", "density": "kg/m^3", "surface_tension": "N/m"},
        }


def blend(materials: Sequence[Material], weights: Sequence[float], model: str | _core.Model = DEFAULT_MODEL) -> Blend:
    """Blend ``materials`` with mass ``weights`` (normalised to mass fractions) under ``model``.

    The density assumes volume-conserving mixing (section 4): 1/rho = sum_i alpha_i / rho_i. The surface tension
    is the mean by mass fraction, gamma = sum_i alpha_i gamma_i [N/m]: the rule the solver applies to each
    particle's (dynamic) mixing ratios (docs/solver.md, "Surface tension"), as it blends kappa and mu.
    """
    if len(materials) != len(weights):
        raise InputError(f"blend: {len(materials)} materials but {len(weights)} weights")
    if not materials:
        raise InputError("blend: give at least one LABEL=WEIGHT")
    mo = get_model(model)
    p = _core.blend([(m.label, m.h, m.eta, m.sigma_y) for m in materials], [float(w) for w in weights], mo)
    bad = [(k, v) for k, v in (("h", p.h), ("eta", p.eta), ("sigma_y", p.sigma_y))
           if not (v == v and abs(v) != float("inf")) or v < 0 or (k != "sigma_y" and v == 0)]
    if bad:
        got = ", ".join(f"{k} = {v}" for k, v in bad)
        raise InputError(f"--model {model if isinstance(model, str) else mo.describe()}: gives {got} "
                         "for this mixture; a model must give a finite h > 0, eta > 0 [Pa s^h] and sigma_y >= 0 "
                         "[Pa]")
    total = float(sum(weights))
    fractions = [float(w) / total for w in weights]
    density = _core.blend_density(fractions, [m.density for m in materials])  # 1/rho = sum alpha_i / rho_i
    # gamma = sum alpha_i gamma_i [N/m]
    gamma = _core.blend_surface_tension(fractions, [m.surface_tension for m in materials])
    name = mo.name if mo.name != "general" else f"general ({mo.describe()})"
    return Blend(p.h, p.eta, p.sigma_y, density, name, tuple(zip(materials, fractions)), gamma)


def parse_mixture(items: Sequence[str]) -> list[tuple[str, float]]:
    """Parse command-line ``LABEL=WEIGHT`` items; errors name the item and what is allowed."""
    out: list[tuple[str, float]] = []
    for it in items:
        if "=" not in it:
            raise InputError(f"'{it}': write LABEL=WEIGHT, e.g. Ho_b=0.5")
        label, w = it.rsplit("=", 1)
        try:
            weight = float(w)
        except ValueError:
            raise InputError(f"{label}: weight must be a number >= 0, got '{w}'") from None
        if not (weight >= 0) or weight == float("inf"):
            raise InputError(f"{label}: weight must be a finite number >= 0, got {w}")
        if any(label == l for l, _ in out):
            raise InputError(f"{label}: given twice; give each constituent once")
        out.append((label, weight))
    if out and sum(w for _, w in out) <= 0:
        raise InputError("weights: must not all be zero")
    return out
