"""An effect from outside the package: register it, then hand this file to ``--effect-module``.

    chute synth-drop --effect-module examples/user_effects.py --effect sluggish_yaw:factor=3 ...
    chute sysid LOGS --effect-module examples/user_effects.py --out report   # and it becomes a candidate

The pipeline's study uses it the other way round: given only to synth-drop, it is an effect the candidate library
lacks, and ``chute sysid`` must report the residual as unexplained rather than claim a library effect.
"""

from chute_env.effects import Effect, Param, register_effect


@register_effect
class SluggishYaw(Effect):
    name = "sluggish_yaw"
    description = "weaker yaw damping than the paper's: the yaw-rate e-folding time T_r of Eq. 23 times a factor"
    params = {"factor": Param(3.0, (0.2, 10.0), "-", "multiplies T_r = 2 s")}
    null = {"factor": 1.0}

    def modify_params(self, sp, v):
        sp.yaw_damping_time_s *= v["factor"]


@register_effect
class GpsVelocityScale(Effect):
    name = "gps_velocity_scale"
    description = "a GPS receiver whose velocities are scaled: it changes what is measured, not the flight"
    params = {"scale": Param(1.05, (0.8, 1.2), "-", "logged velocity / true velocity")}
    null = {"scale": 1.0}

    def modify_sensors(self, sensors, v):
        # validated again: the product must stay inside SensorConfig's range
        return type(sensors).model_validate(sensors.model_dump() | {"gps_velocity_scale":
                                                                    sensors.gps_velocity_scale * v["scale"]})
