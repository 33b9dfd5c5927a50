"""Studies built from runs: comparisons, sweeps, calibration, reproduction, the league, robustness,
the metrics they report, both tuners and the benchmark.

Here: bench, lawtune, league, metrics, robustness, studies, tune.
"""
