"""The controllers: the paper's family (eq. 13), the laws after the paper and the model-based
baselines, the registry that reads their declarations, and plug-ins with the worker processes
their code runs in.

Here: baselines, controllers, laws, plugins, registry, sandbox, worker.
"""
