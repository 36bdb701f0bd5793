"""Trim, linearization and modes of a system, from the compiled kernel itself.

:func:`find_trim` solves for steady flight in calm air: a vertical descent, or, for a canopy unstable at
alpha = 0 (an Orion-style C_N(alpha) with a trim angle), the steady glide at its trim angle. :func:`linearize`
differentiates the same state derivative the simulator integrates (:func:`chute_env.dynamics.derivative`) by
central differences, in the perturbation coordinates dx = [dv_b (3), domega_b (3), dphi (3)] with the attitude
q = q_trim (x) [1, dphi / 2]; the position is left out (it does not feed back in calm air but through the
density, a mode of hours). :func:`modes` lists the eigenvalues with their frequency, damping and a name read
from the eigenvector (pendulum in the pitch or roll plane, heave, yaw, heading; where the container swings,
effect ``payload_swing``, its swing angles and rates are four more coordinates and its rocking mode is named).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, root

from chute_env import dynamics as dyn
from chute_env.frames import euler_to_quat
from chute_env.kernel import EnvVector, SystemVector
from chute_env.params import SystemParams
from chute_env.simulator import DropSetup, pack_environment
from chute_env.wind import WindProfile

COORDS = ("u", "v", "w", "p", "q", "r", "roll", "pitch", "yaw")  # perturbation coordinates, {b} and body angles
# and, where the container swings (effect payload_swing), its swing angles about x_b, y_b and their rates
SWING_COORDS = ("swing_x", "swing_y", "swing_x_rate", "swing_y_rate")
_SW = dyn.X_SWING


class TrimError(ValueError):
    """No steady flight found for the system (the message names what was tried)."""


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


@dataclass(frozen=True)
class Trim:
    """Steady flight: the state x (NX,), the air-relative speed (m/s), the total angle of attack (rad) and the
    kernel inputs it was found with."""

    x: np.ndarray
    speed_mps: float
    alpha_rad: float
    sp: np.ndarray
    env: np.ndarray
    wtab: np.ndarray


def kernel_inputs(system: SystemParams, altitude_msl: float, *, temperature_offset_k: float = 0.0,
                  atmosphere: str = "isa", effects: tuple = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's system vector (with ``effects``, ((Effect, values), ...), applied as a drop applies them),
    environment vector and calm wind table for ``system`` at ``altitude_msl``."""
    setup = DropSetup(system=system, wind=WindProfile.uniform(0.0, 0.0),
                      release_u=np.array([0.0, 0.0, altitude_msl]), z_ground_msl=max(-1000.0, altitude_msl - 5000.0),
                      temperature_offset_k=temperature_offset_k, atmosphere=atmosphere)
    env, wtab = pack_environment(setup)
    sp = dyn.pack_system(system)
    for effect, values in effects:
        effect.modify_params(SystemVector(sp), values)
    return sp, env, wtab


def _state(u: float, w: float, pitch: float, altitude: float) -> np.ndarray:
    x = np.zeros(dyn.NX)
    x[2] = altitude
    x[3:7] = euler_to_quat(0.0, pitch, 0.0)
    x[7], x[9] = u, w
    return x


def find_trim(system: SystemParams, altitude_msl: float = 1000.0, *, temperature_offset_k: float = 0.0,
              atmosphere: str = "isa", effects: tuple = (), glide: bool | None = None) -> Trim:
    """Steady flight at ``altitude_msl`` in calm air: the steady glide near the trim angle of an Orion-style
    normal force (cn_alpha_per_rad != 0; solved for u, w and the pitch, the x_b-z_b plane as the glide plane) where
    one exists, else the vertical descent. ``glide`` True: the glide or an error; False: the vertical descent
    (which is a trim of every axisymmetric system, stable or not)."""
    sp, env, wtab = kernel_inputs(system, altitude_msl, temperature_offset_k=temperature_offset_k,
                                  atmosphere=atmosphere, effects=effects)
    view = SystemVector(sp)
    glide_asked = bool(glide)
    glide = float(view.cn_alpha_per_rad) != 0.0 if glide is None else glide

    def wdot(w: float) -> float:
        return dyn.derivative(_state(0.0, w, 0.0, altitude_msl), sp, env, wtab)[9]

    try:
        w0 = brentq(wdot, 0.5, 200.0, xtol=1e-12)
    except ValueError:
        raise TrimError(f"no steady vertical descent between 0.5 and 200 m/s at {altitude_msl:.0f} m MSL") from None
    x = _state(0.0, w0, 0.0, altitude_msl)
    if glide:
        a0 = float(view.trim_rad)

        def res(z: np.ndarray) -> np.ndarray:
            d = dyn.derivative(_state(z[0], z[1], z[2], altitude_msl), sp, env, wtab)
            return np.array([d[7], d[9], d[11]])

        best = None
        for frac in (1.0, 0.5, 1.5):  # from the trim angle in: the body tilted back, the air meeting it at a
            for sign in (1.0, -1.0):
                z0 = [sign * w0 * math.sin(frac * a0), w0 * math.cos(frac * a0), -sign * frac * a0]
                sol = root(res, z0, method="lm", tol=1e-14)
                alpha = math.atan2(abs(sol.x[0]), sol.x[1])
                if np.max(np.abs(res(sol.x))) < 1e-9 and alpha > 1e-4 and (best is None or alpha > best[0]):
                    best = (alpha, sol.x)
        if best is not None:
            x = _state(best[1][0], best[1][1], best[1][2], altitude_msl)
        elif glide_asked:
            raise TrimError(f"no steady glide near the trim angle {math.degrees(a0):.1f} deg: the restoring moment "
                            "keeps the vertical descent the only trim")
    d = dyn.derivative(x, sp, env, wtab)
    resid = np.concatenate([d[7:13], d[_SW + 2:_SW + 4]])  # a swinging container must hang still too
    if np.max(np.abs(resid)) > 1e-7:
        raise TrimError(f"trim residual {np.max(np.abs(resid)):.2e} (m/s^2, rad/s^2): no steady flight found")
    speed = float(np.linalg.norm(x[7:10]))
    return Trim(x, speed, math.acos(min(1.0, x[9] / speed)), sp, env, wtab)


def coordinates(trim: Trim) -> tuple[str, ...]:
    """The perturbation coordinates of a trim: :data:`COORDS`, and :data:`SWING_COORDS` where the container swings."""
    return COORDS + SWING_COORDS if SystemVector(trim.sp).swing_on != 0.0 else COORDS


def _perturbed(x0: np.ndarray, d: np.ndarray) -> np.ndarray:
    x = x0.copy()
    x[7:13] += d[:6]
    dq = np.concatenate([[1.0], 0.5 * d[6:9]])
    q = _quat_mul(x0[3:7], dq)
    x[3:7] = q / np.linalg.norm(q)
    x[_SW:_SW + len(d) - 9] += d[9:]
    return x


def _rates(x0: np.ndarray, d: np.ndarray, sp, env, wtab) -> np.ndarray:
    x = _perturbed(x0, d)
    xd = dyn.derivative(x, sp, env, wtab)
    q = x[3:7]
    q_conj = np.array([q[0], -q[1], -q[2], -q[3]])
    dphi = 2.0 * _quat_mul(q_conj, xd[3:7])[1:]  # body angular rate from q_dot: equals omega for the kernel
    return np.concatenate([xd[7:13], dphi, xd[_SW:_SW + len(d) - 9]])


def linearize(trim: Trim, *, steps=(1e-5, 1e-6, 1e-6)) -> np.ndarray:
    """The Jacobian A of d(dx)/dt = A dx at the trim, 9 x 9 (13 x 13 with the swing: :func:`coordinates`), by
    central differences of the compiled derivative; steps in m/s, rad/s and rad (the swing's in rad and rad/s)."""
    n = len(coordinates(trim))
    jac = np.empty((n, n))
    h = np.concatenate([np.repeat(np.asarray(steps, dtype=float), 3), [steps[2]] * 2, [steps[1]] * 2])[:n]
    for k in range(n):
        e = np.zeros(n)
        e[k] = h[k]
        jac[:, k] = (_rates(trim.x, e, trim.sp, trim.env, trim.wtab)
                     - _rates(trim.x, -e, trim.sp, trim.env, trim.wtab)) / (2.0 * h[k])
    # the attitude rows are the kinematics: dphi_dot = domega exactly at a trim without rotation
    return jac


@dataclass(frozen=True)
class Mode:
    """One mode: eigenvalue (1/s), frequency (Hz, 0 for a real root), period (s, None for a real root), damping
    ratio, time to half (or to double, negative) amplitude (s, None for a neutral root), and the shape: each
    coordinate's share of the eigenvector (velocities over the trim speed, rates times the canopy radius over it,
    angles in rad), largest first."""

    name: str
    eigenvalue: complex
    frequency_hz: float
    period_s: float | None
    damping_ratio: float
    time_to_half_s: float | None
    shape: dict[str, float]

    def as_dict(self) -> dict:
        return {"name": self.name, "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
                "frequency_hz": self.frequency_hz, "period_s": self.period_s, "damping_ratio": self.damping_ratio,
                "time_to_half_s": self.time_to_half_s, "shape": self.shape}


def _name(lam: complex, share: dict[str, float]) -> str:
    swing = {k: share[k] for k in ("u", "v", "p", "q", "roll", "pitch")}
    container = {k: share.get(k, 0.0) for k in SWING_COORDS}
    groups = {"swing": sum(swing.values()), "heave": share["w"], "yaw": share["r"] + share["yaw"],
              "container": sum(container.values())}
    top = max(groups, key=groups.get)
    if top == "container":  # the container rocking against the canopy: about y_b is in the pitch plane
        plane = "pitch" if container["swing_y"] + container["swing_y_rate"] >= container["swing_x"] + container[
            "swing_x_rate"] else "roll"
        return f"container swing ({plane} plane)"
    if top == "heave":
        return "heave"
    if top == "yaw":
        return "heading (neutral)" if abs(lam) < 1e-6 else "yaw"
    plane = "pitch" if swing["u"] + swing["q"] + swing["pitch"] >= swing["v"] + swing["p"] + swing["roll"] else "roll"
    return f"pendulum ({plane} plane)" if abs(lam.imag) > 1e-9 else f"swing subsidence ({plane} plane)"


def modes_of(jac: np.ndarray, trim: Trim, radius_m: float) -> list[Mode]:
    """The modes of a Jacobian (one per complex pair, the one with positive frequency), slowest first."""
    lam, vec = np.linalg.eig(jac)
    names = coordinates(trim)
    scale = np.array(([1.0 / trim.speed_mps] * 3 + [radius_m / trim.speed_mps] * 3 + [1.0] * 3
                      + [1.0] * 2 + [radius_m / trim.speed_mps] * 2)[:len(names)])
    out = []
    for k in np.argsort(np.abs(lam)):
        lk = complex(lam[k])
        if lk.imag < -1e-9:
            continue
        mag = np.abs(vec[:, k] * scale)
        share = dict(zip(names, (mag / mag.sum()).tolist(), strict=True))
        wn = abs(lk)
        zeta = -lk.real / wn if wn > 1e-9 else 0.0
        f = lk.imag / (2 * math.pi)
        half = math.log(2.0) / -lk.real if abs(lk.real) > 1e-9 else None
        shape = dict(sorted(((c, round(v, 4)) for c, v in share.items() if v >= 0.01), key=lambda kv: -kv[1]))
        out.append(Mode(_name(lk, share), lk, f, 1.0 / f if f > 1e-9 else None, zeta, half, shape))
    return out


def system_modes(system: SystemParams, altitude_msl: float = 1000.0, **kw) -> tuple[Trim, list[Mode]]:
    """Trim, linearize and list the modes of ``system`` at ``altitude_msl``."""
    from chute_env.mass_properties import compute_mass_properties

    trim = find_trim(system, altitude_msl, **kw)
    return trim, modes_of(linearize(trim), trim, compute_mass_properties(system).inflated_radius_m)


def lester_check(system: SystemParams, trim: Trim) -> dict:
    """Lester's (1962) planar stability test of the system in its vertical descent: his assumptions (the load a
    point at the payload, the canopy's mass neglected, no rate derivatives), the cubic's coefficients (Eqs. 43-46),
    Eq. 47 and the roots (1/s)."""
    from chute_env.aerodynamics import cd_identified
    from chute_env.atmosphere import air_density
    from chute_env.mass_properties import compute_mass_properties
    from chute_env.stability import lester_cubic, lester_parameters, lester_roots, routh_hurwitz

    v = SystemVector(trim.sp)
    cd = cd_identified(0.0, float(v.cd0_bar), float(v.cd_alpha_drop), float(v.k_cd0), float(v.k_cda))
    env = EnvVector(trim.env)
    rho = air_density(trim.x[2], float(env.temperature_offset_k), int(env.atmosphere))
    p = lester_parameters(trim.sp, rho, trim.speed_mps, cd,
                          load_distance_m=compute_mass_properties(system).components[3].z_m)
    alpha, roots = lester_cubic(p), lester_roots(p)
    return {"alpha": alpha.tolist(), "stable": routh_hurwitz(alpha),
            "roots_per_s": [[float(r.real), float(r.imag)] for r in roots],
            "pendulum_frequency_hz": float(np.max(np.abs(roots.imag)) / (2 * math.pi)),
            "assumptions": "Lester Eqs. 42-47: planar, load a point mass at the payload, canopy mass neglected, "
                           "no rate derivatives, the kernel's apparent masses and restoring moment"}


def modes_report(system: SystemParams, altitude_msl: float, *, name: str = "g12", effects: tuple = ()) -> dict:
    """The JSON of ``chute modes``: the trim, the modes (:meth:`Mode.as_dict`) and, for a vertical descent,
    Lester's stability test (:func:`lester_check`)."""
    trim, ms = system_modes(system, altitude_msl, effects=effects)
    v = trim.x[7:10]
    glide = trim.alpha_rad > 1e-4
    return {"system": name, "altitude_m": altitude_msl,
            "trim": {"speed_mps": trim.speed_mps, "alpha_deg": math.degrees(trim.alpha_rad),
                     "glide": glide, "velocity_b_mps": v.tolist()},
            "modes": [m.as_dict() for m in ms],
            "lester": None if glide else lester_check(system, trim)}


def plot_modes_vs_altitude(system: SystemParams, path, *, altitudes=None, effects: tuple = ()) -> None:
    """Frequency and damping ratio of every oscillatory mode against altitude (a PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    altitudes = np.linspace(0.0, 6000.0, 13) if altitudes is None else np.asarray(altitudes, dtype=float)
    rows = {}
    for h in altitudes:
        for m in system_modes(system, float(h), effects=effects)[1]:
            if m.frequency_hz > 0:
                rows.setdefault(m.name, []).append((h, m.frequency_hz, m.damping_ratio))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for name, r in rows.items():
        r = np.array(r)
        a1.plot(r[:, 0], r[:, 1], "o-", label=name)
        a2.plot(r[:, 0], r[:, 2], "o-", label=name)
    a1.set(xlabel="altitude (m MSL)", ylabel="frequency (Hz)", title="modes against altitude")
    a2.set(xlabel="altitude (m MSL)", ylabel="damping ratio (-)")
    a1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
