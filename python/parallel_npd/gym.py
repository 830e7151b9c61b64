"""A Gymnasium environment: bring the end effector of a redundantly actuated parallel robot (a
point robot's end effector, or a platform robot's platform) to a target with actuator torques.

``gymnasium.make("parallel_npd/ReachTarget-v0")`` (registered when this module is imported).

- **Action**: the actuator torques, N m, one per actuator, within the scene's
  ``controller.torque_limit`` (``torque_limit`` here when the scene has none; default 5 N m),
  held for ``action_period`` s (default 10 ms: ten 1 ms control periods).
- **Observation**: ``[X (D), X' (D), q (2N), q' (2N), X_d (D)]`` (m, m/s, rad, rad/s, m), float64,
  with ``D = 2`` for a point robot and ``D = 3`` (``X = (x, y, psi)``, rad and rad/s on the third)
  for a platform robot (``scene="four_rrr"``).
- **Reward**: ``-|X_d - X| / 0.01 - 1e-3 * |tau|^2`` per step (the distance in centimetres, a
  platform's ``|(x~, y~, L psi~)|`` in the task metric, and a small torque cost); ``-100`` on the
  step a fault ends the episode.
- **Termination**: a fault of the simulation (near a singular pose per the scene's
  ``[limits]``, an unreachable pose, a non-finite state) ends the episode (``terminated``);
  ``max_steps`` steps (default 200: 2 s) truncate it. ``info`` has ``error_m`` and ``fault``.
- **Reset**: the start and the target positions are drawn uniformly in discs of ``start_radius``
  and ``target_radius`` (m) about the scene's start (a platform's orientation kept at the
  start's), from ``reset(seed=...)``: reproducible.
- **Render**: ``render_mode="rgb_array"`` draws the robot (a 256 x 256 RGB array, no display).

``reference_episode(env, seed)`` runs the scene's own law (the neural PD for ``"tuned"``) on
the episode ``reset(seed=seed)`` starts, scored the same way: what a learned policy has to
beat. ``pd_gravity_policy(env)`` is a scripted policy from the observation alone.
"""

from __future__ import annotations

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError(
        "parallel_npd.gym needs gymnasium: pip install 'gymnasium>=1.0'"
    ) from e

from ._native import Scene, SceneError, Sim

__all__ = ["ReachTarget", "pd_gravity_policy", "reference_episode"]


class ReachTarget(gymnasium.Env):
    """Reach a target with the end effector (see the module's documentation)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        scene: str = "tuned",
        model: str = "analytic",
        max_steps: int = 200,
        action_period: float = 0.01,
        start_radius: float = 0.02,
        target_radius: float = 0.03,
        torque_limit: float = 5.0,
        render_mode: str | None = None,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self._scene = scene if isinstance(scene, Scene) else Scene.open(scene)
        self._sim = Sim(self._scene, model=model, law="external")
        dt, control = self._sim.timing
        self._substeps = max(1, round(action_period / dt))
        self.max_steps = int(max_steps)
        self._centre = np.array(self._scene.x0, dtype=np.float64)
        self._dim = len(self._centre)
        self._scale = np.array(self._scene.robot.task_scale(), dtype=np.float64)
        self._radii = (float(start_radius), float(target_radius))
        limits = np.array(self._sim.torque_limits, dtype=np.float64)
        limits[~np.isfinite(limits)] = torque_limit
        self._limits = limits
        m = len(limits)
        n_obs = 3 * self._dim + 4 * m
        self.action_space = spaces.Box(-limits.astype(np.float32), limits.astype(np.float32), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        self._robot = self._scene.robot.description()
        self._target = self._centre.copy()
        self._steps = 0

    def _disc(self, radius: float) -> np.ndarray:
        r = radius * np.sqrt(self.np_random.uniform())
        a = self.np_random.uniform(0.0, 2.0 * np.pi)
        step = np.zeros(self._dim)
        step[:2] = r * np.array([np.cos(a), np.sin(a)])
        return self._centre + step

    def _error(self, x: np.ndarray) -> float:
        return float(np.linalg.norm((self._target - x) * self._scale))

    def _observation(self) -> np.ndarray:
        state = self._sim.state()
        return np.concatenate([state, self._target]).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        for _ in range(100):
            x0, target = self._disc(self._radii[0]), self._disc(self._radii[1])
            try:
                self._sim.reset(x=x0.tolist(), xdot=[0.0] * self._dim, target=target.tolist())
            except SceneError:
                continue  # out of reach or too near a singular pose: draw again
            self._target = target
            self._steps = 0
            return self._observation(), {"error_m": self._error(x0), "fault": None}
        raise RuntimeError("no reachable start and target in 100 draws: smaller radii?")

    def step(self, action):
        tau = np.clip(np.asarray(action, dtype=np.float64), -self._limits, self._limits)
        ok = self._sim.step(tau, steps=self._substeps)
        self._steps += 1
        obs = self._observation()
        error = self._error(obs[: self._dim])
        fault = self._sim.fault
        if not ok:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            return obs, -100.0, True, False, {"error_m": error, "fault": fault}
        reward = -error / 0.01 - 1e-3 * float(tau @ tau)
        truncated = self._steps >= self.max_steps
        return obs, reward, False, truncated, {"error_m": error, "fault": None}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return _draw(self._robot, self._sim.state(), self._target, self._dim)


def _draw(robot: dict, state: np.ndarray, target: np.ndarray, dim: int, size: int = 256) -> np.ndarray:
    """The robot as a picture: bases, links, the end effector (a platform through its attachment
    points) and the target."""
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    branches = robot["branches"]
    bases = np.array([b["base"] for b in branches])
    lo, hi = bases.min(axis=0) - 0.12, bases.max(axis=0) + 0.12
    scale = (size - 1) / float(max(hi - lo))

    def pixel(p):
        u = (np.asarray(p) - lo) * scale
        return int(round(u[0])), int(round(size - 1 - u[1]))

    def line(p, q, colour):
        (x0, y0), (x1, y1) = pixel(p), pixel(q)
        n = max(abs(x1 - x0), abs(y1 - y0), 1)
        xs = np.clip(np.round(np.linspace(x0, x1, n + 1)).astype(int), 0, size - 1)
        ys = np.clip(np.round(np.linspace(y0, y1, n + 1)).astype(int), 0, size - 1)
        for dx in (0, 1):
            img[ys, np.clip(xs + dx, 0, size - 1)] = colour

    def dot(p, colour, r=3):
        x, y = pixel(p)
        img[max(0, y - r): y + r + 1, max(0, x - r): x + r + 1] = colour

    n = len(branches)
    x = state[:2]
    theta = state[2 * dim: 2 * dim + n]
    psi = state[2] if dim == 3 else 0.0
    rot = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    tips = [x + rot @ np.array(b.get("attach", [0.0, 0.0])) for b in branches]
    for b, th, tip in zip(branches, theta, tips):
        base = np.array(b["base"])
        elbow = base + b["a"] * np.array([np.cos(th), np.sin(th)])
        line(base, elbow, (40, 90, 200))
        line(elbow, tip, (90, 150, 230))
        dot(base, (0, 0, 0))
    if dim == 3:
        for p, q in zip(tips, tips[1:] + tips[:1]):
            line(p, q, (20, 160, 60))
    dot(target[:2], (220, 40, 40), 4)
    dot(x, (20, 160, 60), 3)
    return img


def reference_episode(env: ReachTarget, seed: int) -> dict:
    """The scene's own law (the neural PD for ``"tuned"``) on the episode ``env.reset(seed=seed)``
    would start: the same start, target, action period, reward and limits, the law acting
    instead of an agent. Returns ``{"return": float, "final_error_m": float, "steps": int,
    "fault": None or str}``: the score a learned policy has to beat."""
    base = env.unwrapped
    base.reset(seed=seed)
    x0 = base._sim.state()[: base._dim]
    law = Sim(base._scene, law="scene")
    law.reset(x=x0.tolist(), xdot=[0.0] * base._dim, target=base._target.tolist())
    total, steps, error = 0.0, 0, float("nan")
    for steps in range(1, base.max_steps + 1):
        ok = law.step(steps=base._substeps)
        obs = law.observation()
        error = base._error(obs["x"])
        if not ok:
            return {"return": total - 100.0, "final_error_m": error, "steps": steps, "fault": law.fault}
        tau = np.asarray(obs["tau"])
        total += -error / 0.01 - 1e-3 * float(tau @ tau)
    return {"return": total, "final_error_m": error, "steps": steps, "fault": None}


def pd_gravity_policy(env: ReachTarget, kp: float = 400.0, kd: float = 10.0):
    """A scripted policy from the observation alone: PD plus the estimated model's gravity in
    task space (eq. 14's idea, damped in task space; the gains act in the task metric, so on a
    platform's ``L psi``), resolved into torques by least norm."""
    base = env.unwrapped
    robot = base._scene.estimated
    d = base._dim
    scale2 = base._scale ** 2

    def policy(obs: np.ndarray) -> np.ndarray:
        x, xdot, target = obs[:d], obs[d:2 * d], obs[-d:]
        _, _, g = robot.MCG(x)
        force = scale2 * (kp * (target - x) - kd * xdot) + g
        tau = robot.resolve(x, force)
        return np.clip(tau, -base._limits, base._limits).astype(np.float32)

    return policy


gymnasium.register(id="parallel_npd/ReachTarget-v0", entry_point=ReachTarget)
