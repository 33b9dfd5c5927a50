"""The controller protocol's step inputs, by name and in order (plugins.py has the protocol):
a leaf module, so that what is named after them (an exported law's golden vectors and FMU
variables, export/; an FMU's variables read back, foreign.py) imports nothing else."""

STEP_INPUTS = ("y", "q_d", "qd_d", "qdd_d", "tau_prev")
