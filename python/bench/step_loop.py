"""Steps a raw-binding Env (mode env) or an 8-instance VecEnv with out= buffers (mode vec) N env
steps with fixed random actions, one thread: python/bench/instructions.sh counts its instructions."""
import sys
import numpy as np
from activepose import _activepose
from activepose._config import dumps, env_config
mode, n = sys.argv[1], int(sys.argv[2])
config = dumps(env_config(3, 6, "ctcr", {}))
rng = np.random.default_rng(0)
if mode == "env":
    drawn = rng.integers(0, 3, size=(max(n, 1), 3, 3))
    env = _activepose.Env("blank", config, 0)
    env.reset(0)
    for i in range(n):
        result = env.step(drawn[i])
        if result.terminated or result.truncated:
            env.reset()
else:
    drawn = rng.integers(0, 3, size=(max(n // 8, 1), 8, 3, 3))
    envs = _activepose.VecEnv("blank", config, 8, False, 1)
    out = envs.reset(0)
    for i in range(n // 8):
        envs.step(drawn[i], out)
