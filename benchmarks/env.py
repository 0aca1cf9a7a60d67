"""The Gymnasium environments' speed (issue 27, goal 3):

    python benchmarks/env.py [--steps 3000]

Steps a second for each level (sailsitl/SailRaw-v0 at 0.1 s a step, SailHeading-v0 at 1 s, SailPlan-v0 at 5 s),
one env in this process and an AsyncVectorEnv of one world per core; calm water (the default beam reach), a
fixed action. And the share of a raw step spent outside the physics (sitl.model.BoatModel.advance, timed
alone over the same steps). Run it on a quiet machine: the figures are wall-clock.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym
    import numpy as np

    import runner.envs

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args(argv)
    cores = os.cpu_count() or 1
    print(f"# benchmarks/env.py, {platform.machine()}, {cores} cores, Python {platform.python_version()}")
    print("| id | step s | one env steps/s | x real | vector env (" + str(cores) + " workers) steps/s |")
    print("|---|---|---|---|---|")
    for env_id in runner.envs.ENV_IDS:
        env = gym.make(env_id)
        env.reset(seed=1)
        action = np.zeros(env.action_space.shape, dtype=np.float32)
        steps = max(20, args.steps // int(round(env.unwrapped.step_s / 0.1)))
        started = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        one = steps / (time.perf_counter() - started)
        step_s = env.unwrapped.step_s
        env.close()
        envs = gym.vector.AsyncVectorEnv([lambda env_id=env_id: gym.make(env_id)] * cores)
        envs.reset(seed=list(range(cores)))
        actions = np.zeros((cores, *action.shape), dtype=np.float32)
        started = time.perf_counter()
        for _ in range(steps):
            envs.step(actions)
        vector = cores * steps / (time.perf_counter() - started)
        envs.close()
        print(f"| {env_id} | {step_s:g} | {one:,.0f} | {one * step_s:,.0f} | {vector:,.0f} |")
    # The physics alone, on the raw level's own steps.
    env = gym.make("sailsitl/SailRaw-v0").unwrapped
    env.reset(seed=1)
    sim = env._sim
    calls: list[float] = []
    advance = sim.model.advance

    def timed(*a, **k):
        t = time.perf_counter()
        result = advance(*a, **k)
        calls.append(time.perf_counter() - t)
        return result

    sim.model.advance = timed
    action = np.zeros(2, dtype=np.float32)
    started = time.perf_counter()
    for _ in range(args.steps):
        env.step(action)
    total = time.perf_counter() - started
    sim.model.advance = advance
    print(
        f"\nraw level: {1e6 * total / args.steps:.1f} us a step, the physics {1e6 * sum(calls) / args.steps:.1f} us "
        f"({100 * (1 - sum(calls) / total):.0f} % of the step outside it)"
    )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
