"""The compiled kernel's interface: named fields of its parameter, environment and state vectors.

The kernel (:mod:`chute_env.dynamics`) reads plain float arrays, because compiled code wants them. Their layout is
declared once here, as a tuple of named fields with sizes and units; the offsets the kernel uses are derived from
it, and every other module reads and writes the vectors through a named view (:class:`SystemVector`,
:class:`EnvVector`, :class:`StateVector`) -- never by index. A new body (a cluster canopy) or phase (inflation)
declares its own field tuple and view here in the same way. Adding a parameter is one line in
:data:`SYSTEM_FIELDS` (plus the kernel code that uses it, and its value in :func:`chute_env.dynamics.pack_system`).
Adding a state is one line in :data:`STATE_FIELDS`, its derivative in the kernel and a knob that switches it on;
it stays at rest (zero) otherwise, so a rigid system's first :data:`RIGID_NX` states are the model as before. The
container swing (:class:`chute_env.effects.PayloadSwing`) is the first such state.

A view works on one drop's vector ``(NP,)`` or a batch ``(N, NP)``: ``SystemVector(sim.SP).k_cd0`` is the (N,)
column, ``SystemVector(sim.SP[i]).k_cd0 *= 1.1`` changes drop i; a field of size 4 is a writable view.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

# (name, size, unit and meaning). The order is the vector's layout.
SYSTEM_FIELDS: tuple[tuple[str, int, str], ...] = (
    ("mass_kg", 1, "kg, whole system (Table A3)"),
    ("first_moment_kg_m", 1, "kg m, K = sum m_i z_i about O (Eq. 10)"),
    ("i_xx", 1, "kg m^2 about O"),
    ("i_yy", 1, "kg m^2 about O"),
    ("i_zz", 1, "kg m^2 about O"),
    ("alpha11", 1, "kg per kg/m^3 of density (Eq. 15)"),
    ("alpha33", 1, "kg per kg/m^3"),
    ("alpha44", 1, "kg m^2 per kg/m^3"),
    ("alpha15", 1, "kg m per kg/m^3"),
    ("alpha66", 1, "kg m^2 per kg/m^3"),
    ("s0_m2", 1, "reference area S0 (m^2)"),
    ("r0_m", 1, "uninflated canopy radius R0 (m)"),
    ("z_cp_m", 1, "centre of pressure below O (m)"),
    ("z_bottom_m", 1, "container bottom below O (m)"),
    ("cd0_bar", 1, "C-bar_D,alpha=0 of Eq. 25 (-)"),
    ("cd_alpha_drop", 1, "C_D*(90 deg) = (1 - drop) C_D*(0) (-)"),
    ("cm_slope_per_rad", 1, "dC_m*/dalpha at 0 (1/rad)"),
    ("k_cd0", 1, "Eq. 25 factor (-)"),
    ("k_cda", 1, "Eq. 25 factor (-)"),
    ("k_cm", 1, "Eq. 26 factor (-)"),
    ("drive_ratio", 1, "riser drive kappa of Eq. 24 (-)"),
    ("yaw_moment_peak", 1, "peak of C_n^l(l) of Eq. 23 (-)"),
    ("yaw_damping_time_s", 1, "T_r of Eq. 23 (s)"),
    ("riser_azimuth_rad", 1, "body azimuth of riser 1 (rad)"),
    ("transition_time_s", 1, "PMA full vent/fill time tau (s)"),
    ("gravity_mps2", 1, "g (m/s^2), 0 to switch gravity off"),
    ("aerodynamics_on", 1, "1 with aerodynamic forces, 0 without"),
    ("air_acceleration_on", 1, "1 with the forces of the air's own acceleration, 0 without"),
    ("included_volume_m3", 1, "air volume the canopy encloses, the hemispheroid of Eq. 14 (m^3)"),
    # Effect knobs (chute_env.effects); their neutral values leave the paper's model unchanged.
    ("tau_factor", 4, "transition-time factor of riser k (1)"),
    ("drive_factor", 4, "drive factor of riser k (1)"),
    ("cn0", 1, "constant yaw-moment coefficient added to Eq. 23 (0)"),
    ("cd_vented1", 1, "relative drag change with one riser vented (0)"),
    ("cd_vented2", 1, "relative drag change with two risers vented (0)"),
    ("breathing_amplitude", 1, "drag-area oscillation amplitude (0)"),
    ("breathing_frequency_hz", 1, "drag-area oscillation frequency (Hz)"),
    ("breathing_phase_rad", 1, "drag-area oscillation phase (rad)"),
    ("cn_alpha_per_rad", 1, "Orion-style normal-force slope C_Na of Eq. 6 (0 = off, 1/rad)"),
    ("trim_rad", 1, "Orion-style trim angle a0 (rad)"),
    # The container as a body of its own (effect payload_swing): its share of the totals above, and its hinge.
    ("payload_mass_kg", 1, "container mass, part of mass_kg (Table A2)"),
    ("payload_z_m", 1, "container centroid below O with the swing at rest (m, Table 1)"),
    ("payload_inertia_kg_m2", 1, "container inertia about its centroid, a solid cube's a^2 m / 6 (kg m^2)"),
    ("swing_on", 1, "1 with the container swinging about its hinge (the swing states), 0 rigid (0)"),
    ("hinge_z_m", 1, "swing hinge below O (m)"),
    ("swing_stiffness_nm_per_rad", 1, "restoring moment of the hinge per radian (N m/rad)"),
    ("swing_damping_nms_per_rad", 1, "damping moment of the hinge per rad/s (N m s/rad)"),
)

ENV_FIELDS: tuple[tuple[str, int, str], ...] = (
    ("z_ground_msl", 1, "drop-zone ground above MSL (m)"),
    ("temperature_offset_k", 1, "ISA + dT (K)"),
    ("atmosphere", 1, "atmosphere model code (chute_env.atmosphere.ATMOSPHERE_MODELS)"),
    ("turbulence_severity", 1, "Dryden severity code, -1 for none (chute_env.turbulence.SEVERITY)"),
    ("wind_z0_m", 1, "altitude of the first wind-table node (m MSL)"),
    ("wind_dz_m", 1, "wind-table spacing (m)"),
    ("turbulence_scale", 1, "factor on the Dryden sigmas (-)"),
    ("turbulence_model", 1, "0 aircraft, 1 path (chute_env.turbulence.TURBULENCE_MODELS)"),
)


STATE_FIELDS: tuple[tuple[str, int, str], ...] = (
    ("p_u", 3, "position of the body origin O (m, ENU {u}: x east, y north, z MSL)"),
    ("q_nb", 4, "attitude quaternion of {b} in NED (w, x, y, z)"),
    ("v_b", 3, "velocity of O in {b} (m/s)"),
    ("omega_b", 3, "angular velocity in {b} (rad/s)"),
    # Effect states: at rest (zero) unless an effect switches their dynamics on.
    ("swing", 4, "container swing about its hinge: angles about x_b then the swung y_b (rad), their rates (rad/s)"),
)
RIGID_NX = 13  # p_u, q_nb, v_b, omega_b: the one-body state a rigid system needs


def offsets(fields: tuple[tuple[str, int, str], ...]) -> dict[str, slice]:
    out, k = {}, 0
    for name, size, _ in fields:
        out[name] = slice(k, k + size)
        k += size
    return out


SYSTEM_SLICES = offsets(SYSTEM_FIELDS)
ENV_SLICES = offsets(ENV_FIELDS)
STATE_SLICES = offsets(STATE_FIELDS)
NP = sum(size for _, size, _ in SYSTEM_FIELDS)
NE = sum(size for _, size, _ in ENV_FIELDS)
NX = sum(size for _, size, _ in STATE_FIELDS)


class PackedView:
    """Named read/write access to a packed vector (or a batch of them, fields along the last axis)."""

    __slots__ = ("array",)
    SLICES: ClassVar[dict[str, slice]] = {}
    SIZE: ClassVar[int] = 0

    def __init__(self, array: np.ndarray) -> None:
        if not isinstance(array, np.ndarray):
            array = np.asarray(array)
        if array.shape[-1:] != (self.SIZE,):
            raise ValueError(f"{type(self).__name__}: array of shape {array.shape}, expected (..., {self.SIZE})")
        object.__setattr__(self, "array", array)

    def _slice(self, name: str) -> slice:
        try:
            return self.SLICES[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}; fields: {list(self.SLICES)}") from None

    def __getattr__(self, name: str):
        sl = self._slice(name)
        v = self.array[..., sl]
        return v[..., 0] if sl.stop - sl.start == 1 else v

    def __setattr__(self, name: str, value) -> None:
        sl = self._slice(name)
        if sl.stop - sl.start == 1:
            self.array[..., sl.start] = value
        else:
            self.array[..., sl] = value

    def __getitem__(self, key):  # positional access, for effect modules written against the raw vector
        return self.array[key]

    def __setitem__(self, key, value) -> None:
        self.array[key] = value

    def as_dict(self) -> dict[str, float | list[float]]:
        """One drop's fields by name (floats; size-4 fields as lists)."""
        return {k: (float(self.array[s.start]) if s.stop - s.start == 1 else self.array[s].tolist())
                for k, s in self.SLICES.items()}


class SystemVector(PackedView):
    """The kernel's system parameters by name (:data:`SYSTEM_FIELDS`)."""

    __slots__ = ()
    SLICES = SYSTEM_SLICES
    SIZE = NP


class EnvVector(PackedView):
    """The kernel's per-drop environment by name (:data:`ENV_FIELDS`)."""

    __slots__ = ()
    SLICES = ENV_SLICES
    SIZE = NE


class StateVector(PackedView):
    """The kernel's state by name (:data:`STATE_FIELDS`): ``StateVector(sim.X).q_nb`` is (N, 4)."""

    __slots__ = ()
    SLICES = STATE_SLICES
    SIZE = NX
