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

The matrices themselves (:func:`field_matrix`, :func:`station_matrix`) document the method and are
used by the tests; the solver applies them row by row to a few state columns at once, which is the
same product without building 4x4 matrices per speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


def _pedestal_pole_factor(stations: StationArrays, omega_rad_s: np.ndarray) -> np.ndarray | None:
    """``prod (k_t + k_s - m_s W^2)`` over the pedestals (undamped): the condensed pedestal makes the
    determinant of Eq. 16 pass through poles where this vanishes; multiplied by it, the
    determinant is that of the system with the pedestal DOFs kept, whose roots are the same."""
    if stations.pedestals is None or not np.any(stations.pedestals.mass_kg > 0):
        return None
    w = np.asarray(omega_rad_s, dtype=float)
    p = stations.pedestals
    varying_k_t, _ = stations.speed_dependence.at(w) if stations.speed_dependence is not None else ({}, {})
    factor = np.ones_like(w)
    for j, i in enumerate(p.stations):
        k_b = np.ravel(varying_k_t.get(int(i), stations.k_t_n_m[int(i)]) + 0.0 * w[:, None])
        factor = factor * (k_b + p.stiffness_n_m[j] - p.mass_kg[j] * w**2) / (k_b + p.stiffness_n_m[j])
    return factor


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


#: Rescale every this many stations: often enough that no product of station stiffnesses
#: (at most ~1e12 per station) can overflow, rare enough to cost little.
_NORMALIZE_EVERY = 8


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
    normalize: bool = False,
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
    normalize : rescale all columns of a speed by one positive factor at every station. This keeps
        the determinant's sign (and roots) and avoids overflow on long rotors; it is only valid when
        nothing is recorded and no column is forced.
    """
    if normalize and (record or forced_column is not None):
        raise ValueError("normalize is only valid for an unrecorded free-vibration propagation")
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
        if normalize and i % _NORMALIZE_EVERY == _NORMALIZE_EVERY - 1:
            scale = (np.abs(y).max(axis=1) + np.abs(th).max(axis=1) + np.abs(mom).max(axis=1) + np.abs(q).max(axis=1))[:, None]
            scale[scale == 0] = 1.0
            y, th, mom, q = y / scale, th / scale, mom / scale, q / scale
    return Propagation(end=np.stack([y, th, mom, q]), y=ys, theta=ths)


_FREE_END_COLUMNS = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])


def frequency_determinant(stations: StationArrays, omega_rad_s, normalize: bool = True) -> np.ndarray:
    """Undamped frequency determinant ``Delta(W) = T31 T42 - T32 T41`` (paper Eq. 16), for each speed.

    With ``normalize`` the value is scaled by a positive factor per speed: its sign and roots are those
    of Eq. 16, its magnitude is not. With pedestals that have mass, it is multiplied by their pole
    factor (:func:`_pedestal_pole_factor`) so that it changes sign at roots only.
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    end = propagate(stations, w, _FREE_END_COLUMNS, damped=False, normalize=normalize).end
    det = end[2, :, 0] * end[3, :, 1] - end[2, :, 1] * end[3, :, 0]
    poles = _pedestal_pole_factor(stations, w)
    if poles is not None:
        det = det * poles
    return det if np.ndim(omega_rad_s) else det[0]


def mode_shape(stations: StationArrays, omega_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Undamped mode shape at a root of Eq. 16: ``(Y, theta)`` at every station.

    Starts from the paper's initial vector ``{1, -T31/T32, 0, 0}`` (or ``-T41/T42`` when ``T32`` is the
    smaller of the two, which is the same root of a singular 2x2 system). Normalized so that the
    largest ``|Y|`` is 1 and positive.
    """
    prop = propagate(stations, np.array([omega_rad_s]), _FREE_END_COLUMNS, damped=False, record=True)
    t31, t32 = prop.end[2, 0, 0], prop.end[2, 0, 1]
    t41, t42 = prop.end[3, 0, 0], prop.end[3, 0, 1]
    theta0 = -t31 / t32 if abs(t32) >= abs(t42) else -t41 / t42
    y = prop.y[:, 0, 0] + theta0 * prop.y[:, 0, 1]
    th = prop.theta[:, 0, 0] + theta0 * prop.theta[:, 0, 1]
    k = int(np.argmax(np.abs(y)))
    scale = y[k]
    return y / scale, th / scale


def unbalance_responses(stations: StationArrays, omega_rad_s, unbalance_kg_m, damped: bool = True
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state synchronous response to several unbalance cases at once, at every station and speed.

    Equivalent to the extended transfer matrix ``[[T, f_1 .. f_k], [0, I]]``: columns ``e1`` and
    ``e2`` carry the unknown free-end state ``Y0, theta0``, one further column per case carries its
    forcing ``F = U W^2`` [N] with ``U = m e exp(i theta)`` [kg m] the case's complex unbalance at each
    station (a heavy spot of ``m e`` at ``theta`` from the keyphasor notch, in the direction of
    rotation); the free right end (``M = Q = 0``, Eq. 15) fixes ``Y0, theta0`` per case. One pass
    through the stations serves every case (the 2x2 end system is shared).

    unbalance_kg_m : (n_stations, k) complex [kg m], one column per case.
    Returns ``(Y, theta)``: complex 0-peak phasors of shape (n_stations, n_w, k), [m] and [rad],
    with the physical displacement along x ``Re(Y exp(i W t))``.
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    u = np.asarray(unbalance_kg_m, dtype=complex).reshape(stations.n_stations, -1)
    k = u.shape[1]
    initial = np.zeros((4, 2 + k))
    initial[0, 0] = initial[1, 1] = 1.0
    prop = propagate(stations, w, initial, forced_column=2, damped=damped, record=True, forcing_kg_m=u)
    m_end, q_end = prop.end[2], prop.end[3]
    a11, a12, a21, a22 = (m_end[:, 0, None], m_end[:, 1, None], q_end[:, 0, None], q_end[:, 1, None])
    det = a11 * a22 - a12 * a21
    with np.errstate(divide="ignore", invalid="ignore"):
        y0 = (-m_end[:, 2:] * a22 + a12 * q_end[:, 2:]) / det
        th0 = (-a11 * q_end[:, 2:] + a21 * m_end[:, 2:]) / det
    y = prop.y[:, :, 0, None] * y0 + prop.y[:, :, 1, None] * th0 + prop.y[:, :, 2:]
    th = prop.theta[:, :, 0, None] * y0 + prop.theta[:, :, 1, None] * th0 + prop.theta[:, :, 2:]
    return y, th


def unbalance_response(stations: StationArrays, omega_rad_s, damped: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state synchronous response to the stations' own unbalance (:func:`unbalance_responses`
    with the one case ``stations.unbalance_kg_m``). Returns ``(Y, theta)`` of shape (n_stations, n_w)."""
    y, th = unbalance_responses(stations, omega_rad_s, stations.unbalance_kg_m[:, None], damped=damped)
    return y[:, :, 0], th[:, :, 0]
