"""The Gymnasium environments' speed (issue 27, goal 3):

    python benchmarks/env.py [--steps 3000] [--repeats 5]

Steps a second for each level (sailsitl/SailRaw-v0 at 0.1 s a step, SailHeading-v0 at 1 s, SailPlan-v0 at 5 s),
one env made by gym.make in this process, Gymnasium's AsyncVectorEnv of one world a core, and gym.make_vec's
SailVectorEnv (runner.envs.vector) of --worlds worlds a core over one worker a core; calm water (the default
beam reach: an episode reaches the mark in about 100 s, so resets are counted in), a fixed action. And the share
of a raw step spent outside the physics (sitl.model.BoatModel.advance, timed alone over the same steps). Each
figure is the median of --repeats runs, the range in brackets: the figures are wall-clock, and a shared machine's
speed wanders by tens of per cent from one second to the next.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym
    import numpy as np

    import runner.envs

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000, help="raw-level steps a run (fewer at the slower levels)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--worlds", type=int, default=32, help="make_vec's worlds a core")
    args = parser.parse_args(argv)
    cores = os.cpu_count() or 1
    print(f"# benchmarks/env.py, {platform.machine()}, {cores} cores, Python {platform.python_version()}")
    worlds = args.worlds * cores
    print(
        f"| id | step s | one env steps/s | x real | AsyncVectorEnv ({cores} workers) steps/s "
        f"| make_vec ({worlds} worlds, {cores} workers) steps/s |"
    )
    print("|---|---|---|---|---|---|")
    for env_id in runner.envs.ENV_IDS:
        env = gym.make(env_id)
        env.reset(seed=1)
        action = np.zeros(env.action_space.shape, dtype=np.float32)
        step_s = env.unwrapped.step_s
        steps = max(20, args.steps // int(round(step_s / 0.1)))

        def one(env=env, action=action, steps=steps) -> float:
            started = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()
            return steps / (time.perf_counter() - started)

        singles = _repeated(one, args.repeats)
        env.close()
        envs = gym.vector.AsyncVectorEnv([lambda env_id=env_id: gym.make(env_id)] * cores)
        envs.reset(seed=list(range(cores)))
        actions = np.zeros((cores, *action.shape), dtype=np.float32)

        def vector(envs=envs, actions=actions, steps=steps) -> float:
            started = time.perf_counter()
            for _ in range(steps):
                envs.step(actions)  # (the vector env resets its worlds itself)
            return cores * steps / (time.perf_counter() - started)

        vectors = _repeated(vector, max(1, args.repeats // 2))
        envs.close()
        batched_envs = gym.make_vec(env_id, num_envs=worlds)
        batched_envs.reset(seed=1)
        batch = np.zeros((worlds, *action.shape), dtype=np.float32)
        batch_steps = max(10, steps // args.worlds)

        def batched(envs=batched_envs, actions=batch, steps=batch_steps) -> float:
            started = time.perf_counter()
            for _ in range(steps):
                envs.step(actions)
            return worlds * steps / (time.perf_counter() - started)

        batches = _repeated(batched, max(1, args.repeats // 2))
        batched_envs.close()
        real = [value * step_s for value in singles]
        print(f"| {env_id} | {step_s:g} | {_cell(singles)} | {_cell(real)} | {_cell(vectors)} | {_cell(batches)} |")
    # The physics alone, on the raw level's own steps.
    env = gym.make("sailsitl/SailRaw-v0").unwrapped
    env.reset(seed=1)
    model = env._sim.model
    advance = model.advance
    calls: list[float] = []

    def timed(*a, **k):
        t = time.perf_counter()
        result = advance(*a, **k)
        calls.append(time.perf_counter() - t)
        return result

    model.advance = timed
    action = np.zeros(2, dtype=np.float32)
    steps_us, physics_us, outside = [], [], []
    for _ in range(args.repeats):
        calls.clear()
        started = time.perf_counter()
        for _ in range(args.steps):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        total = time.perf_counter() - started
        steps_us.append(1e6 * total / args.steps)
        physics_us.append(1e6 * sum(calls) / args.steps)
        outside.append(100 * (1 - sum(calls) / total))
    del model.advance
    print(
        f"\nraw level, unwrapped: {_cell(steps_us, 1)} us a step, the physics {_cell(physics_us, 1)} us; "
        f"{_cell(outside, 0)} % of the step outside the physics"
    )
    return 0


def _repeated(run: Callable[[], float], repeats: int) -> list[float]:
    return [run() for _ in range(repeats)]


def _cell(values: list[float], digits: int = 0) -> str:
    median = statistics.median(values)
    if len(values) == 1:
        return f"{median:,.{digits}f}"
    return f"{median:,.{digits}f} ({min(values):,.{digits}f}-{max(values):,.{digits}f})"


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
