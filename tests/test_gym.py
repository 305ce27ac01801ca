"""The learning environments (workbench.gym): conformance, seeding, slots, rewards, adapter.

References: Gymnasium's own checker (``check_env``) for the API contract; the
scenario's ordinary run for the loop (a zero ``colav`` action reproduces it bit
for bit, and a policy run through the adapter reproduces the environment's
trajectory); the metric registry for the reward's integral and the final info;
the actuator limits of the plant that runs for the action scaling.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import workbench as wb  # noqa: E402
import workbench.gym  # noqa: E402, F401  (registers workbench/Scenario-v0)
from plants.errors import InputError  # noqa: E402
from workbench.gym import PolicyController, ScenarioEnv  # noqa: E402
from workbench.sim import engine  # noqa: E402
from workbench.sim.scenario import Scenario, list_scenarios, load_scenario  # noqa: E402

FAST = "cargo-nomoto2-heading"


def _structure(data):
    """The shape of a scenario document: its tables and keys, leaf types, and the values
    that choose code paths (ship, controller and observer types); scenarios of one shape
    (the generated encounter family differs only in target positions) take the same path."""
    def shape(v, key=""):
        if isinstance(v, dict):
            return {k: shape(x, k) for k, x in sorted(v.items())}
        if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            return sorted({json.dumps(shape(x), sort_keys=True) for x in v})
        return v if key in ("name", "type") else type(v).__name__
    return json.dumps(shape({k: x for k, x in data.items() if k != "scenario"}),
                      sort_keys=True)


def _with_controller():
    out, seen = [], set()
    for s in list_scenarios():
        data = load_scenario(s["name"]).data
        sig = _structure(data)
        if "controller" in data and sig not in seen:
            seen.add(sig)
            out.append(s["name"])
    return out


#: every built-in scenario with a controller slot, one per document shape
WITH_CONTROLLER = _with_controller()


def _pd(layout):
    """A PD heading policy on the named entries of an observation layout."""
    names = [e.name for e in layout]
    ie, ir = names.index("heading_error"), names.index("r")

    def policy(obs):
        return [max(-1.0, min(1.0, -1.5 * obs[ie] - 60.0 * obs[ir]))]
    return policy


@pytest.mark.parametrize("name", WITH_CONTROLLER)
def test_check_env_passes_on_every_scenario_with_a_controller(name):
    """Gymnasium's checker on every built-in scenario with a controller slot (one per
    document shape), made by id."""
    rate = float(load_scenario(name).data["controller"].get("rate_hz", 10.0))
    env = gymnasium.make("workbench/Scenario-v0", scenario=name, duration=max(1.0, 3.0 / rate))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # unbounded entries, documented
        from gymnasium.utils.env_checker import check_env

        check_env(env.unwrapped)
    lay = env.unwrapped.observation_layout
    assert [e.index for e in lay] == list(range(env.observation_space.shape[0]))
    env.close()


def test_same_seed_same_actions_give_identical_observations_and_rewards():
    """reset(seed=s) then the same actions: identical bits; another seed: other noise."""
    def episode(seed):
        env = ScenarioEnv(FAST, duration=30.0)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(7)
        out, rewards = [obs], []
        while True:
            obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, 1))
            out.append(obs)
            rewards.append(r)
            if te or tr:
                return np.array(out), np.array(rewards)
    o1, r1 = episode(5)
    o2, r2 = episode(5)
    o3, _ = episode(6)
    assert o1.tobytes() == o2.tobytes() and r1.tobytes() == r2.tobytes()
    assert not np.array_equal(o1, o3)  # the heading noise is the seed's


def test_zero_colav_offsets_reproduce_the_scenario_run_bit_for_bit():
    """The colav slot with zero offsets is the scenario's own LOS run (same log, metrics)."""
    sc = load_scenario("kvlcc2-los-gnss-ekf").with_overrides({"scenario.duration": 60.0})
    env = ScenarioEnv(sc, action="colav")
    assert env.action_layout[0][0] == "course_offset"
    env.reset(seed=2)
    while True:
        _, _, te, tr, info = env.step(np.zeros(2))
        if te or tr:
            break
    ref = engine.run(sc, seed=2)
    assert tr and not te
    assert np.array_equal(env.result.log.X, ref.log.X)
    assert np.array_equal(env.result.log.U_cmd[:-1, 0], ref.log.U_cmd[:-1, 0])
    for key in ("path_deviation_rms_m", "cross_track_rms_m", "legs_completed"):
        assert info["metrics"][key] == ref.metrics[key]


def test_policy_through_the_adapter_gives_the_environments_trajectory():
    """wb.run with PolicyController and the env driven by the same policy and seed: same
    true trajectory; campaign metrics equal the run's."""
    sc = load_scenario("kvlcc2-heading-autopilot").with_overrides({"scenario.duration": 150.0})
    env = ScenarioEnv(sc)
    policy = _pd(env.observation_layout)
    obs, _ = env.reset(seed=4)
    while True:
        obs, _, te, tr, info = env.step(np.asarray(policy(obs)))
        if te or tr:
            break
    ctl = PolicyController(sc, policy)
    res = wb.run(sc, controller=ctl, seed=4, progress=False)
    assert np.array_equal(env.result.log.X, res.log.X)
    assert np.array_equal(env.result.log.U_act[:-1], res.log.U_act[:-1])
    assert info["metrics"]["heading_error_rms_deg"] == res.metrics["heading_error_rms_deg"]
    camp = wb.campaign(sc, controller=ctl, runs=1, seed=4, executor="serial", progress=False)
    assert camp.records[0]["metrics"]["heading_error_rms_deg"] == \
        res.metrics["heading_error_rms_deg"]


def test_actuator_action_scales_over_the_limits_of_the_plant_that_runs():
    """Action +1 / -1 commands exactly the actuator limit (here the scenario's 20 deg)."""
    sc = load_scenario(FAST).with_overrides({"actuators.rudder.limit": 20.0,
                                             "scenario.duration": 2.0})
    env = ScenarioEnv(sc)
    env.reset(seed=1)
    env.step(np.ones(1))
    env.step(-np.ones(1))
    env.step(np.full(1, 7.0))  # clipped to +1
    cmd = env._log.U_cmd[:3, 0]
    assert cmd.tolist() == [math.radians(20.0), -math.radians(20.0), math.radians(20.0)]


def test_heading_reward_integrates_the_metrics_heading_error():
    """Sum of the heading_error costs = integral of the metric's squared error over the
    samples after the first (controller tick = plant tick here)."""
    sc = load_scenario(FAST).with_overrides({"scenario.duration": 100.0})
    env = ScenarioEnv(sc, reward={"heading_error": 1.0})
    obs, _ = env.reset(seed=1)
    policy = _pd(env.observation_layout)
    total = 0.0
    while True:
        obs, r, te, tr, info = env.step(np.asarray(policy(obs)))
        total += r
        if te or tr:
            break
    log = env.result.log
    from plants.angles import wrap_to_pi

    err = np.asarray(wrap_to_pi(log.state("psi") - log.series("ref.psi_d")))
    h = sc.tick
    rms = math.radians(info["metrics"]["heading_error_rms_deg"])
    assert -total == pytest.approx(float(np.sum(err[1:] ** 2)) * h, rel=1e-12)
    assert -total == pytest.approx((rms ** 2 * err.size - err[0] ** 2) * h, rel=1e-9)


def test_course_speed_slot_is_the_scenarios_autopilot_at_the_commanded_heading():
    """A constant heading command of 20 deg through the slot: the trajectory of the
    scenario's own PID with a 20 deg heading reference (to rounding of the set-point:
    pi * 20/180 against radians(20)); the Nomoto cargo ship has no propeller, so the
    action has one component."""
    sc = load_scenario(FAST).with_overrides({"scenario.duration": 200.0})
    env = ScenarioEnv(sc, action="course-speed", observation="truth")
    assert env.action_layout == [("heading", "pi rad")]
    env.reset(seed=1)
    while True:
        _, _, te, tr, _ = env.step(np.array([20.0 / 180.0]))
        if te or tr:
            break
    ref = engine.run(sc.with_overrides({"reference.heading": 20.0}), seed=1)
    psi, psi_ref = env.result.log.state("psi"), ref.log.state("psi")
    assert np.max(np.abs(psi - psi_ref)) < 1e-9
    assert abs(math.degrees(psi[-1]) - 20.0) < 3.0  # near the set-point (PID still settling)


def test_vectorised_async_envs_match_single_envs():
    """make_vec(async) with 2 envs and seeds [1, 2]: each equals a single env of that seed."""
    venv = gymnasium.make_vec("workbench/Scenario-v0", num_envs=2,
                              vectorization_mode="async", scenario=FAST, duration=5.0)
    obs, _ = venv.reset(seed=[1, 2])
    for _ in range(3):
        obs, rew, _, _, _ = venv.step(np.full((2, 1), 0.3, dtype=np.float32))
    venv.close()
    for i, seed in enumerate((1, 2)):
        env = ScenarioEnv(FAST, duration=5.0)
        o, _ = env.reset(seed=seed)
        for _ in range(3):
            o, r, _, _, _ = env.step(np.full(1, 0.3, dtype=np.float32))
        assert o.tobytes() == obs[i].tobytes() and r == rew[i]


def test_render_returns_the_track_figure_as_pixels():
    env = ScenarioEnv(FAST, duration=5.0, render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(10):
        env.step(np.ones(1))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.min() < 128 < img.max()  # a drawn track, not a blank canvas
    env.close()
    human = ScenarioEnv(FAST, duration=2.0, render_mode="human")
    human.reset(seed=1)
    human.step(np.ones(1))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*non-interactive.*")  # Agg in the tests
        assert human.render() is None  # shown, not returned
    assert human._fig is not None
    human.close()
    assert human._fig is None


def test_gym_table_sets_slot_and_reward_weights():
    """[gym] in the scenario file: the slot and [gym.reward] weights are used."""
    doc = {k: v for k, v in load_scenario(FAST).data.items()}
    doc = {**doc, "ship": {k: v for k, v in doc["ship"].items() if k != "_family"},
           "gym": {"observation": "truth", "reward": {"rudder": 2.0}}}
    doc["scenario"] = {**doc["scenario"], "duration": 3.0}
    env = ScenarioEnv(Scenario.from_dict(doc))
    assert env.iface.reward.weights == {"rudder": 2.0}
    assert env.iface.obs.source == "truth"
    env.reset(seed=1)
    for _ in range(8):  # past the 0.5 s dead time: the actual rudder moves
        _, r, _, _, info = env.step(np.ones(1))
    assert set(info["costs"]) == {"rudder"} and r < 0


@pytest.mark.parametrize("kwargs,match", [
    ({"action": "helm"}, "action = 'helm'"),
    ({"reward": {"speed": 1.0}}, "reward terms"),
    ({"reward": {"cross_track": 1.0}}, "no waypoints"),
    ({"action": "colav"}, "route guidance"),
    ({"observation": "radar"}, "observation = 'radar'"),
])
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(InputError, match=match):
        ScenarioEnv(FAST, duration=2.0, **kwargs)


@pytest.mark.parametrize("options,match", [
    ({"initial_state": [0.0, 0.0]}, r"reset\(options\) = keys 'initial_state': expected "
                                    r"None or \{\} \(this environment accepts no reset "
                                    r"options"),
    ({"duration": 5.0, "seed": 1}, r"reset\(options\) = keys 'duration', 'seed': expected"),
    ([("duration", 5.0)], r"reset\(options\) = \[\('duration', 5\.0\)\]: expected None "
                          r"or \{\}"),
])
def test_reset_options_are_refused_not_ignored(options, match):
    """Options used to be documented as unused and dropped without a word (an initial state
    given had no effect). Invariant: a non-empty dict or a non-dict is an InputError naming
    what was given; None and {} (what Gymnasium's checker passes) start the same episode,
    bit for bit."""
    env = ScenarioEnv(FAST, duration=2.0)
    with pytest.raises(InputError, match=match):
        env.reset(seed=3, options=options)
    a, info_a = env.reset(seed=3, options={})
    b, info_b = env.reset(seed=3, options=None)
    assert a.tobytes() == b.tobytes() and info_a == info_b


def test_adapter_observes_the_estimate_and_names_a_wrong_action_shape():
    """A controller sees only the estimate; a policy of the wrong shape stops the run with
    the reason."""
    ctl = PolicyController(FAST, lambda o: [0.0])
    assert ctl.obs.source == "estimate"
    res = wb.run(FAST, controller=PolicyController(FAST, lambda o: [0.0, 0.0]), duration=1.0,
                 progress=False)
    assert res.status == "error" and "shape (2,)" in res.message


def test_traffic_scenario_observes_the_nearest_targets():
    """With traffic, the truth observation's nearest track is the nearest target's logged
    position relative to the own ship, and the tracker's tracks reach the estimate's."""
    if "kvlcc2-imazu-05" not in [s["name"] for s in list_scenarios()]:
        pytest.skip("no traffic scenarios on this branch")
    env = gymnasium.make("workbench/Scenario-v0", scenario="kvlcc2-imazu-05",
                         observation="truth", duration=1.0).unwrapped
    obs, _ = env.reset(seed=1)
    names = [e.name for e in env.observation_layout]
    log = env._log
    rel = []
    for key in log.data:
        if key.startswith("traffic.") and key.endswith(".x"):
            tgt = key[len("traffic."):-2]
            rel.append((math.hypot(log.data[key][0] - log.X[0, 0],
                                   log.data[f"traffic.{tgt}.y"][0] - log.X[0, 1]),
                        log.data[key][0] - log.X[0, 0]))
    assert obs[names.index("track0.valid")] == 1.0
    assert obs[names.index("track0.north")] == min(rel)[1]
    est = gymnasium.make("workbench/Scenario-v0", scenario="kvlcc2-imazu-05",
                         duration=30.0).unwrapped
    obs, _ = est.reset(seed=1)
    valid = [e.name for e in est.observation_layout].index("track0.valid")
    seen = 0.0
    while True:
        obs, _, te, tr, _ = est.step(np.zeros(1))
        seen = max(seen, obs[valid])
        if te or tr:
            break
    assert seen == 1.0
