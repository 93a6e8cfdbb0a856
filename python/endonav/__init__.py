"""endonav: ICA-to-MCA micro-catheter and micro-guidewire navigation as a Gymnasium environment.

The task of Robertshaw et al. 2025 (mechanical thrombectomy, second stage), simulated by
endonav's Rust core (elastic-rod mechanics in rigid vessels; no SOFA). Importing the
package registers the Gymnasium id ``endonav/CerebralMT-v0``::

    import gymnasium as gym
    import endonav

    env = gym.make("endonav/CerebralMT-v0", cases=["vasc01"], reward="R1")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Units: millimetres, seconds, radians, newtons (in the info keys' names: ``tip_force_n``,
``path_length_mm``).
"""

import gymnasium as _gym

from ._endonav import (
    ACTION_LEN,
    BUILTIN_CASES,
    OBS_LEN,
    EndonavError,
    __version__,
    case_json,
    default_params,
    observation_layout,
)
from .env import ENV_ID, CerebralMTEnv, evaluate, expert_action

__all__ = [
    "ACTION_LEN",
    "BUILTIN_CASES",
    "ENV_ID",
    "OBS_LEN",
    "CerebralMTEnv",
    "EndonavError",
    "__version__",
    "case_json",
    "default_params",
    "evaluate",
    "expert_action",
    "observation_layout",
]

if ENV_ID not in _gym.registry:
    # No TimeLimit wrapper: the env truncates itself after `max_steps` (default 200) and
    # says why in info["truncation_reason"].
    _gym.register(id=ENV_ID, entry_point="endonav.env:CerebralMTEnv")
