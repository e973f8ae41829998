"""The core install's proof of life, run as a script in another interpreter (a venv with the wheel
alone, or one in which the extras' modules cannot be imported): the thesis's adaptive SMC on the ramp
task (x_d = t for 30 s, thesis III.6.1). It prints one line: the steps, terminated, truncated, and the
largest |x - x_d| over the last 5 s."""

ASMC_RAMP_EPISODE = """
import gymnasium as gym
import smc_gym
from smc_gym.controllers import AdaptiveDecoupledSMC

env = gym.make("SmcCartPole-track-v0")
policy = AdaptiveDecoupledSMC.from_env(env)
obs, _ = env.reset(seed=3)
state, start, errors = None, True, []
while True:
    action, state = policy.predict(obs, state, start)
    obs, reward, terminated, truncated, info = env.step(action)
    start = False
    errors.append(abs(float(obs[2])))
    if terminated or truncated:
        break
print(len(errors), terminated, truncated, max(errors[-500:]))
"""
