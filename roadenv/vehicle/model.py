"""Linear state-space form of the 7-DOF model, for closed-form checks and model-based control.

``dx/dt = A x + B z_road`` with x the 14-entry state of :mod:`roadenv.vehicle.core`
and z_road the four road heights (FL, FR, RL, RR), for a linear tyre, no bump
stops and fixed damper coefficients. The matrices are assembled from the same
kinematics as eq. (21) (a corner matrix T with rows ``[1, x_i, y_i]``); the tests
prove that they equal the Jacobian of :func:`roadenv.vehicle.core.derivative`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roadenv.vehicle.params import VehicleParams

#: Named outputs of :func:`output_matrices`, with their number of channels.
OUTPUTS: dict[str, int] = {
    "heave_acc": 1,  # body heave acceleration at the c.o.g. [m/s^2]
    "pitch": 1,  # [rad]
    "roll": 1,  # [rad]
    "pitch_acc": 1,  # [rad/s^2]
    "roll_acc": 1,  # [rad/s^2]
    "tyre_force": 4,  # dynamic tyre force k_t (z_road - z_u) [N]
    "deflection": 4,  # suspension deflection, + in extension [m]
}


def corner_matrix(p: VehicleParams) -> np.ndarray:
    """T (4, 3): body corner heights = T @ [z, alpha, beta] (eq. 21)."""
    return np.column_stack([np.ones(4), p.corner_x, p.corner_y])


def mass_matrix(p: VehicleParams) -> np.ndarray:
    """M (7, 7) = diag(m, I_alpha, I_beta, m_u...)."""
    return np.diag(
        np.concatenate([[p.sprung_mass, p.pitch_inertia, p.roll_inertia], p.unsprung_mass])
    )


def _strut_matrix(p: VehicleParams, coeff: np.ndarray, tyre: np.ndarray | None) -> np.ndarray:
    """Generalised matrix of four struts of rate ``coeff`` between body corners and wheels."""
    t = corner_matrix(p)
    s = np.diag(coeff)
    k = np.zeros((7, 7))
    k[:3, :3] = t.T @ s @ t
    k[:3, 3:] = -t.T @ s
    k[3:, :3] = -s @ t
    k[3:, 3:] = s + (np.diag(tyre) if tyre is not None else 0.0)
    return k


def stiffness_matrix(p: VehicleParams) -> np.ndarray:
    """K (7, 7): suspension springs and tyres."""
    return _strut_matrix(p, p.spring_stiffness, p.tyre_stiffness)


def static_road_gain(p: VehicleParams) -> np.ndarray:
    """G (7, 4): the static equilibrium ``q = G z_road`` on road heights z_road (FL..RR) [m].

    With every rate and acceleration zero, eq. (22) reduces to ``K q = [0; K_t] z_road``
    (gravity is balanced at q = 0, the state being measured from static equilibrium),
    so ``G = K^-1 [0; K_t]``: the first three rows are the body's heave, pitch and roll,
    the last four the wheels. It holds for the linear tyre and away from the bump
    stops, and does not depend on the masses (a payload leaves it unchanged).
    """
    kt = np.zeros((7, 4))
    kt[3:, :] = np.diag(p.tyre_stiffness)
    return np.linalg.solve(stiffness_matrix(p), kt)


def damping_matrix(p: VehicleParams, damping: np.ndarray | None = None) -> np.ndarray:
    """C (7, 7) for damper coefficients per corner (default: nominal passive)."""
    c = p.passive_damping if damping is None else _corner_values("damping", damping)
    return _strut_matrix(p, c, None)


@dataclass(frozen=True)
class StateSpace:
    """``dx/dt = A x + B u``, ``y = C x + D u`` with u the four road heights."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    output_names: tuple[str, ...]

    def frequency_response(self, f: np.ndarray) -> np.ndarray:
        """H(j 2 pi f) = C (sI - A)^-1 B + D, shape (len(f), n_outputs, 4)."""
        f = np.atleast_1d(np.asarray(f, dtype=float))
        eye = np.eye(self.A.shape[0])
        h = np.empty((f.size, self.C.shape[0], self.B.shape[1]), dtype=complex)
        for k, fk in enumerate(f):
            s = 2j * np.pi * fk
            h[k] = self.C @ np.linalg.solve(s * eye - self.A, self.B) + self.D
        return h


def state_space(
    p: VehicleParams,
    damping: np.ndarray | None = None,
    outputs: tuple[str, ...] = ("heave_acc", "pitch", "roll", "tyre_force", "deflection"),
) -> StateSpace:
    """Linear model of the car for fixed damper coefficients ``damping`` (4,) [N s/m]."""
    minv = np.linalg.inv(mass_matrix(p))
    k = stiffness_matrix(p)
    c = damping_matrix(p, damping)
    a = np.zeros((14, 14))
    a[:7, 7:] = np.eye(7)
    a[7:, :7] = -minv @ k
    a[7:, 7:] = -minv @ c
    b = np.zeros((14, 4))
    b[7:, :] = minv[:, 3:] @ np.diag(p.tyre_stiffness)
    rows_c: list[np.ndarray] = []
    rows_d: list[np.ndarray] = []
    names: list[str] = []
    t = corner_matrix(p)
    for name in outputs:
        if name not in OUTPUTS:
            raise ValueError(f"outputs must be among {', '.join(OUTPUTS)}; got {name!r}")
        if name in ("heave_acc", "pitch_acc", "roll_acc"):
            j = {"heave_acc": 7, "pitch_acc": 8, "roll_acc": 9}[name]
            rows_c.append(a[j : j + 1])
            rows_d.append(b[j : j + 1])
        elif name in ("pitch", "roll"):
            e = np.zeros((1, 14))
            e[0, 1 if name == "pitch" else 2] = 1.0
            rows_c.append(e)
            rows_d.append(np.zeros((1, 4)))
        elif name == "tyre_force":
            e = np.zeros((4, 14))
            e[:, 3:7] = -np.diag(p.tyre_stiffness)
            rows_c.append(e)
            rows_d.append(np.diag(p.tyre_stiffness))
        else:  # deflection
            e = np.zeros((4, 14))
            e[:, :3] = t
            e[:, 3:7] = -np.eye(4)
            rows_c.append(e)
            rows_d.append(np.zeros((4, 4)))
        names.extend(
            [name] if OUTPUTS[name] == 1 else [f"{name}_{c}" for c in ("FL", "FR", "RL", "RR")]
        )
    return StateSpace(a, b, np.vstack(rows_c), np.vstack(rows_d), tuple(names))


def natural_frequencies(p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies [Hz] (ascending) and mode shapes (7, 7) as columns."""
    m = mass_matrix(p)
    k = stiffness_matrix(p)
    # Symmetric form: M^-1/2 K M^-1/2.
    ms = np.diag(1.0 / np.sqrt(np.diag(m)))
    w2, v = np.linalg.eigh(ms @ k @ ms)
    return np.sqrt(w2) / (2.0 * np.pi), ms @ v


def _corner_values(name: str, value: np.ndarray | float) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (4,)).copy()
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be four finite values >= 0 N s/m, got {value!r}")
    return arr
