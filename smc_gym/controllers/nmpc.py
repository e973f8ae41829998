"""Nonlinear model predictive control on the nominal model: CasADi's SQP method, warm-started by shifting.

The prediction model is the env's equations of motion (:func:`smc_gym.dynamics.accelerations_from_trig`,
written here once more in CasADi's symbols, without the disturbance: the controller knows only the
nominal plant and its model, ``lagrangian`` or ``thesis``), in the error coordinates
``e = [theta, theta_dot, x - x_d, x_dot - x_dot_d]`` the env observes (exact while the reference
does not accelerate: the equations do not depend on ``x``). One classical RK4 step per control
period ``dt`` with the force held over it (the env's zero-order hold).

Multiple shooting over ``N`` periods, the states ``e_0..e_N`` and actions ``a_0..a_{N-1}``
(``a = force / max_force``) the decision variables::

    min  sum_{k=0}^{N-1} (e_k' Q e_k + r a_k^2) + e_N' P e_N,   r = R max_force^2
    s.t. e_0 = measured,  e_{k+1} = RK4(e_k, a_k),  -1 <= a_k <= 1

with the weights and the terminal cost ``P`` of :class:`~smc_gym.controllers.mpc.LinearMPC` (the
DARE solution of the discrete linearisation): the two controllers pose the same problem, the one on
the linearisation, the other on the nonlinear model, so at small errors the first moves agree
(tests/test_nmpc.py) and they differ where the nonlinearity does.

Solver: CasADi's ``sqpmethod`` with its ``qrqp`` active-set QP solver and the exact Hessian, both
shipped in CasADi's wheel. Measured on this machine against IPOPT (CasADi's wheel has it too) on the
thesis's initial state, warm-started, 100 closed-loop steps, the same run: 7.1 ms against 29.8 ms
median per solve (load average 8.7, two cores), both converging to the same trajectory. An
interior-point method starts every solve from the interior and cannot reuse a warm start as well
as an active-set SQP, whose previous active set (the saturated stretch of the plan) is
mostly right again one step later.

Warm start by shifting (the per-env memory, one row per env): the previous solution advanced by one
period, its last state extended by the discrete LQR's move on the linearisation, and the measured
state put in place of the first. A fresh episode starts from the linear MPC's plan of its first
observation, rolled out on the linearisation. The memory is ``(n, 5 N + 4)`` floats, NaN where no
previous solution exists.

Per env, one solve after another: milliseconds per env-step, a different engineering proposition
from the sliding-mode laws' microseconds (``docs/controllers.md`` has the numbers).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import CartPoleParams, centrifugal_sign
from ..extras import require
from .base import STATE_CLIP, Controller, ControlStep, clip, env_attribute
from .lqr import DEFAULT_R
from .mpc import DEFAULT_HORIZON, LinearMPC

# The SQP's tolerances on the primal and dual infeasibility: far below the float32 resolution of the
# action the env receives.
SOLVER_TOL = 1e-8

# The SQP iterations per solve at most: warm-started in closed loop it converges in 2-5, a fresh
# episode from the linear MPC's plan in about 5; the cap bounds the time of a state it cannot
# bring back (the iterate's first move is still applied, and counted in ``failures``).
SQP_ITERATIONS = 20

# The SQP's statuses besides success that mean its iterate is the solution: a step too small to
# move it (at the optimum, the KKT residual's last digits are rounding: a third of the square
# wave's solves, with a flat stretch of the plan, end so).
CONVERGED_STATUSES = frozenset({"Search_Direction_Becomes_Too_Small"})


class NonlinearMPC(Controller):
    """Nonlinear MPC with the force bound as a constraint, on the nominal model (module docstring).

    Stateful: the memory is each env's previous solution (for the warm start), not a gain.

    Args:
        Q: state weight, (4, 4) symmetric positive semi-definite or 4 diagonal entries (default the LQR's).
        R: force weight in 1/N^2 (default the LQR's 0.01).
        horizon: prediction horizon in control periods (default 50: 0.5 s at ``dt = 0.01``, the
            pendulum's fall time; the linear MPC's, so that the two pose the same problem).
        model: the prediction model's equations, ``"lagrangian"`` or ``"thesis"`` (``from_env``
            takes the env's).
        params: nominal plant parameters (``from_env`` takes the env's nominal ones).
        dt: control period in s (the RK4 step). max_force: N, the force at action 1 (the bound).
        name: default ``"NMPC"``.

    Attributes:
        linear: the :class:`~smc_gym.controllers.mpc.LinearMPC` of the same weights and horizon (its
            ``P`` is the terminal cost; its plan starts a fresh episode's warm start).
        failures: how many solves did not report success from either start (their action is
            still the bounded iterate's first move); a count for the user, not part of any result.
    """

    name = "NMPC"
    stateful = True
    state_is_gain = False
    # About a thousand env-steps' worth of work per env-step (a 10-25 ms solve against a step's few
    # microseconds): the evaluation then gives each of its scenarios a job of its own
    # (smc_gym.report.scenario_groups), which parallel workers or a Ray cluster share.
    step_cost = 1000

    def __init__(self, Q: Any = None, R: float = DEFAULT_R, horizon: int = DEFAULT_HORIZON, *,
                 model: str = "lagrangian", params: CartPoleParams | None = None, dt: float = 0.01,
                 max_force: float = 50.0, name: str | None = None) -> None:
        super().__init__(params=params, dt=dt, max_force=max_force, name=name)
        self.linear = LinearMPC(Q, R, horizon, params=self.params, dt=self.dt, max_force=self.max_force)
        self.Q, self.R, self.horizon = self.linear.Q, self.linear.R, self.linear.horizon
        self.model = model
        self.sign = centrifugal_sign(model)
        self.memory_size = 5 * self.horizon + 4
        self.failures = 0
        self._solver: Any = None
        self._step: Any = None  # the RK4 step as a CasADi function, made with the solver
        with require("mpc", "NonlinearMPC"):
            import casadi  # noqa: F401

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> Controller:
        """A controller for ``env``: its ``dt``, ``max_force``, nominal parameters and model."""
        try:
            model = env_attribute(env, "model")
        except ValueError:  # an env of another kind: the default model
            model = "lagrangian"
        return super().from_env(env, **{"model": model, **overrides})

    def __getstate__(self) -> dict[str, Any]:
        # The CasADi solver is rebuilt where it is needed: it neither pickles nor has a stable digest.
        state = {**self.__dict__, "_solver": None}
        state["_step"] = None  # made with the solver
        return state

    # -------------------------------------------------------------- state

    def initial_state(self, n_envs: int) -> np.ndarray:
        """No previous solution: NaN rows (a fresh episode's warm start is the linear MPC's plan)."""
        return np.full((n_envs, self.memory_size), np.nan)

    def _prepare_state(self, state: Any, starts: np.ndarray | None, n: int) -> np.ndarray:
        if state is None:
            return self.initial_state(n)
        try:
            memory = np.array(state, dtype=np.float64)  # a copy: the caller's array is never changed
        except (TypeError, ValueError):
            raise ValueError(f"state must be None or a float array of shape ({n}, {self.memory_size}), "
                             f"got {state!r}") from None
        if memory.shape != (n, self.memory_size):
            raise ValueError(f"state must be None or of shape ({n}, {self.memory_size}) for {n} env(s) at horizon "
                             f"{self.horizon}, got shape {memory.shape}")
        if starts is not None and starts.any():
            memory[starts] = np.nan
        return memory

    # ------------------------------------------------------------ the law

    def solver(self) -> Any:
        """The CasADi ``sqpmethod`` solver of the multiple-shooting program, made at the first call."""
        if self._solver is None:
            self._solver = self._build()
        return self._solver

    def _build(self) -> Any:
        with require("mpc", "NonlinearMPC"):
            import casadi as ca
        p, N, F = self.params, self.horizon, self.max_force
        m_p, m_t, L, g = p.m_p, p.m_t, p.L, p.g

        def rate(e: Any, a: Any) -> Any:  # dynamics.accelerations_from_trig, disturbance-free
            s, c, spin, u = ca.sin(e[0]), ca.cos(e[0]), e[1] * e[1], F * a
            D = (4.0 / 3.0) * m_t - m_p * c * c
            theta_ddot = (m_t * g * s - m_p * L * s * c * spin + c * u) / (L * D)
            x_ddot = (self.sign * (4.0 / 3.0) * m_p * L * spin * s + m_p * g * s * c + (4.0 / 3.0) * u) / D
            return ca.vertcat(e[1], theta_ddot, e[3], x_ddot)

        e, a, h = ca.SX.sym("e", 4), ca.SX.sym("a"), self.dt
        k1 = rate(e, a)
        k2 = rate(e + 0.5 * h * k1, a)
        k3 = rate(e + 0.5 * h * k2, a)
        k4 = rate(e + h * k3, a)
        step = ca.Function("rk4", [e, a], [e + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)])
        self._step = step

        E, U, measured = ca.SX.sym("E", 4, N + 1), ca.SX.sym("U", 1, N), ca.SX.sym("measured", 4)
        r = self.R * F ** 2
        cost, gaps = 0, [E[:, 0] - measured]
        for k in range(N):
            cost += ca.bilin(self.Q, E[:, k], E[:, k]) + r * U[k] * U[k]
            gaps.append(step(E[:, k], U[k]) - E[:, k + 1])
        cost += ca.bilin(self.linear.P, E[:, N], E[:, N])
        program = {"x": ca.vertcat(ca.vec(E), ca.vec(U)), "f": cost, "g": ca.vertcat(*gaps), "p": measured}
        quiet = {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}
        return ca.nlpsol("nmpc", "sqpmethod", program, {
            "qpsol": "qrqp", "qpsol_options": quiet, "print_time": False, "print_header": False,
            "print_iteration": False, "print_status": False, "tol_pr": SOLVER_TOL, "tol_du": SOLVER_TOL,
            "max_iter": SQP_ITERATIONS, "error_on_fail": False,
            # An iterate that overflows is a failed solve, counted in failures; not a message per step.
            "show_eval_warnings": False})

    def _cold_guess(self, e: np.ndarray) -> np.ndarray:
        """A fresh episode's initial guess: the linear MPC's plan and its states on the linearisation."""
        actions = self.linear.plan(e[None, :])[0]
        states = [e]
        for a in actions:
            states.append(self.linear.Ad @ states[-1] + self.linear.Bd[:, 0] * a)
        return np.concatenate([np.ravel(states), actions])

    def _shifted(self, previous: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The previous solution one period on, the last state extended by the discrete LQR's move."""
        N = self.horizon
        states, actions = previous[:4 * (N + 1)].reshape(N + 1, 4), previous[4 * (N + 1):]
        last = states[-1]
        tail = float(np.clip(-self.linear.K @ last, -1.0, 1.0))
        states = np.vstack([e, states[2:], self.linear.Ad @ last + self.linear.Bd[:, 0] * tail])
        return np.concatenate([states.ravel(), actions[1:], [tail]])

    def solve(self, e: np.ndarray, previous: np.ndarray) -> np.ndarray:
        """One env's solution (the flat ``[e_0..e_N, a_0..a_{N-1}]``) for its error ``e`` and its
        previous solution (NaN: none).

        The shifted previous solution is the first guess; where the SQP fails from it (a square
        wave's jump moves ``x - x_d`` by metres between two steps, so the shifted plan starts far
        from the measurement), a second solve starts from the linear MPC's plan."""
        fresh = np.isnan(previous).any()
        solution, success = self._solve_from(self._cold_guess(e) if fresh else self._shifted(previous, e), e)
        if not success and not fresh:
            solution, success = self._solve_from(self._cold_guess(e), e)
        if not success:
            self.failures += 1
        if not np.all(np.isfinite(solution)):  # no usable iterate: the linear MPC's plan instead
            solution = self._cold_guess(e)
        return solution

    def _solve_from(self, guess: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, bool]:
        solver, N = self.solver(), self.horizon
        n_states = 4 * (N + 1)
        lower = np.concatenate([np.full(n_states, -np.inf), -np.ones(N)])
        upper = np.concatenate([np.full(n_states, np.inf), np.ones(N)])
        out = solver(x0=guess, p=e, lbx=lower, ubx=upper, lbg=0.0, ubg=0.0)
        stats = solver.stats()
        return np.asarray(out["x"], dtype=np.float64).ravel(), bool(stats["success"]) or \
            stats["return_status"] in CONVERGED_STATUSES

    def compute_action(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        """Each env's first planned move (one solve per env), on the box, and its solution as memory."""
        assert memory is not None
        e = clip(obs, -STATE_CLIP, STATE_CLIP)
        solutions = np.stack([self.solve(e[i], memory[i]) for i in range(e.shape[0])]) if e.shape[0] \
            else np.zeros((0, self.memory_size))
        action = clip(solutions[:, 4 * (self.horizon + 1)], -1.0, 1.0)
        return ControlStep(action, solutions)

    def _checked_step(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        # The base class's check expects an (n,) memory; this one is (n, 5 N + 4).
        return self.compute_action(obs, memory)

    def __repr__(self) -> str:
        return (f"NonlinearMPC(name={self.name!r}, horizon={self.horizon}, R={self.R}, model={self.model!r}, "
                f"dt={self.dt})")


__all__ = ["CONVERGED_STATUSES", "SOLVER_TOL", "SQP_ITERATIONS", "NonlinearMPC"]
