"""Two-plane finite-element model of the lumped rotor: the independent reference for the two-plane TMM.

The same stations and massless Euler-Bernoulli fields as the TMM (``StationArrays``), in both
lateral planes. Axes: x at 0 deg (the keyphasor probe's direction), y at 90 deg in the direction of
rotation (interfaces.md "Phase"), z along the shaft from its left end, so that (x, y, z) is
right-handed and the spin ``Omega`` [rad/s] is about +z. Degrees of freedom per station ``i``
(indices ``4 i + 0..3``): ``x, y`` [m] and the small rotations ``theta_x, theta_y`` [rad] about the
x and y axes (right-hand rule), so ``theta_y = dx/dz`` and ``theta_x = -dy/dz``; then one ``x, y``
pair per pedestal (indices ``4 n + 2 p + 0..1``).

Equations of motion (Lalanne and Ferraris, *Rotordynamics Prediction in Engineering*, 2nd ed. 1998,
Sec. 2.1-2.3; Genta, *Dynamics of Rotating Systems*, 2005, Sec. 4.4):

    M q'' + (C + Omega G) q' + K q = f

- ``K``: beam elements (cubic Hermite, Przemieniecki 1968 Eq. 5.116, ``model.fem.beam_element_stiffness``)
  on ``[x, theta_y]`` in the x-z plane and on ``[y, -theta_x]`` in the y-z plane; bearing bending
  stiffness ``k_r`` on both rotations; bearings' 2x2 ``K`` between journal and pedestal (or ground),
  pedestals' ``diag(k_sx, k_sy)`` to ground (``model.rotor.LateralSupports``). Not symmetric when
  ``k_xy != k_yx``.
- ``C``: bearings' 2x2 ``C``, pedestals' ``diag(c_sx, c_sy)``, the stations' damping to ground.
- ``M``: diagonal lumped mass ``m`` [kg] on ``x, y``, diametral inertia ``J_d`` [kg m^2] on both
  rotations, pedestal mass ``m_s``.
- ``G``: gyroscopic, skew; per station ``J_p [[0, 1], [-1, 0]]`` on ``(theta_x, theta_y)`` [kg m^2],
  from ``dH/dt = M`` with ``H = (J_d theta_x' + J_p Omega theta_y, J_d theta_y' - J_p Omega theta_x,
  J_p Omega)``. Under synchronous circular forward whirl (``X_y = -i X_x``, so ``Theta_y = -i
  Theta_x``) the tilt rows reduce to ``J_d - J_p``: the single-plane ``gyroscopic = true`` model.
  Only with ``gyroscopic`` (default: the rotor's ``[rotor] gyroscopic``); the paper's model has none.

Sparse (``scipy.sparse``, CSR): a station couples only to its neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .fem import beam_element_stiffness
from .rotor import Rotor, station_coefficients

#: DOFs per station: x, y, theta_x, theta_y.
STATION_DOFS = 4
X, Y, THETA_X, THETA_Y = range(STATION_DOFS)


@dataclass(frozen=True)
class LateralMatrices:
    """``M q'' + (C + Omega G) q' + K q = f`` of one rotor (module docstring), sparse CSR.

    n_stations; pedestal_dof (k_bearings,) index of each bearing's pedestal x DOF (y is the next),
    -1 on a rigid foundation; rotation_scale_m: a mean field length [m], by which solvers may scale
    the rotations to balance the matrices (the eigenvalues do not change).
    """

    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    gyroscopic: sp.csr_matrix
    mass: sp.csr_matrix
    n_stations: int
    pedestal_dof: np.ndarray
    rotation_scale_m: float

    @property
    def n_dofs(self) -> int:
        return int(self.mass.shape[0])

    def translation_dofs(self) -> tuple[np.ndarray, np.ndarray]:
        """The x and y DOF indices of every station."""
        base = STATION_DOFS * np.arange(self.n_stations)
        return base + X, base + Y

    def rotation_dofs(self) -> np.ndarray:
        base = STATION_DOFS * np.arange(self.n_stations)
        return np.concatenate([base + THETA_X, base + THETA_Y])


def _beam_triplets(stations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """COO rows, columns and values of every element in both planes."""
    n_el = stations.n_stations - 1
    local = np.array([beam_element_stiffness(L, ei) for L, ei in zip(stations.field_length_m, stations.field_ei_n_m2)])
    first = STATION_DOFS * np.arange(n_el)[:, None]
    # x-z plane on [x1, theta_y1, x2, theta_y2]; y-z plane on [y1, theta_x1, y2, theta_x2] with
    # theta_x = -dy/dz: the same element under the sign change T = diag(1, -1, 1, -1)
    xz = first + np.array([X, THETA_Y, STATION_DOFS + X, STATION_DOFS + THETA_Y])
    yz = first + np.array([Y, THETA_X, STATION_DOFS + Y, STATION_DOFS + THETA_X])
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    rows, cols, vals = [], [], []
    for dofs, k in ((xz, local), (yz, local * np.outer(sign, sign))):
        rows.append(np.repeat(dofs, 4, axis=1).ravel())
        cols.append(np.tile(dofs, (1, 4)).ravel())
        vals.append(k.reshape(n_el, 16).ravel())
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def require_two_plane_rotor(rotor: Rotor) -> None:
    """Refuse a rotor the two-plane models (this FE and ``model.lateral_tmm``) cannot take: one
    without two-plane supports, one with speed-dependent bearings (they take constant coefficients),
    one whose stations were edited after it was built."""
    if rotor.lateral_supports is None or rotor.polar_inertia_kg_m2 is None:
        raise ValueError(f"{rotor.source}: the rotor carries no two-plane supports (build it with model.rotor.build_rotor)")
    if rotor.stations.speed_dependence is not None:
        raise ValueError(f"{rotor.source}: [rotor] speed_dependent_bearings = true: the two-plane models take "
                         "constant bearing coefficients (build the rotor without it)")
    _require_current_supports(rotor)


def _require_current_supports(rotor: Rotor) -> None:
    """``lateral_supports`` is built beside ``stations``; a caller that edits the stations afterwards
    (``dataclasses.replace``, as calibration does) would leave it stale. The stations carry the mean
    of the two directions (``model.rotor.build_rotor``): check that they still do."""
    st, sup = rotor.stations, rotor.lateral_supports
    k_t, c = station_coefficients(sup, st.n_stations)
    for name, built, now in (("radial stiffness", k_t, st.k_t_n_m), ("damping", c, st.c_n_s_m)):
        if not np.allclose(built, now, rtol=1e-12, atol=0.0):
            k = int(np.argmax(np.abs(built - now)))
            raise ValueError(f"{rotor.source}: station {k} at {st.position_m[k]:g} m: bearing {name} {now[k]:.6g} differs "
                             f"from the {built[k]:.6g} of the two-plane supports it was "
                             "built with (edited after build_rotor?): rebuild the rotor")


def assemble_lateral(rotor: Rotor, gyroscopic: bool | None = None) -> LateralMatrices:
    """The two-plane FE matrices of ``rotor`` (module docstring); ``gyroscopic`` overrides
    ``[rotor] gyroscopic``. The rotor must come from ``build_rotor(..., two_plane=True)`` or be
    isotropic (any built rotor carries ``lateral_supports``)."""
    require_two_plane_rotor(rotor)
    st = rotor.stations
    sup = rotor.lateral_supports
    n = st.n_stations
    gyro = rotor.gyroscopic if gyroscopic is None else gyroscopic
    j_p = np.asarray(rotor.polar_inertia_kg_m2, dtype=float)
    # StationArrays holds J_d - J_p under [rotor] gyroscopic (the synchronous forward reduction)
    j_d = st.inertia_kg_m2 + (j_p if rotor.gyroscopic else 0.0)
    n_ped = int(sup.on_pedestal.sum())
    size = STATION_DOFS * n + 2 * n_ped
    pedestal_dof = np.full(sup.stations.size, -1, dtype=int)
    pedestal_dof[sup.on_pedestal] = STATION_DOFS * n + 2 * np.arange(n_ped)

    beam_rows, beam_cols, beam_vals = _beam_triplets(st)
    k_rows, k_cols, k_vals = [beam_rows], [beam_cols], [beam_vals]
    c_rows, c_cols, c_vals = [], [], []

    def add(rows, cols, vals, r, c, v):
        rows.append(np.atleast_1d(r))
        cols.append(np.atleast_1d(c))
        vals.append(np.atleast_1d(v).astype(float))

    base = STATION_DOFS * np.arange(n)
    for dof in (THETA_X, THETA_Y):
        add(k_rows, k_cols, k_vals, base + dof, base + dof, st.k_r_n_m_rad)
    for dof in (X, Y):
        add(c_rows, c_cols, c_vals, base + dof, base + dof, sup.ground_damping_n_s_m)
    for j, station in enumerate(sup.stations):
        journal = STATION_DOFS * int(station) + np.array([X, Y])
        ends = [(journal, journal, 1.0)]
        if pedestal_dof[j] >= 0:
            ped = pedestal_dof[j] + np.arange(2)
            ends += [(journal, ped, -1.0), (ped, journal, -1.0), (ped, ped, 1.0)]
            add(k_rows, k_cols, k_vals, ped, ped, sup.pedestal_stiffness_n_m[j])
            add(c_rows, c_cols, c_vals, ped, ped, sup.pedestal_damping_n_s_m[j])
        for r, c, sign in ends:
            rr, cc = np.meshgrid(r, c, indexing="ij")
            add(k_rows, k_cols, k_vals, rr.ravel(), cc.ravel(), sign * sup.stiffness_n_m[j].ravel())
            add(c_rows, c_cols, c_vals, rr.ravel(), cc.ravel(), sign * sup.damping_n_s_m[j].ravel())

    mass = np.zeros(size)
    mass[base + X] = mass[base + Y] = st.mass_kg
    mass[base + THETA_X] = mass[base + THETA_Y] = j_d
    mass[pedestal_dof[pedestal_dof >= 0]] = mass[pedestal_dof[pedestal_dof >= 0] + 1] = sup.pedestal_mass_kg[sup.on_pedestal]
    g_vals = j_p if gyro else np.zeros(n)
    gyro_m = sp.coo_matrix((np.concatenate([g_vals, -g_vals]),
                            (np.concatenate([base + THETA_X, base + THETA_Y]), np.concatenate([base + THETA_Y, base + THETA_X]))),
                           shape=(size, size))

    def csr(rows, cols, vals):
        return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(size, size)).tocsr()

    return LateralMatrices(
        stiffness=csr(k_rows, k_cols, k_vals),
        damping=csr(c_rows, c_cols, c_vals),
        gyroscopic=gyro_m.tocsr(),
        mass=sp.diags(mass).tocsr(),
        n_stations=n,
        pedestal_dof=pedestal_dof,
        rotation_scale_m=float(np.mean(st.field_length_m)),
    )
