"""Types of ``saucepan._core``, the pybind11 module of the C++ core (``cpp/bindings``).

Blending (Nagasawa et al. 2019, section 4), fitting (eq. 2), the MPM solver (section 5; docs/physics.md) and the
OpenVDB caches. SI units throughout. ``tests/test_stub.py`` checks that every public name of the compiled module is
here and the other way round, and that the parameter names match the bindings.
"""

from collections.abc import Sequence
from math import nan
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

# --- errors: the core's exception family (cpp/saucepan/errors.h, mapped in cpp/bindings/errors.cpp) ---------------

class Error(RuntimeError):
    """Base of the core's runtime errors."""

class DomainError(ValueError):
    """A value outside what the core accepts; the message names the field, the value and what is allowed."""

class IoError(OSError):
    """A file the core could not read or write; the message names the file and the reason."""

class InstabilityError(Error):
    """The simulation became unstable (a NaN, an inverted particle or a runaway speed)."""

class Cancelled(Error):
    """A long call stopped because it was asked to: ``Simulation.advance`` after ``cancel()``, or a call given a
    ``CancelToken`` (``cancel=``) after its ``cancel()``. It leaves no file behind."""

class CancelToken:
    """A request to stop, set from any thread and polled by the long calls given it as ``cancel=``
    (write_surface, write_points, write_mesh, mesh_sdf, Simulation.add_fill): they raise Cancelled soon after
    (docs/scenes.md, Stopping a bake)."""

    def __init__(self) -> None: ...
    def cancel(self) -> None:
        """Ask every call polling this token to stop (from any thread)."""
    def reset(self) -> None:
        """Clear a ``cancel()``."""
    @property
    def cancelled(self) -> bool: ...

# --- constants ------------------------------------------------------------------------------------------------------

SIGMA_Y_FLOOR: float
"""Yield stresses below this [Pa] count as this in a logarithmic sigma_Y blend (docs/physics.md, Blending domain)."""

MAX_CONSTITUENTS: int
"""The most constituents (materials) one simulation accepts."""

# --- blending and fitting -------------------------------------------------------------------------------------------

class HerschelBulkley:
    """Herschel-Bulkley parameters in simple-shear (rheometer) space, eq. (1): sigma = sigma_Y + eta rate^h."""

    def __init__(self, h: float, eta: float, sigma_y: float) -> None: ...
    @property
    def h(self) -> float:
        """Herschel-Bulkley power [-]."""
    @h.setter
    def h(self, value: float) -> None: ...
    @property
    def eta(self) -> float:
        """Consistency [Pa s^h]."""
    @eta.setter
    def eta(self, value: float) -> None: ...
    @property
    def sigma_y(self) -> float:
        """Yield stress [Pa]."""
    @sigma_y.setter
    def sigma_y(self, value: float) -> None: ...
    def stress(self, rate: ArrayLike) -> Any:
        """Shear stress [Pa] at shear rate ``rate`` [1/s], eq. (1): a float for a scalar, else an array."""

class Model:
    """A blending model: a map F of eq. (18) (docs/blending.md)."""

    @staticmethod
    def by_name(name: str) -> Model:
        """A named model (``names()``); DomainError names the allowed ones."""
    @staticmethod
    def names() -> list[str]: ...
    @staticmethod
    def general(q: float, p: float, f_terms: Sequence[tuple[int, float]]) -> Model:
        """The section 4.5 family F = (h^q, eta^f(h), sigma_Y^p), f(h) = sum of c h^k over (k, c) terms; q = 0 or
        p = 0 mean the logarithm."""
    @property
    def name(self) -> str: ...
    @property
    def q(self) -> float:
        """Exponent of the h warp, eq. (29) [-]; 0 means ln h."""
    @property
    def p(self) -> float:
        """Exponent of the sigma_Y warp, eq. (28) [-]; 0 means ln sigma_Y."""
    @property
    def f_terms(self) -> list[tuple[int, float]]:
        """f(h) as (power k, coefficient c) pairs."""
    @property
    def eta_warp(self) -> str:
        """One of "power" (eta^f(h)), "log" (ln eta) or "refutas" (eq. 23)."""
    def f(self, h: ArrayLike) -> Any:
        """The exponent f(h) of eq. (30) [-]: a float for a scalar, else an array."""
    def describe(self) -> str: ...

class Blender:
    """A fixed set of constituents under one model, their warped parameters cached."""

    def __init__(self, constituents: Sequence[tuple[str, float, float, float]], model: Model) -> None:
        """``constituents``: (name, h [-], eta [Pa s^h], sigma_y [Pa]) rows; checked against the model's domain."""
    @property
    def size(self) -> int: ...
    def blend(self, weights: Sequence[float]) -> HerschelBulkley:
        """Blend with mass weights (finite, >= 0, not all zero)."""
    def blend_many(self, alpha: ArrayLike) -> NDArray[np.float64]:
        """Blend n rows of mass fractions ((n, size), rows normalised) in parallel; returns (n, 3): h [-],
        eta [Pa s^h], sigma_y [Pa]."""

def blend(constituents: Sequence[tuple[str, float, float, float]], weights: Sequence[float],
          model: Model) -> HerschelBulkley:
    """Blend (name, h [-], eta [Pa s^h], sigma_y [Pa]) rows with mass weights; zero-weight constituents are dropped
    first (eq. 5)."""

def blend_density(fractions: Sequence[float], densities: Sequence[float]) -> float:
    """Density [kg/m^3] of a volume-additive mixture: 1/rho = sum_i fractions[i] / densities[i] (section 4); mass
    fractions [-] >= 0 (not all zero), densities [kg/m^3] > 0, one each per constituent."""
def blend_surface_tension(fractions: Sequence[float], surface_tensions: Sequence[float]) -> float:
    """Surface tension gamma [N/m] of a mixture, the mean by mass fraction: sum_i fractions[i] surface_tensions[i]
    / sum_i fractions[i], the solver's rule per particle; mass fractions [-] >= 0 (not all zero), surface tensions
    [N/m] >= 0, one each per constituent."""

def nonlinear_h_domain() -> tuple[float, float]:
    """The open interval of h [-] where f(h) of eq. (31) is negative: about (0.0374, 1.1478)."""

class FitResult:
    """What fit_herschel_bulkley found: the parameters and how well they fit."""

    @property
    def h(self) -> float:
        """Herschel-Bulkley power [-]."""
    @property
    def eta(self) -> float:
        """Consistency [Pa s^h]."""
    @property
    def sigma_y(self) -> float:
        """Yield stress [Pa]."""
    @property
    def relative_error(self) -> list[float]:
        """Per point, (model - measured) / measured [-], in the order of the rates."""
    @property
    def objective(self) -> float:
        """The sum of squared relative errors of eq. (2) [-]."""

def fit_herschel_bulkley(rates: Sequence[float], stresses: Sequence[float], h_min: float = 0.02,
                         h_max: float = 3.0) -> FitResult:
    """Relative least-squares fit of eq. (2) to rates [1/s] and stresses [Pa], sigma_y >= 0: h [-],
    eta [Pa s^h], sigma_y [Pa], relative_error [-], objective [-]."""

# --- the MPM solver (docs/solver.md, docs/physics.md) ----------------------------------------------------------------

def ugimp_axis_weights(xr: float, l: float, dx: float) -> tuple[int, list[float], list[float], float]:
    """One axis of the uGIMP kernel at xr = (x - x_0)/dx [cells] for box half-width l [cells] and cell dx [m]:
    (first node, 3 weights [-], 3 gradients [1/m], this axis' D_p entry [m^2])."""

def relax_excess_stress(x0: float, a: float, eta: float, h: float, guess: float = -1.0) -> float:
    """The return mapping's flow rule by backward Euler: the x [Pa] with x + a (x/eta)^(1/h) = x0, for x0 [Pa],
    a = 2 mu_hat dt [Pa s], eta [Pa s^h], h [-]; ``guess`` [Pa] is a warm start (<= 0: none)."""

class Sdf:
    """A signed distance field [m], negative inside."""

    def phi(self, x: Sequence[float]) -> float:
        """Signed distance [m] at the point x [m]."""
    def gradient(self, x: Sequence[float]) -> list[float]:
        """Unit outward normal [-] at x [m]."""

class PlaneSdf(Sdf):
    """The half-space below a plane through ``point`` [m]; ``normal`` points out of the solid."""

    def __init__(self, point: Sequence[float], normal: Sequence[float]) -> None: ...

class BoxSdf(Sdf):
    """An axis-aligned box from ``min`` to ``max`` [m]."""

    def __init__(self, min: Sequence[float], max: Sequence[float]) -> None: ...

class SphereSdf(Sdf):
    def __init__(self, center: Sequence[float], radius: float) -> None:
        """A ball of ``radius`` [m] about ``center`` [m]."""

class CylinderSdf(Sdf):
    def __init__(self, a: Sequence[float], b: Sequence[float], radius: float) -> None:
        """A solid cylinder of ``radius`` [m] with axis end points a and b [m]."""

class GridSdf(Sdf):
    """A sampled SDF on a regular grid (trilinear): what ``mesh_sdf`` returns."""

def mesh_sdf(vertices: ArrayLike, triangles: ArrayLike, voxel: float, cancel: CancelToken | None = None) -> GridSdf:
    """A closed triangle mesh (vertices (n, 3) [m], triangles (m, 3) indices) as an SDF of voxel size ``voxel``
    [m], through OpenVDB (its meshToVolume polls ``cancel``); releases the GIL."""

class _MaterialLike(Protocol):
    """What ``Simulation`` reads of a material (``saucepan.materials.Material`` has it): rheometer-space parameters."""

    @property
    def label(self) -> str: ...
    @property
    def h(self) -> float: ...        # [-]
    @property
    def eta(self) -> float: ...      # [Pa s^h]
    @property
    def sigma_y(self) -> float: ...  # [Pa]
    @property
    def density(self) -> float: ...  # [kg/m^3]
    @property
    def kappa(self) -> float: ...    # [Pa]
    @property
    def mu(self) -> float: ...       # [Pa]

class Simulation:
    """The MPM solver. Build it with ``saucepan.sim.Simulation``, not directly. The particle arrays are zero-copy
    views; they stay valid until the particle count changes, so fetch them again after ``advance()``."""

    def __init__(self, lo: Sequence[float], hi: Sequence[float], dx: float,
                 walls: Sequence[tuple[str, float, Sequence[float]]], gravity: Sequence[float],
                 materials: Sequence[_MaterialLike], mixing: str = "blend", model: Model | None = None,
                 calibration: str = "measured", cfl: float = 0.5, dt_max: float = 0.001,
                 particle_half_width: float = 0.25, moduli_scale: float = 1.0, max_speed: float = 100.0,
                 seed: int = 1, integrator: str = "projection", pressure_tolerance: float = 1e-06,
                 pressure_max_iterations: int = 500, elastic_strain: float = 0.02,
                 reference_rate: float = 10.0, pressure_preconditioner: str = "incomplete_cholesky",
                 volume_ratio: str = "cell", boundary_position: str = "nodes",
                 surface_tension_force: str = "csf",
                 wall_wetting: Sequence[str] = [], heat: bool = False, air_temperature: float = 293.15,
                 air_heat_transfer: float = 0.0, wall_heat: Sequence[tuple[float, float]] = [],
                 wall_contact_angle: Sequence[float] = []) -> None:
        """Domain lo, hi [m], cell dx [m]; 6 walls (-x, +x, -y, +y, -z, +z) as (boundary, friction [-],
        velocity [m/s]); gravity [m/s^2]; materials: ``saucepan.materials.Material`` objects (or any with their
        attributes), at most MAX_CONSTITUENTS; mixing "blend" or "labels"; model None for the nonlinear one;
        calibration "measured" (rheometer values, converted) or "paper" (the model's own); cfl [-], dt_max [s],
        particle_half_width [cells], moduli_scale [-], max_speed [m/s]; integrator "explicit" or "projection"
        (the volumetric stress by a pressure solve on the grid, docs/solver.md), pressure_tolerance [-] and
        pressure_max_iterations of its CG; elastic_strain [-] (> 0: every shear modulus is
        (sigma_y + eta reference_rate^h) / elastic_strain [Pa] instead of mu x moduli_scale) and reference_rate
        [1/s]; pressure_preconditioner "incomplete_cholesky" (IC(0)) or "jacobi", of the projection's CG;
        volume_ratio "cell" (F-bar, the default) or "particle": the explicit path's J in the bulk stress;
        boundary_position "nodes" (the default) or "surface" (ghost velocities): where the solids' conditions act;
        surface_tension_force "csf" (the default, the continuum surface force on the nodes) or "balanced" (the
        projection only: a pressure gamma kappa's traction in the pressure solve's operator, docs/solver.md);
        wall_wetting: the 6 walls' "air", "neutral" or "wet" (empty: all "neutral"), what each is to the surface
        tension (docs/solver.md, "Wetting"), and wall_contact_angle the angles [rad] the sauce meets the neutral
        ones at (20 to 160 degrees; nan, or empty for all: none, the mirror alone); heat: temperature as state (the
        materials' conductivity [W/(m K)], specific_heat [J/(kg K)] and temperature_law act), air_temperature [K]
        and air_heat_transfer
        [W/(m^2 K)] at the free surface, wall_heat: the 6 walls' (temperature [K], heat_transfer [W/(m^2 K)], 0:
        insulated) or none (docs/solver.md, "Temperature")."""
    def add_fill(self, sdf: Sdf, rotation: Sequence[float] = [1.0, 0.0, 0.0, 0.0],
                 translation: Sequence[float] = [0.0, 0.0, 0.0], mixture: Sequence[float] = ...,
                 velocity: Sequence[float] = [0.0, 0.0, 0.0], jitter: float = 0.5,
                 cancel: CancelToken | None = None, temperature: float = 0.0) -> int:
        """Seed 8 particles per cell (at ``temperature`` [K], with heat) inside the SDF posed by ``rotation`` (w, x, y, z) and ``translation`` [m],
        with initial ``velocity`` [m/s] and a jitter [fraction of the spacing]; returns how many. ``mixture`` (one
        weight per material) is required. Releases the GIL; ``cancel`` is polled per layer of seeds (Cancelled;
        the particles seeded so far stay, so discard the simulation)."""
    def add_particles(self, x: ArrayLike, v: ArrayLike, alpha: ArrayLike, temperature: ArrayLike | None = None) -> None:
        """Add particles at x (n, 3) [m] with velocities v (n, 3) [m/s] and mixing ratios alpha (n, K) [-]; with
        heat, temperatures (n,) [K] (None: the air's)."""
    def add_collider(self, sdf: Sdf, times: Sequence[float] = [0.0],
                     positions: Sequence[Sequence[float]] = [[0.0, 0.0, 0.0]],
                     rotations: Sequence[Sequence[float]] = [[1.0, 0.0, 0.0, 0.0]], boundary: str = "slip",
                     friction: float = 0.0, wetting: str = "neutral", temperature: float = 0.0,
                     heat_transfer: float = 0.0, contact_angle: float = nan) -> None:
        """A collider moved by keyframes: times [s], positions [m], rotations (w, x, y, z); boundary "sticky",
        "slip" or "separate"; Coulomb friction [-]; wetting "air", "neutral" or "wet": what it is to the surface
        tension (docs/solver.md, "Wetting"), with "neutral" at contact_angle [rad] (20 to 160 degrees; nan: none, the
        mirror alone); with heat, a fixed temperature [K] and its heat_transfer coefficient
        [W/(m^2 K)] to the sauce (0: insulated)."""
    def add_emitter(self, center: Sequence[float], direction: Sequence[float], radius: float, speed: float,
                    start: float = 0.0, stop: float = 1e30, mixture: Sequence[float] = ...,
                    jitter: float = 1.0, temperature: float = 0.0) -> None:
        """A nozzle: a disk at ``center`` [m] of ``radius`` [m] pouring along ``direction`` at ``speed`` [m/s] from
        ``start`` to ``stop`` [s]. ``mixture`` (one weight per material) is required; ``jitter``: each
        particle's random offset in its lattice cell, a fraction of the cell [-]; with heat, the sauce's
        ``temperature`` [K]."""
    def advance(self, seconds: float) -> None:
        """Advance by ``seconds`` [s]; releases the GIL; raises Cancelled if ``cancel()`` was called."""
    def cancel(self) -> None:
        """Ask a running ``advance()`` to stop (from any thread)."""
    def reset_cancel(self) -> None: ...
    def substep(self, dt_limit: float = 1e30) -> float:
        """One substep of at most ``dt_limit`` [s]; returns the step taken [s]."""
    def stable_dt(self) -> float:
        """The step [s] the CFL bound (and with surface tension the capillary one, and the deformation bound
        cfl / max |grad v|) allows now (docs/physics.md, Time step; docs/solver.md, Surface tension, Time step)."""
    def stable_dt_bound(self) -> str:
        """The bound that sets ``stable_dt()`` now: "cfl", "capillary", "deformation" or "dt_max"."""
    def save_state(self, cancel: CancelToken | None = None) -> bytes:
        """The whole evolving state (a checkpoint); releases the GIL, ``cancel`` is polled between the arrays."""
    def load_state(self, state: bytes) -> None:
        """Restore ``save_state()`` of a simulation built from the same scene; fetch the views anew."""
    def transfer_round_trip(self) -> None:
        """P2G then G2P without forces or advection (for the conservation tests)."""
    def grid_totals(self) -> tuple[float, list[float], list[float]]:
        """(mass [kg], momentum [kg m/s], angular momentum [kg m^2/s]) on the grid after ``transfer_round_trip``."""
    @property
    def time(self) -> float:
        """Simulated time [s]."""
    @property
    def num_particles(self) -> int: ...
    @property
    def num_materials(self) -> int: ...
    @property
    def substeps(self) -> int:
        """Substeps taken so far."""
    @property
    def threads(self) -> int:
        """Threads for this simulation's parallel loops, 0 for OpenMP's default; applied on whichever thread
        advances it (OpenMP's setting is per thread)."""
    @threads.setter
    def threads(self, n: int) -> None: ...
    @property
    def team_size(self) -> int:
        """Threads that ran the last substep's particle update (0 before the first)."""
    @property
    def last_dt(self) -> float:
        """The last substep [s]."""
    @property
    def last_dt_bound(self) -> str:
        """The bound that set the last substep: "cfl" (wave speed and max |v|), "capillary" (surface tension),
        "deformation" (cfl / max |grad v|), "dt_max", "limit" (advance landing on its time), or "" before the first substep and after load_state."""
    @property
    def dt_bound_substeps(self) -> dict[str, int]:
        """{"dt_max": n, "cfl": n, "capillary": n, "deformation": n}: of the substeps since the start (part of the state), how many
        each bound of stable_dt set; one cut short to land on advance()'s time counts under the bound it was cut
        from, so the counts sum to substeps."""
    @property
    def has_heat(self) -> bool:
        """Whether temperature is state (heat=True): particles carry one, heat conducts."""
    @property
    def temperatures(self) -> NDArray[np.float64]:
        """(n,) the particles' temperatures T_p [K], a writable zero-copy view (empty without heat)."""
    @property
    def total_heat(self) -> float:
        """sum_p m_p c_p T_p [J] (0 without heat)."""
    @property
    def conduction_dt(self) -> float:
        """The conduction's own step bound [s]: a longer substep conducts in several steps."""
    @property
    def specific_heats(self) -> NDArray[np.float64]:
        """(n,) each particle's specific heat capacity c_p [J/(kg K)], a copy."""
    @property
    def has_surface_tension(self) -> bool:
        """Whether any material has surface_tension > 0 [N/m]."""
    def particle_surface_tension(self) -> NDArray[np.float64]:
        """(n,) each particle's surface tension gamma_p [N/m] (a copy)."""
    @property
    def max_speed(self) -> float:
        """The largest particle speed of the last substep [m/s]."""
    @property
    def bytes_per_particle(self) -> int: ...
    @property
    def grid_bytes(self) -> int: ...
    @property
    def total_mass(self) -> float:
        """[kg]"""
    @property
    def total_momentum(self) -> list[float]:
        """[kg m/s]"""
    @property
    def total_angular_momentum(self) -> list[float]:
        """About the origin, the APIC affine part included [kg m^2/s]."""
    def pressure_at(self, points: ArrayLike) -> NDArray[np.float64]:
        """Integrator "projection": the pressure [Pa] (positive in compression) of the last solve in the cell of
        each point [m] (n, 3); 0 outside the cells that held particles, and always 0 for "explicit"."""
    @property
    def pressure_iterations(self) -> int:
        """CG iterations of the last pressure solve (integrator "projection"; else 0)."""
    @property
    def pressure_iterations_total(self) -> int:
        """CG iterations of every pressure solve since the simulation was built (integrator "projection"; else 0)."""
    @property
    def pressure_seconds(self) -> float:
        """Wall seconds [s] spent in the pressure solves since the simulation was built (integrator "projection";
        else 0)."""
    @property
    def pressure_cells(self) -> int:
        """Cells of the last pressure solve (integrator "projection"; else 0)."""
    def collider_distances(self, points: ArrayLike) -> NDArray[np.float64]:
        """(n, colliders) signed distances [m], negative inside, of the points [m] to each collider, posed at the
        current time."""
    @property
    def positions(self) -> NDArray[np.float64]:
        """(n, 3) positions [m], a writable view."""
    @property
    def velocities(self) -> NDArray[np.float64]:
        """(n, 3) velocities [m/s], a writable view."""
    @property
    def ids(self) -> NDArray[np.uint64]:
        """(n,) persistent ids: ``advance()`` re-sorts the arrays by grid block, so track particles by id."""
    @property
    def J(self) -> NDArray[np.float64]:
        """(n,) det F [-]."""
    @property
    def mass(self) -> NDArray[np.float64]:
        """(n,) particle masses [kg]."""
    @property
    def kirchhoff_stress(self) -> NDArray[np.float64]:
        """(n, 3, 3) Kirchhoff stress tau [Pa]; the Cauchy stress is tau / J."""
    @property
    def mixture(self) -> NDArray[np.float32]:
        """(n, K) initial mixing ratios alpha_p [-]."""
    @property
    def dynamic_mixture(self) -> NDArray[np.float32]:
        """(n, K) dynamic mixing ratios of eq. (44) [-]."""
    @property
    def parameters(self) -> NDArray[np.float64]:
        """(n, 5) model-space kappa [Pa], mu [Pa], sigma_Y [Pa], eta [Pa s^h], h [-] per particle."""
    @property
    def affine(self) -> NDArray[np.float64]:
        """(n, 3, 3) APIC affine matrices B_p [m^2/s], a writable view."""

# --- OpenVDB --------------------------------------------------------------------------------------------------------

class SurfaceResult:
    """What write_surface did and how long each half took."""

    @property
    def active_voxels(self) -> int:
        """Active voxels of the level set 'surface'."""
    @property
    def level(self) -> float:
        """The volume fraction the surface was drawn at [-]."""
    @property
    def particle_volume(self) -> float:
        """The particles' volume [m^3]."""
    @property
    def enclosed_volume(self) -> float:
        """Volume where the smoothed volume fraction exceeds the level [m^3]."""
    @property
    def surfacing_s(self) -> float:
        """Wall time of rasterising, smoothing, redistancing and sampling [s]."""
    @property
    def write_s(self) -> float:
        """Wall time of writing the file [s]."""

class NormalDeviation:
    """How rough a level set is: over the voxels of its zero band, the angles between each unit normal and the mean
    normal of the band nearby."""

    @property
    def count(self) -> int:
        """Voxels of the zero band."""
    @property
    def median(self) -> float:
        """[degrees]"""
    @property
    def p90(self) -> float:
        """90th percentile [degrees]."""
    @property
    def volume(self) -> float:
        """Enclosed volume [m^3]."""

class PointsData:
    """The points of a points file, in file order; the arrays are zero-copy views of what was read, which they keep
    alive."""

    @property
    def positions(self) -> NDArray[np.float64]:
        """(n, 3) positions [m]."""
    @property
    def velocities(self) -> NDArray[np.float32]:
        """(n, 3) velocities [m/s] (zeros if the file has no v)."""
    @property
    def ids(self) -> NDArray[np.int64]:
        """(n,) ids (-1 if the file has no id)."""
    @property
    def labels(self) -> list[str]:
        """The constituents: the file's mix_<label> attributes."""
    @property
    def mixture(self) -> NDArray[np.float32]:
        """(n, K) mixing ratios [-], a column per label."""
    @property
    def temperatures(self) -> NDArray[np.float32]:
        """(n,) temperatures [K] (empty if the file has no temperature attribute)."""

class LevelSetData:
    """The active voxels of a FloatGrid, in tree order; the arrays are zero-copy views of what was read, which they
    keep alive."""

    @property
    def positions(self) -> NDArray[np.float64]:
        """(n, 3) voxel centres [m]."""
    @property
    def values(self) -> NDArray[np.float32]:
        """(n,) values (of a level set: signed distance [m], negative inside)."""
    @property
    def voxel_size(self) -> float:
        """The grid's voxel size along x [m]."""
    @property
    def level_set(self) -> bool:
        """The grid's class is level set."""

class MeshResult:
    """What write_mesh wrote and how long each part took."""

    @property
    def vertices(self) -> int:
        """Vertices written."""
    @property
    def triangles(self) -> int:
        """Triangles written."""
    @property
    def properties(self) -> list[str]:
        """Per-vertex properties after x y z, in file order."""
    @property
    def read_s(self) -> float:
        """Wall time of reading the surface file [s]."""
    @property
    def mesh_s(self) -> float:
        """Wall time of volumeToMesh and splitting the quads [s]."""
    @property
    def sample_s(self) -> float:
        """Wall time of sampling velocity and mixture at the vertices [s]."""
    @property
    def write_s(self) -> float:
        """Wall time of writing the PLY file [s]."""

def write_sphere_level_set(path: str, grid_name: str, center: Sequence[float], radius: float, voxel_size: float,
                           half_width: float = 3.0) -> int:
    """Write a sphere level set (center, radius, voxel_size [m]; half_width [voxels]); returns the active voxels."""

def write_surface(path: str, positions: ArrayLike, velocities: ArrayLike, mixture: ArrayLike, labels: Sequence[str],
                  voxel_size: float, particle_spacing: float, smoothing_radius: float, half_width: float = 3.0,
                  keep_volume: bool = True, cancel: CancelToken | None = None,
                  scalar_names: Sequence[str] = []) -> SurfaceResult:
    """Write the grids surface (level set [m]), velocity [m/s] and mix_<label> [-] from particles (positions [m],
    velocities [m/s], mixture (n, K)): the isosurface of their volume fraction (particle_spacing^3 each [m^3])
    smoothed by a Gaussian of smoothing_radius [m], at the level enclosing their volume (keep_volume) or 1/2;
    voxel_size [m]; half_width [voxels]. Returns a SurfaceResult: active_voxels, level [-], particle_volume and
    enclosed_volume [m^3], surfacing_s and write_s (wall times [s]). Releases the GIL; ``cancel`` stops it
    (Cancelled, no file). ``scalar_names``: further per-particle scalars (e.g. "temperature" [K]) as the last
    columns of mixture, written as FloatGrids of those names."""

def normal_deviation(path: str, grid: str = "surface", radius: float = 0.001) -> NormalDeviation:
    """Over the zero band of a level set, the angles [degrees] between each normal and the mean normal within
    radius [m]: count, median, p90; and the enclosed volume [m^3]."""

def write_points(path: str, positions: ArrayLike, velocities: ArrayLike, mixture: ArrayLike, ids: ArrayLike,
                 labels: Sequence[str], voxel_size: float, cancel: CancelToken | None = None,
                 scalar_names: Sequence[str] = []) -> int:
    """Write a PointDataGrid "particles" (P [m], v [m/s], id, mix_<label> [-]); returns the point count. Releases
    the GIL; ``cancel`` stops it (Cancelled, no file). ``scalar_names``: further float attributes (e.g.
    "temperature" [K]) as the last columns of mixture."""

def read_points(path: str, grid: str = "particles") -> PointsData:
    """Read a points file: positions [m], velocities [m/s], ids, labels and mixture (n, K) [-]."""

def read_level_set(path: str, grid: str = "surface", inside_only: bool = False) -> LevelSetData:
    """Read the active voxels of a FloatGrid: positions (n, 3) voxel centres [m], values (n,) signed distance [m],
    voxel_size [m], level_set (bool); ``inside_only`` keeps the negative ones."""

MESH_ADAPTIVITY: float  # write_mesh's default adaptivity [-]

def write_mesh(surface_path: str, ply_path: str, adaptivity: float = 0.05, grid: str = "surface",
               labels: Sequence[str] = [], cancel: CancelToken | None = None) -> MeshResult:
    """Polygonise the level set ``grid`` of a surface file (OpenVDB volumeToMesh, isovalue 0, ``adaptivity`` 0 to 1
    [-], default MESH_ADAPTIVITY) into a binary little-endian PLY at ``ply_path`` of triangles facing out of the
    inside (counter-clockwise seen from outside): per vertex x y z [m], then vx vy vz [m/s] and mix_<label> [-],
    sampled trilinearly from the file's ``velocity`` and ``mix_<label>`` grids: the ``labels`` given, in their
    order (OSError if one is missing), or else every mix_ grid, sorted by name. Returns a MeshResult: vertices,
    triangles, properties (the names after x y z), read_s, mesh_s, sample_s and write_s (wall times [s]). Releases
    the GIL; ``cancel`` is checked between the steps and while sampling and writing (volumeToMesh itself takes
    none): Cancelled, no file."""

def vdb_grid_names(path: str) -> list[str]: ...
def openvdb_version() -> str: ...
def eigen_version() -> str: ...
def set_num_threads(n: int) -> None:
    """OpenMP threads for the solver and the blends."""
def openmp_max_threads() -> int: ...
