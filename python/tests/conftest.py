import gymnasium as gym
import pytest

import endonav


@pytest.fixture
def make():
    """gym.make on one small case (vasc01) unless told otherwise; closes what it made."""
    made = []

    def _make(**kw):
        kw.setdefault("cases", ["vasc01"])
        env = gym.make(endonav.ENV_ID, **kw)
        made.append(env)
        return env

    yield _make
    for e in made:
        e.close()
