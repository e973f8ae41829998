"""The jobs behind the command line (``smc-gym <command>``, :mod:`smc_gym.cli`).

One module per job, each with ``main(argv) -> exit status``:

* :mod:`smc_gym.commands.evaluate`    the baseline evaluation (``python baselines/evaluate.py``);
* :mod:`smc_gym.commands.robustness`  the robustness sweeps (``python baselines/robustness.py``);
* :mod:`smc_gym.commands.animate`     the side-by-side GIF (``python baselines/animate.py``);
* :mod:`smc_gym.commands.report`      one self-contained HTML report (``python baselines/report.py``);
* :mod:`smc_gym.commands.benchmark`   throughput ratios against peers (``python benchmarks/run.py``).

The repository's script files are thin wrappers on these modules. Nothing here
is imported by ``import smc_gym``: each module loads its heavy dependencies itself.
"""
