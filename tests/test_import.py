import subprocess
import sys


def test_import_smc_gym_stays_light():
    code = ("import sys, smc_gym, smc_gym.env, smc_gym.dynamics; "
            "heavy = [m for m in ('torch', 'stable_baselines3', 'matplotlib', 'ray', 'numba', 'tqdm', 'yaml') "
            "if m in sys.modules]; "
            "print(heavy); sys.exit(1 if heavy else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_import_registers_the_four_envs():
    import gymnasium as gym

    import smc_gym

    assert smc_gym.ENV_IDS == ("SmcCartPole-stabilise-v0", "SmcCartPole-track-v0", "SmcCartPole-square-v0",
                               "SmcCartPole-balance-v0")
    for env_id in smc_gym.ENV_IDS:
        assert env_id in gym.registry
        assert gym.make(env_id).unwrapped.task.name in env_id
