"""The endonav Gymnasium env: API conformance, determinism, errors, render, expert."""

import json
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import endonav

PLAIN = (bool, int, float, str, type(None))


def test_import_registers_the_id():
    assert endonav.ENV_ID == "endonav/CerebralMT-v0"
    assert endonav.ENV_ID in gym.registry
    assert endonav.BUILTIN_CASES[0] == "vasc01" and len(endonav.BUILTIN_CASES) == 12
    assert len(endonav.observation_layout()) == endonav.OBS_LEN == 30


def test_check_env_passes_without_warnings(make):
    env = make(render_mode="rgb_array", render_width=200)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    msgs = [str(w.message) for w in caught]
    assert msgs == [], msgs


def test_spaces_are_the_documented_boxes(make):
    env = make()
    o, a = env.observation_space, env.action_space
    assert isinstance(o, gym.spaces.Box) and isinstance(a, gym.spaces.Box)
    assert o.shape == (30,) and a.shape == (4,)
    assert o.dtype == np.float32 and a.dtype == np.float32
    assert np.all(o.low == -1) and np.all(o.high == 1)
    assert np.all(a.low == -1) and np.all(a.high == 1)
    obs, _ = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (30,) and obs in o
    # At reset the previous action (last four elements) is zero and the "previous" points
    # equal the current ones.
    assert np.all(obs[26:] == 0)
    assert np.array_equal(obs[0:12], obs[12:24])


def _rollout(env, seed, n):
    rng = np.random.default_rng(1234)
    obs, info = env.reset(seed=seed)
    out = [(obs, None, info)]
    for _ in range(n):
        a = rng.uniform(-1, 1, 4).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
        if term or trunc:
            obs, info = env.reset()
            out.append((obs, None, info))
    return out


def test_same_seed_same_actions_same_observations(make):
    a = _rollout(make(cases=["vasc01", "vasc02"]), 11, 80)
    b = _rollout(make(cases=["vasc01", "vasc02"]), 11, 80)
    assert len(a) == len(b)
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b):
        assert oa.tobytes() == ob.tobytes()
        assert ra == rb
        assert json.dumps(ia, sort_keys=True) == json.dumps(ib, sort_keys=True)
    # ... and the sequences do depend on the seed and move.
    c = _rollout(make(cases=["vasc01", "vasc02"]), 12, 80)
    assert any(x[0].tobytes() != y[0].tobytes() for x, y in zip(a, c))
    assert a[0][0].tobytes() != a[20][0].tobytes()


def test_unseeded_first_reset_uses_the_constructor_seed(make):
    o1, i1 = make(seed=5).reset()
    o2, i2 = make().reset(seed=5)
    assert o1.tobytes() == o2.tobytes() and i1 == i2


def test_info_holds_the_papers_metrics_as_plain_values(make):
    env = make(max_steps=5)
    _, info = env.reset(seed=0)
    assert info["case"] == "vasc01" and info["side"] in ("left", "right")
    assert 0 <= info["target_index"] < 10 and info["seed"] == 0
    assert info["initial_path_length_mm"] > 20
    for k in range(5):
        obs, r, term, trunc, info = env.step(np.zeros(4, np.float32))
        assert isinstance(r, float) and isinstance(term, bool) and isinstance(trunc, bool)
        for key in ("success", "tip_force_n", "path_length_mm", "wrong_branch",
                    "wrong_branch_entered", "truncation_reason", "distance_to_target_mm",
                    "step", "sim_error"):
            assert key in info, key
        assert all(isinstance(v, PLAIN) for k2, v in info.items() if k2 != "episode_metrics")
        assert info["step"] == k + 1 and info["tip_force_n"] >= 0.0
    # Holding still for 5 steps: no progress, R1 = the step penalty only, time limit.
    assert trunc and not term
    assert info["truncation_reason"] == "max_steps"
    assert r == pytest.approx(-0.005, abs=1e-6)
    m = info["episode_metrics"]
    assert m["success"] is False and m["steps"] == 5 and m["truncation"] == "max_steps"
    assert m["episode_return"] == pytest.approx(5 * -0.005, abs=1e-5)
    assert env.unwrapped.episode_metrics() == m


def test_pushing_advances_and_changes_the_path_length(make):
    env = make()
    _, info0 = env.reset(seed=1)
    for _ in range(6):
        obs, r, term, trunc, info = env.step(np.array([1, 0, 1, 0], np.float32))
    assert info["path_length_mm"] < info0["initial_path_length_mm"] - 5
    # Previous action is echoed in the observation.
    assert np.allclose(obs[26:], [1, 0, 1, 0])


def test_bad_actions_raise_clear_errors(make):
    env = make()
    env.reset(seed=0)
    with pytest.raises(endonav.EndonavError, match=r"shape \(4,\)"):
        env.step(np.zeros(3))
    with pytest.raises(endonav.EndonavError, match=r"shape \(4,\)"):
        env.step(np.zeros((1, 4)))
    with pytest.raises(endonav.EndonavError, match="not finite"):
        env.step(np.array([0.0, math.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([0.0, 0.0, math.inf, 0.0]))
    with pytest.raises(ValueError):
        env.step(["a", "b", "c", "d"])
    # The env is still usable after the errors; out-of-range elements are clipped.
    obs, *_ = env.step(np.array([5.0, -5.0, 0.0, 0.0]))
    assert np.allclose(obs[26:], [1, -1, 0, 0])


def test_order_errors_raise():
    env = endonav.CerebralMTEnv(cases=["vasc01"], max_steps=1)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros(4))
    with pytest.raises(RuntimeError):
        env.expert_action()
    env.reset(seed=0)
    *_, trunc, _ = env.step(np.zeros(4))
    assert trunc
    with pytest.raises(RuntimeError, match="episode ended"):
        env.step(np.zeros(4))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"cases": ["vasc99"]}, "vasc99"),
        ({"cases": []}, "at least one case"),
        ({"reward": "R2"}, "learned reward model"),
        ({"reward": "R6"}, "learned reward model"),
        ({"reward": "R9"}, "R1"),
        ({"side": "up"}, "side"),
        ({"targets": [12]}, "out of range"),
        ({"targets": "most"}, "targets"),
        ({"max_steps": 0}, "max_steps"),
        ({"params": {"max_stepz": 3}}, "max_stepz"),
        ({"params": {"augmentation": {"height_range": [1.3, 0.7]}}}, "height_range"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_settings_raise(kwargs, match):
    kwargs.setdefault("cases", ["vasc01"])
    with pytest.raises(endonav.EndonavError, match=match):
        endonav.CerebralMTEnv(**kwargs)


def test_malformed_case_file_raises_naming_the_file(tmp_path):
    bad = tmp_path / "broken_case.json"
    bad.write_text('{"format_version": 1, "name": "x", "tree": {"branches": [}')
    with pytest.raises(endonav.EndonavError, match="broken_case.json"):
        endonav.CerebralMTEnv(cases=[str(bad)])
    wrong = tmp_path / "wrong_case.json"
    wrong.write_text('{"format_version": 1, "name": 3}')
    with pytest.raises(endonav.EndonavError, match="wrong_case.json"):
        endonav.CerebralMTEnv(cases=[str(wrong)])


def test_settings_reach_the_rust_params():
    env = endonav.CerebralMTEnv(cases="vasc03", side="left", reward="r4", augmentation=True,
                                targets="experiment1_eval", max_episode_steps=50,
                                force_threshold_n=0.5)
    p = env.env_params()
    assert p["cases"] == ["vasc03"] and p["sides"] == ["left"] and p["reward"] == "r4"
    assert p["augmentation"]["enabled"] is True
    assert p["augmentation"]["height_range"] == [0.7, 1.3]
    assert p["targets"] == "experiment1_eval" and p["max_steps"] == 50
    assert p["force_threshold_n"] == 0.5
    assert "max_steps = 50" in env.env_params_toml()
    for seed in range(6):
        _, info = env.reset(seed=seed)
        assert info["side"] == "left" and info["target_index"] % 2 == 1
        assert info["height_scale"] != 1.0 and 0.7 <= info["height_scale"] <= 1.3


def test_config_file_is_read_and_keywords_override_it(tmp_path):
    cfg = tmp_path / "env.toml"
    cfg.write_text('cases = ["vasc02"]\nmax_steps = 17\nreward = "r4"\n')
    env = endonav.CerebralMTEnv(config=cfg, reward="R1")
    p = env.env_params()
    assert p["cases"] == ["vasc02"] and p["max_steps"] == 17 and p["reward"] == "r1"
    cfg.write_text("max_stepz = 1\n")
    with pytest.raises(endonav.EndonavError, match="max_stepz"):
        endonav.CerebralMTEnv(config=cfg)


def test_render_returns_an_rgb_view_that_follows_the_devices(make):
    env = make(render_mode="rgb_array", render_width=320)
    env.reset(seed=2)
    f0 = env.render()
    assert isinstance(f0, np.ndarray) and f0.dtype == np.uint8
    assert f0.ndim == 3 and f0.shape[1] == 320 and f0.shape[2] == 3 and f0.shape[0] > 100
    assert len(np.unique(f0.reshape(-1, 3), axis=0)) > 10  # a picture, not a blank
    for _ in range(8):
        env.step(np.array([1, 0, 1, 0], np.float32))
    f1 = env.render()
    assert f1.shape == f0.shape and np.any(f1 != f0)
    # Without a render mode: Gymnasium's convention, a warning and None.
    plain = make()
    plain.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert plain.render() is None


def _episode(env, seed, policy):
    env.reset(seed=seed)
    while True:
        obs, r, term, trunc, info = env.step(policy(env))
        if term or trunc:
            return info


def test_expert_reaches_targets_and_doing_nothing_does_not(make):
    env = make()
    expert = [_episode(env, s, endonav.expert_action) for s in range(3)]
    idle = [_episode(env, s, lambda e: np.zeros(4, np.float32)) for s in range(3)]
    ok = sum(i["success"] for i in expert)
    assert ok >= 2, [i["episode_metrics"] for i in expert]
    assert not any(i["success"] for i in idle)
    for i in expert:
        if i["success"]:
            assert i["distance_to_target_mm"] <= 5.0
            assert i["episode_metrics"]["procedure_time_s"] > 0


def test_expert_action_is_stable_until_the_next_step(make):
    env = make()
    env.reset(seed=4)
    a1 = endonav.expert_action(env)
    a2 = endonav.expert_action(env)
    assert a1.dtype == np.float32 and a1.shape == (4,) and np.array_equal(a1, a2)
    assert a1 in env.action_space
    with pytest.raises(TypeError):
        endonav.expert_action(gym.make("CartPole-v1"))


def test_envs_in_threads_match_sequential_runs(make):
    import threading

    seqs = [_rollout(make(), s, 30) for s in (1, 2)]
    envs = [make(), make()]
    res = [None, None]

    def run(i):
        res[i] = _rollout(envs[i], i + 1, 30)

    ts = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for seq, par in zip(seqs, res):
        assert [o.tobytes() for o, _, _ in seq] == [o.tobytes() for o, _, _ in par]


def test_bench_module_runs_and_reports_both_rates(capsys):
    from endonav import bench

    assert bench.main(["--steps", "20", "--threads", "2"]) == 0
    assert bench.main(["--steps", "10", "--threads", "0", "--policy", "expert"]) == 0
    out = capsys.readouterr().out
    assert out.count("Rust only") == 2 and out.count("gym.make + env.step") == 2
    assert out.count("Python overhead per step") == 2
    assert "2 envs in 2 Python threads" in out
    env = endonav.CerebralMTEnv(cases=["vasc01"])
    with pytest.raises(endonav.EndonavError, match="policy"):
        env._core.bench_rust(1, 0, "greedy")


def test_reset_options_start_a_given_episode(make):
    env = make(cases=["vasc01", "vasc02"])
    _, info = env.reset(options={"episode": {"case": "vasc02", "side": "right",
                                             "target_index": 3}})
    assert info["case"] == "vasc02" and info["side"] == "right" and info["target_index"] == 3
    assert info["catheter_rotation_rad"] == 0.0 and info["height_scale"] == 1.0
    o1, _ = env.reset(options={"episode": {"case_index": 0, "side": "left", "target_index": 9,
                                           "guidewire_rotation_rad": 1.0}})
    o2, i2 = env.reset(options={"episode": {"case_index": 0, "side": "left", "target_index": 9,
                                            "guidewire_rotation_rad": 1.0}})
    assert o1.tobytes() == o2.tobytes() and i2["guidewire_rotation_rad"] == 1.0
    with pytest.raises(endonav.EndonavError, match="vasc07"):
        env.reset(options={"episode": {"case": "vasc07", "side": "left", "target_index": 0}})
    with pytest.raises(endonav.EndonavError, match="episode spec"):
        env.reset(options={"episode": {"case_index": 0, "side": "up", "target_index": 0}})
    with pytest.raises(endonav.EndonavError, match="beyond"):
        env.reset(options={"episode": {"case_index": 5, "side": "left", "target_index": 0}})
    with pytest.raises(endonav.EndonavError, match="unknown reset options"):
        env.reset(options={"spec": {}})


def test_physics_runs_without_the_gil():
    """While a worker thread is inside a long Rust loop, this thread keeps running Python
    code. If the loop held the GIL, this thread would be stopped for the whole loop and
    see the worker finish almost at once (measured: 8 ms of a 340 ms loop); with the GIL
    released it spins through nearly all of it."""
    import threading
    import time

    env = endonav.CerebralMTEnv(cases=["vasc01"])
    env.reset(seed=0)
    started = threading.Event()
    result = []

    def work():
        started.set()
        result.append(env._core.bench_rust(3000, 0, "random"))

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    spins, t0 = 0, time.perf_counter()
    while t.is_alive():
        spins += 1
    spun_s = time.perf_counter() - t0
    t.join()
    rust_s, _ = result[0]
    assert rust_s > 0.05
    assert spun_s > 0.5 * rust_s, (spun_s, rust_s, spins)


def test_python_expert_episode_equals_the_rust_one(make):
    """Stepping through Python (numpy in and out, Gymnasium's wrappers) changes nothing:
    the expert's episode driven from Python has the very metrics of the same episode run
    entirely in Rust (env::run_episode, as `endonav eval` runs it)."""
    env = make()
    core = env.unwrapped._core
    for seed in (0, 5):
        env.reset(seed=seed)
        while True:
            # float64 as in Rust (endonav.expert_action rounds to the float32 action space).
            *_, term, trunc, info = env.step(core.expert_action())
            if term or trunc:
                break
        assert info["episode_metrics"] == core.expert_episode(seed)


def test_vector_env_steps_several_envs(make):
    envs = gym.make_vec(endonav.ENV_ID, num_envs=2, vectorization_mode="sync",
                        cases=["vasc01"])
    obs, infos = envs.reset(seed=[1, 2])
    assert obs.shape == (2, 30) and obs.dtype == np.float32
    assert obs[0].tobytes() != obs[1].tobytes()
    for _ in range(3):
        obs, r, term, trunc, infos = envs.step(envs.action_space.sample())
    assert r.shape == (2,) and "tip_force_n" in infos
    envs.close()


def test_cases_sharing_a_name_are_kept_apart(tmp_path):
    """Issue 20: two different case files with the same name get distinct keys in infos,
    episode metrics and evaluation reports, and each row equals that case evaluated alone."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(endonav.case_json("vasc01"))
    renamed = json.loads(endonav.case_json("vasc02"))
    renamed["name"] = "vasc01"
    b.write_text(json.dumps(renamed))
    env = endonav.CerebralMTEnv(cases=[str(a), str(b)], max_steps=3)
    keys = set()
    for i in (0, 1):
        _, info = env.reset(options={"episode": {"case_index": i, "side": "right",
                                                 "target_index": 0}})
        assert info["case"] == "vasc01"
        keys.add(info["case_key"])
        while True:
            *_, term, trunc, info = env.step(np.zeros(4))
            if term or trunc:
                break
        assert info["episode_metrics"]["case_key"] == env.unwrapped.episode_metrics()["case_key"]
    assert keys == {"vasc01#1", "vasc01#2"}
    both = endonav.evaluate(env, "push", episodes=2, seed=4)
    assert sorted(both["per_case"]) == ["vasc01#1", "vasc01#2"]
    assert [c["source"] for c in both["cases"]] == [str(a), str(b)]
    for key, path in (("vasc01#1", a), ("vasc01#2", b)):
        alone = endonav.evaluate(endonav.CerebralMTEnv(cases=[str(path)], max_steps=3),
                                 "push", episodes=2, seed=4)
        assert both["per_case"][key] == alone["per_case"]["vasc01"]
    assert both["overall"]["episodes"] == 4


def _push_trace(env, seed, steps=60):
    env.reset(seed=seed)
    trace = []
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(np.array([1.0, 0.0, 1.0, 0.0], np.float32))
        trace.append((obs.tobytes(), info["path_length_mm"], info["tip_force_n"]))
        if term or trunc:
            break
    return trace


def test_physics_settings_reach_the_simulator(make, tmp_path):
    sticky = make(physics={"friction": 0.5})
    p = sticky.unwrapped.env_params()["physics"]
    assert p["friction"] == 0.5
    assert p["guidewire"] == make().unwrapped.env_params()["physics"]["guidewire"]
    assert _push_trace(sticky, 3) != _push_trace(make(), 3), "friction changes the episode"
    assert _push_trace(sticky, 3) == _push_trace(make(physics={"friction": 0.5}), 3)
    # Nested tables merge key by key; a preset names a scene; the file's table is kept.
    env = make(physics={"solver": {"substeps": 3}})
    assert env.unwrapped.env_params()["physics"]["solver"]["substeps"] == 3
    assert env.unwrapped.env_params()["physics"]["solver"]["iterations"] > 0
    scene = make(physics={"preset": "steve-dualdevice"}).unwrapped.env_params()["physics"]
    assert scene["guidewire"] != p["guidewire"]
    cfg = tmp_path / "task.toml"
    cfg.write_text("[physics]\nfriction = 0.3\n")
    env = endonav.CerebralMTEnv(cases="vasc01", config=cfg, physics={"max_push_force_n": 0.2})
    q = env.env_params()["physics"]
    assert q["friction"] == 0.3 and q["max_push_force_n"] == 0.2
    with pytest.raises(endonav.EndonavError, match="physics.frction"):
        make(physics={"frction": 0.5})
    with pytest.raises(endonav.EndonavError, match="friction"):
        make(physics={"friction": -1.0})
    with pytest.raises(endonav.EndonavError, match="physics must be a dict"):
        make(physics=0.5)
