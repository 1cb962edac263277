"""Fitting (sigma_Y, eta, h) to a measured flow curve by the paper's relative least squares, eq. (2).

The fit itself is C++ (``saucepan._core.fit_herschel_bulkley``); this module reads rheometer exports.

Accepted files: comma, semicolon or tab separated text (UTF-8, UTF-16 as Anton Paar RheoCompass exports, or
Latin-1), with any preamble lines, a header row naming a shear-rate column and a shear-stress column, and units either
in those header cells (``Shear Rate [1/s]``, ``Shear Stress (Pa)``) or in the row just below (``[1/s]``, ``[Pa]``).
Decimal commas are read when the separator is not a comma. Rows that are not numbers (interval markers, blank lines)
are skipped. Rate units: 1/s, s^-1, 1/min; stress units: Pa, mPa, kPa, dyn/cm^2.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

from . import _core
from .errors import InputError

_RATE_UNITS = {"1/s": 1.0, "s^-1": 1.0, "s-1": 1.0, "1/sec": 1.0, "/s": 1.0, "s⁻¹": 1.0, "1/min": 1.0 / 60.0}
_STRESS_UNITS = {"pa": 1.0, "mpa": 1e-3, "kpa": 1e3, "dyn/cm^2": 0.1, "dyn/cm2": 0.1, "dyn/cm²": 0.1}
_UNIT_IN_CELL = re.compile(r"[\[(]\s*([^\])]+?)\s*[\])]")


@dataclass
class FlowCurve:
    """A measured flow curve in SI units."""

    rates: list[float]     # shear rate [1/s]
    stresses: list[float]  # shear stress [Pa]
    rate_column: str
    stress_column: str


def _decode(raw: bytes, path: Path) -> str:
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return raw.decode("utf-16")
    for enc in ("utf-8-sig", "latin-1"):
        try:
            return raw.decode(enc)
        except UnicodeDecodeError:
            continue
    raise InputError(f"{path}: cannot decode the file as text")


def _is_rate(cell: str) -> bool:
    c = cell.lower()
    return "rate" in c or "γ̇" in c or c.strip() in ("gamma_dot", "shear_rate", "gammadot")


def _is_stress(cell: str) -> bool:
    c = cell.lower()
    return "stress" in c or c.strip().startswith("τ") or c.strip() in ("tau", "shear_stress")


def _unit(cell: str) -> str | None:
    m = _UNIT_IN_CELL.search(cell)
    return m.group(1).strip() if m else None


def _number(cell: str, decimal_comma: bool) -> float | None:
    c = cell.strip().replace("\u00a0", "").replace(" ", "")
    if decimal_comma:
        c = c.replace(".", "").replace(",", ".") if re.fullmatch(r"-?[\d.]+,\d*([eE][+-]?\d+)?", c) else c
    try:
        v = float(c)
    except ValueError:
        return None
    return v


def read_flow_curve(path: str | Path) -> FlowCurve:
    """Read a flow curve (shear rate, shear stress) from a rheometer export; convert to 1/s and Pa."""
    path = Path(path)
    try:
        text = _decode(path.read_bytes(), path)
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}") from None
    lines = text.splitlines()
    nonempty = [l for l in lines[:200] if l.strip()]
    # Tabs, then semicolons (exports with decimal commas), then commas: the first that most lines contain.
    delim = next((d for d in ("\t", ";") if sum(d in l for l in nonempty) >= 0.5 * len(nonempty)), ",")
    if "\x00" in text[:65536]:
        raise InputError(f"{path}: not a flow-curve table: it holds binary data (NUL bytes); export the "
                         "measurement as CSV or tab-separated text")
    try:
        rows = list(csv.reader(io.StringIO(text), delimiter=delim))
    except csv.Error as e:
        raise InputError(f"{path}: not a flow-curve table: {e}; export the measurement as CSV or tab-separated "
                         "text") from None
    decimal_comma = delim != ","

    header = None
    for i, row in enumerate(rows):
        ri = next((j for j, c in enumerate(row) if _is_rate(c)), None)
        si = next((j for j, c in enumerate(row) if _is_stress(c)), None)
        if ri is not None and si is not None:
            header = (i, ri, si)
            break
    if header is None:
        raise InputError(f"{path}: no header row with a shear-rate column and a shear-stress column; write e.g. "
                         "'shear rate [1/s],shear stress [Pa]'")
    hi, ri, si = header
    rate_name, stress_name = rows[hi][ri].strip(), rows[hi][si].strip()
    ru, su = _unit(rows[hi][ri]), _unit(rows[hi][si])
    start = hi + 1
    if (ru is None or su is None) and start < len(rows):  # units in the row below (Anton Paar style)
        nxt = rows[start]
        ru = ru or (_unit(nxt[ri]) if ri < len(nxt) else None)
        su = su or (_unit(nxt[si]) if si < len(nxt) else None)
    if ru is None:
        raise InputError(f"{path}: column '{rate_name}' has no unit; write it in the header, e.g. "
                         f"'shear rate [1/s]' (allowed: {', '.join(_RATE_UNITS)})")
    if su is None:
        raise InputError(f"{path}: column '{stress_name}' has no unit; write it in the header, e.g. "
                         f"'shear stress [Pa]' (allowed: Pa, mPa, kPa, dyn/cm^2)")
    rate_scale = _RATE_UNITS.get(ru.replace(" ", ""))
    stress_scale = _STRESS_UNITS.get(su.replace(" ", "").lower())
    if rate_scale is None:
        raise InputError(f"{path}: column '{rate_name}': unit '{ru}' is not a shear-rate unit; allowed: "
                         f"{', '.join(_RATE_UNITS)}")
    if stress_scale is None:
        raise InputError(f"{path}: column '{stress_name}': unit '{su}' is not a stress unit; allowed: "
                         "Pa, mPa, kPa, dyn/cm^2")

    rates, stresses = [], []
    for n, row in enumerate(rows[start:], start=start + 1):
        if len(row) <= max(ri, si):
            continue
        r, s = _number(row[ri], decimal_comma), _number(row[si], decimal_comma)
        if r is None or s is None:
            continue
        if not (math.isfinite(r) and r > 0):
            raise InputError(f"{path}: line {n}: {rate_name} must be > 0, got {row[ri].strip()}")
        if not (math.isfinite(s) and s > 0):
            raise InputError(f"{path}: line {n}: {stress_name} must be > 0 (eq. 2 divides by it), "
                             f"got {row[si].strip()}")
        rates.append(r * rate_scale)
        stresses.append(s * stress_scale)
    if len(rates) < 3:
        raise InputError(f"{path}: needs at least 3 data rows (shear rate, stress) to fit 3 parameters, "
                         f"found {len(rates)}")
    return FlowCurve(rates, stresses, rate_name, stress_name)


@dataclass
class Fit:
    """A fitted material. Units: h [-], eta [Pa s^h], sigma_y [Pa]; relative errors [-]."""

    h: float
    eta: float
    sigma_y: float
    curve: FlowCurve
    relative_error: list[float]
    objective: float

    def to_json(self) -> dict:
        return {
            "h": self.h, "eta": self.eta, "sigma_y": self.sigma_y,
            "relative_error": self.relative_error,
            "max_abs_relative_error": max(abs(e) for e in self.relative_error),
            "rms_relative_error": math.sqrt(self.objective / len(self.relative_error)),
            "points": [{"rate": r, "stress": s, "fitted": s * (1 + e), "relative_error": e}
                       for r, s, e in zip(self.curve.rates, self.curve.stresses, self.relative_error)],
            "units": {"h": "-", "eta": "Pa s^h", "sigma_y": "Pa", "rate": "1/s", "stress": "Pa"},
        }


def fit_flow_curve(curve: FlowCurve, source: str = "flow curve") -> Fit:
    """Eq. (2): argmin over (sigma_Y >= 0, eta, h) of the summed squared relative stress error.

    InputError if the data hold no viscosity: when the fitted viscous stress eta rate^h at the largest rate is
    under 0.1% of the measured stress there (a constant stress, say), eta and h are not determined by the data."""
    r = _core.fit_herschel_bulkley(curve.rates, curve.stresses)
    top = max(range(len(curve.rates)), key=lambda i: curve.rates[i])
    viscous = r.eta * curve.rates[top] ** r.h
    if not (viscous >= 1e-3 * curve.stresses[top]):
        raise InputError(f"{source}: the stress hardly grows with the shear rate ({min(curve.stresses):.4g} to "
                         f"{max(curve.stresses):.4g} Pa over {min(curve.rates):.4g} to {max(curve.rates):.4g} 1/s), "
                         f"so eq. 2 finds no viscosity (eta = {r.eta:.3g} Pa s^h); measure over a wider range of "
                         "shear rates")
    return Fit(r.h, r.eta, r.sigma_y, curve, list(r.relative_error), r.objective)


def fit_file(path: str | Path) -> Fit:
    return fit_flow_curve(read_flow_curve(path), str(path))
