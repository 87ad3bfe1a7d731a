"""One EvoTorch run of a Gymnasium id, for benchmarks/gymnasium_envs.py; prints one JSON line.

Run by the peer's own interpreter (EvoTorch needs PyTorch, which evobots does not, so it
lives in ``.venv-peers/evotorch``); it imports nothing from evobots.

    .venv-peers/evotorch/bin/python benchmarks/_evotorch_runner.py \
        '{"env": "HalfCheetah-v5", "seed": 0, "steps": 500000, "popsize": 16, "test": 10}'

The setup is EvoTorch's own: ``GymNE`` with a linear policy (``Linear(obs_length,
act_length)``), its observation normalisation and one episode per solution, searched by
``PGPE`` with the ClipUp optimiser, symmetric sampling, EvoTorch's stdev learning rate 0.1
and radius 0.27, and a center step size tuned for this budget (:data:`CENTER_LR`), stepped
until the problem's interaction count reaches ``steps``. The
result is its last center, scored as a policy (with the normalisation it learned) on
``test`` episodes whose reset seeds are 10_000 + i, the same held-out starts as evobots'.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from evotorch.algorithms import PGPE
from evotorch.neuroevolution import GymNE

#: PGPE's center step size (ClipUp's max speed is twice it, as the ClipUp paper advises).
#: EvoTorch's MuJoCo examples use 0.01125 with populations of hundreds and thousands of
#: generations; at this benchmark's 20 generations of 16 that barely moves the center
#: (HalfCheetah-v5, seed 100, 160,000 steps: held-out 0.5), so the peer is given the best of
#: 0.01125, 0.05 and 0.15 there (0.5, 377.6 and -17.2): 0.05.
CENTER_LR = 0.05


def held_out(problem: GymNE, center: torch.Tensor, env_id: str, episodes: int) -> list[float]:
    policy = problem.to_policy(center)
    env = gym.make(env_id)
    out = []
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=10_000 + i)
            total, done = 0.0, False
            while not done:
                with torch.no_grad():
                    act = policy(torch.as_tensor(obs, dtype=torch.float32)).numpy()
                obs, reward, term, trunc, _ = env.step(act)
                total += float(reward)
                done = bool(term or trunc)
            out.append(total)
    finally:
        env.close()
    return out


def main(spec: dict[str, Any]) -> dict[str, Any]:
    seed = int(spec["seed"])
    # EvoTorch draws from torch's and numpy's global generators; its environments reset
    # unseeded, as its own examples run them.
    torch.manual_seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - the global generator is the one EvoTorch reads
    t0, c0 = time.perf_counter(), time.process_time()
    problem = GymNE(env=spec["env"], network="Linear(obs_length, act_length)",
                    observation_normalization=True, num_episodes=1, num_actors=1)
    lr = float(spec.get("center_lr", CENTER_LR))
    searcher = PGPE(problem, popsize=int(spec["popsize"]), center_learning_rate=lr,
                    stdev_learning_rate=0.1, optimizer="clipup",
                    optimizer_config={"max_speed": 2 * lr},
                    radius_init=float(spec.get("radius", 0.27)), symmetric=True)
    generations = 0
    while problem.interaction_count < int(spec["steps"]):
        searcher.step()
        generations += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    returns = held_out(problem, searcher.status["center"], spec["env"], int(spec["test"]))
    return {"side": "evotorch PGPE", "env": spec["env"], "seed": seed,
            "steps": int(problem.interaction_count), "generations": generations,
            "wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
            "test_returns": returns, "test_mean": float(np.mean(returns))}


if __name__ == "__main__":
    print(json.dumps(main(json.loads(sys.argv[1]))))
