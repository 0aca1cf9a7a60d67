"""Many worlds on every core: `gym.make_vec("sailsitl/SailRaw-v0", num_envs=16)` (the ids' vector entry point).

Gymnasium's AsyncVectorEnv runs one world a process and pays a message each way every step: at the raw level
that message costs more than the step (benchmarks/env.py). SailVectorEnv splits its worlds over `workers`
processes (one a core by default) and each worker steps its share in one go, as gymnasium.vector.SyncVectorEnv
steps its worlds, so one message a worker a step carries a batch. The result is the SyncVectorEnv's, world for
world (same seeds, same autoreset: Gymnasium's next-step mode, the same infos), which tests/test_envs.py checks
against one."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

__all__ = ["SailVectorEnv", "vector_entry_point"]

_JOIN_S = 5.0


class SailVectorEnv(gym.vector.VectorEnv):
    """num_envs worlds of env_id (made with env_kwargs) in `workers` processes."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012  (Gymnasium's own attribute)

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        *,
        workers: int | None = None,
        context: str | None = None,
        **env_kwargs: Any,
    ) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        count = min(num_envs, workers if workers is not None else os.cpu_count() or 1)
        if count < 1:
            raise ValueError(f"workers must be >= 1, got {workers!r}")
        probe = gym.make(env_id, **env_kwargs)  # the spaces, and any bad keyword, here rather than in a worker
        self.single_observation_space, self.single_action_space = probe.observation_space, probe.action_space
        probe.close()
        self.num_envs = num_envs
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        shares = [num_envs // count + (1 if k < num_envs % count else 0) for k in range(count)]
        self._slices = [slice(sum(shares[:k]), sum(shares[: k + 1])) for k in range(count)]
        self._counts = shares
        ctx: Any = multiprocessing.get_context(context)  # (typeshed's BaseContext lacks Process)
        self._pipes, self._processes = [], []
        for share in shares:
            parent, child = ctx.Pipe()
            process = ctx.Process(target=_worker, args=(child, env_id, share, env_kwargs), daemon=True)
            process.start()
            child.close()
            self._pipes.append(parent)
            self._processes.append(process)
        self.closed = False

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """seed: one number (the worlds take seed, seed + 1, ...), one a world, or None."""
        if seed is None or isinstance(seed, int):
            seeds: list[int | None] = [None if seed is None else seed + k for k in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed needs one a world ({self.num_envs}), got {len(seeds)}")
        for pipe, part in zip(self._pipes, self._slices, strict=True):
            pipe.send(("reset", (seeds[part], options)))
        observations, infos = zip(*self._answers(), strict=True)
        return np.concatenate(observations), _joined(infos, self._counts)

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape[:1] != (self.num_envs,):
            raise ValueError(f"actions need one a world: shape ({self.num_envs}, ...), got {actions.shape}")
        for pipe, part in zip(self._pipes, self._slices, strict=True):
            pipe.send(("step", actions[part]))
        observations, rewards, terminated, truncated, infos = zip(*self._answers(), strict=True)
        return (
            np.concatenate(observations),
            np.concatenate(rewards),
            np.concatenate(terminated),
            np.concatenate(truncated),
            _joined(infos, self._counts),
        )

    def close_extras(self, **kwargs: Any) -> None:
        for pipe in self._pipes:
            with contextlib.suppress(BrokenPipeError, OSError):  # a worker already gone
                pipe.send(("close", None))
        for process in self._processes:
            process.join(_JOIN_S)
            if process.is_alive():
                process.terminate()
                process.join(_JOIN_S)
        for pipe in self._pipes:
            pipe.close()

    def _answers(self) -> list[Any]:
        answers = []
        for pipe in self._pipes:
            try:
                kind, value = pipe.recv()
            except EOFError:
                raise RuntimeError("a SailVectorEnv worker ended") from None
            answers.append((kind, value))
        failures = [value for kind, value in answers if kind == "error"]
        if failures:
            raise RuntimeError(f"a SailVectorEnv worker failed: {failures[0]}")
        return [value for _, value in answers]


def _joined(infos: Sequence[dict[str, Any]], counts: Sequence[int]) -> dict[str, Any]:
    """The workers' batched infos (a key's values and its `_key` mask, as VectorEnv._add_info makes them) as one
    batch: a key a worker's worlds did not give is zeros there, masked out."""
    keys = list(dict.fromkeys(key for info in infos for key in info))  # in the order they first come
    joined: dict[str, Any] = {}
    for key in keys:
        given = next(info[key] for info in infos if key in info)
        if isinstance(given, dict):
            joined[key] = _joined([info.get(key, {}) for info in infos], counts)
            continue
        parts = [
            info[key] if key in info else np.zeros((count, *given.shape[1:]), dtype=given.dtype)
            for info, count in zip(infos, counts, strict=True)
        ]
        joined[key] = np.concatenate(parts)
    return joined


class _Worlds:
    """A worker's share of the worlds, stepped as gymnasium's SyncVectorEnv steps them (next-step autoreset:
    the step after an episode's end resets that world, with reward 0), its infos batched by the same rule
    (VectorEnv._add_info: a key's values and its `_key` mask), at a fraction of the cost a world."""

    def __init__(self, envs: list[gym.Env]) -> None:
        self.envs = envs
        self.count = len(envs)
        self.autoreset = np.zeros(self.count, dtype=bool)

    def reset(self, seeds: list[int | None], options: dict[str, Any] | None):
        answers = [env.reset(seed=seed, options=options) for env, seed in zip(self.envs, seeds, strict=True)]
        self.autoreset[:] = False
        return np.stack([observation for observation, _ in answers]), self._infos([info for _, info in answers])

    def step(self, actions: np.ndarray):
        observations, infos = [], []
        rewards = np.zeros(self.count)
        terminated = np.zeros(self.count, dtype=bool)
        truncated = np.zeros(self.count, dtype=bool)
        for i, env in enumerate(self.envs):
            if self.autoreset[i]:
                observation, info = env.reset()
            else:
                observation, rewards[i], terminated[i], truncated[i], info = env.step(actions[i])
            observations.append(observation)
            infos.append(info)
        self.autoreset = terminated | truncated
        return np.stack(observations), rewards, terminated, truncated, self._infos(infos)

    def _infos(self, infos: list[dict[str, Any]]) -> dict[str, Any]:
        columns: dict[str, list[Any]] = {}
        for info in infos:
            for key in info:
                columns.setdefault(key, [])
        batched: dict[str, Any] = {}
        for key in columns:
            present = [key in info for info in infos]
            if all(present):  # (every world gives every key: one array a key, made at once)
                values = [info[key] for info in infos]
                batched[key] = _column(values)
                batched[f"_{key}"] = np.ones(self.count, dtype=bool)
                continue
            given = next(info[key] for info in infos if key in info)
            column = _empty(given, self.count)
            for i, info in enumerate(infos):
                if key in info:
                    column[i] = info[key]
            batched[key], batched[f"_{key}"] = column, np.array(present)
        return batched


def _column(values: list[Any]) -> np.ndarray:
    """Every world's value of an info key, typed as gymnasium.vector.VectorEnv._add_info types it."""
    first = values[0]
    if type(first) in (int, float, bool) or isinstance(first, np.number):
        return np.array(values, dtype=type(first))
    if isinstance(first, np.ndarray):
        return np.stack(values).astype(first.dtype, copy=False)
    column = np.full(len(values), fill_value=None, dtype=object)
    for i, value in enumerate(values):  # (one by one: a slice would unpack a tuple or a list)
        column[i] = value
    return column


def _empty(value: Any, count: int) -> np.ndarray:
    """An info key's batch with no values yet (VectorEnv._add_info's zeros, or Nones for an object)."""
    if type(value) in (int, float, bool) or isinstance(value, np.number):
        return np.zeros(count, dtype=type(value))
    if isinstance(value, np.ndarray):
        return np.zeros((count, *value.shape), dtype=value.dtype)
    return np.full(count, fill_value=None, dtype=object)


def _worker(pipe, env_id: str, count: int, env_kwargs: dict[str, Any]) -> None:
    worlds = _Worlds([gym.make(env_id, **env_kwargs) for _ in range(count)])
    try:
        while True:
            command, data = pipe.recv()
            if command == "close":
                break
            try:
                answer = worlds.step(data) if command == "step" else worlds.reset(*data)
            except Exception as err:  # the main process raises it; the worker keeps its worlds
                pipe.send(("error", f"{type(err).__name__}: {err}"))
            else:
                pipe.send(("ok", answer))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        for env in worlds.envs:
            env.close()


def vector_entry_point(env_id: str):
    """The creator gym.make_vec calls for env_id (num_envs=, workers=, and the env's own keywords)."""

    def create(*, num_envs: int = 1, **kwargs: Any) -> SailVectorEnv:
        return SailVectorEnv(env_id, num_envs, **kwargs)

    return create
