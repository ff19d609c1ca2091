"""A design as python-control systems, and feeddrive's margins for any discrete loop.

``to_control(design)`` builds every system from the state space (docs/interop.md): the
continuous two-mass velocity block for G_m, the ZOH plant by ``control.sample_system``, and the
controller of Eq. 8 as small state-space blocks, joined by python-control's ``series`` and
``feedback``. No polynomial is expanded. python-control is needed here (the ``[control]``
extra) and nowhere else in feeddrive.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..analysis.margins import system_margins
from ..design.batch import make_batch
from ..design.schema import Design
from ..errors import DesignError
from ..model.drive import drive_polynomials, drive_z
from ..model.mechanics import two_mass_of
from ..model.plant import C_MOTOR, C_TABLE

__all__ = ["OPTIONAL_SYSTEMS", "SYSTEMS", "control_blocks", "margins", "system_matrices", "to_control"]

#: name -> what the system maps, for docs, exports and messages
SYSTEMS = {
    "Gm": "continuous, motor command V_s [V] -> table velocity v_t [m/s] (Eq. 7)",
    "P_table": "ZOH plant, V_s [V] -> table position x_t [m]",
    "P_motor": "ZOH plant, V_s [V] -> motor position x_m in table units [m]",
    "L": "loop broken at the plant input (unity negative feedback closes it)",
    "Gc": "closed loop, position command x_c [m] -> table position x_t [m] (Eq. 11)",
    "Go": "the paper's open loop G_o, position loop broken (Eq. 13)",
    "Gsat": "closed loop, position command x_c [m] -> motor command V_s [V] (Eq. 28)",
}
#: the systems a design has only with the matching section: name -> what it maps
OPTIONAL_SYSTEMS = {
    "drive": "the [drive]'s torque-command filters H_d(z) (prewarped bilinear), the velocity "
             "controller's output [V] -> the filtered command [V]",
}


def _control():
    try:
        import control
    except ImportError:
        raise DesignError("to_control", "needs python-control: pip install "
                          "'feeddrive[control]'") from None
    return control


def control_blocks(design: Design) -> dict[str, Any]:
    """The discrete building blocks: ``sensors`` (V_s -> [y_pos, y_vel], with the computation
    delay), ``table`` and ``motor`` (V_s -> x_t, x_m, delayed alike), ``H`` ([y_pos, y_vel] ->
    K_p y_pos + (1 - z^-1)/T y_vel), ``Gvc`` (Eq. 8), ``pre`` (K_p + F(z)) and ``inner``
    ([y_pos, y_vel] -> -F y_pos + (1 - z^-1)/T y_vel, the paper's inner loop)."""
    ct = _control()
    two = two_mass_of(design)
    a, b = two.state_space()  # with a current loop, its state last
    c = design.controller
    t = c.sampling_period
    c_pos = C_MOTOR if c.position_feedback == "motor" else C_TABLE
    c_vel = C_MOTOR if c.velocity_feedback == "motor" else C_TABLE
    outputs = np.vstack([c_pos, c_vel, C_TABLE, C_MOTOR])
    outputs = np.pad(outputs, ((0, 0), (0, a.shape[0] - outputs.shape[1])))
    plant = ct.sample_system(ct.ss(a, b[:, None], outputs, np.zeros((4, 1))), t, "zoh")
    if c.computation_delay:
        delay = ct.ss(ct.tf([1.0], [1.0] + [0.0] * c.computation_delay, t))
        plant = ct.series(delay, plant)
    p = 1.0 if c.integrator == "pi" else float(np.exp(-t / c.tau_vi))
    gain = t * c.ki / c.tau_vi
    # K_v (1 + gain z / (z - p)) = K_v (1 + gain) + K_v gain p / (z - p)
    gvc = ct.ss([[p]], [[1.0]], [[c.kv * gain * p]], [[c.kv * (1.0 + gain)]], t)
    h = ct.ss([[0.0]], [[0.0, 1.0]], [[-1.0 / t]], [[c.kp, 1.0 / t]], t)
    f = c.kf / t
    pre = ct.ss([[0.0]], [[1.0]], [[-f]], [[c.kp + f]], t)
    inner = ct.ss(np.zeros((2, 2)), np.eye(2), [[f, -1.0 / t]], [[-f, 1.0 / t]], t)
    blocks = {"sensors": plant[0:2, :], "table": plant[2, :], "motor": plant[3, :], "H": h,
              "Gvc": gvc, "pre": pre, "inner": inner}
    filters = drive_polynomials(make_batch(design).values)
    if filters is not None:  # the drive's torque-command filters, their own block
        blocks["drive"] = ct.ss(ct.tf(*drive_z(filters[0], filters[1]), t))
    return blocks


def to_control(design: Design) -> dict[str, Any]:
    """The design's systems as python-control objects.

    Parameters
    ----------
    design : Design
        A validated design (:func:`feeddrive.load_design`).

    Returns
    -------
    dict
        ``"Gm"`` (continuous, V_s -> v_t), ``"P_table"`` and ``"P_motor"`` (ZOH, V_s -> x_t
        and x_m), ``"L"`` (the loop at the plant input), ``"Gc"``, ``"Go"`` and ``"Gsat"``;
        with a ``[drive]``, ``"drive"`` (its filters, also inside L, G_c, G_o and G_sat; its
        current loop is a state of the plants); every discrete one with ``dt`` = T_s, all
        :class:`control.StateSpace`.
    """
    ct = _control()
    blocks = control_blocks(design)
    a3, b3 = two_mass_of(design).velocity_block()
    gm = ct.ss(a3, b3[:, None], [[0.0, 0.0, 1.0] + [0.0] * (a3.shape[0] - 3)], [[0.0]])
    sensors, gvc = blocks["sensors"], blocks["Gvc"]
    if "drive" in blocks:  # the filters act on the velocity controller's output
        gvc = ct.series(gvc, blocks["drive"])
    loop = ct.series(sensors, blocks["H"], gvc)
    gsat = ct.series(blocks["pre"], ct.feedback(gvc, ct.series(sensors, blocks["H"])))
    go = ct.series(blocks["pre"], ct.feedback(gvc, ct.series(sensors, blocks["inner"])),
                   sensors[0, :])
    systems = {"Gm": gm, "P_table": blocks["table"], "P_motor": blocks["motor"], "L": loop,
               "Gc": ct.series(gsat, blocks["table"]), "Go": go, "Gsat": gsat}
    if "drive" in blocks:
        systems["drive"] = blocks["drive"]
    for name, system in systems.items():
        system.name = name
    return systems


def system_matrices(system) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The state-space matrices of a loop given to :func:`feeddrive.margins`.

    Parameters
    ----------
    system : python-control system or tuple
        A state-space or transfer-function system, or a tuple ``(A, B, C, D, dt)``.

    Returns
    -------
    tuple
        ``(A, B, C, D, dt)``; dt is 0 for a continuous system.
    """
    if isinstance(system, (tuple, list)):
        if len(system) != 5:
            raise DesignError("system", f"expected (A, B, C, D, dt), got {len(system)} items")
        return (*(np.atleast_2d(np.asarray(m, dtype=float)) for m in system[:4]), system[4])
    if not hasattr(system, "dt") or not hasattr(system, "ninputs"):
        raise DesignError("system", f"expected a python-control system or (A, B, C, D, dt), "
                          f"got {type(system).__name__}")
    if system.ninputs != 1 or system.noutputs != 1:
        raise DesignError("system", f"expected a SISO loop, got {system.noutputs} outputs and "
                          f"{system.ninputs} inputs")
    ss = _control().ss(system)
    return ss.A, ss.B, ss.C, ss.D, ss.dt


def margins(system) -> dict[str, float | bool]:
    """feeddrive's margins of a SISO discrete open loop, closed by unity negative feedback.

    Parameters
    ----------
    system : control.StateSpace, control.TransferFunction or tuple
        A discrete SISO loop (``dt`` a number of seconds), or ``(A, B, C, D, dt)``.

    Returns
    -------
    dict
        ``gain_margin_db``, ``phase_margin_deg``, ``reduction_margin_db``, ``modulus_margin``,
        ``phase_crossover_rad_s``, ``gain_crossover_rad_s``, ``modulus_margin_rad_s`` and
        ``stable``: worst over every crossing, refined, as for a design's loop (inf where the
        response never crosses). These are the margins of the loop given: for a design's
        ``to_control(design)["L"]`` they are :func:`feeddrive.evaluate`'s ``loop_*`` margins
        (L at the plant input), not its ``gain_margin_db`` and ``phase_margin_deg``, which are
        the paper's G_o (Eq. 13); the keys are python-control's names, kept for scripts.
    """
    a, b, c, d, dt = system_matrices(system)
    if np.shape(b)[-1] != 1 or np.shape(c)[0] != 1:
        raise DesignError("system", f"expected a SISO loop, got {np.shape(c)[0]} outputs and "
                          f"{np.shape(b)[-1]} inputs")
    if dt is True or dt is None:
        raise DesignError("system", "the loop's dt is unspecified (True or None): give it a "
                          "sampling period in seconds")
    return system_margins(a, b, c, d, dt)._asdict()
