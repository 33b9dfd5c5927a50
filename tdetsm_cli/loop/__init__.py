"""The control loop and the one seam around it: the Python reference loop and the driver of a
controller object, which engine and which workers run a case, and where a batch's chunks run.

Here: engines, executors, simulation.
"""
