"""The plants that integrate the arm: the Moreau step, the event-located RK4 plant, the drive
train's plant, the choice of the plant step, and the compiled core's layout (compiled.py) of a
scenario.

Here: compiled, drivetrain, eventplant, plant, plantstep.
"""
