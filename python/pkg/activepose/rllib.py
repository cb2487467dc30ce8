"""Ray RLlib: `crowd_pose_v6` through `ray.rllib.env.wrappers.pettingzoo_env.ParallelPettingZooEnv`,
one policy shared by every camera, PPO sampled by several env runners (Ray processes that
may live on other machines of a Ray cluster).

Needs `pip install "activepose[rllib]"` (ray[rllib] and torch). Every env runner imports
`activepose`, so install the package on every machine of the cluster.

```python
from activepose.rllib import train

results = train(iterations=2, num_env_runners=2, env_config={"cams": 3, "humans": 3, "max_episode_steps": 50})
print(results[-1]["env_runners"]["episode_return_mean"])
```

`python/examples/rllib_shared_policy.py` is the command-line version (`--address auto` for a
running cluster).
"""

from __future__ import annotations

import os
from typing import Any

try:
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
except ImportError as error:  # pragma: no cover - exercised only without ray
    raise ImportError(
        "activepose.rllib needs ray[rllib] and torch: pip install 'activepose[rllib]'"
    ) from error

from .pettingzoo_env import parallel_env

#: The name the env is registered under with `ray.tune.registry.register_env`.
ENV_NAME = "activepose_crowd_pose_v6"
#: The one policy (RLModule) every camera maps to.
SHARED_POLICY = "shared"


class ActivePoseRLlibEnv(ParallelPettingZooEnv):
    """`activepose.parallel_env(**env_config)` as an RLlib `MultiAgentEnv`.

    Every camera is live for the whole episode, so the agent lists are all cameras (set here
    too, since some RLlib releases left them empty in the wrapper).
    """

    def __init__(self, env_config: dict[str, Any] | None = None) -> None:
        super().__init__(parallel_env(**dict(env_config or {})))
        self.possible_agents = list(self.par_env.possible_agents)
        self.agents = list(self.possible_agents)
        self._agent_ids = set(self.possible_agents)

    def render(self, *_: Any) -> None:
        """No renderer."""
        return None


def shared_policy(agent_id: Any, *args: Any, **kwargs: Any) -> str:
    """Maps every camera to the shared policy."""
    return SHARED_POLICY


def register() -> None:
    """Registers `ENV_NAME` with Ray Tune (idempotent)."""
    from ray.tune.registry import register_env

    register_env(ENV_NAME, lambda config: ActivePoseRLlibEnv(dict(config)))


def build_config(
    num_env_runners: int = 2,
    env_config: dict[str, Any] | None = None,
    seed: int = 0,
    train_batch_size: int = 600,
    minibatch_size: int = 150,
    num_epochs: int = 2,
    lr: float = 3e-4,
    hidden: tuple[int, ...] = (64, 64),
) -> Any:
    """A PPO config (RLlib's new API stack) for the shared camera policy.

    Args:
        num_env_runners: env-runner processes sampling in parallel (0: sample in the driver).
        env_config: keyword arguments of `activepose.parallel_env` (`cams`, `humans`,
            `max_episode_steps`, `action_masking`, ...).
        seed: RLlib's seed (env runners and the learner).
        train_batch_size: agent steps per training batch.
        minibatch_size: agent steps per SGD minibatch.
        num_epochs: passes over each batch.
        lr: learning rate.
        hidden: the MLP's hidden layer sizes.
    """
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    return (
        PPOConfig()
        .environment(ENV_NAME, env_config=dict(env_config or {}))
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=1)
        .multi_agent(policies={SHARED_POLICY}, policy_mapping_fn=shared_policy)
        .rl_module(
            rl_module_spec=MultiRLModuleSpec(
                rl_module_specs={
                    SHARED_POLICY: RLModuleSpec(model_config=DefaultModelConfig(fcnet_hiddens=list(hidden)))
                }
            )
        )
        .training(
            lr=lr,
            gamma=0.99,
            lambda_=0.95,
            clip_param=0.2,
            train_batch_size_per_learner=train_batch_size,
            minibatch_size=minibatch_size,
            num_epochs=num_epochs,
        )
        .debugging(seed=seed)
    )


def train(
    iterations: int = 2,
    num_env_runners: int = 2,
    env_config: dict[str, Any] | None = None,
    address: str | None = None,
    seed: int = 0,
    checkpoint_dir: str | None = None,
    **config_options: Any,
) -> list[dict[str, Any]]:
    """Trains the shared policy for `iterations` PPO iterations and returns each iteration's
    result dict (`training_iteration`, `num_env_steps_sampled_lifetime`,
    `env_runners/episode_return_mean`, ...).

    Args:
        address: a running Ray cluster (`"auto"`, or `"ray://host:10001"`); `None` starts a
            local one with `max(2, num_env_runners + 1)` CPUs.
        checkpoint_dir: where to save the trained algorithm at the end (`None`: not saved).
        **config_options: passed to `build_config`.
    """
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    started = False
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=max(2, num_env_runners + 1), include_dashboard=False)
        else:
            ray.init(address=address)
        started = True
    register()
    algo = build_config(num_env_runners, env_config, seed, **config_options).build_algo()
    try:
        results = [algo.train() for _ in range(iterations)]
        if checkpoint_dir is not None:
            algo.save_to_path(os.path.abspath(checkpoint_dir))
    finally:
        algo.stop()
        if started:
            ray.shutdown()
    return results


class RLlibPolicy:
    """A camera policy trained by `train` (the shared RLModule of an algorithm checkpoint, as
    `checkpoint_dir` or `rllib_shared_policy.py --checkpoint` saves it), acting like the
    package's own policies: `act_dict(env)` on the env's latest observations, so
    `activepose.run_episode(RLlibPolicy(path), env, seed=s)` scores it on the same episodes
    as a `LearnedPolicy` or a `ScriptedPolicy`.

    `greedy` takes each component's most likely choice (the distribution's mode, as
    `LearnedPolicy` does by default); otherwise actions are sampled from torch's generator,
    seeded by `reset`. The module is a feed-forward MLP (the default PPO module), so `reset`
    clears no state. `path` is the algorithm checkpoint, or the module's own folder.
    """

    def __init__(self, path: str | os.PathLike[str], *, greedy: bool = True, name: str | None = None) -> None:
        from pathlib import Path

        from ray.rllib.core.rl_module.rl_module import RLModule

        root = Path(path)
        module_dir = root / "learner_group" / "learner" / "rl_module" / SHARED_POLICY
        if not module_dir.is_dir():
            module_dir = root
        if not (module_dir / "module_state.pkl").exists() and not any(module_dir.glob("module_state*")):
            raise FileNotFoundError(f"{root}: no RLlib checkpoint of the `{SHARED_POLICY}` module (learner_group/learner/rl_module/{SHARED_POLICY})")
        # RLlib reads checkpoints through pyarrow, which takes absolute paths only.
        self._module = RLModule.from_checkpoint(str(module_dir.resolve()))
        self._module.eval()
        self._dist = self._module.get_inference_action_dist_cls()
        self.greedy = greedy
        self.name = name or f"rllib:{root.name}"

    def __repr__(self) -> str:
        return f"RLlibPolicy({self.name!r}, greedy={self.greedy})"

    def reset(self, seed: int = 0) -> None:
        """Seeds the sampling (torch's global generator) for a new episode."""
        import torch

        torch.manual_seed(int(seed))

    def act(self, env: Any) -> Any:
        """Every camera's action now, int64 `(cameras, components)`, from the env's latest
        observations."""
        import numpy as np
        import torch

        observations = getattr(env, "unwrapped", env).last_result.observations
        with torch.no_grad():
            batch = {"obs": torch.as_tensor(np.asarray(observations), dtype=torch.float32)}
            logits = self._module.forward_inference(batch)["action_dist_inputs"]
            dist = self._dist.from_logits(logits)
            actions = (dist.to_deterministic() if self.greedy else dist).sample()
        return actions.numpy().astype(np.int64)

    def act_dict(self, env: Any) -> dict[str, Any]:
        """`act(env)` keyed by PettingZoo agent name (`camera_0`, ...)."""
        return {f"camera_{i}": row for i, row in enumerate(self.act(env))}
