"""The arm and what acts on it, as specs and physical laws: the robot's model and limits, friction,
disturbance, the drive train's spec, the sensor, the actuator, the trajectories, and the TDE
condition (Lemma 2) on the plant's side.

Here: actuator, condition, disturbance, drive, friction, linkgeometry, robots, sensors,
trajectories.
"""
