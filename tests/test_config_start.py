"""The start pose's workspace checks run alongside the file's other problems (they used
to wait until every other problem was fixed), and are left out only where a value they
need has a problem of its own."""

from __future__ import annotations

from pathlib import Path

import pytest

from armjog.config import load_config
from armjog.errors import ConfigError

EXAMPLES = Path(__file__).parents[1] / "examples"


def problems(tmp_path: Path, *edits: tuple[str, str]) -> dict[str, list[str]]:
    """The problems of the desk-arm example with ``edits`` (old, new) made, by key."""
    text = (EXAMPLES / "desk_arm.toml").read_text(encoding="utf-8")
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "arm.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    out: dict[str, list[str]] = {}
    for key, message in info.value.problems:
        out.setdefault(key, []).append(message)
    return out


#: alpha 0, beta -30 deg: the tip at y = -0.075 m, below the floor at 0.
BELOW_FLOOR = (("alpha_deg = 60.0", "alpha_deg = 0.0"), ("beta_deg = 120.0", "beta_deg = -30.0"))


def test_the_start_pose_is_checked_with_other_problems(tmp_path):
    found = problems(
        tmp_path,
        *BELOW_FLOOR,
        ("rate_hz = 200", "rate_hz = 0.5"),
        ("max_rate_dps = 90.0", 'max_rate_dps = "fast"'),
    )
    assert set(found) == {"control.rate_hz", "joints.alpha.max_rate_dps", "start"}
    assert found["start"] == [
        "the start pose puts the tip at y = -0.075 m, below workspace.floor_m"
    ]


def test_every_start_pose_problem_at_once(tmp_path):
    found = problems(
        tmp_path,
        *BELOW_FLOOR,
        ('elbow_preference = "up"', 'elbow_preference = "up"\nlink_angle_min_deg = 0.0'),
        (
            "[workspace]\n",
            "[workspace]\nbox = { x_min_m = 0.4, x_max_m = 0.5, y_min_m = -1.0, y_max_m = 1.0 }\n",
        ),
        ("command_timeout_s = 0.1", "command_timeout_s = -1"),
    )
    assert "control.command_timeout_s" in found
    assert len(found["start"]) == 3, found["start"]
    text = " ".join(found["start"])
    assert "below workspace.floor_m" in text and "outside workspace.box" in text
    assert "below arm.link_angle_min_deg" in text


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("l1 = 0.20", "l1 = -0.2"), "arm.l1"),  # the tip is not known
        (("alpha_deg = 0.0", 'alpha_deg = "flat"'), "start.alpha_deg"),  # nor the pose
        (("floor_m = 0.0", 'floor_m = "table"'), "workspace.floor_m"),  # nor the floor
    ],
)
def test_a_check_needing_a_value_with_a_problem_is_left_out(tmp_path, edit, key):
    """Only that value's problem is reported: the default standing in for it would make
    the start-pose problem about an arm the file does not describe."""
    found = problems(tmp_path, *BELOW_FLOOR, edit)
    assert set(found) == {key}


def test_a_start_angle_not_given_needs_the_joint_limits(tmp_path):
    """Not given, a start angle is the middle of the joint's limits: with a limit that has
    a problem that middle is not known either."""
    found = problems(
        tmp_path,
        *BELOW_FLOOR,
        ("alpha_deg = 0.0\n", ""),
        ("min_deg = 0.0", 'min_deg = "low"'),
    )
    assert set(found) == {"joints.alpha.min_deg"}
