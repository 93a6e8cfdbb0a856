"""The Gymnasium environment over endonav's Rust core.

Why a thin Python class: Gymnasium's contract (spaces, ``np_random`` seeding, render
modes, the checker) is Python; the task itself (observations, rewards, termination,
metrics, physics) is the Rust ``env`` crate, reached through ``endonav._endonav.Core``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Optional, Sequence, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _endonav

ENV_ID = "endonav/CerebralMT-v0"

_REWARDS = ("r1", "r2", "r3", "r4", "r5", "r6")
_TARGET_PRESETS = ("all", "experiment1_train", "experiment1_eval", "m2_superior", "m2_inferior",
                   "aca")


def _overrides(
    cases, side, reward, augmentation, targets, max_steps, force_threshold_n, irl_models,
    physics, params
) -> dict:
    """The keyword arguments as `EnvParams` overrides (TOML key names and units)."""
    o: dict = {}
    if cases is not None:
        if isinstance(cases, (str, os.PathLike)):
            cases = [cases]
        cases = [os.fspath(c) for c in cases]
        if not cases:
            raise _endonav.EndonavError("cases: needs at least one case")
        o["cases"] = cases
    if side is not None:
        s = str(side).lower()
        sides = {"both": ["right", "left"], "left": ["left"], "l": ["left"],
                 "right": ["right"], "r": ["right"]}
        if s not in sides:
            raise _endonav.EndonavError(
                f"side must be 'left', 'right' or 'both', is {side!r}")
        o["sides"] = sides[s]
    if reward is not None:
        r = str(reward).lower()
        if r not in _REWARDS:
            raise _endonav.EndonavError(
                f"reward must be one of R1 … R6, is {reward!r}")
        o["reward"] = r
    if augmentation is not None:
        if isinstance(augmentation, bool):
            o["augmentation"] = {"enabled": augmentation}
        elif isinstance(augmentation, dict):
            o["augmentation"] = dict(augmentation)
        else:
            raise _endonav.EndonavError(
                "augmentation must be a bool or a dict with enabled/height_range/width_range")
    if targets is not None:
        if isinstance(targets, str):
            if targets not in _TARGET_PRESETS:
                raise _endonav.EndonavError(
                    f"targets must be one of {_TARGET_PRESETS} or a list of indices 0–9, "
                    f"is {targets!r}")
            o["targets"] = targets
        else:
            try:
                ix = [int(i) for i in targets]
            except (TypeError, ValueError):
                raise _endonav.EndonavError(
                    f"targets must be a preset name or a list of indices 0–9, is {targets!r}"
                ) from None
            if any(i < 0 for i in ix):
                raise _endonav.EndonavError(f"targets: negative index in {ix}")
            o["targets"] = {"indices": ix}
    if max_steps is not None:
        o["max_steps"] = int(max_steps)
    if force_threshold_n is not None:
        o["force_threshold_n"] = float(force_threshold_n)
    if irl_models is not None:
        if not isinstance(irl_models, dict):
            raise _endonav.EndonavError(
                "irl_models must be a dict {'right': path, 'left': path} (either may be left out)")
        unknown = set(irl_models) - {"right", "left"}
        if unknown:
            raise _endonav.EndonavError(
                f"irl_models: unknown side(s) {sorted(unknown)} (the sides are 'right' and 'left')")
        o["irl_models"] = {
            k: (None if v is None else os.fspath(v)) for k, v in irl_models.items()
        }
    if physics is not None:
        if not isinstance(physics, dict):
            raise _endonav.EndonavError(
                "physics must be a dict of physics settings (the [physics] table of a task "
                "file: preset, friction, guidewire, catheter, mesh, solver, ...)")
        o["physics"] = dict(physics)
    if params:
        for k, v in params.items():
            if k in o and isinstance(o[k], dict) and isinstance(v, dict):
                o[k] = {**o[k], **v}
            else:
                o[k] = v
    return o


class CerebralMTEnv(gym.Env):
    """Steer a micro-catheter and micro-guidewire from the ICA to an MCA target.

    Spaces (see the Rust ``env`` crate's docs for the per-element tables):

    * action ``Box(-1, 1, (4,), float32)``: catheter translation (×40 mm/s), catheter
      rotation (×180 °/s), guidewire translation, guidewire rotation; held for 1/7.5 s.
    * observation ``Box(-1, 1, (30,), float32)``: projected tracking points of both
      devices (now and one step before), the target, the previous action.

    ``terminated``: the guidewire tip is within 5 mm of the target. ``truncated``: after
    ``max_steps`` steps (default 200), at a vessel end, or when the simulator fails
    (``info["truncation_reason"]``).

    Keyword arguments (all optional; defaults are the paper's experiment 2 training set-up):
        cases: built-in names (``vasc01`` … ``vasc12``) or case JSON paths; one or a list.
        side: ``"left"``, ``"right"`` or ``"both"``.
        reward: ``"R1"`` (dense path-length reward), ``"R2"`` (the learned IRL reward of
            the episode's side), ``"R3"`` (R1 + 0.001·R2), or ``"R4"``/``"R5"``/``"R6"``
            (R1/R2/R3 with the tip-force penalty above ``force_threshold_n``). R2, R3, R5
            and R6 need ``irl_models``.
        irl_models: ``{"right": path, "left": path}``: the reward model of each side
            (files or directories written by ``endonav irl train``; docs/irl.md), needed
            by R2, R3, R5 and R6 for every side the env uses.
        augmentation: ``True`` for the paper's height/width scaling 0.7–1.3 at each reset,
            or a dict (``enabled``, ``height_range``, ``width_range``).
        targets: ``"all"``, ``"experiment1_train"`` (0, 2, 4, 6, 8),
            ``"experiment1_eval"`` (1, 3, 5, 7, 9) or a list of indices 0–9.
        seed: seed of the first ``reset()`` when that is called without one.
        max_steps (alias max_episode_steps): the env's own step limit. Through
            ``gymnasium.make``, ``max_episode_steps=`` instead adds Gymnasium's TimeLimit
            wrapper on top (which does not fill ``truncation_reason``).
        force_threshold_n: R4–R6's force threshold, N (default 0.0296, the paper's rule on
            the expert's demonstrations: docs/demonstrations.md).
        physics: dict of device-mechanics settings, the ``[physics]`` table of a task file:
            ``preset`` (a scene, e.g. ``"steve-dualdevice"``), ``friction``, ``guidewire`` /
            ``catheter`` (a device preset name or every field), ``mesh``, ``solver``, ...;
            unset fields come from the preset (``paper`` by default). See docs/devices.md.
        config: path to a task TOML file (as ``endonav ... --task``); keywords override it.
        params: dict of further ``EnvParams`` fields (TOML names and units).
        render_mode: ``None`` or ``"rgb_array"``; render_width: image width, px.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 7.5}

    def __init__(
        self,
        cases: Optional[Union[str, Sequence[str]]] = None,
        side: Optional[str] = None,
        reward: Optional[str] = None,
        augmentation: Optional[Union[bool, dict]] = None,
        targets: Optional[Union[str, Sequence[int]]] = None,
        seed: Optional[int] = None,
        max_steps: Optional[int] = None,
        max_episode_steps: Optional[int] = None,
        force_threshold_n: Optional[float] = None,
        irl_models: Optional[dict] = None,
        physics: Optional[dict] = None,
        config: Optional[Union[str, os.PathLike]] = None,
        params: Optional[dict] = None,
        render_mode: Optional[str] = None,
        render_width: int = 640,
    ):
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise _endonav.EndonavError(
                f"render_mode must be None or 'rgb_array', is {render_mode!r}")
        if max_steps is not None and max_episode_steps is not None and max_steps != max_episode_steps:
            raise _endonav.EndonavError(
                f"max_steps ({max_steps}) and max_episode_steps ({max_episode_steps}) differ")
        if max_steps is None:
            max_steps = max_episode_steps
        toml_text = None
        if config is not None:
            with open(config, encoding="utf-8") as f:
                toml_text = f.read()
        overrides = _overrides(
            cases, side, reward, augmentation, targets, max_steps, force_threshold_n,
            irl_models, physics, params
        )
        self._core = _endonav.Core(toml_text, json.dumps(overrides))
        self.render_mode = render_mode
        try:
            self.render_width = int(render_width)
        except (TypeError, ValueError, OverflowError):
            raise _endonav.EndonavError(
                f"render_width must be an integer number of pixels, is {render_width!r}") from None
        if not 200 <= self.render_width <= 4096:
            # The figure needs at least 200 px per panel (anatomy::render::MIN_PANEL_WIDTH_PX).
            raise _endonav.EndonavError(
                f"render_width must be 200–4096 px, is {self.render_width}")
        olo, ohi = self._core.observation_bounds()
        alo, ahi = self._core.action_bounds()
        self.observation_space = spaces.Box(
            np.asarray(olo, dtype=np.float32), np.asarray(ohi, dtype=np.float32),
            dtype=np.float32)
        self.action_space = spaces.Box(
            np.asarray(alo, dtype=np.float32), np.asarray(ahi, dtype=np.float32),
            dtype=np.float32)
        self._first_seed = seed
        self._reset_once = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Start an episode: ``(obs, info)``. With ``seed``, the episode (case, side,
        target, initial rotations, scaling) is the seed's, bit for bit; without, the env's
        stream continues (the very first unseeded reset uses the constructor's ``seed``,
        else one drawn from ``np_random``).

        ``options={"episode": {...}}`` starts a given episode instead, for systematic
        evaluation: ``case`` (a name from ``cases``) or ``case_index``, ``side``
        (``"left"``/``"right"``), ``target_index`` (0–9), and optionally
        ``catheter_rotation_rad``, ``guidewire_rotation_rad`` (default 0),
        ``height_scale``, ``width_scale`` (default 1). The random stream is untouched."""
        options = dict(options or {})
        episode = options.pop("episode", None)
        if options:
            raise _endonav.EndonavError(
                f"unknown reset options {sorted(options)} (known: 'episode')")
        super().reset(seed=seed)
        if episode is not None:
            self._reset_once = True
            return self._core.reset_to(json.dumps(self._episode_spec(episode)))
        rust_seed = seed
        if rust_seed is None and not self._reset_once:
            rust_seed = self._first_seed
            if rust_seed is None:
                rust_seed = int(self.np_random.integers(0, 2**63))
        self._reset_once = True
        return self._core.reset(None if rust_seed is None else int(rust_seed))

    def _episode_spec(self, episode: dict) -> dict:
        spec = {"catheter_rotation_rad": 0.0, "guidewire_rotation_rad": 0.0,
                "height_scale": 1.0, "width_scale": 1.0}
        episode = dict(episode)
        if "case" in episode:
            name = episode.pop("case")
            cases = self._core.params()["cases"]
            if name not in cases:
                raise _endonav.EndonavError(
                    f"episode case {name!r} is not among this env's cases {cases}")
            spec["case_index"] = cases.index(name)
        spec.update(episode)
        return spec

    def step(self, action):
        """One control step: ``(obs, reward, terminated, truncated, info)``."""
        a = np.asarray(action, dtype=np.float64)
        return self._core.step(a)

    def render(self):
        """With ``render_mode="rgb_array"``: the fluoroscopy-like view, uint8 (H, W, 3)."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; make the env with "
                "render_mode='rgb_array'")
            return None
        return self._core.render(self.render_width)

    def expert_action(self) -> np.ndarray:
        """The scripted expert's next action (see :func:`expert_action`)."""
        return self._core.expert_action().astype(np.float32)

    def episode_metrics(self) -> Optional[dict]:
        """The finished episode's metrics (paper's metrics), or None while it runs."""
        return self._core.episode_metrics()

    def env_params(self) -> dict:
        """The task parameters in use (TOML names and units)."""
        return self._core.params()

    def evaluate(self, controller: str = "expert", episodes: int = 10, seed: int = 0,
                 baselines: bool = False) -> dict:
        """The evaluation protocol of ``endonav eval`` on this env's task (see
        :func:`evaluate`)."""
        return self._core.evaluate(controller, int(episodes), int(seed), bool(baselines))

    def env_params_toml(self) -> str:
        """The task parameters in use as TOML text, readable by the ``endonav`` CLI."""
        return self._core.params_toml()


def expert_action(env: gym.Env) -> np.ndarray:
    """The scripted expert's action for ``env``'s current state (float32, shape (4,)).

    The expert reads privileged state (the route to the target, the guidewire's 3D shape)
    and keeps its own state over the episode, so call it once before every ``step`` to
    follow it; it restarts at every ``reset``. Works through wrappers (``gym.make``).
    """
    base = env.unwrapped
    if not isinstance(base, CerebralMTEnv):
        raise TypeError(f"expert_action needs an endonav env, got {type(base).__name__}")
    return base.expert_action()


def evaluate(env: gym.Env, controller: str = "expert", episodes: int = 10, seed: int = 0,
             baselines: bool = False) -> dict:
    """Evaluate a scripted controller on ``env``'s task by the protocol of ``endonav eval``.

    ``episodes`` per case from the schedule of base seed ``seed`` (sides alternate, targets
    cycle through the configured subset, initial rotations from each episode's seed), run
    by ``controller`` (``"expert"``, ``"random"``, ``"push"`` or ``"wire-lead"``) and, with
    ``baselines``, by the baselines (``random``, ``push``, ``wire-lead``: the list
    ``env::evaluation::BASELINES``) on the same episodes; ``env`` itself is left
    untouched. Returns the report ``endonav eval --json`` prints: ``overall``,
    ``per_case`` keyed by case key (the case's name, or ``name#k`` when several cases
    share a name), ``cases`` (each key's name and source), ``baselines``, ``seed``, ``env``.
    """
    base = env.unwrapped
    if not isinstance(base, CerebralMTEnv):
        raise TypeError(f"evaluate needs an endonav env, got {type(base).__name__}")
    return base.evaluate(controller, episodes, seed, baselines)
