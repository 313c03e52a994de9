"""Two-plane transfer-matrix model on the Riccati core (:mod:`model.riccati` with ``p = 4``).

State halves at a station (each lateral plane with the single-plane convention of ``model/tmm.py``,
``M = EI w''``, ``Q = dM/dz``, applied to ``w = x`` and to ``w = y``):

    d = [x, psi_x, y, psi_y]     [m, rad, m, rad],   psi_x = dx/dz = theta_y,  psi_y = dy/dz = -theta_x
    f = [M_x, Q_x, M_y, Q_y]     [N m, N, N m, N]

Axes as in ``model/fem_lateral.py`` (x at 0 deg, the keyphasor probe; y at 90 deg in the direction of
rotation; spin ``Omega`` [rad/s] about +z; ``theta_x``, ``theta_y`` the FE's rotations). Motion is
``Re(d exp(s t))``, ``s`` [rad/s] complex (``s = i w`` for a steady whirl at ``w``).

Fields: the massless Euler-Bernoulli field of ``model/tmm.py`` in each plane, i.e. the blocks of
:func:`model.riccati.field_blocks` repeated on the diagonal (the planes couple at stations only).

Station ``i`` adds ``f_R = f_L + K_i(s, Omega) d + F`` (the single-plane Eq. 11 with its shear-row
sign, physics-notes.md, in both planes; Lalanne and Ferraris 1998 Sec. 2.1-2.3 for the gyroscopic and
2x2 bearing terms, Lund's convention, API 684 Sec. 2.4):

- moment rows: ``[M_x, M_y] += R [psi_x, psi_y]``, ``R = [[k_r + J_d s^2, Omega J_p s],
  [-Omega J_p s, k_r + J_d s^2]]`` (the FE's rows of ``theta_y`` and ``-theta_x``: ``G = J_p [[0, 1],
  [-1, 0]]`` on ``(theta_x, theta_y)`` rewritten in ``psi``). Under synchronous circular forward whirl
  (``s = i Omega``, ``psi_y = -i psi_x``) the x row is ``k_r - (J_d - J_p) Omega^2``, the
  single-plane gyroscopic option; backward whirl sees ``J_d + J_p``.
- shear rows: ``[Q_x, Q_y] -= Z [x, y]``, ``Z = (m s^2 + c_g s) I + sum_bearings Z_j`` with the
  bearing ``Z_b = K_j + s C_j`` (2x2, ``k_xy`` the x force per metre of y) and, on a pedestal
  ``Z_s = diag(k_sx, k_sy) + s diag(c_sx, c_sy) + m_s s^2 I``, the series spring
  ``Z_j = Z_b (Z_b + Z_s)^-1 Z_s`` (the pedestal's ``x, y`` condensed into the station, as the
  single-plane ``Pedestals`` does; ``u_p = (Z_b + Z_s)^-1 Z_b u``).
- unbalance ``U = m e exp(i theta)`` [kg m] at spin ``Omega``: ``F_Qx = U Omega^2``, ``F_Qy = -i U
  Omega^2`` (the FE's forcing, interfaces.md "Phase").

Free ends (``f = 0``) at both ends. The Riccati sweep gives ``S_n``; the free vibration condition is
``det S_n = 0``.

Real forms (for real root searches with the sign-corrected determinant of ``model/riccati.py``): the
change of variables ``y = i y'`` (``T = diag(1, 1, i, i)`` on ``d`` and on ``f``; it commutes with
the plane-diagonal fields) makes ``T^-1 K T`` real at ``s = i w`` whenever damping and cross-coupled
stiffness are absent: the gyroscopic entries become ``-w Omega J_p``. A rotationally symmetric rotor
(every support ``K = [[a, b], [-b, a]]``, ``C`` likewise, pedestals isotropic) is further split
exactly by the plane rotation ``Q = [[1, 1], [1, -1]] / sqrt(2)``: the sum block is the backward
circular whirl (``Y = i X``; on ``s = i w`` its rotational entry is ``k_r - (J_d + J_p Omega / w)
w^2``), the difference block the forward one (``Y = -i X``, ``k_r - (J_d - J_p Omega / w) w^2``),
each a ``p = 2`` problem, ``det S_n = det S_back det S_fwd``. Without
the split the determinant of an isotropic rotor would be a square (double roots, no sign change). Likewise a
rotor without gyroscopic moments and with diagonal supports is split into its x and y planes (its
two planes' roots nearly coincide on near-rigid anisotropic supports). Only a rotor with both
gyroscopic moments (or cross-coupled supports) and anisotropy is solved as one p = 4 factor: there
two roots closer than a scan step can hide from the real root search (a stated limit; the damped
search seeds a dip of ``|D|`` without a sign change twice, which finds such pairs where they dip).

Costs: one Riccati sweep per evaluation, vectorized over columns of ``(s, Omega)``, so that a
Campbell diagram's speeds and modes iterate together. The forced response never sweeps ``p = 4``:
the backward and forward circles are two ``p = 2`` chains that only the anisotropic supports couple
(:func:`unbalance_responses`); ``p = 4`` stays for the free problem of an anisotropic gyroscopic
rotor (its determinant, synchronous criticals, damped modes and :func:`mode_shapes`).
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import condensation, riccati
from .critical_speeds import (COUNTED_SCAN_POINTS, polish_roots, refine_counted_brackets, refine_sign_changes,
                              separate_close_roots)
from .fem_lateral import require_two_plane_rotor  # the same refusals as the FE
from .lateral_modes import whirl_name, whirl_ratio
from .lateral_response import Orbits, orbit_ellipses
from .phase import quantity_factor
from .rotor import Rotor
from .units import rad_s_to_rpm, rpm_to_rad_s

logger = logging.getLogger(__name__)

#: Relative size of a support's asymmetry below which it counts as rotationally symmetric.
SYMMETRY_RTOL = 1.0e-12


@dataclass(frozen=True)
class TwoPlaneRotor:
    """The arrays the two-plane TMM needs (module docstring), from :func:`two_plane_rotor`.

    mass_kg, j_d_kg_m2, j_p_kg_m2 (zero without gyroscopics), k_r_n_m_rad, ground_damping_n_s_m (n,);
    fields: p = 4 blocks; fields_planar: p = 2 blocks; support_station (k,); support_k_n_m,
    support_c_n_s_m (k, 2, 2); pedestal (k,) bool; pedestal_k_n_m, pedestal_c_n_s_m (k, 2);
    pedestal_mass_kg (k,); symmetric: rotationally symmetric supports (module docstring).
    """

    n_stations: int
    mass_kg: np.ndarray
    j_d_kg_m2: np.ndarray
    j_p_kg_m2: np.ndarray
    k_r_n_m_rad: np.ndarray
    ground_damping_n_s_m: np.ndarray
    fields: riccati.FieldBlocks
    fields_planar: riccati.FieldBlocks
    support_station: np.ndarray
    support_k_n_m: np.ndarray
    support_c_n_s_m: np.ndarray
    pedestal: np.ndarray
    pedestal_k_n_m: np.ndarray
    pedestal_c_n_s_m: np.ndarray
    pedestal_mass_kg: np.ndarray
    symmetric: bool

    @property
    def planes_decoupled(self) -> bool:
        """No gyroscopic moments and diagonal supports: the x-z and y-z planes are independent."""
        return not (np.any(self.j_p_kg_m2) or np.any(self.support_k_n_m[:, 0, 1]) or np.any(self.support_k_n_m[:, 1, 0])
                    or np.any(self.support_c_n_s_m[:, 0, 1]) or np.any(self.support_c_n_s_m[:, 1, 0]))

    @property
    def cross_coupled(self) -> bool:
        """Any off-diagonal support stiffness (makes the undamped problem non-real)."""
        return bool(np.any(self.support_k_n_m[:, 0, 1]) or np.any(self.support_k_n_m[:, 1, 0]))


def _block_diagonal(blocks: np.ndarray) -> np.ndarray:
    """(n, 2, 2) -> (n, 4, 4) with the block in both planes."""
    out = np.zeros((blocks.shape[0], 4, 4))
    out[:, :2, :2] = blocks
    out[:, 2:, 2:] = blocks
    return out


def _is_rotationally_symmetric(k: np.ndarray) -> bool:
    """Every (2, 2) matrix of ``k`` of the form ``[[a, b], [-b, a]]``."""
    scale = np.abs(k).max() if k.size else 0.0
    return bool(scale == 0.0 or (np.abs(k[:, 0, 0] - k[:, 1, 1]).max() <= SYMMETRY_RTOL * scale
                                 and np.abs(k[:, 0, 1] + k[:, 1, 0]).max() <= SYMMETRY_RTOL * scale))


def two_plane_rotor(rotor: Rotor, gyroscopic: bool | None = None) -> TwoPlaneRotor:
    """The two-plane arrays of a built rotor (``build_rotor(..., two_plane=True)`` for anisotropic
    files); ``gyroscopic`` overrides ``[rotor] gyroscopic``. Same refusals as ``assemble_lateral``."""
    require_two_plane_rotor(rotor)
    st, sup = rotor.stations, rotor.lateral_supports
    gyro = rotor.gyroscopic if gyroscopic is None else gyroscopic
    j_p = np.asarray(rotor.polar_inertia_kg_m2, dtype=float)
    # StationArrays holds J_d - J_p under [rotor] gyroscopic (the synchronous forward reduction)
    j_d = st.inertia_kg_m2 + (j_p if rotor.gyroscopic else 0.0)
    planar = riccati.field_blocks(st.field_length_m, st.field_ei_n_m2)
    fields = riccati.FieldBlocks(*(_block_diagonal(b) for b in (planar.t11, planar.t12, planar.t22)))
    ped_k, ped_c = sup.pedestal_stiffness_n_m, sup.pedestal_damping_n_s_m
    symmetric = (_is_rotationally_symmetric(sup.stiffness_n_m) and _is_rotationally_symmetric(sup.damping_n_s_m)
                 and np.allclose(ped_k[:, 0], ped_k[:, 1], rtol=SYMMETRY_RTOL, atol=0.0)
                 and np.allclose(ped_c[:, 0], ped_c[:, 1], rtol=SYMMETRY_RTOL, atol=0.0))
    return TwoPlaneRotor(
        n_stations=st.n_stations, mass_kg=st.mass_kg, j_d_kg_m2=j_d, j_p_kg_m2=j_p if gyro else np.zeros_like(j_p),
        k_r_n_m_rad=st.k_r_n_m_rad, ground_damping_n_s_m=sup.ground_damping_n_s_m, fields=fields, fields_planar=planar,
        support_station=np.asarray(sup.stations, dtype=int), support_k_n_m=sup.stiffness_n_m,
        support_c_n_s_m=sup.damping_n_s_m, pedestal=np.asarray(sup.on_pedestal, dtype=bool), pedestal_k_n_m=ped_k,
        pedestal_c_n_s_m=ped_c, pedestal_mass_kg=sup.pedestal_mass_kg, symmetric=symmetric)


def _square(s: np.ndarray, damped: bool) -> np.ndarray:
    """``s^2``, real where the problem is undamped on ``s = i w`` (real arithmetic for the real forms)."""
    return -(s.imag**2) if not damped and not np.any(s.real) else s * s


def support_impedance(tp: TwoPlaneRotor, j: int, s: np.ndarray, damped: bool, cross: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """(2, 2, n) dynamic stiffness ``Z_j`` of support ``j`` at ``s`` (module docstring), and the
    (2, 2, n) ``Z_b + Z_s`` of its pedestal (``None`` on a rigid foundation)."""
    k = tp.support_k_n_m[j].copy()
    if not cross:
        k[0, 1] = k[1, 0] = 0.0
    s2 = _square(s, damped)
    if damped:
        z_b = k[:, :, None] + tp.support_c_n_s_m[j][:, :, None] * s[None, None, :]
    else:
        z_b = np.broadcast_to(k[:, :, None], (2, 2, s.size)).astype(s2.dtype)
    if not tp.pedestal[j]:
        return z_b, None
    z_s = np.zeros_like(z_b)
    for a in range(2):
        z_s[a, a] = tp.pedestal_k_n_m[j, a] + tp.pedestal_mass_kg[j] * s2 + (tp.pedestal_c_n_s_m[j, a] * s if damped else 0.0)
    total = z_b + z_s
    inv, _ = riccati.batched_inverse(total)
    return riccati.mat_mul(riccati.mat_mul(z_b, inv), z_s), total


#: Up to this many columns a sweep reads each station's entries from one stacked set built for all
#: stations at once (a few numpy calls where one per station and entry was most of a sweep's cost on
#: the reference rotor's 38 stations at the criticals' few speeds); beyond it station by station (at
#: the map's 8 001 columns the stacked arrays leave the cache: its p = 2 paths were 10-30 % slower).
STACKED_MAX_COLUMNS = 1024


@dataclass(frozen=True)
class StationStiffness:
    """Stations' 4x4 (or a factor's 2x2) dynamic stiffness on ``d`` into ``f`` at ``n_columns``
    frequencies: ``entries_at(rows)`` gives ``{(row, col): (len(rows), n)}`` for an array of station
    indices ``rows``, the entries one of them has (zero at the others), and ``{(row, col): (n,)}`` for
    one index. Called with a station index it is the ``{(row, col): (n,)}`` of
    ``model.riccati.sweep``: a row of :attr:`every_station` (built once) on few columns, built for
    that station alone on many (``STACKED_MAX_COLUMNS``)."""

    entries_at: Callable[[int | np.ndarray], dict]
    n_stations: int
    n_columns: int

    def __call__(self, i: int) -> dict:
        if self.n_columns <= STACKED_MAX_COLUMNS:
            return {key: value[i] for key, value in self.every_station.items()}
        return self.entries_at(i)

    @functools.cached_property
    def every_station(self) -> dict:
        """``{(row, col): (n_stations, n_columns)}``, built on first use and kept."""
        return self.entries_at(np.arange(self.n_stations))


def station_stiffness(tp: TwoPlaneRotor, s: np.ndarray, spin_rad_s: np.ndarray, damped: bool = True,
                      cross: bool = True) -> StationStiffness:
    """The nonzero entries of the stations' 4x4 dynamic stiffness on ``d`` into ``f`` (module
    docstring) at the complex frequencies ``s`` [rad/s] and spins ``spin_rad_s`` (n,) (each column
    its own pair). ``damped = False`` drops every ``C``; ``cross = False`` drops the supports'
    cross-coupled stiffness (the seeds of the damped root search)."""
    s = np.asarray(s, dtype=complex)
    spin = np.broadcast_to(np.asarray(spin_rad_s, dtype=float), s.shape)
    s2 = _square(s, damped)
    supports: dict[int, np.ndarray] = {}
    for j, i in enumerate(tp.support_station):  # a loop over the few supports
        z, _ = support_impedance(tp, j, s, damped, cross)
        supports[int(i)] = supports[int(i)] + z if int(i) in supports else z

    def entries_at(rows) -> dict:
        one = np.ndim(rows) == 0  # one station: scalar coefficients (numpy's scalar fast path)

        def col(a: np.ndarray):
            return a[rows] if one else a[rows, None]

        trans = col(tp.mass_kg) * s2 + (col(tp.ground_damping_n_s_m) * s if damped else 0.0)
        out = {(1, 0): -trans, (3, 2): -trans}
        if np.any(col(tp.k_r_n_m_rad)) or np.any(col(tp.j_d_kg_m2)):
            out[(0, 1)] = out[(2, 3)] = col(tp.k_r_n_m_rad) + col(tp.j_d_kg_m2) * s2
        if np.any(col(tp.j_p_kg_m2)):
            gyro = col(tp.j_p_kg_m2) * spin * s
            out[(0, 3)], out[(2, 1)] = gyro, -gyro
        if one:
            z = supports.get(int(rows))
        else:
            here = [(k, supports[int(i)]) for k, i in enumerate(rows) if int(i) in supports]
            z = np.zeros((2, 2, rows.size, s.size), dtype=here[0][1].dtype) if here else None
            for k, z_i in here:
                z[:, :, k] = z_i
        if z is not None:
            out[(1, 0)] = out[(1, 0)] - z[0, 0]
            out[(3, 2)] = out[(3, 2)] - z[1, 1]
            out[(1, 2)] = -z[0, 1]
            out[(3, 0)] = -z[1, 0]
        return out

    return StationStiffness(entries_at, tp.n_stations, s.size)


def pedestal_pole_factor(tp: TwoPlaneRotor, problem: "Problem", s: np.ndarray, damped: bool = True,
                         cross: bool = True) -> np.ndarray:
    """(n,) ``prod_j det(W_j(s)) / det(W_j(0))`` over the pedestals, ``W_j = Z_b + Z_s`` in the
    problem's basis (a circular block: its diagonal entry): the condensed pedestals' ``Z_j`` have
    poles where it vanishes; times it, ``det S_n`` is that of the system with the pedestal DOFs kept
    (same roots, no poles). 1 without pedestals."""
    s = np.asarray(s, dtype=complex)
    out = np.ones(s.shape, dtype=complex)
    inv = np.linalg.inv(problem.planes)
    for j in np.flatnonzero(tp.pedestal):
        for at, scale in ((s, None), (np.zeros(1, dtype=complex), 1)):
            _, w = support_impedance(tp, int(j), at, damped, cross)
            w = np.einsum("ab,bcn,cd->adn", inv, w, problem.planes)
            f = riccati.determinant(w) if problem.block is None else w[problem.block, problem.block]
            if scale is None:
                value = f
            else:
                out *= value / f[0]
    return out


# -- bases: the planes' change of variables ---------------------------------------------------------------

#: ``T_plane`` of the module docstring (d = (T_plane kron I_2) d~): plane y = i y' (real form) and
#: the rotation into backward (sum) and forward (difference) circles.
REAL_PLANES = np.diag([1.0, 1.0j])
CIRCULAR_PLANES = REAL_PLANES @ (np.array([[1.0, 1.0], [1.0, -1.0]]) / np.sqrt(2.0))


def transformed(stiffness: StationStiffness, planes: np.ndarray, block: int | None = None,
                real: bool = False) -> StationStiffness:
    """Station stiffness in the basis ``d = (planes kron I_2) d~`` (and the same for ``f``):
    ``K~ = (planes^-1 kron I_2) K (planes kron I_2)``; with ``block`` only that plane's 2x2 block
    (a decoupled factor), re-indexed from 0; ``real``: the real part (the caller's problem is real
    there)."""
    inv = np.linalg.inv(planes)
    targets = range(2) if block is None else (block,)
    offset = 0 if block is None else 2 * block

    def entries_at(rows) -> dict:
        new: dict = {}
        for (r, c), v in stiffness.entries_at(rows).items():
            pr, lr, pc, lc = r // 2, r % 2, c // 2, c % 2
            for a in targets:
                if inv[a, pr] == 0:
                    continue
                for b in targets:
                    factor = inv[a, pr] * planes[pc, b]
                    if factor == 0:
                        continue
                    key = (2 * a + lr - offset, 2 * b + lc - offset)
                    term = factor.real * v if factor.imag == 0 else factor * v  # real entries stay real (the real forms)
                    if real and np.iscomplexobj(term):
                        term = term.real
                    new[key] = new[key] + term if key in new else term  # real + complex: not in place
        return new

    return StationStiffness(entries_at, stiffness.n_stations, stiffness.n_columns)


@dataclass(frozen=True)
class Problem:
    """One determinant factor: ``p`` = 4 (both planes) or 2 (one circular block, or one plane), the
    basis ``planes`` (2, 2) of ``d = (planes kron I_2) d~``, and which block (``None`` for p = 4)."""

    planes: np.ndarray
    block: int | None
    whirl: str | None  # "backward" / "forward" for a circular block


def problems(tp: TwoPlaneRotor, real: bool) -> list[Problem]:
    """The factors of the frequency determinant: the two circular blocks of a symmetric rotor, the
    x and y planes of a rotor without gyroscopic moments or cross-coupled supports, else the whole
    p = 4 problem (in the real basis when ``real``)."""
    if tp.symmetric:
        return [Problem(CIRCULAR_PLANES, 0, "backward"), Problem(CIRCULAR_PLANES, 1, "forward")]
    if tp.planes_decoupled:  # anisotropic without gyroscopics: x and y (nearly equal supports: close roots apart)
        return [Problem(REAL_PLANES, 0, None), Problem(REAL_PLANES, 1, None)]
    return [Problem(REAL_PLANES if real else np.eye(2), None, None)]


def sweep(tp: TwoPlaneRotor, problem: Problem, s: np.ndarray, spin_rad_s: np.ndarray, damped: bool = True,
          cross: bool = True, real: bool = False, record: bool = False, phase: bool = False) -> riccati.Sweep:
    """The free-vibration Riccati sweep of one determinant factor at ``(s, spin)`` columns. ``real``:
    take the real part of the (then real) transformed entries and sweep in floats, so that
    :func:`model.riccati.free_end_determinant` has the sign of the plain determinant."""
    s = np.asarray(s, dtype=complex)
    stiff = transformed(station_stiffness(tp, s, spin_rad_s, damped, cross), problem.planes, problem.block, real)
    fields = tp.fields if problem.block is None else tp.fields_planar
    return riccati.sweep(tp.n_stations, fields, stiff, n_speeds=s.size, dtype=float if real else complex, record=record,
                         phase=phase)


def real_determinant(tp: TwoPlaneRotor, problem: Problem, w_rad_s: np.ndarray, spin_rad_s: np.ndarray,
                     cross: bool = False) -> np.ndarray:
    """Undamped frequency function of one factor on ``s = i w`` (real, module docstring): the
    sign-corrected ``det S_n prod sign(det A_i)`` (:func:`model.riccati.free_end_determinant`),
    times the pedestal pole factor, so that it changes sign at roots only."""
    w = np.asarray(w_rad_s, dtype=float)
    s = 1j * w
    det = riccati.free_end_determinant(sweep(tp, problem, s, spin_rad_s, damped=False, cross=cross, real=True))
    return det * pedestal_pole_factor(tp, problem, s, damped=False, cross=cross).real


# -- forced response ----------------------------------------------------------------------------------------
#
# The rotor itself (shaft fields, masses, J_d, J_p, k_r, ground damping) is isotropic: only the supports
# tell x from y. In the basis of the backward and forward circles every isotropic station is
# block-diagonal (the module docstring's split of a symmetric rotor), so the forced problem is two
# p = 2 chains that touch only at the anisotropic supports' shear rows. ``unbalance_responses``
# sweeps each chain once (the forcing and a unit force at each such support as extra columns of the
# Riccati ``e``) and couples them by a small solve per speed.


#: The backward and forward circles of the forced response, ``sqrt 2 CIRCULAR_PLANES`` written out
#: (unnormalized, so that ``x = b + w`` and ``y = i (b - w)`` cost no scaling passes).
FORCED_CIRCLES = np.array([[1.0, 1.0], [1.0j, -1.0j]])


def forced_basis(tp: TwoPlaneRotor) -> np.ndarray:
    """``planes`` (2, 2) of the forced response's two ``p = 2`` factors (``d = (planes kron I_2) d~``):
    the x and y planes (``REAL_PLANES``) of a rotor without gyroscopic moments or cross-coupled
    supports that is not rotationally symmetric (no station couples them), else the backward and forward
    circles ``FORCED_CIRCLES``, which the gyroscopic moments and every rotationally symmetric support
    leave uncoupled (:func:`unbalance_responses`)."""
    return REAL_PLANES if tp.planes_decoupled and not tp.symmetric else FORCED_CIRCLES


def forced_columns(tp: TwoPlaneRotor, n_cases: int) -> int:
    """Forcing columns of :func:`unbalance_responses`' sweeps for ``n_cases`` cases, both factors together
    and 2 more for a second factor's ``S`` (what ``model.response`` sizes its speed blocks by): the
    cases on the forward circle of a symmetric rotor, on both planes, or on the forward circle with a
    unit force per coupling station (at most every support) on each circle."""
    if tp.symmetric:
        return n_cases
    if forced_basis(tp) is REAL_PLANES:
        return 2 * n_cases + 2
    return n_cases + 2 * tp.support_station.size + 2


def _support_blocks(tp: TwoPlaneRotor, planes: np.ndarray, s: np.ndarray, damped: bool) -> dict[int, np.ndarray]:
    """Station -> (2, 2, n) summed support dynamic stiffness in the basis ``planes``,
    ``Z~ = planes^-1 Z planes`` (:func:`support_impedance`, pedestals condensed, cross terms kept)."""
    inv = np.linalg.inv(planes)
    out: dict[int, np.ndarray] = {}
    for j, i in enumerate(tp.support_station):  # a loop over the few supports
        z = np.einsum("ap,pqn,qb->abn", inv, support_impedance(tp, j, s, damped, True)[0], planes)
        out[int(i)] = out[int(i)] + z if int(i) in out else z
    return out


def unbalance_response(tp: TwoPlaneRotor, speed_rpm, unbalance_kg_m, damped: bool = True) -> np.ndarray:
    """(n_stations, 4, n_speeds) complex 0-peak phasors of ``d = [x, psi_x, y, psi_y]`` [m, rad] for
    the synchronous unbalance ``unbalance_kg_m`` (n_stations,) complex [kg m]: the one case of
    :func:`unbalance_responses`."""
    u = np.asarray(unbalance_kg_m, dtype=complex).reshape(tp.n_stations, 1)
    return unbalance_responses(tp, speed_rpm, u, damped)[:, :, 0, :]


def unbalance_responses(tp: TwoPlaneRotor, speed_rpm, unbalance_kg_m, damped: bool = True) -> np.ndarray:
    """(n_stations, 4, k, n_speeds) complex 0-peak phasors of ``d = [x, psi_x, y, psi_y]`` [m, rad]
    for ``k`` synchronous unbalance cases ``unbalance_kg_m`` (n_stations, k) complex [kg m] (module
    docstring: ``F_Qx = U Omega^2``, ``F_Qy = -i U Omega^2``): two ``p = 2`` Riccati sweeps, one per
    factor of the basis :func:`forced_basis`, coupled at the anisotropic supports.

    **Basis.** ``d = (P kron I_2) d~`` and ``f = (P kron I_2) f~`` with ``P`` = :func:`forced_basis`. The
    circles (C.-W. Lee, *Vibration Analysis of Rotors*, Kluwer 1993: the complex coordinate ``x + i y``
    and its conjugate, forward and backward whirl, coupled by anisotropic supports only; Genta,
    *Dynamics of Rotating Systems*, 2005, Sec. 4.5, the orbit as two counter-rotating circles) are
    ``P = [[1, 1], [i, -i]]``: ``x = b + w``, ``y = i (b - w)`` with ``b``
    the backward (``Y = i X``) and ``w`` the forward (``Y = -i X``) circle of each dof row. A station's
    isotropic 2x2 blocks (``a I``) stay ``a I``; the gyroscopic moment rows ``J_p Omega s [[0, 1], [-1,
    0]]`` (module docstring, on ``psi_x, psi_y``) become ``J_p Omega s diag(i, -i)``, so on ``s = i
    Omega`` the backward circle's moment entry is ``k_r - (J_d + J_p) Omega^2`` and the forward one's
    ``k_r - (J_d - J_p) Omega^2`` [N m/rad]; the fields are plane-diagonal and unchanged. A support's
    ``Z = [[z_xx, z_xy], [z_yx, z_yy]]`` [N/m] (pedestal condensed) becomes ``Z~ = P^-1 Z P``:
    ``Z~_bb = (z_xx + z_yy + i (z_xy - z_yx)) / 2``, ``Z~_ww = (z_xx + z_yy - i (z_xy - z_yx)) / 2``,
    ``Z~_bw = (z_xx - z_yy - i (z_xy + z_yx)) / 2``, ``Z~_wb = (z_xx - z_yy + i (z_xy + z_yx)) / 2``:
    the off-diagonal entries vanish exactly for a rotationally symmetric support (``z_yy = z_xx``,
    ``z_yx = -z_xy``) and are the only terms that couple the circles. The unbalance becomes ``F~ =
    P^-1 [1, -i] U Omega^2 = [0, 1] U Omega^2``: a forward rotating force drives the forward
    circle only. Without gyroscopic moments or cross-coupling the x and y planes (``P = diag(1, i)``,
    ``y = i y'``) are the factors instead: no station couples them.

    **Sweeps.** Each factor ``c`` is a ``p = 2`` chain with its diagonal station entries (the moment
    entry above; the shear entry ``-(m s^2 + c_g s) - Z~_cc``) and, as Riccati forcing columns
    (:mod:`model.riccati`: ``f = S d + e``, ``d_n = -S_n^-1 e_n``, back-substitution), the factor's
    share of the ``k`` unbalance cases (none for the backward circle) and a unit shear force [N] at
    each of the ``m`` coupling stations ``j`` (a support with ``Z~_bw`` or ``Z~_wb`` nonzero): one sweep
    gives the uncoupled response ``d0_c`` and the receptances ``R_c,j`` (the response to a unit force
    at ``j``) at every station [m/N, rad/N].

    **Coupling.** At a coupling station ``j`` the other factor ``c'`` pushes on ``c`` with the shear
    force ``g_c,j = -Z~_cc',j x~_c',j``. By superposition ``x~_c = x0_c + H_c g_c`` at the coupling
    stations (``H_c`` (m, m) the ``x`` rows of ``R_c`` there), so with ``D_bw = diag(Z~_bw,j)``,
    ``D_wb = diag(Z~_wb,j)`` and the factors 0 (backward) and 1 (forward):
    ``(I - H_1 D_10 H_0 D_01) x~_1 = x0_1 - H_1 D_10 x0_0``, then ``x~_0 = x0_0 - H_0 D_01 x~_1``,
    ``g_0 = -D_01 x~_1``, ``g_1 = -D_10 x~_0`` (an m x m solve per speed and case), and at every station
    ``d~_c = d0_c + sum_j R_c,j g_c,j``; finally ``d = (P kron I_2) d~``. This is exact algebra
    (superposition of one linear problem, Gaussian elimination of the ``4 x 4`` stations' coupling onto
    the ``m`` supports), so it equals the ``p = 4`` Riccati sweep of the whole rotor (to ~1e-13 of
    the largest response on the anisotropic gyroscopic blower at 8 001 speeds), at isolated speeds
    excepted where one circle alone, with the supports' mean ``Z~_cc``, is resonant without damping (a
    pivot of this elimination vanishes, as ``det A_i`` of the Riccati sweep's own pivots can). With
    no coupling station (a rotationally symmetric rotor) the backward circle is neither forced nor
    coupled: one sweep, the paper's single-plane response (``x = w``, ``y = -i x``).
    """
    omega = rpm_to_rad_s(np.atleast_1d(np.asarray(speed_rpm, dtype=float)))
    u = np.asarray(unbalance_kg_m, dtype=complex).reshape(tp.n_stations, -1)
    k = u.shape[1]
    w2 = omega * omega
    s = 1j * omega
    planes = forced_basis(tp)
    inv = np.linalg.inv(planes)
    load = inv @ np.array([1.0, -1.0j])  # the unbalance force per unit U Omega^2 in each factor
    gyro = inv @ np.array([[0.0, 1.0], [-1.0, 0.0]]) @ planes  # diag(i, -i) on the circles (docstring)
    supports = _support_blocks(tp, planes, s, damped)
    coupling = [i for i, z in supports.items()
                if np.abs(z[[0, 1], [1, 0]]).max() > SYMMETRY_RTOL * np.abs(z[[0, 1], [0, 1]]).max()]
    m = len(coupling)
    forced_rows = {int(i): u[i][:, None] * w2[None, :] for i in np.flatnonzero(np.any(u != 0, axis=1))}
    ground = tp.ground_damping_n_s_m if damped else np.zeros(tp.n_stations)
    # a factor's forcing columns: the k cases, then a unit force at each coupling station, swept in the
    # order of their first loaded station (the sweep carries a column from there on, model.riccati)
    first_loaded = np.concatenate([np.where(np.any(u != 0, axis=0), np.argmax(u != 0, axis=0), tp.n_stations),
                                   np.array(coupling, dtype=int)])
    total, unit = {}, {}
    for c in range(2):
        forced = abs(load[c]) > 1e-12
        if not (forced or m):
            continue  # the backward circle of a symmetric rotor: neither forced nor coupled, zero
        columns = np.arange(0 if forced else k, k + m)  # of [cases, units]
        columns = columns[np.argsort(first_loaded[columns], kind="stable")]
        place = {int(col): n for n, col in enumerate(columns)}
        # moment entry k_r + J_d s^2 + gyro_cc J_p Omega s = k_r - inertia W^2 on s = i W (real)
        inertia = tp.j_d_kg_m2 - (1j * gyro[c, c]).real * tp.j_p_kg_m2

        def stiffness(i: int, c=c, inertia=inertia) -> dict:
            shear = tp.mass_kg[i] * w2
            if ground[i]:
                shear = shear - ground[i] * s
            if i in supports:
                shear = shear - supports[i][c, c]
            out = {(1, 0): shear}
            if tp.k_r_n_m_rad[i] or inertia[i]:
                out[(0, 1)] = tp.k_r_n_m_rad[i] - inertia[i] * w2
            return out

        def force(i: int, c=c, forced=forced, place=place):
            cases = forced and i in forced_rows
            if not (cases or i in coupling):
                return None
            f = np.zeros((2, len(place), omega.size), dtype=complex)
            if cases:
                for case in range(k):
                    f[1, place[case]] = load[c] * forced_rows[i][case]
            if i in coupling:
                f[1, place[k + coupling.index(i)]] = 1.0
            return f

        result = riccati.sweep(tp.n_stations, tp.fields_planar, stiffness, force, n_speeds=omega.size,
                               n_cases=columns.size, dtype=complex, record=True)
        d = riccati.back_substitute(result, riccati.forced_end_displacement(result))
        total[c] = d[:, :, [place[case] for case in range(k)]] if forced else \
            np.zeros((tp.n_stations, 2, k, omega.size), dtype=complex)
        unit[c] = [d[:, :, place[k + q]] for q in range(m)]  # R_c,j: (n_stations, 2, n_w)
    if m:
        rows = np.array(coupling)
        h = {c: np.stack([r[rows, 0] for r in unit[c]], axis=1) for c in (0, 1)}  # (m, m, n_w): x at j of a unit force at j'
        x0 = {c: total[c][rows, 0] for c in (0, 1)}  # (m, k, n_w)
        z01 = np.array([supports[i][0, 1] for i in coupling])  # (m, n_w)
        z10 = np.array([supports[i][1, 0] for i in coupling])
        # (I - H_1 D_10 H_0 D_01) x_1 = x0_1 - H_1 D_10 x0_0
        h1d10 = h[1] * z10[None, :, :]
        h0d01 = h[0] * z01[None, :, :]
        a = np.eye(m)[:, :, None] - np.einsum("ijn,jln->iln", h1d10, h0d01)
        rhs = x0[1] - np.einsum("ijn,jkn->ikn", h1d10, x0[0])
        x1 = np.moveaxis(np.linalg.solve(np.moveaxis(a, -1, 0), np.moveaxis(rhs, -1, 0)), 0, -1)
        x0_total = x0[0] - np.einsum("ijn,jkn->ikn", h0d01, x1)
        g = {0: -z01[:, None, :] * x1, 1: -z10[:, None, :] * x0_total}
        for c in (0, 1):
            for q in range(m):
                total[c] += unit[c][q][:, :, None, :] * g[c][q][None, None]  # total: this function's own arrays
    out = np.empty((tp.n_stations, 4, k, omega.size), dtype=complex)
    for a in range(2):  # back to the physical planes, d = (P kron I_2) d~: P's rows are l [1, r] with r = +-1
        view = out[:, 2 * a:2 * a + 2]
        terms = [(planes[a, c], total[c]) for c in total if planes[a, c] != 0]
        lead, first = terms[0]
        if len(terms) == 1:
            np.copyto(view, first)
        elif terms[1][0] == lead:
            np.add(first, terms[1][1], out=view)
        else:
            np.subtract(first, terms[1][1], out=view)  # terms[1][0] == -lead: P is one of the two bases
        if lead != 1:
            view *= lead
    return out


def station_orbits(response: np.ndarray) -> Orbits:
    """Orbit ellipses (n_stations, n_speeds) of every station (``model.lateral_response.orbit_ellipses``)."""
    return orbit_ellipses(response[:, 0], response[:, 2])


def pedestal_motion(tp: TwoPlaneRotor, response: np.ndarray, speed_rpm, support: int) -> np.ndarray:
    """(2, ..., n_speeds) pedestal ``x, y`` phasors of support ``support`` on a pedestal:
    ``u_p = (Z_b + Z_s)^-1 Z_b u`` (force balance on the pedestal mass); ``response`` as returned by
    :func:`unbalance_response` or :func:`unbalance_responses` (the cases axis is kept)."""
    omega = rpm_to_rad_s(np.atleast_1d(np.asarray(speed_rpm, dtype=float)))
    s = 1j * omega
    _, total = support_impedance(tp, support, s, True, True)
    z_b = tp.support_k_n_m[support][:, :, None] + tp.support_c_n_s_m[support][:, :, None] * s[None, None, :]
    inv, _ = riccati.batched_inverse(total)
    journal = response[tp.support_station[support]][[0, 2]]
    return np.einsum("abn,b...n->a...n", riccati.mat_mul(inv, z_b), journal)


def sensor_displacements(rotor: Rotor, tp: TwoPlaneRotor, response: np.ndarray, speed_rpm) -> dict[str, np.ndarray]:
    """Each sensor's 1X displacement phasor [m, 0-peak] along its own direction (interfaces.md
    "Phase"), ``P = X cos(phi) + Y sin(phi)`` of its station or, ``location = "housing"``, of its
    bearing's pedestal (:func:`pedestal_motion`): the projection of the orbit ``(Re X e^{iWt}, Re Y
    e^{iWt})`` on the sensor's axis at ``phi = angle_deg``. Shape ``response.shape[2:]``."""
    out = {}
    for sensor in rotor.sensors:
        xy = response[sensor.station][[0, 2]]
        if sensor.location == "housing":
            j = int(np.flatnonzero((tp.support_station == sensor.station) & tp.pedestal)[0])
            xy = pedestal_motion(tp, response, speed_rpm, j)
        phi = np.deg2rad(sensor.angle_deg)
        out[sensor.name] = xy[0] * np.cos(phi) + xy[1] * np.sin(phi)
    return out


def sensor_phasors(rotor: Rotor, tp: TwoPlaneRotor, response: np.ndarray, speed_rpm) -> dict[str, np.ndarray]:
    """Each sensor's 1X phasor (n_speeds,) in its own direction and quantity, as
    ``model.lateral_response.sensor_phasors`` defines it: :func:`sensor_displacements` times
    ``model.phase.quantity_factor``."""
    omega = rpm_to_rad_s(np.atleast_1d(np.asarray(speed_rpm, dtype=float)))
    quantity = {s.name: s.quantity for s in rotor.sensors}
    return {name: p * quantity_factor(quantity[name], omega)
            for name, p in sensor_displacements(rotor, tp, response, speed_rpm).items()}


# -- mode shapes ---------------------------------------------------------------------------------------------

def mode_shapes(tp: TwoPlaneRotor, problem: Problem, s: np.ndarray, spin_rad_s: np.ndarray, damped: bool = True) -> np.ndarray:
    """(n_stations, 4, n) complex ``d = [x, psi_x, y, psi_y]`` at roots ``s`` (n,) of one factor:
    the null vector of each ``S_n`` (the right singular vector of its smallest singular value, as
    :func:`model.riccati.null_vector`, batched) carried back to every station
    (:func:`model.riccati.back_substitute`) and returned to the physical planes."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    result = sweep(tp, problem, s, np.broadcast_to(spin_rad_s, s.shape), damped=damped, record=True)
    return _null_shapes(result, problem.planes, np.full(s.size, -1 if problem.block is None else problem.block))


def _null_shapes(result: riccati.Sweep, planes: np.ndarray, blocks: np.ndarray) -> np.ndarray:
    """:func:`mode_shapes` from a recorded sweep: column ``k``'s block vector placed in block
    ``blocks[k]`` (a p = 2 factor; the other circle's block is zero) and returned to the physical
    planes by ``planes``."""
    _, _, vh = np.linalg.svd(np.moveaxis(result.s_end, -1, 0))
    d_end = np.moveaxis(vh[:, -1, :].conj(), 0, -1)[:, None, :]
    d = riccati.back_substitute(result, d_end)[:, :, 0, :]
    if d.shape[1] == 2:
        full = np.zeros((d.shape[0], 4, d.shape[2]), dtype=complex)
        for b in (0, 1):
            full[:, 2 * b:2 * b + 2, blocks == b] = d[:, :, blocks == b]
        d = full
    out = np.empty_like(d)
    for a in range(2):
        out[:, 2 * a:2 * a + 2] = planes[a, 0] * d[:, 0:2] + planes[a, 1] * d[:, 2:4]
    return out


def _factor_columns(tp: TwoPlaneRotor, factors: list[Problem], w: np.ndarray, labels: np.ndarray,
                    real: bool) -> StationStiffness:
    """The undamped synchronous (``s = i w``, spin ``w``) station stiffness of several p = 2 factors in
    one set of columns: column ``k`` in factor ``labels[k]``'s basis (:func:`transformed`; ``real``: its
    real form), so that one sweep or condensation serves them all."""
    parts = [(labels == i, transformed(station_stiffness(tp, 1j * w[labels == i], w[labels == i], damped=False),
                                       f.planes, f.block, real)) for i, f in enumerate(factors)]

    def entries_at(rows) -> dict:
        out: dict = {}
        for mask, part in parts:
            for key, v in part.entries_at(rows).items():
                if key not in out:
                    out[key] = np.zeros(np.shape(v)[:-1] + (w.size,), dtype=float if real else complex)
                out[key][..., mask] = v
        return out

    return StationStiffness(entries_at, tp.n_stations, w.size)


def _factors_determinant(tp: TwoPlaneRotor, factors: list[Problem], w: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """:func:`real_determinant` of several factors at once, column ``k`` of factor ``labels[k]``
    (one sweep)."""
    result = riccati.sweep(tp.n_stations, tp.fields_planar, _factor_columns(tp, factors, w, labels, True),
                           n_speeds=w.size, dtype=float)
    det = riccati.free_end_determinant(result)
    for i, f in enumerate(factors):
        det[labels == i] *= pedestal_pole_factor(tp, f, 1j * w[labels == i], damped=False).real
    return det


def shape_whirl(shape: np.ndarray) -> tuple[float, str]:
    """Whirl ratio and name of one mode shape (n_stations, 4) (``model.lateral_modes.whirl_ratio``,
    Genta 2005 Sec. 4.5: forward where the orbit turns from x towards y)."""
    ratio = whirl_ratio(shape[:, 0], shape[:, 2])
    return ratio, whirl_name(ratio)


# -- synchronous critical speeds (undamped) ---------------------------------------------------------------

#: Scan step [rpm] of the synchronous critical-speed search, as ``model.critical_speeds.SCAN_STEP_RPM``.
SCAN_STEP_RPM = 5.0
#: Sub-brackets per refinement pass and the relative bracket width at which refinement stops (then
#: linear interpolation: error ~ width^2 |f''/f'| / 8, below 1e-14 relative for a smooth determinant;
#: a 5 rpm bracket at 2000 rpm needs two passes).
def _sign_changes(values: np.ndarray) -> np.ndarray:
    """Indices ``k`` along the last axis where ``values[..., k]`` and ``values[..., k + 1]`` differ in sign."""
    return np.sign(values[..., :-1]) * np.sign(values[..., 1:]) < 0


@dataclass(frozen=True)
class SynchronousCritical:
    """An undamped synchronous critical speed [rpm], its whirl ratio and name (forward / backward /
    linear, from the mode shape) and the shape (n_stations, 4), ``d = [x, psi_x, y, psi_y]``."""

    speed_rpm: float
    whirl: str
    whirl_ratio: float
    shape: np.ndarray


def synchronous_critical_speeds(tp: TwoPlaneRotor, speed_range_rpm, scan_step_rpm: float = SCAN_STEP_RPM) -> list[SynchronousCritical]:
    """Undamped synchronous (1X) critical speeds in ``speed_range_rpm``, forward and backward,
    ascending: the spins ``Omega`` at which a natural frequency equals the spin, i.e. the real roots
    of each determinant factor at ``s = i Omega`` with spin ``Omega`` (API 684 Sec. 2.6; the FE
    solves the same ``(K - Omega^2 (M - i G)) Q = 0``). ``s = -i Omega`` is the complex conjugate
    problem (real coefficients) and adds no root. A scan in ``scan_step_rpm`` steps of the
    sign-corrected real determinant (:func:`real_determinant`) brackets the roots; they are refined
    together (:func:`model.critical_speeds.refine_sign_changes`). Cross-coupled stiffness leaves the problem non-real (and, in
    general, without real roots): refused with a ``ValueError``."""
    if tp.cross_coupled:
        raise ValueError("cross-coupled support stiffness (k_xy, k_yx): the undamped synchronous problem has no real "
                         "roots in general; use the damped modes (campbell) instead")
    lo_rpm, hi_rpm = (float(v) for v in speed_range_rpm)
    n = max(16, int(np.ceil((hi_rpm - lo_rpm) / scan_step_rpm)) + 1)
    w = np.linspace(max(rpm_to_rad_s(lo_rpm), 1e-9), rpm_to_rad_s(hi_rpm), n)
    out = []
    counted = counted_factors(tp)
    factors = problems(tp, real=True)
    # without gyroscopic moments a symmetric rotor's backward and forward circles are one problem (the
    # same p = 2 block, module docstring): solved once, each root listed in both circles
    one_circle = tp.symmetric and not np.any(tp.j_p_kg_m2)
    solved = factors[1:] if one_circle else factors
    # at w = Omega the rotations see k_r - (J_d -+ J_p) w^2: K - w^2 M_eff with K constant and positive
    # semi-definite, so the count is exact even where J_d - J_p < 0 (model.critical_speeds.count_is_exact)
    if counted:  # model.critical_speeds' search on the condensation, every factor in the same calls
        roots, labels = _counted_roots(tp, solved, w[0], w[-1])
        if roots.size:
            out += _criticals(tp, solved, roots, labels, one_circle)
    else:  # p = 4 or pedestal masses (no count): the plain scan of D per factor, polished from the four
        for problem in solved:  # scan points about each sign change
            def det(x, problem=problem):
                return real_determinant(tp, problem, x, x)

            values = det(w)
            k = np.flatnonzero(_sign_changes(values))
            near = np.clip(k - 1, 0, w.size - 4)[:, None] + np.arange(4)[None, :]
            roots = polish_roots(det, w[near], values[near], w[k], w[k + 1]) if k.size else np.array([])
            if roots.size:
                out += _criticals(tp, [problem], roots, np.zeros(roots.size, dtype=int), one_circle)
    return sorted(out, key=lambda c: c.speed_rpm)


def _counted_roots(tp: TwoPlaneRotor, factors: list[Problem], lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Roots [rad/s] of the factors in ``[lo, hi]`` and each root's factor: the counted scan of
    ``model.critical_speeds`` (``COUNTED_SCAN_POINTS``, the count separating close roots) and its
    refinement, the factors' columns stacked in every call (:func:`_factor_columns`)."""
    def scan(x, labels, count=True):
        return _condensed(tp, _factor_columns(tp, factors, x, labels, True), x.size, count)

    grid = np.linspace(lo, hi, COUNTED_SCAN_POINTS)
    f, j = (v.reshape(len(factors), -1) for v in scan(np.tile(grid, len(factors)), np.repeat(np.arange(len(factors)), grid.size)))
    lo_b, hi_b, lab_b, exact, lab_e = [], [], [], [], []
    for i in range(len(factors)):
        g, fi, ji, together = separate_close_roots(lambda x, i=i: scan(x, np.full(x.size, i)), grid, f[i], j[i])
        k = np.flatnonzero(_sign_changes(fi))
        lo_b.append(g[k]), hi_b.append(g[k + 1]), lab_b.append(np.full(k.size, i))
        exact.append(np.concatenate([together, g[fi == 0]]))
        lab_e.append(np.full(exact[-1].size, i))
    lo_b, hi_b, lab_b = np.concatenate(lo_b), np.concatenate(hi_b), np.concatenate(lab_b)
    refined = (refine_counted_brackets(lambda x, lab: scan(x, lab, False)[0],
                                       lambda x, lab: _factors_determinant(tp, factors, x, lab), tp.n_stations,
                                       lo_b, hi_b, labels=lab_b) if lo_b.size else np.array([]))
    roots, labels = np.concatenate([refined, *exact]), np.concatenate([lab_b, *lab_e])
    order = np.lexsort((roots, labels))
    return roots[order], labels[order]


def _criticals(tp: TwoPlaneRotor, factors: list[Problem], roots: np.ndarray, labels: np.ndarray,
               one_circle: bool) -> list[SynchronousCritical]:
    """The synchronous criticals at ``roots`` [rad/s] of the factors ``labels``: speed, whirl and
    shape (one recorded sweep for all, :func:`_null_shapes`); with ``one_circle`` each root also in
    the backward circle (:func:`_backward_circle`)."""
    if factors[0].block is None:
        shapes = mode_shapes(tp, factors[0], 1j * roots, roots, damped=False)
    else:
        result = riccati.sweep(tp.n_stations, tp.fields_planar, _factor_columns(tp, factors, roots, labels, False),
                               n_speeds=roots.size, dtype=complex, record=True)
        shapes = _null_shapes(result, factors[0].planes, np.array([factors[i].block for i in labels]))
    out = []
    for circle in ([_backward_circle(shapes), shapes] if one_circle else [shapes]):
        for j, root in enumerate(roots):
            shape = circle[:, :, j]
            trans = np.concatenate([shape[:, 0], shape[:, 2]])
            shape = shape / trans[np.argmax(np.abs(trans))]
            ratio, name = shape_whirl(shape)
            out.append(SynchronousCritical(float(rad_s_to_rpm(root)), name, ratio, shape))
    return out


def _backward_circle(forward: np.ndarray) -> np.ndarray:
    """(n_stations, 4, n) the backward-circle shapes with the same block vector ``d~`` as the forward
    circle's ``forward`` (physical planes, :func:`mode_shapes`): ``d = (planes kron I_2) d~`` with
    ``d~`` in block 1 (forward) or block 0 (backward) of ``CIRCULAR_PLANES``."""
    block = forward[:, 0:2] / CIRCULAR_PLANES[0, 1]
    return np.concatenate([CIRCULAR_PLANES[0, 0] * block, CIRCULAR_PLANES[1, 0] * block], axis=1)


# -- damped modes: roots of the determinant in the complex s plane ------------------------------------------

#: Frequency step [Hz] of the undamped scan that seeds the damped root search, and the first top of
#: its range (doubled until ``n_modes`` seeds are found at every speed, at most ``_SEED_DOUBLINGS``).
SEED_STEP_HZ, SEED_TOP_HZ, _SEED_DOUBLINGS = 0.5, 100.0, 6
#: Newton-Aberth iterations at most, relative step at convergence, and the relative difference step.
NEWTON_ITERATIONS, NEWTON_RTOL, DIFF_RTOL = 40, 1.0e-13, 1.0e-7


#: Frequency step [Hz] of the seed scan where Sylvester's count is exact (:func:`_counted_seeds`):
#: the count, not the step, separates close modes there; and the points per pass that subdivide an
#: interval holding two or more modes, and then shrink each mode's bracket to under ``SEED_STEP_HZ``.
COUNTED_SEED_STEP_HZ, _COUNTED_SUBDIVISIONS = 8.0, 17
#: Rungs per octave of the ladder ``SEED_TOP_HZ 2^(k / 4)`` (up to ``_SEED_DOUBLINGS`` octaves) on
#: which the counted scan finds its top: the lowest rung where the factors count ``n_modes`` is within
#: a quarter octave above the ``n_modes``-th mode (doubling overshot by up to an octave: the reference
#: rotor's 9th mode at 835 Hz took the 8 Hz grid to 1 600 Hz), and the whole ladder is one count.
_TOP_RUNGS_PER_OCTAVE = 4


def counted_factors(tp: TwoPlaneRotor) -> bool:
    """Whether every undamped factor is a p = 2 block with an exact eigenvalue count (Sylvester's
    count of :mod:`model.condensation`): the circular blocks of a symmetric rotor or the planes of one
    without gyroscopic moments, no pedestal with mass (its condensed pole would need its own pivot).
    Why the count is exact at a fixed spin: a block's dynamic stiffness is ``K - w^2 M + w H`` with
    ``K``, ``M`` positive semi-definite (``J_d >= 0``) and ``H = +-J_p Omega`` on the rotations; at a
    root ``x``, ``w x^T H x = w^2 x^T M x - x^T K x``, so the eigenvalue through zero has ``w dmu/dw =
    x^T (-2 w^2 M + w H) x = -(w^2 x^T M x + x^T K x) < 0``: every root adds one to the count."""
    return (len(problems(tp, real=True)) == 2 and not np.any(tp.pedestal_mass_kg[tp.pedestal] > 0)
            and bool(np.all(tp.j_d_kg_m2 >= 0)))


def counted_function(tp: TwoPlaneRotor, problem: Problem, w: np.ndarray, spin: np.ndarray, count: bool = True):
    """``(F, J)`` of one p = 2 factor, undamped, cross-coupling dropped, at columns ``(w, spin)``
    (:func:`model.condensation.frequency_function`; a station's internal-force block ``K`` is ``-E K``
    externally: rows ``[-K_1, K_0]``)."""
    stiff = transformed(station_stiffness(tp, 1j * w, spin, damped=False, cross=False), problem.planes, problem.block, True)
    return _condensed(tp, stiff, w.size, count)


def _condensed(tp: TwoPlaneRotor, stiff: StationStiffness, n_columns: int, count: bool):
    """:func:`model.condensation.frequency_function` of a p = 2 station stiffness (a factor's, or
    several factors' columns, :func:`_factor_columns`)."""
    ext = np.zeros((2, 2, tp.n_stations, n_columns))
    for (r, c), v in stiff.every_station.items():
        ext[1 - r, c] += v if r == 0 else -v
    return condensation.frequency_function(tp.fields_planar, ext, count)


def _counted_seeds(tp: TwoPlaneRotor, omega: np.ndarray, n_modes: int, top_hz: float | None):
    """Seeds as :func:`mode_seeds` where :func:`counted_factors` holds: per factor, Sylvester's count
    ``J`` on a ``COUNTED_SEED_STEP_HZ`` grid at every spin at once (up to the lowest rung of
    ``_TOP_RUNGS_PER_OCTAVE`` at which the factors together count ``n_modes``); an interval whose
    count rises by two or more is subdivided on the count until each holds one mode (up to two
    passes; a pair still together gets two seeds at its middle, which the Aberth term separates); each mode's bracket is then shrunk by one subdivision
    on ``F`` and the seed interpolated linearly, as the plain scan's."""
    factors = problems(tp, real=True)
    step = 2 * np.pi * SEED_STEP_HZ
    lo = 0.5 * step
    top = np.full(omega.size, 2 * np.pi * (top_hz or SEED_TOP_HZ))
    if top_hz is None:  # the lowest rung at which the factors together count n_modes, in one count per factor
        rungs = top[0] * 2.0 ** (np.arange(_SEED_DOUBLINGS * _TOP_RUNGS_PER_OCTAVE + 1) / _TOP_RUNGS_PER_OCTAVE)
        total = sum(counted_function(tp, f, np.tile(rungs, omega.size), np.repeat(omega, rungs.size))[1]
                    for f in factors).reshape(omega.size, rungs.size)
        reached = total >= n_modes
        top = np.where(reached.any(axis=1), rungs[np.argmax(reached, axis=1)], rungs[-1])
    step_c = 2 * np.pi * COUNTED_SEED_STEP_HZ
    grid = lo + step_c * np.arange(int(np.ceil((top.max() - lo) / step_c)) + 1)[None, :] + 0.0 * top[:, None]
    inside = grid <= top[:, None] + step_c     # each speed's grid up to its own top (n_speeds, n_grid)
    sub = np.linspace(0.0, 1.0, _COUNTED_SUBDIVISIONS)
    brackets = []
    for problem in factors:
        def counts(rows, w, problem=problem):
            """(m, K) counts at the (m, K) frequencies ``w`` of the spins ``omega[rows]``."""
            return counted_function(tp, problem, w.ravel(), np.repeat(omega[rows], w.shape[1]))[1].reshape(w.shape)

        speed, point = np.nonzero(inside)
        j = np.zeros(grid.shape, dtype=np.int64)
        j[speed, point] = counted_function(tp, problem, grid[speed, point], omega[speed])[1]
        j = np.maximum.accumulate(np.where(inside, j, 0), axis=1)  # beyond a speed's top: its count there
        rise = np.diff(j, axis=1)
        rows, k = np.nonzero(rise > 0)
        lo_w, hi_w, rises = grid[rows, k], grid[rows, k + 1], rise[rows, k]
        for _ in range(2):  # intervals with two or more modes: subdivide on the count
            many = rises >= 2
            if not np.any(many):
                break
            fine = lo_w[many, None] + (hi_w - lo_w)[many, None] * sub[None, :]
            fine_rise = np.diff(counts(rows[many], fine), axis=1)
            r2, k2 = np.nonzero(fine_rise > 0)
            rows = np.concatenate([rows[~many], rows[many][r2]])
            lo_w, hi_w = np.concatenate([lo_w[~many], fine[r2, k2]]), np.concatenate([hi_w[~many], fine[r2, k2 + 1]])
            rises = np.concatenate([rises[~many], fine_rise[r2, k2]])
        brackets.append((rows, lo_w, hi_w, rises))
    # only the brackets among each speed's lowest n_modes (over the factors) are worth refining
    rows_all = np.concatenate([b[0] for b in brackets])
    lo_all = np.concatenate([b[1] for b in brackets])
    n_all = np.concatenate([b[3] for b in brackets])
    cap = np.full(omega.size, np.inf)
    for i in np.unique(rows_all):
        mine = rows_all == i
        order = np.argsort(lo_all[mine])
        reached = np.cumsum(n_all[mine][order]) >= n_modes
        if reached.any():
            cap[i] = lo_all[mine][order][np.argmax(reached)]
    found = []
    for p, (problem, (rows, lo_w, hi_w, rises)) in enumerate(zip(factors, brackets)):
        wanted = lo_w <= cap[rows]
        one, pair = wanted & (rises == 1), wanted & (rises > 1)

        def f(w, rows=rows[one], problem=problem):
            return counted_function(tp, problem, w, np.repeat(omega[rows], w.size // rows.size), count=False)[0]

        if np.any(one):  # one subdivision pass (an 8 Hz bracket to 0.5 Hz), then linear interpolation
            seeds = refine_sign_changes(f, lo_w[one], hi_w[one], points=_COUNTED_SUBDIVISIONS, rtol=1.0)
            found += [(int(r), p, float(x), False) for r, x in zip(rows[one], seeds)]
        for r, x, y in zip(rows[pair], lo_w[pair], hi_w[pair]):  # still together: two seeds, Aberth parts them
            found += [(int(r), p, float(x + 0.25 * (y - x)), False), (int(r), p, float(x + 0.75 * (y - x)), False)]
    return found


def mode_seeds(tp: TwoPlaneRotor, omega: np.ndarray, n_modes: int, top_hz: float | None):
    """Undamped natural frequencies [rad/s] at each spin ``omega`` (cross-coupling dropped: a real
    problem), the lowest ``n_modes`` over all factors: (speed index, factor index, w) triples, the
    index that of the factor :func:`damped_modes` polishes. Where only the dropped cross-coupling
    would join the planes (no gyroscopic moments, or standstill), the planes are scanned apart, so
    that near-equal x and y modes keep their sign changes. Where every factor's eigenvalue count is
    exact (:func:`counted_factors`) the count finds them (:func:`_counted_seeds`); else the sign
    changes of each factor's real determinant on a ``SEED_STEP_HZ`` grid, interpolated linearly
    (:func:`_scanned_seeds`; the Newton iteration polishes them); the range grows by doubling until
    every speed has ``n_modes`` (only the new part is scanned)."""
    found = _counted_seeds(tp, omega, n_modes, top_hz) if counted_factors(tp) else _scanned_seeds(tp, omega, n_modes, top_hz)
    out = []
    for i in range(omega.size):
        row = sorted((f for f in found if f[0] == i), key=lambda f: f[2])
        # a dip's seeds may be no roots and polish into higher ones: keep as many more as there are
        # among the lowest n_modes (damped_modes keeps the lowest n_modes roots after polishing)
        extra = sum(f[3] for f in row[:n_modes])
        out += [f[:3] for f in row[:n_modes + extra]]
    return out


def _scanned_seeds(tp: TwoPlaneRotor, omega: np.ndarray, n_modes: int, top_hz: float | None):
    """Seeds as :func:`mode_seeds` by the plain scan (module docstring's p = 4 factors, pedestal masses):
    (speed index, factor index, w, from a dip) for every sign change below the top."""
    planes_split = [Problem(REAL_PLANES, 0, None), Problem(REAL_PLANES, 1, None)]
    if len(problems(tp, real=False)) == 2:  # the same split holds without cross-coupling and damping
        factors = [(f, np.ones(omega.size, dtype=bool), p) for p, f in enumerate(problems(tp, real=True))]
    else:  # one p = 4 factor to polish; seeds from the planes where nothing but cross-coupling joins them
        still = (omega == 0) | (not np.any(tp.j_p_kg_m2))
        factors = [(f, still, 0) for f in planes_split] + [(problems(tp, real=True)[0], ~still, 0)]
    step = 2 * np.pi * SEED_STEP_HZ
    lo, top = 0.5 * step, 2 * np.pi * (top_hz or SEED_TOP_HZ)
    found = []
    for _ in range(_SEED_DOUBLINGS):
        w = np.arange(lo, top + step, step)
        for problem, rows, p in factors:
            if not rows.any():
                continue
            spins = omega[rows]
            val = real_determinant(tp, problem, np.tile(w, spins.size), np.repeat(spins, w.size)).reshape(spins.size, w.size)
            sp, k = np.nonzero(_sign_changes(val))
            f_lo, f_hi = val[sp, k], val[sp, k + 1]
            roots = w[k] - f_lo * step / (f_hi - f_lo)
            found += [(int(a), p, float(b), False) for a, b in zip(np.flatnonzero(rows)[sp], roots)]
            if problem.block is None:  # p = 4: a dip of |D| without a sign change may hide two close roots
                mag = np.abs(val)
                dip = (mag[:, 1:-1] < mag[:, :-2]) & (mag[:, 1:-1] < mag[:, 2:]) & ~_sign_changes(val)[:, :-1] \
                    & ~_sign_changes(val)[:, 1:]
                sp, k = np.nonzero(dip)
                for a, b in zip(np.flatnonzero(rows)[sp], w[k + 1]):
                    found += [(int(a), p, float(b - 0.25 * step), True), (int(a), p, float(b + 0.25 * step), True)]
        counts = np.bincount(np.array([f[0] for f in found if not f[3]], dtype=int), minlength=omega.size)
        if top_hz is not None or counts.min() >= n_modes:
            break
        lo, top = w[-1], 2 * top
    return found


def _newton_steps(tp: TwoPlaneRotor, problem: Problem, s: np.ndarray, spin: np.ndarray) -> np.ndarray:
    """Newton steps ``f / f'`` (n,) of ``f(s) = det S_n prod_i det A_i`` times the pedestal pole
    factor: the plain determinant ``Delta`` (:func:`model.riccati.free_end_determinant`'s proof),
    entire in ``s``, whose zeros are the eigenvalues. ``f'/f`` from the ratio ``f(s + h) / f(s)``,
    formed factor by factor (each near 1: no overflow of ``Delta`` itself), ``h = DIFF_RTOL |s|``;
    the step ``h / (ratio - 1)`` is the secant step, exact at a root."""
    h = DIFF_RTOL * np.abs(s)
    both = np.concatenate([s, s + h])
    result = sweep(tp, problem, both, np.concatenate([spin, spin]), record=True)
    n = s.size
    det_s = riccati.determinant(result.s_end)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = det_s[n:] / det_s[:n]
        for a_inv in result.a_inv:  # det A_i = 1 / det(A_i^-1)
            d = riccati.determinant(a_inv)
            ratio *= d[:n] / d[n:]
        poles = pedestal_pole_factor(tp, problem, both)
        ratio *= poles[n:] / poles[:n]
        return h / (ratio - 1.0)


def _polish(tp: TwoPlaneRotor, problem: Problem, s: np.ndarray, spin: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Roots of the damped determinant from the seeds ``s`` by the Newton-Aberth iteration (Aberth
    1973): ``s_k <- s_k - N_k / (1 - N_k sum_j 1 / (s_k - r_j))``, the ``r_j`` the other current
    roots of the same ``group`` (speed) and the conjugates of all of them (the determinant has real
    coefficients): two seeds repel and cannot converge to one root."""
    s = s.copy()
    # each seed's row (its speed) and place in a (speeds, seeds per speed) table: the sums over a
    # speed's other roots are then (n, seeds per speed), not (n, n)
    _, row = np.unique(group, return_inverse=True)
    counts = np.bincount(row)
    order = np.argsort(row, kind="stable")
    place = np.empty(s.size, dtype=int)
    place[order] = np.arange(s.size) - np.repeat(np.cumsum(counts) - counts, counts)
    active = np.ones(s.size, dtype=bool)  # a converged root is no longer swept (it still repels)
    for _ in range(NEWTON_ITERATIONS):
        idx = np.flatnonzero(active)
        step = _newton_steps(tp, problem, s[idx], spin[idx])
        table = np.full((counts.size, counts.max()), np.nan, dtype=complex)
        table[row, place] = s
        mine = table[row[idx]]
        with np.errstate(divide="ignore", invalid="ignore"):
            other = 1.0 / (s[idx, None] - mine)
            other[np.arange(idx.size), place[idx]] = 0.0  # not itself
            repel = np.nansum(other, axis=1) + np.nansum(1.0 / (s[idx, None] - np.conj(mine)), axis=1)
            correction = step / (1.0 - step * repel)
        correction = np.where(np.isfinite(correction), correction, 0.0)
        s[idx] = s[idx] - correction
        active[idx] = np.abs(correction) > NEWTON_RTOL * np.abs(s[idx])
        if not np.any(active):
            break
    return s


#: The region whose zeros :func:`zeros_in_region` counts: the sector ``ARG_MIN_RAD <= arg s <= pi -
#: ARG_MIN_RAD`` of the annulus ``INNER_RTOL r < |s| < r`` (a mode with ``|zeta| = |cos(arg s)|`` above
#: ``cos ARG_MIN_RAD = 0.9998`` is overdamped, or diverging, for any purpose here and is neither counted
#: nor listed; a root at ``s = 0``, a free rotor's rigid-body motion, is left out by the inner arc); the
#: contour's first points (outer arc, each ray, inner arc), the largest phase step between neighbours
#: before a segment is halved, and the most halving passes.
ARG_MIN_RAD, INNER_RTOL = 0.02, 1e-6
_CONTOUR_POINTS, _PHASE_STEP_RAD, _CONTOUR_PASSES = (48, 16, 4), np.pi / 4, 10
#: The first points where the zeros already found are divided out (``zeros_in_region(known=...)``):
#: the phase left turns ~2 pi over the outer arc per zero not in the list that lies well inside
#: (0.4 rad per step of 16 points, under the halving threshold), and fast only near an unlisted zero
#: close to the contour, where the halving resolves it; on the rays, near the real axis, it turns only
#: near (over)damped zeros with ``|zeta|`` about 0.9998, each such passage a step of ~pi (halved), so
#: 8 geometric points (a factor 5.6 in ``|s|`` each) serve where 16 did.
_KNOWN_CONTOUR_POINTS = (16, 8, 4)
#: Passes that double the seeds where the count says a mode is missing, and the count's radius, in
#: ``|s|`` of the last mode kept, where no higher root was found to put it midway to.
_SEED_PASSES, _RADIUS_BEYOND = 3, 1.02


def in_region(s: np.ndarray, radius) -> np.ndarray:
    """Whether each ``s`` lies in the region :func:`zeros_in_region` counts in (``radius`` broadcast
    against ``s``; False for NaN)."""
    mag, angle = np.abs(s), np.angle(s)
    with np.errstate(invalid="ignore"):
        return (INNER_RTOL * radius < mag) & (mag < radius) & (angle >= ARG_MIN_RAD) & (angle <= np.pi - ARG_MIN_RAD)


def _delta_phase(tp: TwoPlaneRotor, problem: Problem, s: np.ndarray, spin: np.ndarray) -> np.ndarray:
    """``arg f(s)`` (n,) [rad, mod 2 pi] of the entire ``f = det S_n prod_i det A_i`` times the pedestal
    pole factor (:func:`_newton_steps`), summed factor by factor (no overflow of ``f`` itself)."""
    result = sweep(tp, problem, s, spin, phase=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.angle(riccati.determinant(result.s_end)) + result.arg_det + np.angle(pedestal_pole_factor(tp, problem, s))


def _contour(t: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Points ``s`` of the closed contour of :func:`zeros_in_region` at parameters ``t`` in ``[0, 1)``,
    counter-clockwise around the region: the outer arc ``|s| = r`` from ``arg s = ARG_MIN_RAD`` to
    ``pi - ARG_MIN_RAD`` (``t < 0.5``), the ray at ``pi - ARG_MIN_RAD`` in to ``INNER_RTOL r`` (``t <
    0.7``, geometric in ``|s|``: the phase of a zero near the origin turns with ``log |s|``), the inner
    arc back to ``ARG_MIN_RAD`` (``t < 0.8``), the ray at ``ARG_MIN_RAD`` out to ``r``."""
    top = np.pi - ARG_MIN_RAD
    u_ray_in, u_inner, u_ray_out = (t - 0.5) / 0.2, (t - 0.7) / 0.1, (t - 0.8) / 0.2
    log_inner = np.log(INNER_RTOL)
    angle = np.select([t < 0.5, t < 0.7, t < 0.8], [ARG_MIN_RAD + (top - ARG_MIN_RAD) * 2 * t, top,
                                                     top - (top - ARG_MIN_RAD) * u_inner], ARG_MIN_RAD)
    rel = np.select([t < 0.5, t < 0.7, t < 0.8], [1.0, np.exp(log_inner * u_ray_in), INNER_RTOL],
                    np.exp(log_inner * (1.0 - u_ray_out)))
    return radius * rel * np.exp(1j * angle)


def zeros_in_region(tp: TwoPlaneRotor, problem: Problem, radius: np.ndarray, spin: np.ndarray,
                    known: np.ndarray | None = None) -> np.ndarray:
    """(m,) number of zeros of one factor's entire determinant (:func:`_delta_phase`) in the region
    ``INNER_RTOL radius < |s| < radius``, ``ARG_MIN_RAD <= arg s <= pi - ARG_MIN_RAD`` (the damped
    modes with ``Im s > 0`` and ``|s| < radius``), at each spin ``spin`` (m,): the argument principle (Ahlfors 1979 Sec. 5.2),
    the winding of ``f`` along the region's boundary, ``N = (1 / 2 pi) sum Delta arg f``. The phase
    steps between neighbouring contour points are taken in ``(-pi, pi]``, so a segment is halved while
    its step exceeds ``_PHASE_STEP_RAD`` (all contours at once, one sweep per pass): a zero at distance
    ``d`` from the contour turns the phase by ~``ds / d`` along it, so the halving resolves every zero
    not closer to the contour than the final spacing. The caller puts the radius between two roots.
    Contours still unresolved after ``_CONTOUR_PASSES`` give -1.

    known : (m, k) complex, NaN-padded, optional: zeros of ``f`` already found at each spin (the
        polished roots). The winding is then taken of ``g = f / P``, ``P(s) = prod_j (s - z_j) (s -
        conj z_j)`` (the determinant's real coefficients make the conjugates zeros too), and the
        listed zeros inside the region added: ``f = g P`` on the contour, so the windings add,
        whatever the list holds (a listed value that is no zero is a pole of ``g`` and leaves the sum
        unchanged; a zero missing from it is counted by ``g``). Same count; but the listed zeros'
        phase (``~2 pi`` each over the contour, ``~pi`` at once where one lies near it) is gone, so
        the first grid is ``_KNOWN_CONTOUR_POINTS``, not ``_CONTOUR_POINTS``.
    """
    n_arc, n_ray, n_inner = _CONTOUR_POINTS if known is None else _KNOWN_CONTOUR_POINTS
    t0 = np.concatenate([0.5 * np.arange(n_arc) / n_arc, 0.5 + 0.2 * np.arange(n_ray) / n_ray,
                         0.7 + 0.1 * np.arange(n_inner) / n_inner, 0.8 + 0.2 * np.arange(n_ray) / n_ray])
    owner = np.repeat(np.arange(radius.size), t0.size)
    t = np.tile(t0, radius.size)

    def phase_of(owner: np.ndarray, t: np.ndarray) -> np.ndarray:
        s = _contour(t, radius[owner])
        phase = _delta_phase(tp, problem, s, spin[owner])
        if known is not None:  # minus arg P(s); NaN entries (no root) add nothing
            z = known[owner]
            with np.errstate(invalid="ignore"):
                phase = phase - np.nansum(np.angle(s[:, None] - z) + np.angle(s[:, None] - np.conj(z)), axis=1)
        return phase

    phase = phase_of(owner, t)
    for pass_no in range(_CONTOUR_PASSES + 1):
        order = np.lexsort((t, owner))
        owner, t, phase = owner[order], t[order], phase[order]
        first = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
        nxt = np.arange(t.size) + 1  # each point's successor on its own closed contour
        nxt[np.r_[first[1:] - 1, t.size - 1]] = first
        step = np.angle(np.exp(1j * (phase[nxt] - phase)))
        coarse = np.abs(step) > _PHASE_STEP_RAD
        bad = np.bincount(owner[coarse], minlength=radius.size) > 0
        if not coarse.any() or pass_no == _CONTOUR_PASSES:
            break
        t_next = np.where(nxt > np.arange(t.size), t[nxt], 1.0)
        new_t = 0.5 * (t[coarse] + t_next[coarse])
        new_owner = owner[coarse]
        new_phase = phase_of(new_owner, new_t)
        owner, t, phase = np.concatenate([owner, new_owner]), np.concatenate([t, new_t]), np.concatenate([phase, new_phase])
    winding = np.rint(np.bincount(owner, weights=step, minlength=radius.size) / (2 * np.pi)).astype(int)
    if known is not None:
        winding = winding + np.sum(in_region(np.concatenate([known, np.conj(known)], axis=1), radius[:, None]), axis=1)
    return np.where(bad | ~np.all(np.isfinite(phase)), -1, winding)


def _polished_roots(tp: TwoPlaneRotor, omega: np.ndarray, n_seeds: int, top_hz: float | None) -> list[list]:
    """Per spin, the damped roots ``(factor index, s)`` with ``Im s > 0`` polished (:func:`_polish`)
    from the lowest ``n_seeds`` undamped seeds (:func:`mode_seeds`; over many speeds by continuation,
    :func:`model.mode_continuation.continued_seeds`), duplicates dropped."""
    from .mode_continuation import continued_seeds  # it calls back into this module's seed scan

    seeds = continued_seeds(tp, omega, n_seeds, top_hz)
    rows: list[list] = [[] for _ in omega]
    for p, problem in enumerate(problems(tp, real=False)):
        mine = [f for f in seeds if f[1] == p]
        if not mine:
            continue
        group = np.array([f[0] for f in mine])
        roots = _polish(tp, problem, 1j * np.array([f[2] for f in mine]), omega[group], group)
        for g, root in zip(group, roots):
            # a dip's seed may land on a conjugate (Im s < 0): not a mode of its own; nor a second copy
            if np.isfinite(root) and root.imag > 0 and not any(q == p and abs(r - root) <= 1e-9 * abs(root)
                                                              for q, r in rows[g]):
                rows[int(g)].append((p, root))
    return rows


def damped_modes(tp: TwoPlaneRotor, speed_rpm, n_modes: int = 8, top_hz: float | None = None):
    """Damped modes at each spin speed (``model.lateral_modes.DampedModes``; API 684 Sec. 2.8): the
    ``n_modes`` roots ``s = -zeta w_n + i w_d`` (``Im s > 0``) of the damped frequency determinant
    with the smallest ``|s| = w_n`` (as the FE's), in ascending ``w_d``, ``frequency_hz = w_d / 2 pi``,
    ``damping_ratio = -Re s / |s|``, ``log_decrement = -2 pi Re s / Im s``, whirl from the mode shape
    (:func:`mode_shapes`; a circular block's modes are circles by construction, ratio -1 backward
    and +1 forward: ``whirl_ratio`` of their shapes is that to 4e-16, so their shapes are not
    formed). Found from the undamped natural frequencies at the same spin
    (:func:`mode_seeds`, cross-coupling dropped), by :func:`_polish`
    (all speeds and modes together, one sweep per iteration and factor). A seed need not polish into
    the damped root of its own mode (seen: undamped 89.76 and 92.12 Hz, damped 88.20 and 92.70 Hz
    with zeta 0.076 and 0.027, the first seed went to 92.70 Hz), so the list is checked: the argument
    principle counts each factor's zeros with ``|s|`` below the midpoint between the last mode kept
    and the next root found, or ``_RADIUS_BEYOND`` times the last mode's (:func:`zeros_in_region`,
    the roots found divided out: ``known``), and where it counts more than were found the speed is
    polished again from twice the seeds (``_SEED_PASSES``; a speed still short is logged as
    a warning). ``top_hz``: search the seeds below it only (default: widen until enough are found)."""
    from .lateral_modes import DampedModes

    speeds = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    omega = rpm_to_rad_s(speeds)
    factors = problems(tp, real=False)
    rows: list[list] = [[] for _ in speeds]
    todo, n_seeds = np.arange(speeds.size), n_modes
    for _ in range(_SEED_PASSES):
        for i, found in zip(todo, _polished_roots(tp, omega[todo], n_seeds, top_hz)):
            rows[i] = sorted(found, key=lambda r: abs(r[1]))
        # the count's radius: midway between the last mode kept and the next root found, else just beyond it
        radius = np.array([0.5 * (abs(rows[i][n_modes - 1][1]) + abs(rows[i][n_modes][1])) if len(rows[i]) > n_modes
                           else _RADIUS_BEYOND * abs(rows[i][-1][1]) if rows[i] else 0.0 for i in todo])
        short = np.zeros(todo.size, dtype=bool)
        for p, problem in enumerate(factors):
            mine = [[r for q, r in rows[i] if q == p] for i in todo]  # this factor's roots found, per speed
            known = np.full((todo.size, max(1, max(map(len, mine)))), np.nan, dtype=complex)
            for k, roots in enumerate(mine):
                known[k, :len(roots)] = roots
            counted = zeros_in_region(tp, problem, radius, omega[todo], known)
            have = np.sum(in_region(known, radius[:, None]), axis=1)
            short |= (counted != have) & (radius > 0)
        todo, n_seeds = todo[short], 2 * n_seeds
        if not todo.size:
            break
    if todo.size:
        logger.warning("damped modes: the argument principle counts more roots than were found at %s rpm "
                       "(after %d seed passes); the lowest modes there may be incomplete", speeds[todo].tolist(), _SEED_PASSES)
    shape = (speeds.size, n_modes)
    out = {k: np.full(shape, np.nan) for k in ("frequency_hz", "damping_ratio", "log_decrement", "whirl_ratio")}
    whirl = np.full(shape, "", dtype=object)
    modes: list[list] = [[] for _ in speeds]
    for p, problem in enumerate(factors):
        kept = [(i, r) for i in range(speeds.size) for q, r in rows[i][:n_modes] if q == p]
        if not kept:
            continue
        if problem.whirl is not None:  # a circular block: Y = -+i X at every station (module docstring), ratio -+1
            ratios = np.full(len(kept), 1.0 if problem.whirl == "forward" else -1.0)
        else:
            group = np.array([i for i, _ in kept])
            shapes = mode_shapes(tp, problem, np.array([r for _, r in kept]), omega[group])
            ratios = whirl_ratio(shapes[:, 0], shapes[:, 2])  # every mode at once (shape_whirl's ratio)
        for (i, root), ratio in zip(kept, ratios):
            modes[i].append((root, float(ratio), whirl_name(ratio)))
    for i, found in enumerate(modes):
        for j, (root, ratio, name) in enumerate(sorted(found, key=lambda r: r[0].imag)):
            out["frequency_hz"][i, j] = root.imag / (2 * np.pi)
            out["damping_ratio"][i, j] = -root.real / abs(root)
            out["log_decrement"][i, j] = -2 * np.pi * root.real / root.imag
            out["whirl_ratio"][i, j] = ratio
            whirl[i, j] = name
    return DampedModes(speed_rpm=speeds, whirl=whirl, **out)


__all__ = ["TwoPlaneRotor", "two_plane_rotor", "station_stiffness", "unbalance_response", "unbalance_responses",
           "forced_basis", "forced_columns",
           "station_orbits", "pedestal_motion", "sensor_displacements", "sensor_phasors", "mode_shapes", "real_determinant", "problems",
           "synchronous_critical_speeds", "damped_modes"]
