"""The jog loop: the controller (time-free), the workspace, clocks and the loop."""
