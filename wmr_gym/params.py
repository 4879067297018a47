"""The robot's parameters: the thesis's Table 1, once.

Every physical constant of the robot lives in :class:`RobotParams` and nowhere else. Names carry
their units. Derived quantities (total mass with load, yaw inertia, normal loads at rest, ...) are
properties, so they can never drift from the table.

Castor geometry (SPEC 1). Table 1 gives both the castor y-offset ``l_c`` and the castor x-offset
``l_e`` as 0.8 m, which cannot both hold for "a front and a rear castor" on a 1.6 m square body with
the driven wheels 0.8 m either side. We choose **one front and one rear castor on the centre line**,
at x = +l_e and x = -l_e in the body frame (so the front castor contact is the control point
P = l_b ahead of the centre of mass, as thesis 2.3 says, since l_b = l_e = 0.8 m), and keep the
lateral offset as the parameter ``castor_y_offset_m`` with default 0.0 (the table's 0.8 for l_c is
not used by default; set it to move both castors sideways, the front one to +y and the rear one to
-y, keeping the centre of support under the axle).

Heights. The body frame B sits at the driven axle height ``R + l_d`` above the floor (0.34 m); the
body is a box of height ``l_Bh`` centred on B, and the load a box of height ``l_Lh`` resting on the
body's top, centred above the axle. The combined centre of mass stays above the axle's midpoint.

Numbers the table does not give (chosen here, documented, overridable): tyre/floor friction
coefficient (0.8), load footprint (0.4 m square), driven wheel width (0.05 m), the speed below
which Coulomb and rolling friction are smoothed (0.02 m/s), and gravity.

Tyre friction. ``tire_friction_coeff`` = 0.8 is the kinetic coefficient of rubber on dry
concrete in Serway & Beichner, *Physics for Scientists and Engineers*, 5th ed., Table 5.2
(static 1.0, kinetic 0.8; engineering tables give 0.6-0.85 dry, 0.45-0.75 wet). One coefficient
serves as both the grip limit and the sliding friction: it caps the lateral no-slip impulse at
the driven axle, and with ``traction="friction_circle"`` each driven wheel's whole floor force
(``sqrt(F_x^2 + F_y^2) <= mu N_i``). At rest each driven wheel carries Mg/4 = 303 N, so it can
push 243 N, while the motor at 30 N m drives it with beta tau / R = 667 N: the torque limit
binds only past the tyres' grip (straight-line grip limit mu g / 2 = 3.9 m/s^2). The thesis has
no tyre friction (no slip).

Motor speed. Table 1 gives a torque limit and no motor speed: by default nothing limits speed
but the viscous drive-train friction, so full torque balances it only at
``max_straight_speed_m_per_s`` = 2 beta tau_max / (R xi_v) = 33 m/s (the time-optimal plans of
the benchmark reach about 8.7 m/s, about 4.7 kW per motor). ``motor_no_load_speed_rad_per_s``
(finite) adds a DC motor's torque-speed line: at motor speed ``beta om`` the torque is within
``[-T (1 + beta om / om0), T (1 - beta om / om0)]`` clipped to the limits ``+/-T``, so the
wheels cannot turn faster than ``om0 / beta``. Table 1 gives no gear or motor-rotor inertia; a sliding wheel spins
with the wheel's own inertia m_w R^2 / 2 (the no-slip model's wheel equation 1-2).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

__all__ = ["RobotParams", "THESIS_PARAMS"]

# Fields that may be zero; every other length, mass and coefficient must be strictly positive
# (the torque limits are checked separately).
_MAY_BE_ZERO = frozenset(
    {
        "load_mass_kg",
        "load_height_m",
        "castor_y_offset_m",
        "viscous_friction_kg_per_s",
        "coulomb_friction_coeff",
        "rolling_friction_coeff",
        "castor_trail_m",
        "wheel_z_offset_m",
        "castor_z_offset_m",
    }
)


@dataclass(frozen=True)
class RobotParams:
    """Physical parameters of the 4-wheel, 2-DOF robot (thesis Table 1), SI units.

    Driven wheel 1 is the **right** wheel, wheel 2 the **left** one (thesis convention); the body
    frame has x forward, y to the left, z up.
    """

    # --- thesis Table 1 -------------------------------------------------------------------------
    body_height_m: float = 0.8  # l_Bh
    load_height_m: float = 0.2  # l_Lh, above the body
    half_track_m: float = 0.8  # l_a, driven wheel to centre line
    half_length_m: float = 0.8  # l_b, half the body length; also the control-point offset
    castor_y_offset_m: float = 0.0  # l_c: the table's 0.8 is inconsistent, see module docstring
    wheel_z_offset_m: float = 0.16  # l_d, driven axle below the body frame
    castor_x_offset_m: float = 0.8  # l_e, front castor at +l_e, rear at -l_e
    castor_z_offset_m: float = 0.14  # l_f
    castor_trail_m: float = 0.018  # l_g, castor steering-axis length (trail)
    wheel_radius_m: float = 0.18  # R, driven wheels (nominal; mismatch is a plant option)
    castor_radius_m: float = 0.04  # r
    body_mass_kg: float = 120.5  # m_b
    wheel_mass_kg: float = 1.55  # m_w, each driven wheel
    load_mass_kg: float = 0.0  # m_L, 0 or 20 in the thesis
    gear_ratio: float = 4.0  # beta: wheel torque = beta * motor torque
    viscous_friction_kg_per_s: float = 40.0  # xi_v, total over both driven wheels
    coulomb_friction_coeff: float = 0.01  # xi_c, drive-train Coulomb friction per unit normal load
    rolling_friction_coeff: float = 0.001  # xi_r, rolling resistance per unit normal load
    motor_torque_max_nm: float = 30.0  # tau_max
    motor_torque_min_nm: float = -30.0  # tau_min

    # --- not in the table: chosen here ---------------------------------------------------------
    tire_friction_coeff: float = 0.8  # rubber on dry concrete (kinetic; see module docstring)
    load_footprint_m: float = 0.4  # side of the (square) load box, for its yaw inertia
    wheel_width_m: float = 0.05
    friction_smoothing_speed_m_per_s: float = 0.02  # Coulomb/rolling use tanh(v / this)
    gravity_m_per_s2: float = 9.81
    yaw_inertia_scale: float = 1.0  # multiplies the computed yaw inertia (domain randomisation)
    #: DC motor torque-speed line: the motor shaft speed (rad/s) at which the available torque
    #: falls to zero (stall torque = the torque limit); ``inf`` (default): off, no speed limit
    motor_no_load_speed_rad_per_s: float = math.inf

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"RobotParams.{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value) and not (
                f.name == "motor_no_load_speed_rad_per_s" and value == math.inf
            ):
                raise ValueError(f"RobotParams.{f.name} must be finite, got {value!r}")
            if f.name in ("motor_torque_max_nm", "motor_torque_min_nm"):
                continue
            if f.name in _MAY_BE_ZERO:
                if value < 0:
                    raise ValueError(f"RobotParams.{f.name} must be >= 0, got {value!r}")
            elif value <= 0:
                raise ValueError(f"RobotParams.{f.name} must be > 0, got {value!r}")
        if not self.motor_torque_min_nm < self.motor_torque_max_nm:
            raise ValueError(
                "RobotParams needs motor_torque_min_nm < motor_torque_max_nm, got "
                f"motor_torque_min_nm={self.motor_torque_min_nm!r}, "
                f"motor_torque_max_nm={self.motor_torque_max_nm!r}"
            )

    def replace(self, **changes: float) -> RobotParams:
        """A copy with some fields changed (validated again); unknown names raise TypeError."""
        return dataclasses.replace(self, **changes)

    # --- derived quantities --------------------------------------------------------------------
    @cached_property
    def total_mass_kg(self) -> float:
        """Body + both driven wheels + load (castors are massless here)."""
        return self.body_mass_kg + 2.0 * self.wheel_mass_kg + self.load_mass_kg

    @cached_property
    def axle_height_m(self) -> float:
        """Height of the body frame B above the floor: R + l_d (the axle is l_d below B)."""
        return self.wheel_radius_m + self.wheel_z_offset_m

    @cached_property
    def com_height_m(self) -> float:
        """Height of the combined centre of mass (body, wheels, load) above the floor."""
        h_body = self.axle_height_m
        h_wheel = self.wheel_radius_m
        h_load = self.axle_height_m + 0.5 * self.body_height_m + 0.5 * self.load_height_m
        m = self.total_mass_kg
        return (
            self.body_mass_kg * h_body
            + 2 * self.wheel_mass_kg * h_wheel
            + self.load_mass_kg * h_load
        ) / m

    @cached_property
    def wheel_spin_inertia_kg_m2(self) -> float:
        """Inertia of one driven wheel about its axle (uniform disc)."""
        return 0.5 * self.wheel_mass_kg * self.wheel_radius_m**2

    @cached_property
    def yaw_inertia_kg_m2(self) -> float:
        """Yaw inertia about the centre of mass: body box, both wheels (discs at +/- l_a), load box."""
        width = 2.0 * self.half_track_m
        length = 2.0 * self.half_length_m
        body = self.body_mass_kg * (width**2 + length**2) / 12.0
        # a disc about a diameter: m (3 R^2 + w^2) / 12, shifted by l_a
        wheel_own = self.wheel_mass_kg * (3 * self.wheel_radius_m**2 + self.wheel_width_m**2) / 12
        wheels = 2.0 * (wheel_own + self.wheel_mass_kg * self.half_track_m**2)
        load = self.load_mass_kg * (2 * self.load_footprint_m**2) / 12.0
        return (body + wheels + load) * self.yaw_inertia_scale

    @cached_property
    def weight_n(self) -> float:
        return self.total_mass_kg * self.gravity_m_per_s2

    @cached_property
    def viscous_wheel_torque_coeff_nms(self) -> float:
        """Viscous drive-train torque per unit wheel rate, each wheel: xi_v R^2 / 2 (N m s/rad).

        Chosen so that straight driving at speed v costs a total force xi_v * v, the anchor of
        SPEC 3: ``tau1 = tau2 = R xi_v v / (2 beta)``.
        """
        return 0.5 * self.viscous_friction_kg_per_s * self.wheel_radius_m**2

    @cached_property
    def rest_normal_loads_n(self) -> tuple[float, float, float, float]:
        """Normal loads (right wheel, left wheel, front castor, rear castor) at rest.

        The four-point support is statically indeterminate by one degree of freedom; the weighted
        minimum-norm solution of the thesis (3-15) with equal force weights shares the weight
        equally, Mg/4 on each contact (see ``dynamics``).
        """
        q = self.weight_n / 4.0
        return (q, q, q, q)

    @cached_property
    def max_wheel_force_n(self) -> float:
        """Traction of one driven wheel at the torque limit, beta * tau_max / R."""
        return (
            self.gear_ratio
            * max(abs(self.motor_torque_max_nm), abs(self.motor_torque_min_nm))
            / (self.wheel_radius_m)
        )

    @cached_property
    def max_straight_speed_m_per_s(self) -> float:
        """Steady straight speed at the torque limit (viscous balance, ignoring Coulomb/rolling)."""
        return (
            2.0 * self.max_wheel_force_n / self.viscous_friction_kg_per_s
            if (self.viscous_friction_kg_per_s > 0)
            else math.inf
        )


THESIS_PARAMS = RobotParams()
"""Table 1 as printed, no load."""
