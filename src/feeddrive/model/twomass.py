"""The two-mass model of the feed drive (Section 2, Eq. 7): one frozen parameter object.

:class:`TwoMass` holds the nine physical parameters that the mechanics (Eqs. 3-6) reduce a
design to, as arrays of one batch shape. The plant (ZOH, Eq. 9), the time-domain simulator and
identification all take it, so each equation of the model is written once, here:

* the state space, states ``[x_t, delta, v_m, v_t]`` (table position, spring deflection seen at
  the table ``R theta_m - x_t``, motor-side linear velocity ``R dtheta_m/dt``, table velocity);
* Eq. 7's coefficients a1-a3, b1 (with the *fix* of docs/model.md: b1 = R K_t K_eq / (J_1 M_t));
* the undamped natural frequency and the rigid-body facts (inertia, damping, DC gain).

See docs/model.md, "Mechanical subsystem".
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

__all__ = ["TwoMass", "zoh"]


@dataclass(frozen=True)
class TwoMass:
    """Physical parameters of the two-mass model, SI units, arrays of one batch shape.

    Attributes
    ----------
    motor_side_inertia : J_1, rotor + coupling + screw [kg m^2]
    table_mass : M_t [kg]
    lead_ratio : R = l / (2 pi) [m/rad]
    efficiency : eta [-]
    equivalent_stiffness : K_eq (Eq. 6) [N/m]
    motor_damping : B, motor side (plus back-EMF in voltage mode) [N m s/rad]
    table_damping : B_t [N s/m]
    structural_damping : c, a damper across K_eq [N s/m]
    torque_per_volt : K_t, torque per volt of V_s [N m/V]
    current_loop : omega_c, the drive's current-loop bandwidth [rad/s] (NaN: the torque
        follows the command at once, Part I's)
    """

    motor_side_inertia: np.ndarray
    table_mass: np.ndarray
    lead_ratio: np.ndarray
    efficiency: np.ndarray
    equivalent_stiffness: np.ndarray
    motor_damping: np.ndarray
    table_damping: np.ndarray
    structural_damping: np.ndarray
    torque_per_volt: np.ndarray
    current_loop: np.ndarray = np.nan

    @property
    def shape(self) -> tuple[int, ...]:
        return np.broadcast_shapes(*(np.shape(getattr(self, f.name)) for f in fields(self)))

    def broadcast_to(self, shape: tuple[int, ...]) -> TwoMass:
        """Every parameter as a float array of ``shape`` (a copy, so it can be indexed)."""
        return TwoMass(**{f.name: np.broadcast_to(np.asarray(getattr(self, f.name), dtype=float),
                                                  shape).copy() for f in fields(self)})

    def take(self, index) -> TwoMass:
        """The designs at ``index`` of a flat batch (every parameter of the batch's shape)."""
        return TwoMass(**{f.name: np.asarray(getattr(self, f.name))[index] for f in fields(self)})

    def with_values(self, **values) -> TwoMass:
        """A copy with some parameters replaced (identification varies K_eq, B and B_t)."""
        return replace(self, **values)

    # --- the state space -------------------------------------------------------------------
    @property
    def with_current_loop(self) -> bool:
        """Whether the drive's current loop is a state (all designs or none)."""
        given = ~np.isnan(np.asarray(self.current_loop, dtype=float))
        if given.any() and not given.all():
            raise ValueError("a batch's designs must all have a current loop or none")
        return bool(given.all())

    def velocity_block(self) -> tuple[np.ndarray, np.ndarray]:
        """A3 (..., m, m) and B3 (..., m) of the velocity states [delta, v_m, v_t], input V_s;
        with a current loop (m = 4) its state y last, the torque K_t y with
        y' = omega_c (V_s - y) (docs/robust.md, "The drive")."""
        j1, mass, ratio, eta, k_eq, b_m, b_t, c, k_t, w_c = np.broadcast_arrays(
            *(np.asarray(getattr(self, f.name), dtype=float) for f in fields(self)))
        m = 4 if self.with_current_loop else 3
        a = np.zeros(j1.shape + (m, m))
        g = ratio**2 / (eta * j1)
        a[..., 0, 1] = 1.0
        a[..., 0, 2] = -1.0
        a[..., 1, 0] = -g * k_eq
        a[..., 1, 1] = -b_m / j1 - g * c
        a[..., 1, 2] = g * c
        a[..., 2, 0] = k_eq / mass
        a[..., 2, 1] = c / mass
        a[..., 2, 2] = -(b_t + c) / mass
        b = np.zeros(j1.shape + (m,))
        if m == 3:
            b[..., 1] = ratio * k_t / j1
        else:
            a[..., 1, 3] = ratio * k_t / j1
            a[..., 3, 3] = -w_c
            b[..., 3] = w_c
        return a, b

    def state_space(self, disturbances: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (A, B), A of shape (..., 4, 4), states ``[x_t, delta, v_m, v_t]`` (and the
        current loop's state y last where there is one: (..., 5, 5)).

        B is (..., 4) for the input V_s [V]; with ``disturbances`` it is (..., 4, 3), its columns
        V_s, a force on the table [N] and a torque on the motor [N m] (the simulator's friction
        and backlash act through the last two).
        """
        a3, b3 = self.velocity_block()
        n = a3.shape[-1] + 1
        a = np.zeros(a3.shape[:-2] + (n, n))
        a[..., 0, 3] = 1.0
        a[..., 1:, 1:] = a3
        if not disturbances:
            b = np.zeros(b3.shape[:-1] + (n,))
            b[..., 1:] = b3
            return a, b
        j1 = np.broadcast_to(self.motor_side_inertia, b3.shape[:-1])
        b = np.zeros(b3.shape[:-1] + (n, 3))
        b[..., 1:, 0] = b3
        b[..., 3, 1] = 1.0 / np.broadcast_to(self.table_mass, j1.shape)
        b[..., 2, 2] = np.broadcast_to(self.lead_ratio, j1.shape) / j1
        return a, b

    # --- Eq. 7 -----------------------------------------------------------------------------
    def eq7_coefficients(self, damper: bool = True):
        """Eq. 7: G_m(s) = b1 (1 + (c/K_eq) s) / (s^3 + a1 s^2 + a2 s + a3), V_s -> v_t.

        The a_i are the paper's; b1 = R K_t K_eq / (J_1 M_t) (*fix*: the printed eta is
        dropped). With ``damper`` the terms of c (docs/model.md) are added; without, c = 0 as in the
        paper. Returns (a1 [1/s], a2 [1/s^2], a3 [1/s^3], b1 [m/(V s^4)]).
        """
        j1, mass, ratio, eta = (self.motor_side_inertia, self.table_mass, self.lead_ratio,
                                self.efficiency)
        k_eq, b_m, b_t = self.equivalent_stiffness, self.motor_damping, self.table_damping
        c = self.structural_damping if damper else 0.0
        jm = j1 * mass
        a1 = (j1 * b_t + b_m * mass) / jm + c * (j1 * eta + ratio**2 * mass) / (jm * eta)
        a2 = (b_m * b_t / jm + (j1 * eta + ratio**2 * mass) * k_eq / (jm * eta)
              + c * (b_m * eta + ratio**2 * b_t) / (jm * eta))
        a3 = b_m * k_eq / jm + ratio**2 * b_t * k_eq / (jm * eta)
        b1 = ratio * self.torque_per_volt * k_eq / jm
        return a1, a2, a3, b1

    def velocity_polynomials(self, output: str = "table") -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of V_s -> v_t (Eq. 7, c = 0) or V_s -> v_m, high power
        first, for one design. The motor side has the numerator
        R K_t (M_t s^2 + B_t s + K_eq) / (J_1 M_t)."""
        a1, a2, a3, b1 = (float(x) for x in self.eq7_coefficients(damper=False))
        den = np.array([1.0, a1, a2, a3])
        if output == "table":
            return np.array([b1]), den
        j1, mass = float(self.motor_side_inertia), float(self.table_mass)
        gain = float(self.lead_ratio) * float(self.torque_per_volt) / (j1 * mass)
        return gain * np.array([mass, float(self.table_damping),
                                float(self.equivalent_stiffness)]), den

    # --- frequencies and rigid-body facts --------------------------------------------------
    @property
    def natural_frequency(self) -> np.ndarray:
        """Undamped two-mass mode sqrt(K_eq (1/M_t + R^2/(eta J_1))) [rad/s]."""
        return np.sqrt(self.equivalent_stiffness * (
            1.0 / self.table_mass + self.lead_ratio**2 / (self.efficiency * self.motor_side_inertia)))

    @property
    def rigid_inertia(self) -> np.ndarray:
        """J_eq = J_1 + R^2 M_t / eta, the whole axis seen at the motor [kg m^2]."""
        return self.motor_side_inertia + self.lead_ratio**2 * self.table_mass / self.efficiency

    @property
    def rigid_damping(self) -> np.ndarray:
        """B_eq = B + R^2 B_t / eta, the whole axis's damping at the motor [N m s/rad]."""
        return self.motor_damping + self.lead_ratio**2 * self.table_damping / self.efficiency

    @property
    def time_constant(self) -> np.ndarray:
        """The slow (rigid-body) pole's time constant J_eq / B_eq [s]; inf without damping."""
        b = self.rigid_damping
        with np.errstate(divide="ignore"):
            return np.where(b > 0, self.rigid_inertia / np.where(b > 0, b, 1.0), np.inf)

    @property
    def dc_gain(self) -> np.ndarray:
        """Table velocity per volt at DC, R K_t / B_eq [m/(V s)]; inf without damping."""
        b = self.rigid_damping
        return np.where(b > 0, self.lead_ratio * self.torque_per_volt / np.where(b > 0, b, 1.0),
                        np.inf)

    @property
    def rigid_body_gain(self) -> np.ndarray:
        """Acceleration per volt of the rigid axis, R K_t / J_eq [m/(V s^2)]."""
        return self.lead_ratio * self.torque_per_volt / self.rigid_inertia


def zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact ZOH over ``h`` [s] of x' = A x + B w for a stack of designs: (A_h, B_h), by
    the matrix exponential of [[A, B], [0, 0]] h."""
    import scipy.linalg

    n, m = a.shape[-1], b.shape[-1]
    big = np.zeros(a.shape[:-2] + (n + m, n + m))
    big[..., :n, :n] = a * h
    big[..., :n, n:] = b * h
    e = scipy.linalg.expm(big)
    return e[..., :n, :n], e[..., :n, n:]
