"""The precomputed unbalance response map: the one object the monitor needs from the model.

Conventions (stated once, used everywhere):
- amplitudes are 0-peak (single amplitude) of the synchronous (1X) steady-state response;
- complex values are phasors ``X`` with the physical signal ``Re(X exp(i W t))``, ``t = 0`` at the
  keyphasor pulse; ``displacement_m`` is what each sensor sees along its own mounting direction
  (``P = X_x exp(-i phi)``, circular forward whirl); reported phase is the lag of the sensor's own
  quantity behind the keyphasor, ``(-arg Q) mod 360`` (``model.phase``, interfaces.md "Phase");
- speeds are in rpm at this interface;
- responses are per unit of the rotor file's reference unbalance set (scale 1.0 = the reference
  ``[[unbalance]]`` entries as given). Response is linear in unbalance, so a monitor scales it.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .errors import ResponseMapError
from .phase import phase_lag_deg, quantity_factor
from .units import rpm_to_rad_s

FORMAT_VERSION = 1
#: An ``.npz`` is a zip archive; anything else is refused before numpy sees it.
_ZIP_MAGIC = b"PK\x03\x04"

_ARRAY_FIELDS = (
    "speed_rpm",
    "displacement_m",
    "critical_speeds_rpm",
    "amplification_factors",
    "half_power_speeds_rpm",
    "sensor_positions_m",
)

_PLANE_FIELDS = ("plane_positions_m", "plane_radii_m", "plane_masses_kg")


@dataclass(frozen=True, eq=False)
class ResponseMap:
    """Per-sensor complex unbalance response over a speed grid, with the rotor's critical speeds.

    Attributes
    ----------
    asset : rotor name (``[rotor] name``), used in key expressions.
    speed_rpm : (n_speeds,) ascending speed grid [rpm].
    sensor_names, sensor_quantities : per sensor; quantity is what the sensor measures.
    sensor_positions_m : (n_sensors,) axial position [m].
    displacement_m : (n_sensors, n_speeds) complex 0-peak displacement phasor [m] for the reference
        unbalance, along each sensor's mounting direction (``model.phase``).
    reference_unbalance_kg_m : sum of the reference unbalance magnitudes [kg m].
    rotor_mass_kg : total rotor mass (shaft + disks) [kg], for balance-grade scaling.
    working_speed_rpm : rated speed [rpm].
    critical_speeds_rpm : (k,) undamped lateral critical speeds in the map's range [rpm].
    amplification_factors : (k,) API 684 half-power amplification factor of each resonance peak
        (NaN where the peak's half-power points are not both inside the grid).
    half_power_speeds_rpm : (k, 2) the half-power speeds N1, N2 [rpm] (NaN where not found).
    plane_names, plane_positions_m, plane_radii_m : the balancing planes (name, axial position [m],
        correction radius [m]); plane_masses_kg : the rotor mass each carries for its ISO 21940-11
        permissible unbalance (``model.response.plane_mass_shares_kg``) [kg].
    influence : (n_sensors, n_planes, n_speeds) complex influence coefficients: each sensor's reading
        in its own quantity (m, m/s or m/s^2, 0-peak, on its mounting angle) per 1 kg m at 0 deg on
        each plane (``model.influence``). Maps written before the planes existed have none (0 planes).
    sensor_angles_deg : (n_sensors,) each sensor's mounting angle [deg] (``[[sensor]] angle_deg``, from
        the keyphasor probe in the direction of rotation): the direction ``displacement_m`` is along.
        Saved (and hashed) only where one is not 0, so maps of 0 deg sensors keep their hash.
    """

    asset: str
    speed_rpm: np.ndarray
    sensor_names: tuple[str, ...]
    sensor_quantities: tuple[str, ...]
    sensor_positions_m: np.ndarray
    displacement_m: np.ndarray
    reference_unbalance_kg_m: float
    rotor_mass_kg: float
    working_speed_rpm: float
    critical_speeds_rpm: np.ndarray
    amplification_factors: np.ndarray
    half_power_speeds_rpm: np.ndarray
    content_hash: str = field(default="")
    plane_names: tuple[str, ...] = ()
    plane_positions_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plane_radii_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plane_masses_kg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    influence: np.ndarray | None = None
    sensor_angles_deg: tuple[float, ...] = ()

    def __post_init__(self):
        n_sensors = len(self.sensor_names)
        speed = np.asarray(self.speed_rpm, dtype=float)
        disp = np.asarray(self.displacement_m, dtype=complex)
        if speed.ndim != 1 or speed.size < 2 or np.any(np.diff(speed) <= 0):
            raise ResponseMapError("response map: speed_rpm must be a 1-D ascending grid of >= 2 speeds")
        if disp.shape != (n_sensors, speed.size):
            raise ResponseMapError(
                f"response map: displacement_m has shape {disp.shape}, expected {(n_sensors, speed.size)}"
            )
        if len(self.sensor_quantities) != n_sensors:
            raise ResponseMapError("response map: one quantity per sensor is required")
        angles = tuple(float(a) for a in self.sensor_angles_deg) or (0.0,) * n_sensors
        if len(angles) != n_sensors:
            raise ResponseMapError(f"response map: {len(angles)} sensor angles for {n_sensors} sensors")
        object.__setattr__(self, "sensor_angles_deg", angles)
        object.__setattr__(self, "speed_rpm", speed)
        object.__setattr__(self, "displacement_m", disp)
        object.__setattr__(self, "sensor_positions_m", np.asarray(self.sensor_positions_m, dtype=float))
        object.__setattr__(self, "critical_speeds_rpm", np.asarray(self.critical_speeds_rpm, dtype=float))
        object.__setattr__(self, "amplification_factors", np.asarray(self.amplification_factors, dtype=float))
        object.__setattr__(
            self, "half_power_speeds_rpm", np.asarray(self.half_power_speeds_rpm, dtype=float).reshape(-1, 2)
        )
        n_planes = len(self.plane_names)
        influence = (np.zeros((n_sensors, 0, speed.size), dtype=complex) if self.influence is None
                     else np.asarray(self.influence, dtype=complex))
        if influence.shape != (n_sensors, n_planes, speed.size):
            raise ResponseMapError(f"response map: influence has shape {influence.shape}, expected "
                                   f"{(n_sensors, n_planes, speed.size)}")
        object.__setattr__(self, "influence", influence)
        object.__setattr__(self, "plane_names", tuple(self.plane_names))
        for name in _PLANE_FIELDS:
            value = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if value.size != n_planes:
                raise ResponseMapError(f"response map: {name} has {value.size} values for {n_planes} planes")
            object.__setattr__(self, name, value)
        computed = self._compute_hash()
        if self.content_hash and self.content_hash != computed:
            raise ResponseMapError(
                f"response map: content hash {self.content_hash!r} does not match the content ({computed!r})"
            )
        object.__setattr__(self, "content_hash", computed)

    # -- derived quantities -------------------------------------------------------------------
    def sensor_index(self, sensor: str) -> int:
        try:
            return self.sensor_names.index(sensor)
        except ValueError:
            raise KeyError(f"response map of {self.asset!r} has no sensor {sensor!r}") from None

    # cached: the map is immutable, and a monitor asks for these per sample
    @cached_property
    def acceleration_m_s2(self) -> np.ndarray:
        """(n_sensors, n_speeds) complex 0-peak acceleration phasor [m/s^2]: ``-W^2 X``."""
        return -(rpm_to_rad_s(self.speed_rpm) ** 2) * self.displacement_m

    @cached_property
    def acceleration_amplitude_m_s2(self) -> np.ndarray:
        """(n_sensors, n_speeds) 0-peak acceleration amplitude [m/s^2]: ``W^2 |X|``."""
        return np.abs(self.acceleration_m_s2)

    @cached_property
    def velocity_m_s(self) -> np.ndarray:
        """(n_sensors, n_speeds) complex 0-peak velocity phasor [m/s]: ``i W X``."""
        return 1j * rpm_to_rad_s(self.speed_rpm) * self.displacement_m

    def sensor_phasor(self, sensor: str) -> np.ndarray:
        """(n_speeds,) complex 0-peak phasor of what ``sensor`` measures: displacement [m], velocity
        [m/s] or acceleration [m/s^2], per its quantity."""
        i = self.sensor_index(sensor)
        return self.displacement_m[i] * quantity_factor(self.sensor_quantities[i], rpm_to_rad_s(self.speed_rpm))

    def plane_index(self, plane: str) -> int:
        try:
            return self.plane_names.index(plane)
        except ValueError:
            raise KeyError(f"response map of {self.asset!r} has no balancing plane {plane!r}") from None

    def sensor_phase_lag_deg(self, sensor: str) -> np.ndarray:
        """(n_speeds,) phase lag [deg, 0..360) of what ``sensor`` measures behind the keyphasor
        (interfaces.md "Phase"; accelerometer = displacement lag + 180, velocity = - 90)."""
        return phase_lag_deg(self.sensor_phasor(sensor))

    def predict_acceleration_m_s2(self, sensor: str, speed_rpm, scale: float = 1.0):
        """Predicted 0-peak 1X acceleration amplitude [m/s^2] at ``speed_rpm`` (linear interpolation
        of the amplitude on the map grid; NaN outside the grid), for ``scale`` x the reference unbalance."""
        amp = self.acceleration_amplitude_m_s2[self.sensor_index(sensor)]
        out = np.interp(speed_rpm, self.speed_rpm, amp, left=np.nan, right=np.nan) * abs(scale)
        return float(out) if np.ndim(out) == 0 else out

    # -- persistence ----------------------------------------------------------------------------
    def _metadata(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "asset": self.asset,
            "sensor_names": list(self.sensor_names),
            "sensor_quantities": list(self.sensor_quantities),
            "reference_unbalance_kg_m": float(self.reference_unbalance_kg_m),
            "rotor_mass_kg": float(self.rotor_mass_kg),
            "working_speed_rpm": float(self.working_speed_rpm),
            "amplitude_convention": "0-peak",
        } | ({"sensor_angles_deg": list(self.sensor_angles_deg)} if any(self.sensor_angles_deg) else {})

    def _array_fields(self) -> tuple[str, ...]:
        # a map without planes hashes and saves as before they existed, so old files keep their hash
        return _ARRAY_FIELDS + (_PLANE_FIELDS + ("influence",) if self.plane_names else ())

    def _compute_hash(self) -> str:
        meta = self._metadata()
        if self.plane_names:
            meta["plane_names"] = list(self.plane_names)
        h = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
        for name in self._array_fields():
            arr = np.ascontiguousarray(getattr(self, name))
            h.update(name.encode())
            h.update(str(arr.shape).encode())
            h.update(arr.tobytes())
        return h.hexdigest()[:16]

    def to_bytes(self) -> bytes:
        """The map as one ``.npz`` byte string (no pickles), as saved and as served over Zenoh."""
        buf = io.BytesIO()
        meta = dict(self._metadata(), content_hash=self.content_hash, plane_names=list(self.plane_names))
        np.savez_compressed(buf, metadata=np.array(json.dumps(meta)), **{n: getattr(self, n) for n in self._array_fields()})
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes, source: str = "<bytes>") -> "ResponseMap":
        not_a_map = f"{source} is not a response map (.npz written by blower-model map)"
        if not data.startswith(_ZIP_MAGIC):
            # anything else reaches numpy's pickle branch, whose allow_pickle text says nothing useful
            raise ResponseMapError(f"{not_a_map}: it is not an .npz (zip) file")
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                meta = json.loads(str(npz["metadata"]))
                arrays = {n: npz[n] for n in _ARRAY_FIELDS}
                if meta.get("plane_names"):
                    arrays |= {n: npz[n] for n in _PLANE_FIELDS + ("influence",)}
        except KeyError as exc:
            raise ResponseMapError(f"{not_a_map}: it lacks the map's arrays (metadata, {', '.join(_ARRAY_FIELDS[:2])}, "
                                   f"...)") from exc
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise ResponseMapError(f"{not_a_map}: unreadable .npz ({type(exc).__name__})") from exc
        if meta.get("format_version") != FORMAT_VERSION:
            raise ResponseMapError(f"{source}: format_version {meta.get('format_version')!r} is not {FORMAT_VERSION}")
        try:
            return cls(
                asset=meta["asset"],
                sensor_names=tuple(meta["sensor_names"]),
                sensor_quantities=tuple(meta["sensor_quantities"]),
                reference_unbalance_kg_m=meta["reference_unbalance_kg_m"],
                rotor_mass_kg=meta["rotor_mass_kg"],
                working_speed_rpm=meta["working_speed_rpm"],
                content_hash=meta["content_hash"],
                plane_names=tuple(meta.get("plane_names", ())),
                sensor_angles_deg=tuple(meta.get("sensor_angles_deg", ())),
                **arrays,
            )
        except KeyError as exc:
            raise ResponseMapError(f"{source}: missing field {exc}") from exc
        except ResponseMapError as exc:
            raise ResponseMapError(f"{source}: {exc}") from exc

    def save(self, path) -> Path:
        path = Path(path)
        path.write_bytes(self.to_bytes())
        return path

    @classmethod
    def load(cls, path) -> "ResponseMap":
        path = Path(path)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ResponseMapError(f"{path}: cannot read response map ({exc})") from exc
        return cls.from_bytes(data, source=str(path))
