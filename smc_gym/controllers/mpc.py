"""Linear model predictive control: a condensed QP on the nominal linearisation, solved by proxsuite.

The plant is the LQR's linearisation about upright (:func:`smc_gym.controllers.lqr.linearise`), in
the error coordinates ``e = [theta, theta_dot, x - x_d, x_dot - x_dot_d]`` the env observes,
discretised with a zero-order hold over the control period (the env holds the force constant over
``dt``)::

    e_{k+1} = Ad e_k + Bd a_k,   [Ad Bd; 0 I] = expm([A B max_force; 0 0] dt)

with the decision variable the action ``a = force / max_force`` itself, so the force bound is the
box ``-1 <= a_k <= 1``. Over a horizon of ``N`` steps the cost is::

    J = sum_{k=0}^{N-1} (e_k' Q e_k + r a_k^2) + e_N' P e_N,   r = R max_force^2

with ``P`` the discrete Riccati (DARE) solution of ``(Ad, Bd, Q, r)``. Substituting the predictions
``E = Sx e_0 + Su a`` ("condensing") leaves a QP in the ``N`` actions only::

    min_a  1/2 a' H a + (F e_0)' a   s.t.  -1 <= a <= 1,
    H = 2 (Su' Qbar Su + r I),   F = 2 Su' Qbar Sx

``H`` is the same for every env and step; only the linear term ``F e_0`` moves with the state.
The first action ``a_0`` is applied and the QP is solved again at the next step (receding horizon).

Two facts make it cheap and exact:

* the QP is convex, so where the unconstrained minimiser ``-H^-1 F e_0`` (one matrix product for
  the whole batch) lies inside the box, it *is* the QP's solution: no solver call;
* elsewhere (a bound active somewhere on the horizon) a primal-dual active-set method
  (:func:`box_qp_active_set`) solves every such env's QP at once, from the unconstrained plan,
  with one small linear system of the active set's size per env and iteration (2-5 iterations):
  its fixed point satisfies the KKT conditions exactly, so it is the QP's solution, not an
  approximation. An env whose active sets have not settled in :data:`ACTIVE_SET_ITERATIONS` goes to
  proxsuite's dense solver (the box as its box constraints, ``eps_abs = 1e-9``; one solver object
  holds ``H`` for every env).

Why not proxsuite for every env: one proxsuite solve per env costs a millisecond on this loaded
2-core machine (1.1 ms at load average 10, five iterations), which at 1000 envs with a third of
them bound is 405 us per env-step; the batched active-set method costs 32 us per env-step on the
same observations in the same run (``benchmarks/run.py``'s LMPC rows). proxsuite's own batch
(``solve_in_parallel``) needs one QP object per env, whose set-up alone cost 7.5 ms each there.

With the DARE terminal cost the unconstrained MPC is the discrete LQR for every horizon (the
terminal cost is the exact cost-to-go of the unconstrained problem), so the MPC differs from the
discrete LQR only where the force bound binds: it plans around the saturation instead of clipping
(tests/test_mpc.py checks both facts).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from ..dynamics import CartPoleParams
from ..extras import require
from ..validation import check_number
from .base import STATE_CLIP, Controller, ControlStep, clip, times_transpose
from .lqr import DEFAULT_Q, DEFAULT_R, check_weight, linearise

# 0.5 s: the pendulum's fall time is about 0.5-1 s (SPEC section 6), and a bound that binds is
# planned for over that long; beyond it the DARE terminal cost stands for the rest.
DEFAULT_HORIZON = 50

# The solver's absolute tolerance on the KKT residuals (proxsuite's eps_abs): far below the float32
# resolution of the action the env receives, so the action does not depend on the solver's stopping.
SOLVER_EPS = 1e-9


def zero_order_hold(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ad, Bd)`` of ``de/dt = A e + B u`` with ``u`` held constant over ``dt`` (the matrix exponential)."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    M = scipy.linalg.expm(block * dt)
    return M[:n, :n], M[:n, n:]


def condense(Ad: np.ndarray, Bd: np.ndarray, Q: np.ndarray, r: float, P: np.ndarray, horizon: int
             ) -> tuple[np.ndarray, np.ndarray]:
    """``(H, F)`` of the condensed QP ``min 1/2 a' H a + (F e0)' a`` (module docstring) for one input."""
    nx = Ad.shape[0]
    Sx = np.zeros((horizon * nx, nx))
    Su = np.zeros((horizon * nx, horizon))
    powers = [np.eye(nx)]
    for _ in range(horizon):
        powers.append(Ad @ powers[-1])
    for k in range(horizon):  # row block k: e_{k+1} = Ad^{k+1} e0 + sum_j Ad^{k-j} Bd a_j
        Sx[k * nx:(k + 1) * nx] = powers[k + 1]
        for j in range(k + 1):
            Su[k * nx:(k + 1) * nx, j] = (powers[k - j] @ Bd).ravel()
    Qbar = scipy.linalg.block_diag(*([Q] * (horizon - 1) + [P]))
    H = 2.0 * (Su.T @ Qbar @ Su + r * np.eye(horizon))
    F = 2.0 * Su.T @ Qbar @ Sx
    return 0.5 * (H + H.T), F


# The primal-dual active-set iterations before a row is handed to proxsuite: it stops in a few
# (2-5 on the evaluation's states) where it converges.
ACTIVE_SET_ITERATIONS = 25


def box_qp_active_set(H_inv: np.ndarray, plans: np.ndarray,
                      iterations: int = ACTIVE_SET_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """``min 1/2 a' H a + g' a`` on ``[-1, 1]^N`` for each row, by the primal-dual active-set method
    (Hintermueller, Ito, Kunisch, SIAM J. Optim. 13, 2003), all rows at once, from each row's
    unconstrained minimiser ``u = -H^-1 g`` (``plans``) and ``H_inv = H^-1``.

    With the actions of an active set ``A`` fixed on their bounds ``s_A``, the minimiser is
    ``a = u - H_inv[:, A] nu`` with ``H_inv[A, A] nu = u_A - s_A``, and ``nu`` are the bounds'
    multipliers (``lam = -(H a + g)`` is ``nu`` on ``A``, zero elsewhere): one small system of the
    active set's size per row, not one of the horizon's. The next active sets are ``a + lam > 1``
    and ``a + lam < -1``. A row whose sets repeat satisfies the KKT conditions of the convex QP
    (free actions inside the box, each multiplier of its bound's sign), so its ``a`` is the QP's
    unique solution.

    Returns ``(a, converged)``; rows not ``converged`` within ``iterations`` hold their last iterate.
    Every row's bits are the same in a batch of any size (sums written out per column, one LAPACK
    solve per row).
    """
    m, n = plans.shape
    upper, lower = plans > 1.0, plans < -1.0
    a = np.clip(plans, -1.0, 1.0)
    converged = np.zeros(m, dtype=bool)
    todo = np.arange(m)
    for _ in range(iterations):
        if todo.size == 0:
            break
        up, lo, u = upper[todo], lower[todo], plans[todo]
        active = up | lo
        k = int(active.sum(axis=1).max())
        # Each row's active indices first (stable order), padded with inactive ones masked out.
        order = np.argsort(~active, axis=1, kind="stable")[:, :k]
        valid = np.take_along_axis(active, order, axis=1)
        bound = np.where(np.take_along_axis(up, order, axis=1), 1.0, -1.0)
        S = H_inv[order[:, :, None], order[:, None, :]]
        S = np.where(valid[:, :, None] & valid[:, None, :], S, 0.0) + np.eye(k) * ~valid[:, :, None]
        rhs = np.where(valid, np.take_along_axis(u, order, axis=1) - bound, 0.0)
        nu = np.linalg.solve(S, rhs[:, :, None])[:, :, 0] if k else np.zeros((todo.size, 0))
        x = u.copy()
        for j in range(k):
            x -= nu[:, j:j + 1] * H_inv[order[:, j]]
        lam = np.zeros_like(x)
        np.put_along_axis(lam, order, np.where(valid, nu, 0.0), axis=1)
        new_up, new_lo = x + lam > 1.0, x + lam < -1.0
        done = np.all(new_up == up, axis=1) & np.all(new_lo == lo, axis=1)
        a[todo] = x
        converged[todo[done]] = True
        upper[todo], lower[todo] = new_up, new_lo
        todo = todo[~done]
    return a, converged

class LinearMPC(Controller):
    """Linear MPC with the force bound as a constraint, on the nominal linearisation (module docstring).

    Stateless: the QP depends on the current observation only (no warm start is kept: the
    active-set method starts from the unconstrained plan, which is the exact solution's shape in
    most steps). No diagnostics.

    Args:
        Q: state weight, (4, 4) symmetric positive semi-definite or 4 diagonal entries (default:
            the LQR's ``diag(10, 1, 10, 1)``, so that the two differ only by the constraint).
        R: force weight in 1/N^2 (default the LQR's 0.01).
        horizon: prediction horizon in control periods (default 50: 0.5 s at ``dt = 0.01``).
        params: nominal plant parameters (``from_env`` takes the env's nominal ones).
        dt: control period in s (the discretisation's hold time).
        max_force: N, the force at action 1 (the bound).
        name: default ``"LMPC"``.

    Attributes:
        Ad, Bd: the discrete linearisation (``Bd`` per unit action); ``P``: the DARE solution;
        H, F: the condensed QP; ``K``: the discrete LQR gain per unit action, (4,) (``a = -K e``
        where no bound binds).
    """

    name = "LMPC"

    def __init__(self, Q: Any = None, R: float = DEFAULT_R, horizon: int = DEFAULT_HORIZON, *,
                 params: CartPoleParams | None = None, dt: float = 0.01, max_force: float = 50.0,
                 name: str | None = None) -> None:
        super().__init__(params=params, dt=dt, max_force=max_force, name=name)
        self.Q = check_weight(DEFAULT_Q if Q is None else Q)
        self.R = check_number("R", R, low=0, low_open=True)
        self.horizon = check_number("horizon", horizon, low=1, integer=True)
        A, B = linearise(self.params)
        self.Ad, self.Bd = zero_order_hold(A, B * self.max_force, self.dt)
        r = self.R * self.max_force ** 2
        self.P = scipy.linalg.solve_discrete_are(self.Ad, self.Bd, self.Q, np.array([[r]]))
        self.K = np.linalg.solve(r + self.Bd.T @ self.P @ self.Bd, self.Bd.T @ self.P @ self.Ad).ravel()
        self.H, self.F = condense(self.Ad, self.Bd, self.Q, r, self.P, self.horizon)
        # Row k: the unconstrained minimiser's a_k per unit of e0.
        self.plan_gain = -np.linalg.solve(self.H, self.F)
        self.H_inv = np.linalg.inv(self.H)
        self._solver: Any = None
        self._check_solver_installed()

    def _check_solver_installed(self) -> None:
        with require("mpc", "LinearMPC"):
            import proxsuite  # noqa: F401

    def __getstate__(self) -> dict[str, Any]:
        # The solver object is rebuilt where it is needed: it neither pickles nor has a stable digest.
        return {**self.__dict__, "_solver": None}

    def solver(self) -> Any:
        """The proxsuite dense QP holding ``H`` and the box ``[-1, 1]^N``, made at the first call."""
        if self._solver is None:
            with require("mpc", "LinearMPC"):
                import proxsuite
            n = self.horizon
            qp = proxsuite.proxqp.dense.QP(n, 0, 0, True)
            qp.settings.eps_abs, qp.settings.eps_rel = SOLVER_EPS, 0.0
            qp.settings.verbose = False
            qp.init(self.H, np.zeros(n), None, None, None, None, None, -np.ones(n), np.ones(n))
            self._solver = qp
        return self._solver

    def plan(self, obs: np.ndarray) -> np.ndarray:
        """The QP's solution, the ``(n, N)`` planned actions, for a checked ``(n, 4)`` batch of errors."""
        e = clip(obs, -STATE_CLIP, STATE_CLIP)
        plans = times_transpose(e, self.plan_gain)
        bound = np.flatnonzero(np.abs(plans).max(axis=1) > 1.0)
        if bound.size:
            solved, converged = box_qp_active_set(self.H_inv, plans[bound], ACTIVE_SET_ITERATIONS)
            plans[bound] = solved
            if not converged.all():
                qp = self.solver()
                g = times_transpose(e[bound[~converged]], self.F)
                for row, g_row in zip(bound[~converged].tolist(), g):
                    qp.update(g=g_row)
                    qp.solve()
                    plans[row] = qp.results.x
        return plans

    def compute_action(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        """The first planned action, on the box (the solver's ``1e-9`` tolerance clipped away)."""
        return ControlStep(clip(self.plan(obs)[:, 0], -1.0, 1.0))

    def __repr__(self) -> str:
        return f"LinearMPC(name={self.name!r}, horizon={self.horizon}, R={self.R}, dt={self.dt})"


__all__ = ["ACTIVE_SET_ITERATIONS", "DEFAULT_HORIZON", "LinearMPC", "box_qp_active_set", "condense", "zero_order_hold"]
