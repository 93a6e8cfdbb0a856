"""Opt-in: Stable-Baselines3 SAC trains on the env, and the README's example runs as written.

torch is large, so this runs only with ENDONAV_TEST_SB3=1 and stable-baselines3 installed:

    pip install stable-baselines3
    ENDONAV_TEST_SB3=1 python -m pytest python/tests/test_sb3.py
"""

import os
import pathlib
import re

import pytest

if os.environ.get("ENDONAV_TEST_SB3") != "1":
    pytest.skip("SB3 smoke test is opt-in: set ENDONAV_TEST_SB3=1 (needs stable-baselines3)",
                allow_module_level=True)

sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")
# One torch thread: on a small shared machine two threads made the SAC run ~4× slower (326 s vs 75 s).
torch.set_num_threads(1)

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import endonav  # noqa: E402


def test_sb3_env_checker_and_sac_smoke_run():
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(endonav.ENV_ID, cases=["vasc01"])
    sb3_check_env(env.unwrapped)
    model = SAC("MlpPolicy", env, learning_starts=500, batch_size=64, seed=0, verbose=0)
    model.learn(total_timesteps=2000)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4,) and np.all(np.abs(action) <= 1)
    assert model.num_timesteps == 2000


def test_readme_example_runs_as_written(tmp_path, monkeypatch):
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    blocks = re.findall(r"<!-- python-example -->\s*```python\n(.*?)```", readme.read_text(), re.S)
    assert len(blocks) == 1, "README.md must hold one ```python block after <!-- python-example -->"
    code = blocks[0]
    assert len(code.strip().splitlines()) <= 12
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md example", "exec"), {})
