"""Transfer-matrix method (paper Section 2.4, Eqs. 10-16), vectorized over speeds.

State vector at a station: ``[Y, theta, M, Q]`` = transverse displacement [m], slope [rad], bending
moment [N m], shear force [N].

Sign convention (``shared/design/physics-notes.md``), proved by the Jeffcott and overhung-disk tests:
``M = EI Y''`` and ``Q = dM/dx``, so that the massless Euler-Bernoulli field of length ``L`` is

    Y_R = Y + L theta + L^2/(2EI) M + L^3/(6EI) Q
    theta_R = theta + L/EI M + L^2/(2EI) Q
    M_R = M + L Q,   Q_R = Q

and a station with translational dynamic stiffness ``k_t + i W C - m W^2`` and rotational dynamic
stiffness ``k_r - J W^2`` (paper Eq. 11; Eq. 12 is the same with ``k_t = C = k_r = 0``) gives

    M_R = M_L + (k_r - J W^2) theta,   Q_R = Q_L - (k_t + i W C - m W^2) Y + F

where ``F`` is an external force phasor in +Y (the unbalance). The paper prints ``+`` in the shear
row; with this field matrix ``-`` is the sign that reproduces the closed forms (physics-notes.md).
Phasors: the physical signal is ``Re(X exp(i W t))``.

The overall matrix is ``T = S_n F_{n-1} S_{n-1} ... F_1 S_1`` (paper Eqs. 13-14, reading its
``[T]_i`` as "station i, then the field to station i+1"). Both ends are free (``M = Q = 0``, Eq. 15),
so the frequency determinant is ``T31 T42 - T32 T41`` (Eq. 16).

The matrices themselves (:func:`field_matrix`, :func:`station_matrix`, :func:`overall_matrix`) and
:func:`propagate` (the same product applied row by row to a few state columns) document the method
and are the reference of the tests. The commands solve the same equations with Riccati transfer
matrices (:mod:`model.riccati`; Horner and Pilkey, 1978): the plain product loses the roots of
Eq. 16 to cancellation on several stiff supports (5 bearings of 1e12 N/m: thousands of spurious
sign changes), the Riccati relation ``f = S d + e`` does not.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import condensation, riccati


@dataclass(frozen=True)
class SpeedDependentCoefficients:
    """Bearing coefficients that vary with speed (the film term of Eq. 8 and the damping of Eq. 9).

    stations : (k,) indices of the stations whose coefficients vary;
    omega_rad_s : (n_tab,) ascending table speeds [rad/s];
    k_t_n_m, c_n_s_m : (k, n_tab) the stations' total radial stiffness [N/m] and damping [N s/m].
    Between table speeds the coefficients are interpolated linearly; outside they are held.
    """

    stations: np.ndarray
    omega_rad_s: np.ndarray
    k_t_n_m: np.ndarray
    c_n_s_m: np.ndarray

    def at(self, omega_rad_s: np.ndarray) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        """Per varying station: ``k_t`` and ``C`` at each speed, as (n_w, 1) columns."""
        k_t, c = {}, {}
        for j, station in enumerate(self.stations):  # a loop over the few bearing stations
            k_t[int(station)] = np.interp(omega_rad_s, self.omega_rad_s, self.k_t_n_m[j])[:, None]
            c[int(station)] = np.interp(omega_rad_s, self.omega_rad_s, self.c_n_s_m[j])[:, None]
        return k_t, c


@dataclass(frozen=True)
class Pedestals:
    """Bearing pedestals: the bearing (``k_t + i W C``) in series with a support of stiffness
    ``k_s`` [N/m], damping ``c_s`` [N s/m] and moving mass ``m_s`` [kg] to the rigid foundation.

    stations : (k,) station indices of the bearings that sit on a pedestal. The station then sees
    ``Z = Z_b Z_s / (Z_b + Z_s)`` with ``Z_b = k_t + i W C`` and ``Z_s = k_s + i W c_s - m_s W^2``
    (the pedestal's degree of freedom condensed out), and the pedestal moves by
    ``Y_p = Z_b / (Z_b + Z_s) Y`` (force balance on the pedestal mass).
    """

    stations: np.ndarray
    stiffness_n_m: np.ndarray
    damping_n_s_m: np.ndarray
    mass_kg: np.ndarray


@dataclass(frozen=True)
class StationArrays:
    """The lumped-mass rotor as the TMM sees it: ``n`` stations joined by ``n - 1`` massless fields.

    position_m (n,) [m]; mass_kg (n,) [kg]; inertia_kg_m2 (n,) effective diametral inertia ``J`` [kg m^2]
    (``J_d``, or ``J_d - J_p`` for synchronous forward whirl with gyroscopic moments); k_t_n_m (n,) [N/m];
    k_r_n_m_rad (n,) [N m/rad]; c_n_s_m (n,) [N s/m]; unbalance_kg_m (n,) complex ``m e exp(i phase)``
    [kg m]; field_length_m (n-1,) [m]; field_ei_n_m2 (n-1,) bending stiffness ``E I`` [N m^2];
    speed_dependence: optional speed-dependent ``k_t`` and ``C`` of some stations;
    pedestals: optional flexible supports in series with some bearings.
    """

    position_m: np.ndarray
    mass_kg: np.ndarray
    inertia_kg_m2: np.ndarray
    k_t_n_m: np.ndarray
    k_r_n_m_rad: np.ndarray
    c_n_s_m: np.ndarray
    unbalance_kg_m: np.ndarray
    field_length_m: np.ndarray
    field_ei_n_m2: np.ndarray
    speed_dependence: SpeedDependentCoefficients | None = None  # replaces k_t, c at its stations
    pedestals: Pedestals | None = None  # bearings on flexible supports

    @property
    def n_stations(self) -> int:
        return int(self.position_m.size)

    @cached_property
    def fields(self) -> riccati.FieldBlocks:
        """The fields' transfer blocks (:func:`model.riccati.field_blocks`), formed once per rotor: every
        sweep and condensation reads them (on 38 stations their forming cost a tenth of a sweep)."""
        return riccati.field_blocks(self.field_length_m, self.field_ei_n_m2)


def support_dynamic_stiffness(stations: StationArrays, omega_rad_s: np.ndarray, damped: bool = True):
    """Translational dynamic stiffness [N/m] of the supports that are not plain constants.

    Returns ``{station: (n_w, 1) array}`` for stations with speed-dependent coefficients or a
    pedestal: ``Z_b = k_t(W) + i W C(W)`` (``i W C`` only when ``damped``), in series with the
    pedestal's ``Z_s`` where there is one (:class:`Pedestals`). Real when undamped.
    """
    w = np.asarray(omega_rad_s, dtype=float).reshape(-1, 1)
    varying_k_t, varying_c = stations.speed_dependence.at(w[:, 0]) if stations.speed_dependence is not None else ({}, {})
    out = {}
    indices = set(varying_k_t)
    if stations.pedestals is not None:
        indices |= {int(i) for i in stations.pedestals.stations}
    for i in indices:
        z = varying_k_t.get(i, stations.k_t_n_m[i]) + 0.0 * w
        if damped:
            z = z + 1j * w * varying_c.get(i, stations.c_n_s_m[i])
        out[i] = z
    if stations.pedestals is not None:
        p = stations.pedestals
        for j, i in enumerate(p.stations):
            z_s = p.stiffness_n_m[j] - p.mass_kg[j] * w * w + (1j * w * p.damping_n_s_m[j] if damped else 0.0)
            z_b = out[int(i)]
            out[int(i)] = z_b * z_s / (z_b + z_s)
    return out


def pedestal_transmissibility(stations: StationArrays, omega_rad_s: np.ndarray) -> dict[int, np.ndarray]:
    """``{station: (n_w,) Y_p / Y}``: pedestal (housing) motion per unit journal motion, damped."""
    if stations.pedestals is None:
        return {}
    w = np.asarray(omega_rad_s, dtype=float)
    p = stations.pedestals
    varying_k_t, varying_c = stations.speed_dependence.at(w) if stations.speed_dependence is not None else ({}, {})
    out = {}
    for j, i in enumerate(p.stations):
        i = int(i)
        z_b = np.ravel(varying_k_t.get(i, stations.k_t_n_m[i]) + 1j * w[:, None] * varying_c.get(i, stations.c_n_s_m[i]))
        z_s = p.stiffness_n_m[j] - p.mass_kg[j] * w**2 + 1j * w * p.damping_n_s_m[j]
        out[i] = z_b / (z_b + z_s)
    return out


def _pedestal_pivots(stations: StationArrays, omega_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pedestal, ``(k_b + k_s - m_s W^2, k_b + k_s)`` (each (n_ped, n_w), undamped, [N/m]):
    the pivot of the pedestal's own degree of freedom when it is condensed into its station."""
    w = np.asarray(omega_rad_s, dtype=float)
    p = stations.pedestals
    varying_k_t, _ = stations.speed_dependence.at(w) if stations.speed_dependence is not None else ({}, {})
    k_b = np.array([np.ravel(varying_k_t.get(int(i), stations.k_t_n_m[int(i)]) + 0.0 * w[:, None])
                    for i in p.stations]).reshape(len(p.stations), w.size)
    static = k_b + p.stiffness_n_m[:, None]
    return static - p.mass_kg[:, None] * w**2, static


def _has_pedestal_mass(stations: StationArrays) -> bool:
    return stations.pedestals is not None and bool(np.any(stations.pedestals.mass_kg > 0))


def field_matrix(length_m: float, ei_n_m2: float) -> np.ndarray:
    """4x4 transfer matrix of a massless Euler-Bernoulli segment acting on ``[Y, theta, M, Q]``.

    Length [m], bending stiffness EI [N m^2]; convention in the module docstring.
    """
    L, ei = float(length_m), float(ei_n_m2)
    return np.array(
        [
            [1.0, L, L**2 / (2 * ei), L**3 / (6 * ei)],
            [0.0, 1.0, L / ei, L**2 / (2 * ei)],
            [0.0, 0.0, 1.0, L],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def station_matrix(k_t, k_r, c, m, J, omega_rad_s) -> np.ndarray:
    """4x4 station transfer matrix (paper Eq. 11, sign of the shear row per the module docstring).

    k_t [N/m], k_r [N m/rad], c [N s/m], m [kg], J [kg m^2], omega [rad/s]. Eq. 12 is ``k_t = c = k_r = 0``.
    """
    w = float(omega_rad_s)
    s = np.eye(4, dtype=complex)
    s[2, 1] = k_r - J * w**2
    s[3, 0] = -(k_t + 1j * w * c - m * w**2)
    return s


def overall_matrix(stations: StationArrays, omega_rad_s: float, damped: bool = True) -> np.ndarray:
    """The overall 4x4 matrix ``T`` of Eq. 14 at one speed, by explicit matrix products (reference path)."""
    k_t = stations.k_t_n_m.astype(complex)
    c = stations.c_n_s_m.astype(float) if damped else np.zeros(stations.n_stations)
    for i, z in support_dynamic_stiffness(stations, np.array([float(omega_rad_s)]), damped).items():
        k_t[i], c[i] = z[0, 0], 0.0  # Z already holds i W C
    t = np.eye(4, dtype=complex)
    for i in range(stations.n_stations):
        s = station_matrix(k_t[i], stations.k_r_n_m_rad[i], c[i], stations.mass_kg[i], stations.inertia_kg_m2[i], omega_rad_s)
        t = s @ t
        if i < stations.n_stations - 1:
            t = field_matrix(stations.field_length_m[i], stations.field_ei_n_m2[i]) @ t
    return t


@dataclass(frozen=True)
class Propagation:
    """Result of carrying state columns from the left end to the right end.

    end : (4, n_w, k) state rows ``Y, theta, M, Q`` at the right end of the last station.
    y, theta : (n_stations, n_w, k) displacement and slope at each station (``None`` unless recorded).
    """

    end: np.ndarray
    y: np.ndarray | None
    theta: np.ndarray | None


def propagate(
    stations: StationArrays,
    omega_rad_s: np.ndarray,
    initial: np.ndarray,
    forced_column: int | None = None,
    damped: bool = True,
    record: bool = False,
    forcing_kg_m: np.ndarray | None = None,
) -> Propagation:
    """Carry ``k`` initial state columns through every station and field, for all speeds at once.

    Parameters
    ----------
    omega_rad_s : (n_w,) speeds [rad/s].
    initial : (4, k) initial states ``[Y, theta, M, Q]`` at the left end.
    forced_column : index of the first column that carries an unbalance forcing ``F = U W^2`` [N]
        (the 5th column of the extended 5x5 transfer matrix); ``None`` for a free vibration problem.
    forcing_kg_m : (n_stations, n_forced) complex unbalance ``m e exp(i theta)`` [kg m] of each forced
        column, columns ``forced_column .. forced_column + n_forced - 1``; default: the stations' own
        ``unbalance_kg_m`` in the one column ``forced_column``. Several columns (one per balancing
        plane, say) share one pass through the stations: the response is linear in the forcing.
    damped : include ``i W C`` at the bearings.
    record : keep ``Y`` and ``theta`` at each station.

    This is the plain transfer-matrix product of Eq. 14, kept as the reference the Riccati path
    (:mod:`model.riccati`) is tested against: on many stiff supports its columns cancel in the end
    conditions (the classical loss of the transfer-matrix method), so the commands do not use it.
    """
    if forcing_kg_m is not None and forced_column is None:
        raise ValueError("forcing_kg_m needs forced_column (the index of its first column)")
    w = np.asarray(omega_rad_s, dtype=float).reshape(-1, 1)
    w2 = w * w
    has_damping = np.any(stations.c_n_s_m) or stations.speed_dependence is not None or stations.pedestals is not None
    dtype = complex if (damped and has_damping) or forced_column is not None else float
    state = np.broadcast_to(np.asarray(initial, dtype=dtype)[:, None, :], (4, w.shape[0], initial.shape[1])).copy()
    y, th, mom, q = state
    n = stations.n_stations
    ys = np.empty((n,) + y.shape, dtype=dtype) if record else None
    ths = np.empty((n,) + y.shape, dtype=dtype) if record else None
    supports = support_dynamic_stiffness(stations, w, damped=damped and dtype is complex)
    if forced_column is not None:
        forcing = (stations.unbalance_kg_m[:, None] if forcing_kg_m is None
                   else np.asarray(forcing_kg_m, dtype=complex).reshape(n, -1))
        forced = slice(forced_column, forced_column + forcing.shape[1])
        forced_stations = np.flatnonzero(np.any(forcing != 0, axis=1))
    else:
        forced_stations = ()
    for i in range(n):  # a loop over stations only; every operation is vectorized over speeds
        if record:
            ys[i] = y
            ths[i] = th
        if i in supports:
            kt = supports[i] - stations.mass_kg[i] * w2
        else:
            kt = stations.k_t_n_m[i] - stations.mass_kg[i] * w2
            if dtype is complex and damped:
                kt = kt + 1j * w * stations.c_n_s_m[i]
        kr = stations.k_r_n_m_rad[i] - stations.inertia_kg_m2[i] * w2
        mom = mom + kr * th
        q = q - kt * y
        if i in forced_stations:
            q[:, forced] += forcing[i][None, :] * w2
        if i < n - 1:
            L = stations.field_length_m[i]
            ei = stations.field_ei_n_m2[i]
            y = y + L * th + (L * L / (2 * ei)) * mom + (L**3 / (6 * ei)) * q
            th = th + (L / ei) * mom + (L * L / (2 * ei)) * q
            mom = mom + L * q
    return Propagation(end=np.stack([y, th, mom, q]), y=ys, theta=ths)


def _station_stiffness(stations: StationArrays, omega_rad_s: np.ndarray, damped: bool):
    """``i -> {(row, col): (n_w,)}``: the nonzero entries of station ``i``'s dynamic stiffness acting
    on ``d = [Y, theta]`` into ``f = [M, Q]`` (Eq. 11 with the shear-row sign of the module
    docstring), ``[[0, k_r - J W^2], [-(k_t + i W C - m W^2), 0]]``; supports with speed-dependent
    coefficients or pedestals take their ``Z(W)`` (:func:`support_dynamic_stiffness`)."""
    w = np.asarray(omega_rad_s, dtype=float)
    w2 = w * w
    supports = support_dynamic_stiffness(stations, w, damped=damped)
    # every station's entries at once (n, n_w): one numpy call each instead of one per station
    minus_kt = stations.mass_kg[:, None] * w2[None, :] - stations.k_t_n_m[:, None]
    if damped and np.any(stations.c_n_s_m):
        minus_kt = minus_kt - 1j * stations.c_n_s_m[:, None] * w[None, :]
    if supports:  # one copy to the supports' dtype (complex where damped), not one per support
        minus_kt = minus_kt.astype(np.result_type(minus_kt, *supports.values()))
    for i, z in supports.items():
        minus_kt[i] = stations.mass_kg[i] * w2 - z[:, 0]
    kr = stations.k_r_n_m_rad[:, None] - stations.inertia_kg_m2[:, None] * w2[None, :]

    def stiffness(i: int) -> dict:
        return {(0, 1): kr[i], (1, 0): minus_kt[i]}

    return stiffness


def riccati_sweep(stations: StationArrays, omega_rad_s: np.ndarray, damped: bool, record: bool = False,
                  forcing_kg_m: np.ndarray | None = None, magnitude: bool = False) -> riccati.Sweep:
    """The Riccati sweep (:func:`model.riccati.sweep`) of the rotor at the speeds ``omega_rad_s``,
    with forcing ``F = U W^2`` [N] in the shear row for each column of ``forcing_kg_m`` (n, k) [kg m]."""
    w = np.asarray(omega_rad_s, dtype=float)
    has_damping = np.any(stations.c_n_s_m) or stations.speed_dependence is not None or stations.pedestals is not None
    damped = bool(damped and has_damping)
    u = (np.zeros((stations.n_stations, 0), dtype=complex) if forcing_kg_m is None
         else np.asarray(forcing_kg_m, dtype=complex).reshape(stations.n_stations, -1))
    forced = set(np.flatnonzero(np.any(u != 0, axis=1)).tolist())
    w2 = w * w

    def force(i: int):
        if i not in forced:
            return None
        out = np.zeros((2, u.shape[1], w.size), dtype=complex)
        out[1] = u[i][:, None] * w2[None, :]  # the shear row, f = [M, Q]
        return out

    return riccati.sweep(
        stations.n_stations, stations.fields,
        _station_stiffness(stations, w, damped), force, n_speeds=w.size, n_cases=u.shape[1],
        dtype=complex if (damped or forcing_kg_m is not None) else float, record=record, magnitude=magnitude)


def _external_station_stiffness(stations: StationArrays, omega_rad_s: np.ndarray) -> np.ndarray:
    """(2, 2, n, n_w) undamped station blocks ``diag(k_t - m W^2, k_r - J W^2)`` on ``[Y, theta]``
    (Eq. 11 in external forces, :mod:`model.condensation`), supports with speed-dependent coefficients
    or pedestals at their ``Z(W)`` (:func:`support_dynamic_stiffness`), all stations in one array."""
    w2 = np.asarray(omega_rad_s, dtype=float) ** 2
    out = np.zeros((2, 2, stations.n_stations, w2.size))
    out[0, 0] = stations.k_t_n_m[:, None] - stations.mass_kg[:, None] * w2
    for i, z in support_dynamic_stiffness(stations, np.sqrt(w2), damped=False).items():
        out[0, 0, i] = z[:, 0].real - stations.mass_kg[i] * w2
    out[1, 1] = stations.k_r_n_m_rad[:, None] - stations.inertia_kg_m2[:, None] * w2
    return out


def _pedestal_pole_factor(stations: StationArrays, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(prod (pivot / static), count of negative pivots)`` over the pedestals with mass, (n_w,) each.

    The condensed pedestal's impedance ``Z_b Z_s / (Z_b + Z_s)`` has a pole where its pivot ``k_b + k_s
    - m_s W^2`` vanishes, and the frequency function changes sign there without a root of the rotor;
    times this factor, which changes sign at the same speed, it keeps its sign (it touches zero there
    without a sign change, which no bracket of the scan takes for a root). The count adds the
    pedestal's own degree of freedom to Sylvester's count. ``(1, 0)`` without pedestal masses."""
    if not _has_pedestal_mass(stations):
        return np.ones(w.size), np.zeros(w.size, dtype=np.int64)
    pivot, static = _pedestal_pivots(stations, w)
    return np.prod(pivot / static, axis=0), np.count_nonzero(pivot < 0, axis=0)


def frequency_function(stations: StationArrays, omega_rad_s, count: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """``(F, J)`` for each speed (``J`` is ``None`` without ``count``): a frequency function with the
    sign and roots of Eq. 16 and the number ``J(W)`` of undamped natural frequencies below ``W`` (int),
    both from one condensation of the dynamic stiffness (:mod:`model.condensation`: the Riccati
    sweep's elimination in a balanced-tree order, vectorized over stations). The scan's function:
    cheap on any number of stations, its sign exact away from the roots; within some 1e-6 (relative)
    of a root on 1 600 stations (1.4e-6 seen) its round-off exceeds the Riccati ``D``'s, so roots are polished on
    :func:`frequency_determinant`.

    ``J`` is Sylvester's count of negative eigenvalues of the dynamic stiffness ``K - W^2 M``: the
    sum over the elimination's pivots and its end block and the condensed pedestals' pivots
    (Wittrick & Williams, Q. J. Mech. Appl. Math. 24 (1971) 263, for the same argument on dynamic
    stiffness matrices; the fields are massless, so no field has modes of its own). With constant
    bearing coefficients ``J`` rises by one at every root, negative effective inertias ``J_d - J_p``
    (gyroscopic forward whirl) included (:func:`model.critical_speeds.count_is_exact` proves it), so
    ``J(b) - J(a)`` counts the critical speeds in ``(a, b)`` even where two lie closer than any scan
    step; with speed-dependent coefficients it is the net number of eigenvalue crossings only.
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    fields = stations.fields
    det, roots_below = condensation.frequency_function(fields, _external_station_stiffness(stations, w), count)
    factor, below = _pedestal_pole_factor(stations, w)
    det = det * factor
    if count:
        roots_below = roots_below + below
    if np.ndim(omega_rad_s):
        return det, roots_below
    return det[0], (None if roots_below is None else roots_below[0])


def frequency_determinant(stations: StationArrays, omega_rad_s) -> np.ndarray:
    """Undamped frequency function with the sign and roots of Eq. 16, for each speed.

    ``D(W) = det(S_n) prod_i sign(det A_i)`` of the Riccati sweep (:func:`model.riccati.free_end_determinant`,
    which proves that ``D = Delta / prod_i |det A_i|`` with ``Delta = T31 T42 - T32 T41`` of Eq. 16): it
    changes sign at the roots of Eq. 16 only, never at the poles of the Riccati matrix, and does not
    overflow or lose the roots to cancellation on many stiff supports, as the plain product does. With
    pedestals that have mass, it is multiplied by their pole factor (:func:`_pedestal_pole_factor`).
    The polish's function (:func:`frequency_function` is the scan's).
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    det = riccati.free_end_determinant(riccati_sweep(stations, w, damped=False)) * _pedestal_pole_factor(stations, w)[0]
    return det if np.ndim(omega_rad_s) else det[0]


def mode_shape(stations: StationArrays, omega_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Undamped mode shape at a root of Eq. 16: ``(Y, theta)`` at every station.

    The right end's displacement half is the null vector of the Riccati matrix ``S_n`` (the free end
    ``f_n = S_n d_n = 0``), carried back to every station (:func:`model.riccati.back_substitute`).
    Normalized so that the largest ``|Y|`` is 1 and positive.
    """
    result = riccati_sweep(stations, np.array([float(omega_rad_s)]), damped=False, record=True)
    d_end = riccati.null_vector(result.s_end[:, :, 0])[:, None, None]
    d = riccati.back_substitute(result, d_end)[:, :, 0, 0]
    y, th = d[:, 0], d[:, 1]
    k = int(np.argmax(np.abs(y)))
    scale = y[k]
    return y / scale, th / scale


def unbalance_responses(stations: StationArrays, omega_rad_s, unbalance_kg_m, damped: bool = True
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state synchronous response to several unbalance cases at once, at every station and speed.

    Each case's forcing ``F = U W^2`` [N] (``U = m e exp(i theta)`` [kg m] the case's complex unbalance
    at each station: a heavy spot of ``m e`` at ``theta`` from the keyphasor notch, in the direction
    of rotation) enters the shear row (Eq. 11 extended by its 5th column). The Riccati sweep carries
    ``f = S d + e`` with one column of ``e`` per case; the free right end (``M = Q = 0``, Eq. 15) gives
    ``d_n = -S_n^-1 e_n`` and back-substitution the displacement at every station
    (:mod:`model.riccati`). One sweep serves every case (``S`` is shared).

    unbalance_kg_m : (n_stations, k) complex [kg m], one column per case.
    Returns ``(Y, theta)``: complex 0-peak phasors of shape (n_stations, n_w, k), [m] and [rad],
    with the physical displacement along x ``Re(Y exp(i W t))``.
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    u = np.asarray(unbalance_kg_m, dtype=complex).reshape(stations.n_stations, -1)
    result = riccati_sweep(stations, w, damped=damped, record=True, forcing_kg_m=u)
    d = riccati.back_substitute(result, riccati.forced_end_displacement(result))
    return np.moveaxis(d[:, 0], -1, 1), np.moveaxis(d[:, 1], -1, 1)


def unbalance_response(stations: StationArrays, omega_rad_s, damped: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state synchronous response to the stations' own unbalance (:func:`unbalance_responses`
    with the one case ``stations.unbalance_kg_m``). Returns ``(Y, theta)`` of shape (n_stations, n_w)."""
    y, th = unbalance_responses(stations, omega_rad_s, stations.unbalance_kg_m[:, None], damped=damped)
    return y[:, :, 0], th[:, :, 0]
