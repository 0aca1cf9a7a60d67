"""Learn to sail: train a small policy for the heading level on one of the seed paper's experiments, then compare
it with the polar planner and the baseline on the same seeds (issue 27; the result is in docs/results.md).

    pip install -e '.[learn]'          # gymnasium, stable-baselines3 and torch (a CPU build is enough)
    python examples/train_heading.py [--scenario scenarios/paper/against_wind.toml] [--timesteps 150000]

The policy is stable-baselines3's PPO with a 64x64 MLP, on sailsitl/SailHeading-v0 seen from the boat
(runner.envs.learning.TargetFrame: the heading off the target's bearing, features in the boat's frame). Training
runs episodes of the scenario on fresh seeds, several worlds stepped together in this process. The evaluation
sails the scenario's seeds (as `python -m runner.results` does: its seed and the next ones) with the trained
policy deterministic, with "straight at the target" (the floor a learned policy must beat), and with the polar
planner and the baseline through the in-process backend (runner.in_process, the whole vehicle). It prints one
table and writes the results and the policy to --out.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios/paper/against_wind.toml"))
    parser.add_argument("--timesteps", type=int, default=200_000, help="training steps (1 s of sailing each)")
    parser.add_argument("--envs", type=int, default=8, help="worlds stepped together while training")
    parser.add_argument("--seeds", type=int, default=5, help="evaluation seeds (the scenario's seed and on)")
    parser.add_argument("--train-seed", type=int, default=0, help="the learner's own seed")
    parser.add_argument("--out", type=Path, default=ROOT / "out/train_heading")
    parser.add_argument("--policy", type=Path, help="evaluate this saved policy (a policy.zip) instead of training")
    args = parser.parse_args(argv)
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
    except ImportError as err:
        parser.error(f"{err.name} is missing: pip install -e '.[learn]' (stable-baselines3 and torch)")

    import runner.envs  # noqa: F401  (registers the ids)
    from runner.envs.learning import evaluate_policy, toward_target
    from runner.scenario import load_scenario

    torch.set_num_threads(1)  # a 64x64 MLP: more threads cost more than they give on 2 cores
    scenario = load_scenario(args.scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.policy is not None:
        model, train_s = PPO.load(args.policy, device="cpu"), None
    else:
        model, train_s = _trained(PPO, make_vec_env, scenario, args)
    seeds = [scenario.environment.seed + k for k in range(args.seeds)]

    def learned(features):
        action, _ = model.predict(features, deterministic=True)
        return action

    rows = {
        "learned (PPO)": evaluate_policy(learned, scenario, seeds),
        "straight at the target": evaluate_policy(toward_target, scenario, seeds),
    }
    rows.update(_planners(scenario, seeds))
    trained = (
        f"PPO {args.timesteps:,} steps in {train_s:.0f} s ({args.timesteps / train_s:,.0f} steps/s, {args.envs} worlds)"
        if train_s is not None
        else f"the policy {args.policy}"
    )
    print(f"# {scenario.name}: {trained}, seeds {seeds[0]}-{seeds[-1]}\n")
    print("| policy | reached | time to target, s | left to go, m (missed) | min clearance, m | tacks | path, m |")
    print("|---|---|---|---|---|---|---|")
    for name, results in rows.items():
        print(f"| {name} | " + " | ".join(_cells(results)) + " |")
    summary = {
        "scenario": scenario.source,
        "timesteps": args.timesteps,
        "train_s": None if train_s is None else round(train_s, 1),
        "policy": str(args.policy or args.out / "policy.zip"),
        "envs": args.envs,
        "seeds": seeds,
        "results": rows,
    }
    (args.out / "results.json").write_text(json.dumps(summary, indent=1))
    return 0


def _trained(PPO, make_vec_env, scenario, args):  # (the library's classes, imported when asked)
    """PPO trained on the scenario, saved to --out; -> (the model, seconds of training)."""
    from stable_baselines3.common.vec_env import VecNormalize

    # The worlds in this process: worker processes (SubprocVecEnv) were no faster on 2 cores (300k steps in
    # 9.4 min against 200k in 6.7 min here), the learner's updates waiting on them and they on it.
    # The returns scaled to order one while it learns (the +100 for reaching the mark dwarfs a step's metres
    # otherwise): three learner seeds so reached the mark 15 times in 15; two on the raw reward, 7 in 10.
    envs = VecNormalize(
        make_vec_env(_TrainingWorld(scenario.source), n_envs=args.envs, seed=args.train_seed),
        norm_obs=False,
        norm_reward=True,
    )
    model = PPO(
        "MlpPolicy",
        envs,
        n_steps=256,
        batch_size=256,
        n_epochs=10,
        gamma=0.99,
        learning_rate=3e-4,
        ent_coef=0.0,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": -1.0},  # explore about +-20 deg, not the whole range
        seed=args.train_seed,
        verbose=0,
        device="cpu",
    )
    started = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, progress_bar=False)
    train_s = time.perf_counter() - started
    model.save(args.out / "policy")
    envs.close()
    return model, train_s


class _TrainingWorld:
    """One training world (picklable, should the worlds go to worker processes)."""

    def __init__(self, scenario_file: str) -> None:
        self.scenario_file = scenario_file

    def __call__(self):
        import gymnasium as gym

        import runner.envs  # noqa: F401  (registers the ids, in the worker too)
        from runner.envs.learning import TargetFrame

        return TargetFrame(gym.make("sailsitl/SailHeading-v0", scenario=self.scenario_file))


def _planners(scenario, seeds: list[int]) -> dict[str, list[dict]]:
    """The polar planner and the baseline on the same seeds, the whole vehicle in process (runner.results')."""
    from runner.in_process import PlannerCache, run_in_process
    from runner.metrics import summarise

    cache, rows = PlannerCache(), {}
    for planner in ("polar", "baseline"):
        runs = []
        for seed in seeds:
            changed = scenario.with_changes(planner=planner, seed=seed)
            runs.append(summarise(changed, run_in_process(changed, planners=cache)))
        rows[planner] = runs
    return rows


def _cells(results: list[dict]) -> list[str]:
    def spread(values: list[float], digits: int = 1) -> str:
        if not values:
            return "–"
        median = statistics.median(values)
        if min(values) == max(values):
            return f"{median:.{digits}f}"
        return f"{median:.{digits}f} ({min(values):.{digits}f}–{max(values):.{digits}f})"

    reached = [r for r in results if r["reached"]]
    clearances = [r["min_clearance_m"] for r in results if r.get("min_clearance_m") is not None]
    return [
        f"{len(reached)}/{len(results)}",
        spread([r["time_to_target_s"] for r in reached]),
        spread([r["final_distance_m"] for r in results if not r["reached"]]),
        spread(clearances, 2),
        spread([r["tacks"] for r in results], 0),
        spread([r["path_length_m"] for r in results], 0),
    ]


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
