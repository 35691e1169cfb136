"""The short program that the server and browser tests preview, run, pause, resume and
stop: long enough on its straight line to pause there, short enough to run to the end."""

#: About 4.5 s on the desk arm: there (1.7 s), down a straight line at x = -0.1 (2.6 s),
#: a wait. Its steps' keys are on lines 5, 8 and 12.
SHORT = """\
[program]
name = "short"
speed_mps = 0.1

[[step]]
move_to = [-0.10, 0.25]

[[step]]
line_to = [-0.10, 0.15]
speed_mps = 0.04

[[step]]
wait_s = 0.2
"""
