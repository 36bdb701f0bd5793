"""Effects: physics the base model lacks, as plug-ins with one interface, off unless asked for.

An effect has a registered ``name``, a ``description``, named parameters with defaults, bounds and units, and
``null``: the values of some of them at which it does nothing (identification claims it only where a fitted interval
excludes one of them, :mod:`chute_env.sysid.pipeline`; empty: no such test), and optionally a ``signature``: the
residual channels in which it shows apart from the base factors it trades with (identification measures the
effect's own held-out gain there, :func:`chute_env.sysid.pipeline.direct_channels`, and tells it from no effect
there, :func:`chute_env.sysid.pipeline.signature_test`; empty: every channel). It
changes a drop through three hooks: :meth:`Effect.modify_setup` (the drop's environment: air, winds),
:meth:`Effect.modify_params` (the compiled model's parameters by name, a :class:`chute_env.kernel.SystemVector`
holding the effect knobs of :data:`chute_env.kernel.SYSTEM_FIELDS`) and :meth:`Effect.modify_sensors` (what
``synth-drop`` measures: the sensors' rates, noise, biases, clock offsets, latency and scale, a
:class:`chute_env.synth.SensorConfig`; the log's meta.json keeps the declared data sheet, truth.json the sensors
as flown). ``synth-drop --effect NAME:param=value,...`` uses the same names. An effect adds states by switching on
states the kernel declares by name (:data:`chute_env.kernel.STATE_FIELDS`, at rest unless switched on): the
container swing of :class:`PayloadSwing` sets ``swing_on`` and its hinge's knobs, and the kernel then integrates
the two-body equations (:func:`chute_env.dynamics.swing_solve`).

Add your own without editing the package: subclass :class:`Effect`, decorate it with :func:`register_effect` in
your module, and pass the module's import path or file (``--effect-module mypkg.myeffects`` or
``--effect-module examples/user_effects.py``; :func:`load_effect_module`).
An effect may only combine the knobs and setup fields below; new physics in the compiled kernel needs a knob.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chute_env.kernel import SystemVector


@dataclass(frozen=True)
class Param:
    """An effect parameter: default, closed bounds, unit. ``period``: an angle-like parameter whose values a period
    apart are the same effect (a phase: 2 pi); identification fits it across its bounds' seam and states its
    interval as an arc that may cross it (:mod:`chute_env.sysid.fit`)."""

    default: float
    bounds: tuple[float, float]
    unit: str
    description: str = ""
    period: float | None = None

    def wrap(self, value: float) -> float:
        """``value`` moved by whole periods into [bounds[0], bounds[0] + period); unchanged without a period."""
        if self.period is None:
            return float(value)
        return float(self.bounds[0] + (value - self.bounds[0]) % self.period)

    def nearest_turn(self, value, ref):
        """``value`` (a number or an array) moved by whole periods to within half a period of ``ref``; unchanged
        without a period."""
        if self.period is None:
            return value
        return ref + (np.asarray(value) - ref + self.period / 2.0) % self.period - self.period / 2.0


class Effect:
    """Base class of an effect; subclasses set ``name``, ``description``, ``params`` and override the hooks."""

    name = "base"
    description = ""
    params: dict[str, Param] = {}
    null: dict[str, float] = {}  # parameter values at which the effect does nothing (all of them together)
    # Output-error residual channels (OUTPUT_CHANNELS) in which the effect shows apart from the base factors it trades
    # with; identification measures the effect's own held-out gain in them and tells it from no effect there (every
    # channel and the final fit's intervals when empty).
    signature: tuple[str, ...] = ()

    def values(self, given: dict | None = None) -> dict[str, float]:
        """Defaults completed by ``given``; unknown names and out-of-bounds values are errors naming them."""
        given = dict(given or {})
        unknown = set(given) - set(self.params)
        if unknown:
            raise ValueError(f"effect {self.name!r}: unknown parameter(s) {sorted(unknown)}; allowed "
                             f"{sorted(self.params)}")
        out = {}
        for k, p in self.params.items():
            v = float(given.get(k, p.default))
            if not (math.isfinite(v) and p.bounds[0] <= v <= p.bounds[1]):
                raise ValueError(f"effect {self.name!r}: {k} = {v} outside [{p.bounds[0]}, {p.bounds[1]}] {p.unit}")
            out[k] = v
        return out

    def modify_setup(self, setup, values: dict):
        """Return the drop's setup with this effect's environment changes (default: unchanged)."""
        return setup

    def modify_params(self, sp: SystemVector, values: dict) -> None:
        """Change the drop's kernel parameters in place, by name (``sp.cn0 += 1e-4``, ``sp.tau_factor[k] *= 2``;
        fields in :data:`chute_env.kernel.SYSTEM_FIELDS`). Default: nothing."""

    def modify_sensors(self, sensors, values: dict):
        """Return the sensor model the drop is measured with (a :class:`chute_env.synth.SensorConfig`, frozen: build
        a new one, ``SensorConfig.model_validate(sensors.model_dump() | {...})``, so its ranges are checked).
        Default: unchanged."""
        return sensors

    def describe(self) -> dict:
        return {"name": self.name, "description": self.description, "null": dict(self.null),
                "signature": list(self.signature),
                "params": {k: {"default": p.default, "bounds": list(p.bounds), "unit": p.unit,
                               "description": p.description} for k, p in self.params.items()}}


EFFECTS: dict[str, Effect] = {}
# The output-error residual channels of chute_env.sysid.residuals.channels (docs/sysid.md), which a signature names.
OUTPUT_CHANNELS = ("x", "y", "z", "vz", "vz_hp", "r", "tilt", "l1", "l2", "l3", "l4")


def register_effect(cls: type[Effect]) -> type[Effect]:
    """Class decorator: add an effect to the library under its ``name``. Its ``null`` must name its own parameters
    at values inside their bounds (identification tests against them), its ``signature`` channels of
    :data:`OUTPUT_CHANNELS`: otherwise a ValueError naming the field and value."""
    sig = cls.signature
    wrong = [sig] if isinstance(sig, str) else [c for c in sig if c not in OUTPUT_CHANNELS]
    if wrong:
        raise ValueError(f"effect {cls.name!r}: signature {sig!r}: {wrong} is not a tuple of channels of "
                         f"{list(OUTPUT_CHANNELS)}")
    for k, v in cls.null.items():
        p = cls.params.get(k)
        if p is None:
            raise ValueError(f"effect {cls.name!r}: null names {k!r}, not one of its parameters {sorted(cls.params)}")
        if not (math.isfinite(v) and p.bounds[0] <= v <= p.bounds[1]):
            raise ValueError(f"effect {cls.name!r}: null {k} = {v} outside [{p.bounds[0]}, {p.bounds[1]}] {p.unit}")
    EFFECTS[cls.name] = cls()
    return cls


def load_effect_module(path: str) -> None:
    """Import a user module whose effects register themselves: an import path (``mypkg.effects``) or a ``.py``
    file. Importing runs the module's code (the user asked for it); any failure -- missing, a syntax error, an
    exception while it runs -- is a ValueError naming the module and, where known, the line."""
    name = None
    try:
        if path.endswith(".py"):
            file = Path(path)
            if not file.is_file():
                raise ImportError(f"no such file {file}")
            spec = importlib.util.spec_from_file_location(f"chute_user_effects_{file.stem}", file)
            module = importlib.util.module_from_spec(spec)
            name = spec.name
            sys.modules[name] = module
            spec.loader.exec_module(module)
        else:
            importlib.import_module(path)
    except SyntaxError as exc:
        _forget(name)
        raise ValueError(f"effect module {path!r}: syntax error at line {exc.lineno}: {exc.msg}") from None
    except ImportError as exc:
        _forget(name)
        raise ValueError(f"effect module {path!r} cannot be imported: {exc}") from None
    except Exception as exc:  # the module's own code failed: report it as the module's error, not ours
        _forget(name)
        line = _failing_line(exc, path)
        raise ValueError(f"effect module {path!r} raised {type(exc).__name__} while importing{line}: "
                         f"{str(exc)[:200]}") from None


def _forget(name: str | None) -> None:
    if name is not None:
        sys.modules.pop(name, None)


def _failing_line(exc: BaseException, path: str) -> str:
    """' (line N)' of the innermost frame in the user's file, when there is one."""
    tb, line = exc.__traceback__, ""
    while tb is not None:
        if path.endswith(".py") and Path(tb.tb_frame.f_code.co_filename) == Path(path).resolve():
            line = f" (line {tb.tb_lineno})"
        elif path.endswith(".py") and tb.tb_frame.f_code.co_filename == str(Path(path)):
            line = f" (line {tb.tb_lineno})"
        tb = tb.tb_next
    return line


def parse_effect(spec: str) -> tuple[Effect, dict]:
    """'NAME:param=value,param=value' -> (effect, validated values)."""
    name, _, rest = spec.partition(":")
    if name not in EFFECTS:
        raise ValueError(f"unknown effect {name!r}: library {sorted(EFFECTS)}")
    given = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, val = item.partition("=")
        if not eq:
            raise ValueError(f"effect {name!r}: {item!r} is not param=value")
        try:
            given[key.strip()] = float(val)
        except ValueError:
            raise ValueError(f"effect {name!r}: {key.strip()} = {val!r} is not a number") from None
    eff = EFFECTS[name]
    return eff, eff.values(given)


@register_effect
class Breathing(Effect):
    name = "breathing"
    description = ("canopy breathing: the drag area oscillates, C_D (1 + a sin(2 pi f t + phi)) (Orion paper, Sec. V: "
                   "a 7 s period for the CPAS mains)")
    params = {"amplitude": Param(0.08, (0.0, 0.3), "-", "relative drag-area amplitude"),
              "frequency_hz": Param(0.15, (0.02, 1.0), "Hz"),
              "phase_rad": Param(0.0, (-math.pi, math.pi), "rad", period=2.0 * math.pi)}
    null = {"amplitude": 0.0}

    def modify_params(self, sp, v):
        sp.breathing_amplitude, sp.breathing_frequency_hz = v["amplitude"], v["frequency_hz"]
        sp.breathing_phase_rad = v["phase_rad"]


@register_effect
class VerticalAir(Effect):
    name = "vertical_air"
    description = "a thermal (w > 0) or downdraft (w < 0) column: w_peak exp(-(r/R)^2), fading over the last 100 m"
    params = {"w_peak_mps": Param(2.0, (-6.0, 6.0), "m/s"), "radius_m": Param(600.0, (50.0, 5000.0), "m"),
              "x_m": Param(0.0, (-20000.0, 20000.0), "m", "centre east of the target"),
              "y_m": Param(0.0, (-20000.0, 20000.0), "m", "centre north of the target")}
    null = {"w_peak_mps": 0.0}

    def modify_setup(self, setup, v):
        row = np.array([[v["x_m"], v["y_m"], v["radius_m"], v["w_peak_mps"]]])
        th = row if setup.thermals is None else np.concatenate([setup.thermals, row])
        return dataclasses.replace(setup, thermals=th)


@register_effect
class PMAAsymmetry(Effect):
    name = "pma_asymmetry"
    description = "one PMA riser slower (transition time factor) and/or weaker (drive factor) than the others"
    params = {"riser": Param(1.0, (1.0, 4.0), "-", "riser number 1-4"),
              "tau_factor": Param(1.8, (0.3, 5.0), "-"), "drive_factor": Param(1.0, (0.0, 2.0), "-")}
    null = {"tau_factor": 1.0, "drive_factor": 1.0}

    def modify_params(self, sp, v):
        k = int(round(v["riser"])) - 1
        sp.tau_factor[k] *= v["tau_factor"]
        sp.drive_factor[k] *= v["drive_factor"]


@register_effect
class RiggingYawBias(Effect):
    name = "rigging_yaw_bias"
    description = "a steady turn from asymmetric rigging: a constant yaw-moment coefficient added to Eq. 23"
    params = {"cn0": Param(2e-4, (-3e-3, 3e-3), "-")}
    null = {"cn0": 0.0}

    def modify_params(self, sp, v):
        sp.cn0 += v["cn0"]


@register_effect
class TemperatureOffset(Effect):
    name = "temperature_offset"
    description = "a non-standard day: ISA + dT, changing the density (descent rate, apparent masses)"
    params = {"delta_t_k": Param(15.0, (-40.0, 40.0), "K")}
    null = {"delta_t_k": 0.0}

    def modify_setup(self, setup, v):
        return dataclasses.replace(setup, temperature_offset_k=setup.temperature_offset_k + v["delta_t_k"])


@register_effect
class ControlDrag(Effect):
    name = "control_drag"
    description = ("drag changing with the number of vented risers (the paper's suggested refinement): C_D (1 + d1) "
                   "with one, (1 + d2) with two")
    params = {"d1": Param(-0.05, (-0.4, 0.4), "-"), "d2": Param(-0.10, (-0.4, 0.4), "-")}
    null = {"d1": 0.0, "d2": 0.0}
    # Vented most of the time under the excitation input, it is nearly a k_CD0 change on the drops it acts on; apart
    # from k_CD0 it shows where the vented count changes: the high-passed descent rate steps.
    signature = ("vz_hp",)

    def modify_params(self, sp, v):
        sp.cd_vented1, sp.cd_vented2 = v["d1"], v["d2"]


@register_effect
class PendulumInstability(Effect):
    name = "pendulum_instability"
    description = ("an unstable canopy with trim angle a0: normal force C_N = C_Na/(2 a0^2) (a^3 - a0^2 a) "
                   "(Orion paper, Eq. 6)")
    params = {"cn_alpha_per_rad": Param(0.6, (0.0, 3.0), "1/rad"), "trim_deg": Param(12.0, (2.0, 30.0), "deg")}
    null = {"cn_alpha_per_rad": 0.0}

    def modify_params(self, sp, v):
        sp.cn_alpha_per_rad, sp.trim_rad = v["cn_alpha_per_rad"], math.radians(v["trim_deg"])


@register_effect
class PayloadSwing(Effect):
    """The container swinging about a hinge of its own: the effect that adds states (kernel ``swing``).

    The paper's system is one rigid body (its assumption 1); a container on spread risers also rocks against the
    canopy. Here it hangs from a two-axis hinge a height ``hinge_above_m`` above its centroid, on the axis, with a
    restoring spring and a damper (the spread risers' stiffness, their friction), and the equations of motion
    become those of two bodies (:func:`chute_env.dynamics.swing_solve`). The hinge and its spring are this
    project's documented choice, not a paper's: no source of the four gives the G-12/A-22 riser stiffness. They are
    set by the swing's natural frequency with the canopy held still, ``frequency_hz`` (gravity included:
    I_h w^2 = k + m_p g L, I_h = m_p L^2 + I_p), and its damping ratio (c = 2 zeta I_h w). The IMU and GPS ride
    on the container, so ``synth-drop`` measures its attitude and rates, not the canopy's."""

    name = "payload_swing"
    description = ("the container swings about a hinge above it against a spring and damper (two bodies instead "
                   "of one; adds the kernel's swing states)")
    # With the canopy free the swing couples into a faster mode, the container rocking about nearly its own centroid
    # (1.8 Hz at the defaults; chute_env.dynamics.swing_mode_rate); the simulator refuses a drop whose mode its RK4
    # step cannot follow.
    params = {"frequency_hz": Param(0.8, (0.05, 2.0), "Hz", "swing frequency with the canopy held still"),
              "damping_ratio": Param(0.1, (0.0, 1.0), "-"),
              "hinge_above_m": Param(1.0, (0.1, 3.0), "m", "hinge height above the container's centroid")}

    def modify_params(self, sp, v):
        ln, mpl = v["hinge_above_m"], float(sp.payload_mass_kg)
        i_h = mpl * ln * ln + float(sp.payload_inertia_kg_m2)
        omega = 2.0 * math.pi * v["frequency_hz"]
        k = i_h * omega * omega - mpl * float(sp.gravity_mps2) * ln
        if k < 0.0:
            f_min = math.sqrt(mpl * float(sp.gravity_mps2) * ln / i_h) / (2.0 * math.pi)
            raise ValueError(f"effect 'payload_swing': frequency_hz = {v['frequency_hz']:g} is below {f_min:.3g} Hz, "
                             f"the container's own pendulum frequency about a hinge {ln:g} m above it (the spring "
                             f"would push); allowed [{f_min:.3g}, {self.params['frequency_hz'].bounds[1]:g}] Hz")
        sp.swing_on = 1.0
        sp.hinge_z_m = float(sp.payload_z_m) - ln
        sp.swing_stiffness_nm_per_rad = k
        sp.swing_damping_nms_per_rad = 2.0 * v["damping_ratio"] * i_h * omega
