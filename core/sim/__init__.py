"""The simulated truth and the simulated human. Neither reads the robot's model: the world meets
the belief only through the observations it produces."""
