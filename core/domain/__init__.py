"""The robot's model of the HARPS world: the scenario, the laws of motion and sensing it shares
with the simulated truth, the operator's sketches and statements, the POMDP the robot plans with,
its belief update, the questions it may ask and how it plans during an action."""
