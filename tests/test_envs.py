"""The Gymnasium environments (runner.envs, issue 27): Gymnasium's own checker on every id, the same trajectory
for the same seed, the documented reward and truth, rendering, a vector env."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import runner.envs  # noqa: E402  (registers the ids)
from runner.envs.sail_env import RawSailEnv  # noqa: E402
from sailcommon import state as S  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("env_id", sorted(runner.envs.ENV_IDS))
def test_gymnasiums_checker_passes(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def _trajectory(env_id: str, seed: int, steps: int = 30) -> np.ndarray:
    env = gym.make(env_id)
    observation, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)  # the same actions for every run
    rows = [observation]
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, size=env.action_space.shape).astype(np.float32)
        observation, *_ = env.step(action)
        rows.append(observation)
    env.close()
    return np.array(rows)


@pytest.mark.parametrize("env_id", ["sailsitl/SailRaw-v0", "sailsitl/SailHeading-v0"])
def test_the_same_seed_gives_the_same_trajectory(env_id):
    first, again, other = _trajectory(env_id, 7), _trajectory(env_id, 7), _trajectory(env_id, 8)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)  # the seed drives the sensors' noise


def test_the_raw_levels_lean_world_is_sitls_world_to_the_bit():
    """runner.envs.world_loop.LeanWorld against sitl.world's own advance and sense (WorldLoop): gusts, a wave
    train and a wind shift, noisy sensors, random actuators, past the lean world's 512-frame batch of draws."""
    from runner.envs.sail_env import DEFAULT_SCENARIO
    from runner.envs.world_loop import LeanWorld, WorldLoop
    from runner.scenario import parse_scenario

    text = DEFAULT_SCENARIO.replace(
        'wind_from = "5@270"', 'wind_from = "6@250"\ngusts = 1.5\nwaves = "0.3@45:20"\nshifts = ["30@4@200:10"]'
    )
    scenario = parse_scenario(text, source="<gusty>").with_changes(seed=7)
    full, lean = WorldLoop(scenario), LeanWorld(scenario)
    rng = np.random.default_rng(3)
    for _ in range(600):
        assert np.array_equal(full.observation(), lean.observation())
        assert np.array_equal(full.state, lean.state)
        assert full.true_wind_xy() == lean.true_wind_xy() and full.wind_side() == lean.wind_side()
        rudder, sail = rng.uniform(-0.3, 0.3), rng.uniform(0.0, 1.2)
        full.advance(rudder_rad=rudder, sail_rad=sail)
        lean.advance(rudder_rad=rudder, sail_rad=sail)
    assert full.time_s == lean.time_s == pytest.approx(60.0)
    assert np.linalg.norm(lean.state[:2] - [0.0, 0.0]) > 5.0  # it sailed: the shift and the gusts were met


def test_the_heading_level_sails_the_heading_it_is_given_and_the_reward_is_the_progress():
    env = gym.make("sailsitl/SailHeading-v0")  # the default: a beam reach north to a mark 100 m away
    _, info = env.reset(seed=1)
    total, start = 0.0, info["distance_m"]
    for _ in range(200):
        _, reward, terminated, truncated, info = env.step(np.array([0.5], dtype=np.float32))  # north: pi/2
        total += reward
        if terminated or truncated:
            break
    assert info["reached"] and terminated
    heading = math.atan2(math.sin(info["state"][S.YAW]), math.cos(info["state"][S.YAW]))
    assert abs(heading - math.pi / 2) < math.radians(20)
    assert total == pytest.approx(start - info["distance_m"] + 100.0, abs=1e-6)  # progress, and the bonus


def test_a_scenario_with_obstacles_reports_clearance_and_renders_its_map():
    env = gym.make(
        "sailsitl/SailPlan-v0", scenario=ROOT / "scenarios" / "paper" / "single_obstacle.toml", render_mode="rgb_array"
    )
    _, info = env.reset(seed=2)
    assert math.isfinite(info["clearance_m"])
    env.step(np.zeros(3, dtype=np.float32))
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3 and image.std() > 0
    env.close()


def test_the_reward_charges_each_metre_inside_the_clearance_margin():
    obstacle = ROOT / "scenarios" / "paper" / "single_obstacle.toml"
    default = gym.make("sailsitl/SailRaw-v0", scenario=obstacle).unwrapped
    assert default.clearance_margin_m == 5.0  # the vehicle's FENCE_MARGIN
    rewards = {}
    for margin in (0.0, 100.0):
        env = gym.make("sailsitl/SailRaw-v0", scenario=obstacle, clearance_margin_m=margin)
        env.reset(seed=4)
        _, rewards[margin], *_, info = env.step(np.zeros(2, dtype=np.float32))
    assert 0.0 < info["clearance_m"] < 100.0  # the obstacle's edge is about 62 m off at the start
    assert rewards[0.0] - rewards[100.0] == pytest.approx(10.0 * (100.0 - info["clearance_m"]))
    with pytest.raises(ValueError, match="clearance_margin_m"):
        RawSailEnv(obstacle, clearance_margin_m=math.nan)


def test_a_bad_action_is_refused_with_a_reason():
    env = gym.make("sailsitl/SailRaw-v0").unwrapped
    env.reset(seed=1)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([math.nan, 0.0]))
    with pytest.raises(ValueError, match="render_mode"):
        RawSailEnv(render_mode="human")


def test_reset_takes_a_scenarios_keys_and_a_bad_one_keeps_the_last_good():
    from runner.scenario import ScenarioError

    env = gym.make("sailsitl/SailRaw-v0")
    keys = {"environment": {"wind_from": "6@200"}, "waypoints": [{"x_m": 30.0, "y_m": 40.0}], "run": {}}
    _, info = env.reset(seed=3, options={"scenario": keys})
    assert info["distance_m"] == pytest.approx(50.0, abs=1e-3)  # from the default start, (0, 0)
    speed = math.hypot(*info["true_wind_xy_m_s"])
    toward = math.degrees(math.atan2(info["true_wind_xy_m_s"][1], info["true_wind_xy_m_s"][0]))
    assert speed == pytest.approx(6.0) and toward == pytest.approx(
        70.0
    )  # from 200 deg: toward 20 deg compass, 70 deg ENU
    for bad, reason in (
        ({"environment": {"wind_from": "east"}}, "wind_from"),
        ({"environment": {"wind_from": "5@90"}, "waypoints": [{"x_m": math.nan, "y_m": 0.0}]}, "x_m"),
        ({"environment": {"wind_from": None}}, "not a scenario's keys"),
    ):
        with pytest.raises(ScenarioError, match=reason):
            env.reset(options={"scenario": bad})
    _, again = env.reset(seed=3)  # the last good scenario, still
    assert again["distance_m"] == pytest.approx(50.0, abs=1e-3)
    env.close()


def test_the_rerun_mode_records_each_episode_with_its_map(tmp_path):
    chunk = pytest.importorskip("rerun.chunk")
    path = tmp_path / "env.rrd"
    env = gym.make(
        "sailsitl/SailHeading-v0",
        scenario=ROOT / "scenarios" / "paper" / "single_obstacle.toml",
        render_mode="rerun",
        rerun_sink=f"save:{path}",
    )
    for seed in (1, 2):
        env.reset(seed=seed)
        for _ in range(5):
            env.step(np.array([0.25], dtype=np.float32))
    env.close()
    rows: dict[str, int] = {}
    for part in chunk.RrdReader(path).stream():
        rows[str(part.entity_path)] = rows.get(str(part.entity_path), 0) + part.num_rows
    assert rows["/world/map/boat/hull"] == 12  # each episode's start and its five steps
    assert rows["/world/map/fence"] >= 1 and rows["/world/map/mission/waypoints"] >= 2  # the map, each episode
    # twelve values each, and the static row that names the series (sailcommon.recording)
    assert rows["/plots/heading/truth/heading_deg"] == rows["/plots/wind/truth/true_wind_from_deg"] == 13


def test_the_learners_view_steers_off_the_targets_bearing_and_a_policy_is_scored_as_the_planners_are():
    from runner.envs.learning import FEATURE_NAMES, TargetFrame, evaluate_policy, toward_target

    env = TargetFrame(gym.make("sailsitl/SailHeading-v0"))  # the default: a beam reach to a mark 100 m north
    features, _ = env.reset(seed=1)
    assert features.shape == (len(FEATURE_NAMES),) and env.observation_space.contains(features)
    # at rest, heading north (yaw 90 deg ENU): the mark dead ahead, 1 hundred metres; the wind from the west (port)
    assert features[:3] == pytest.approx([0.0, 1.0, 1.0], abs=0.05)
    assert features[3] > 0.9  # the apparent wind from port, abeam
    for _ in range(30):
        features, *_, info = env.step(np.array([-0.5], dtype=np.float32))  # 45 deg to starboard of the bearing
    course = math.degrees(math.atan2(info["state"][S.POS_Y], info["state"][S.POS_X]))
    assert 20.0 < course < 70.0  # it went north-east: off the bearing (north) to starboard
    with pytest.raises(ValueError, match="heading level"):
        TargetFrame(gym.make("sailsitl/SailRaw-v0"))
    results = evaluate_policy(toward_target, ROOT / "scenarios" / "paper" / "crosswind.toml", [1, 2])
    assert [r["seed"] for r in results] == [1, 2] and all(r["reached"] for r in results)
    for r in results:  # the polar planner's median is 138 s on this experiment (docs/results.md)
        assert 120.0 < r["time_to_target_s"] < 160.0 and r["final_distance_m"] <= 5.0 and r["tacks"] == 0
        assert 104.0 <= r["path_length_m"] < 115.0  # the straight line is 107.7 m, less the 5 m circle


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    action=st.one_of(
        st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=0, max_size=4),
        st.lists(st.integers(min_value=-(2**70), max_value=2**70), min_size=2, max_size=2),
        st.none(),
        st.text(max_size=4),
        st.dictionaries(st.text(max_size=2), st.floats(), max_size=2),
    ),
    level=st.sampled_from(["sailsitl/SailRaw-v0", "sailsitl/SailPlan-v0"]),
)
def test_any_action_steps_the_world_or_is_refused_with_a_reason(action, level):
    env = _HOSTILE.setdefault(level, gym.make(level).unwrapped)
    if env._sim is None or env._sim.time_s > 200.0:
        env.reset(seed=1)
    try:
        observation, reward, *_ = env.step(action)
    except ValueError as err:
        assert "action" in str(err)
    else:
        values = np.asarray(action, dtype=float).ravel()
        assert values.size == env.action_space.shape[0] and np.all(np.isfinite(values))
        assert np.all(np.isfinite(observation)) and math.isfinite(reward)
    assert np.all(np.isfinite(env._sim.state))  # and the world goes on


_HOSTILE: dict = {}


@pytest.mark.e2e  # starts worker processes
def test_a_vector_env_runs_one_world_per_worker():
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make("sailsitl/SailRaw-v0")] * 2)
    try:
        observations, _ = envs.reset(seed=[1, 2])
        assert observations.shape == (2, len(runner.envs.sail_env.OBSERVATION_NAMES))
        for _ in range(10):
            observations, rewards, *_ = envs.step(np.zeros((2, 2), dtype=np.float32))
        assert np.all(np.isfinite(observations)) and rewards.shape == (2,)
    finally:
        envs.close()


@pytest.mark.e2e  # starts worker processes
def test_make_vec_steps_many_worlds_a_worker_as_gymnasiums_sync_vector_env_does():
    from runner.envs.vector import SailVectorEnv

    keys = {"environment": {"wind_from": "5@270"}, "waypoints": [{"x_m": 0.0, "y_m": 100.0}], "run": {}}
    keys["run"]["max_sim_time_s"] = 1.0  # ten steps an episode: the worlds reset themselves twice below
    ours = gym.make_vec("sailsitl/SailRaw-v0", num_envs=5, workers=2, scenario=keys)
    oracle = gym.make_vec("sailsitl/SailRaw-v0", num_envs=5, vectorization_mode="sync", scenario=keys)
    try:
        assert isinstance(ours, SailVectorEnv) and len(ours._processes) == 2  # 3 worlds and 2
        first, _ = ours.reset(seed=10)
        assert np.array_equal(first, oracle.reset(seed=10)[0])
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(25):
            actions = rng.uniform(-1.0, 1.0, size=(5, 2)).astype(np.float32)
            got, expected = ours.step(actions), oracle.step(actions)
            for mine, theirs in zip(got[:4], expected[:4], strict=True):
                assert np.array_equal(mine, theirs)
            assert set(got[4]) == set(expected[4])
            for key, value in expected[4].items():
                assert np.array_equal(got[4][key], value), key
            ended += int(np.sum(got[3]))
        assert ended == 10 and got[4]["true_wind_xy_m_s"].shape == (5, 2)
        with pytest.raises(RuntimeError, match="finite"):  # a world's refusal comes back; the worlds go on
            ours.step(np.full((5, 2), np.nan, dtype=np.float32))
        assert np.all(np.isfinite(ours.step(np.zeros((5, 2), dtype=np.float32))[0]))
    finally:
        ours.close()
        oracle.close()
    assert not any(process.is_alive() for process in ours._processes)


def test_the_readmes_learn_to_sail_snippet_runs_as_written():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Learn to sail", 1)[1]
    snippet = section.split("```python", 1)[1].split("```", 1)[0]
    assert len(snippet.strip().splitlines()) == 5
    namespace: dict = {}
    exec(compile(snippet, "README.md", "exec"), namespace)
    assert namespace["observation"].shape == (len(runner.envs.sail_env.OBSERVATION_NAMES),)
