"""Gymnasium environments on the faithful model (issue 27; runner/envs/sail_env.py documents the spaces):

    import gymnasium as gym
    import runner.envs  # registers the ids
    env = gym.make("sailsitl/SailHeading-v0")

    envs = gym.make_vec("sailsitl/SailRaw-v0", num_envs=16)  # sixteen worlds over the cores (runner.envs.vector)

Ids: `sailsitl/SailRaw-v0` (rudder and sheet), `sailsitl/SailHeading-v0` (a heading; the vehicle's helm and sail
law inside), `sailsitl/SailPlan-v0` (a plan of three courses; the helm and the safety layer inside). Each takes
`scenario=` (a scenario file, its text, or a Scenario), `step_s=` and `render_mode=` ("rgb_array", "rerun")."""

from __future__ import annotations

__all__ = ["ENV_IDS", "register_envs"]

ENV_IDS = {
    "sailsitl/SailRaw-v0": "runner.envs.sail_env:RawSailEnv",
    "sailsitl/SailHeading-v0": "runner.envs.sail_env:HeadingSailEnv",
    "sailsitl/SailPlan-v0": "runner.envs.sail_env:PlanSailEnv",
}


def register_envs() -> None:
    """Register the ids with Gymnasium (once; again is harmless)."""
    from gymnasium.envs.registration import register, registry

    from runner.envs.vector import vector_entry_point

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point(env_id))


register_envs()
