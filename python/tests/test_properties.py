"""Property tests (hypothesis): the Python API never aborts or hangs on bad input.

Random actions (NaN, inf, huge values, wrong shapes and dtypes, non-numbers), random keyword
arguments and physics settings, and mutated case files: each call either works (and the env
then resets, steps and renders) or raises an ``Exception``. A Rust panic reaches Python as
``pyo3_runtime.PanicException``, a ``BaseException`` but not an ``Exception``, so it fails
these tests; an abort kills the pytest process and fails the run. Every example has a
deadline, so a call that loops for long is reported too. Examples are seeded (derandomized),
so a failure reproduces.
"""

import json
import math
import os
import tempfile
import threading

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import endonav

SETTINGS = settings(
    max_examples=100,
    deadline=20_000,  # ms per example
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)

_ENV = {}


def shared_env():
    """One env per test process (hypothesis examples must not build a case each)."""
    if "env" not in _ENV:
        _ENV["env"] = endonav.CerebralMTEnv(cases=["vasc01"], max_steps=20, render_mode="rgb_array",
                                            render_width=320)
    return _ENV["env"]


def exercise(env, steps=2):
    """A constructed env must reset, step and render without trouble."""
    obs, info = env.reset(seed=0)
    assert np.all(np.isfinite(obs))
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(np.array([1.0, 0.2, 1.0, -0.3], np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        if term or trunc:
            break
    if env.render_mode == "rgb_array":
        frame = env.render()
        assert frame.ndim == 3 and frame.shape[2] == 3


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
scalars = st.one_of(floats, st.integers(-(2**70), 2**70), st.booleans(), st.text(max_size=5),
                    st.none())


@st.composite
def actions(draw):
    kind = draw(st.sampled_from(["float32", "float64", "int64", "bool", "object", "list",
                                 "scalar", "nested"]))
    shape = draw(st.lists(st.integers(0, 5), min_size=0, max_size=3).map(tuple))
    if kind in ("float32", "float64"):
        n = int(np.prod(shape)) if shape else 1
        values = draw(st.lists(floats, min_size=n, max_size=n))
        return np.array(values, dtype=np.float64).astype(kind).reshape(shape)
    if kind == "int64":
        return np.array(draw(st.lists(st.integers(-(2**62), 2**62), min_size=4, max_size=4)))
    if kind == "bool":
        return np.array(draw(st.lists(st.booleans(), min_size=0, max_size=6)))
    if kind == "object":
        return np.array(draw(st.lists(scalars, min_size=4, max_size=4)), dtype=object)
    if kind == "list":
        return draw(st.lists(scalars, min_size=0, max_size=6))
    if kind == "nested":
        return draw(st.lists(st.lists(floats, max_size=4), max_size=3))
    return draw(scalars)


@SETTINGS
@given(actions())
def test_any_action_steps_or_raises(action):
    env = shared_env()
    env.reset(seed=1)
    try:
        obs, reward, term, trunc, info = env.step(action)
    except Exception:
        pass
    else:
        assert obs.shape == (endonav.OBS_LEN,) and np.all(np.isfinite(obs))
        assert math.isfinite(reward)
    # Whatever happened, the env is still usable.
    exercise(env, steps=1)


_PHYSICS_KEYS = sorted(endonav.default_params()["physics"].keys()) + ["preset", "bogus"]
_SOLVER_KEYS = sorted(endonav.default_params()["physics"]["solver"].keys())

physics_values = st.one_of(
    floats,
    st.integers(-(2**40), 2**40),
    st.sampled_from(["paper", "steve-dualdevice", "straight-catheter", "echelon10-90",
                     "synchro14-j", "nope"]),
    st.dictionaries(st.sampled_from(["young_modulus_mpa", "outer_diameter_mm", "length_mm",
                                     "inner_diameter_mm", "tip", "x"]), floats, max_size=3),
)


@st.composite
def kwargs(draw):
    k = {}
    if draw(st.booleans()):
        k["cases"] = draw(st.one_of(
            st.just(["vasc01"]), st.just("vasc02"), st.lists(st.text(max_size=8), max_size=2),
            st.integers(), st.just([]), st.just(["vasc01", "vasc01"])))
    else:
        k["cases"] = ["vasc01"]
    for key, strat in [
        ("side", st.one_of(st.sampled_from(["left", "right", "both", "up", ""]), scalars)),
        ("reward", st.one_of(st.sampled_from(["r1", "R4", "r2", "R9"]), scalars)),
        ("augmentation", st.one_of(st.booleans(), st.dictionaries(
            st.sampled_from(["enabled", "height_range", "width_range", "z"]),
            st.one_of(st.booleans(), st.lists(floats, max_size=3), floats), max_size=3), scalars)),
        ("targets", st.one_of(st.sampled_from(["all", "experiment1_eval", "most"]),
                              st.lists(st.integers(-3, 12), max_size=4), scalars)),
        ("max_steps", st.one_of(st.integers(-5, 10**12), floats)),
        ("force_threshold_n", floats),
        ("physics", st.one_of(
            st.dictionaries(st.sampled_from(_PHYSICS_KEYS), physics_values, max_size=3),
            st.fixed_dictionaries({"solver": st.dictionaries(
                st.sampled_from(_SOLVER_KEYS), st.one_of(floats, st.integers(-3, 10**9),
                                                         st.booleans()), max_size=2)}),
            scalars)),
        ("params", st.one_of(st.dictionaries(st.text(max_size=12), scalars, max_size=2),
                             scalars)),
        ("render_mode", st.sampled_from([None, "rgb_array", "human"])),
        ("render_width", st.one_of(st.integers(-10, 10_000), floats, st.text(max_size=3))),
    ]:
        if draw(st.integers(0, 3)) == 0:
            k[key] = draw(strat)
    if k.get("max_steps") is not None and isinstance(k["max_steps"], int):
        # A valid huge limit is fine but the exercise below only takes a few steps.
        pass
    return k


def test_any_keywords_build_a_working_env_or_raise():
    outcomes = {"built": 0, "refused": 0}

    @SETTINGS
    @given(kwargs())
    def prop(kw):
        try:
            env = endonav.CerebralMTEnv(**kw)
        except Exception:
            outcomes["refused"] += 1
            return
        outcomes["built"] += 1
        try:
            env.reset(seed=0)
            for _ in range(2):
                obs, reward, term, trunc, info = env.step(
                    np.array([1.0, 0.0, 1.0, 0.0], np.float32))
                assert np.all(np.isfinite(obs)) and math.isfinite(reward)
                if term or trunc:
                    break
            if env.render_mode == "rgb_array":
                env.render()
        except Exception:
            # Settings that only fail once the episode runs (e.g. a solver that cannot
            # converge) must fail as exceptions too.
            pass
        env.close()

    prop()
    # Not vacuous: some examples build an env, some are refused.
    assert outcomes["built"] >= 10 and outcomes["refused"] >= 10, outcomes


_CASE = endonav.case_json("vasc01")


@st.composite
def mutated_case(draw):
    text = _CASE
    kind = draw(st.sampled_from(["truncate", "flip", "value", "delete", "garbage"]))
    if kind == "truncate":
        return text[: draw(st.integers(0, len(text)))]
    if kind == "flip":
        b = bytearray(text.encode())
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(b) - 1))
            b[i] ^= 1 << draw(st.integers(0, 7))
        return bytes(b)
    if kind == "garbage":
        return draw(st.binary(max_size=200))
    doc = json.loads(text)

    def paths(node, prefix=()):
        if isinstance(node, dict):
            for k, v in node.items():
                yield prefix + (k,)
                yield from paths(v, prefix + (k,))
        elif isinstance(node, list) and node:
            for i in {0, len(node) - 1}:
                yield prefix + (i,)
                yield from paths(node[i], prefix + (i,))

    all_paths = list(paths(doc))
    path = draw(st.sampled_from(all_paths))
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    if kind == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(st.one_of(
            st.floats(allow_nan=False, allow_infinity=False), st.integers(-(2**63), 2**64),
            st.text(max_size=4), st.none(), st.lists(st.integers(-2, 3), max_size=3),
            st.just({})))
    return json.dumps(doc)


@SETTINGS
@given(mutated_case())
def test_mutated_case_files_load_or_raise_naming_the_file(content):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "mutant_case.json")
        with open(path, "wb") as f:
            f.write(content if isinstance(content, bytes) else content.encode())
        try:
            env = endonav.CerebralMTEnv(cases=[path], max_steps=5)
        except endonav.EndonavError as e:
            assert "mutant_case.json" in str(e), str(e)
            return
        try:
            exercise(env)
        except Exception:
            pass
        env.close()


def test_one_env_used_from_several_threads_stays_safe():
    """Concurrent calls on one env object: each works or raises, nothing crashes, and the
    env is usable afterwards (the Rust core is behind a lock)."""
    env = endonav.CerebralMTEnv(cases=["vasc01"], max_steps=30, render_mode="rgb_array",
                                render_width=320)
    env.reset(seed=0)
    errors = []

    def work(k):
        for i in range(15):
            try:
                if i % 5 == 4:
                    env.reset(seed=k * 100 + i)
                elif i % 7 == 6:
                    env.render()
                else:
                    env.step(np.array([1.0, 0.5 * k - 1, 1.0, 0.0], np.float32))
            except Exception as e:  # e.g. "episode ended": fine, it is an exception
                errors.append(type(e).__name__)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
        assert not t.is_alive(), "a thread hung"
    exercise(env)
