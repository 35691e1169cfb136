"""The parts of ``armjog calibrate``: the LeRobot import, the marks, safe moves, the terminal."""
