"""PlanningAgent (issue 10): reaches goals on the perceived map without GT unsafe events."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

import safetymap
from urbannav.agents import AgentInputError, PlanningAgent, run_episode
from urbannav.env import ENV_ID, UrbanNavEnv

gymnasium.register_envs(safetymap)


@pytest.mark.parametrize("replan", ["every_step", "when_unsafe"])
def test_reaches_goal_straight_ahead(replan):
    env = gymnasium.make(ENV_ID, scene="aces-ramp", perception="gt", max_episode_steps=150)
    agent = PlanningAgent(env, replan=replan, seed=1)
    res = run_episode(env, agent, seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (3.0, 0.0)})
    assert res["success"] and res["unsafe_events"] == 0
    # 2.7 m to the tolerance circle at <= 0.5 m/s: at least 54 steps, and not much more
    assert 54 <= res["steps"] <= 90
    assert res["distance_m"] == pytest.approx(2.7, abs=0.25)
    assert res["plans"] >= 1 and (replan == "when_unsafe" or res["plans"] == res["steps"])
    # the agent handed its trajectory to the render hook
    assert env.unwrapped._plan is not None and len(env.unwrapped._plan) > 2


def test_goes_around_an_obstacle_seen_on_the_way():
    # aces-ramp: a lamp pole (r = 0.06 m) at (3.0, 2.2), the back wall's face at y = 2.9;
    # the gap above the pole is too narrow, the agent must pass below it
    env = gymnasium.make(ENV_ID, scene="aces-ramp", perception="gt", max_episode_steps=200)
    agent = PlanningAgent(env, replan="when_unsafe", seed=0)
    obs, info = env.reset(seed=0, options={"start": (0.5, 2.2, 0.0), "goal": (5.0, 2.2)})
    agent.reset()
    ys, term = [], False
    for _ in range(200):
        obs, r, term, trunc, info = env.step(agent.act(obs, info))
        assert info["cost"] == 0.0
        ys.append(info["pose"][1])
        if term or trunc:
            break
    assert term and info["is_success"]
    assert min(ys) < 2.2 - 0.3      # passed below the pole with the disc clear of it


def test_dijkstra_method_and_discrete_actions():
    env = UrbanNavEnv("aces-ramp", perception="noisy", discrete_actions=True)
    agent = PlanningAgent(env, method="dijkstra")
    obs, info = env.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (2.5, 0.5)})
    agent.reset()
    a = agent.act(obs, info)
    assert isinstance(a, int) and env.action_space.contains(a)
    for _ in range(120):
        obs, r, term, trunc, info = env.step(agent.act(obs, info))
        if term:
            break
    assert info["is_success"] and info["cost"] == 0.0


def test_bumper_memory_marks_cells_ahead():
    env = UrbanNavEnv("aces-ramp", perception="gt", terminate_on_unsafe=False)
    agent = PlanningAgent(env)
    obs, info = env.reset(seed=0, options={"start": (2.0, 2.58, math.pi / 2), "goal": (2.0, 0.5)})
    agent.reset()
    obs, r, term, trunc, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
    assert info["cost_collision"] == 1.0          # the wall face is 0.32 m ahead
    agent.act(obs, info)
    assert len(agent.bumps) == 7
    ahead = np.array(agent.bumps)
    assert np.all(ahead[:, 1] > 2.58 + 0.3)       # all ahead of the disc, towards the wall


def test_bad_arguments():
    env = UrbanNavEnv("aces-ramp", perception="gt")
    with pytest.raises(AgentInputError, match="replan"):
        PlanningAgent(env, replan="sometimes")
    with pytest.raises(AgentInputError, match="method"):
        PlanningAgent(env, method="astar")
    with pytest.raises(AgentInputError, match="lookahead"):
        PlanningAgent(env, lookahead=float("nan"))
