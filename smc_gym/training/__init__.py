"""Training of Stable-Baselines3 agents on the smc-gym tasks.

``smc-gym train --algo ppo|sac|ppo-dr --task <task> --seed K`` (or, in a
checkout, ``python train/train.py ...``) is the entry point
(:mod:`smc_gym.training.train`); hyperparameters are data under
``smc_gym/training/configs/<algo>/<task>.yaml``, shipped with the package. The modules here:

* :mod:`smc_gym.training.config`     reading and checking a hyperparameter file, the algorithms;
* :mod:`smc_gym.training.envs`       training and evaluation envs, their seeds;
* :mod:`smc_gym.training.callbacks`  the seeded evaluation and the best-model bookkeeping;
* :mod:`smc_gym.training.train`      the command line and the training run;
* :mod:`smc_gym.training.check_horizon`  held-out horizon check of a checkpoint folder;
* :mod:`smc_gym.training.learning_curve` learning-curve figures, one run or all seeds of a task;
* :mod:`smc_gym.training.rlzoo`      RL Zoo hyperparameter files generated from the configs;
* :mod:`smc_gym.training.ship`       the queue that trains the shipped checkpoints.

The repository's ``train/<name>.py`` files are thin wrappers that run these
modules' ``main`` (so the documented ``python train/<name>.py`` commands keep
working); ``python -m smc_gym.training.<name>`` does the same from an installed wheel.
Nothing here is imported by ``import smc_gym``.
"""
