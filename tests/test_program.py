"""Programs: parsing with line numbers and keys, planning every step, running on the loop."""

from __future__ import annotations

import json
import math
import textwrap

import pytest

from armjog.errors import ArmjogError, PathError
from armjog.moves.program import (
    KeyLines,
    ProgramError,
    StepPathError,
    parse_program,
    plan_program,
)
from test_moves_support import GRIPPER_ARM, arm, desk, follow, new_loop

GOOD = textwrap.dedent(
    """\
    # a small program
    [program]
    name = "demo"
    speed_mps = 0.1

    [[step]]
    move_to = [-0.10, 0.25]

    [[step]]
    line_to = [-0.10, 0.15]
    speed_mps = 0.05

    [[step]]
    arc = { center = [-0.15, 0.15], to = [-0.20, 0.15], direction = "ccw" }

    [[step]]
    wait_s = 0.25

    [[step]]
    speed_mps = 0.2

    [[step]]
    waypoints = [
      [-0.15, 0.25],
      [-0.05, 0.28],
    ]
    corner_m = 0.003
    """
)


def _problems(text: str) -> list[tuple[int, str, str]]:
    with pytest.raises(ProgramError) as info:
        parse_program(text, "p.toml")
    return [(p.line, p.key, p.message) for p in info.value.problems]


def test_a_good_program_parses() -> None:
    prog = parse_program(GOOD)
    assert prog.name == "demo" and prog.speed_mps == 0.1
    kinds = [s.kind for s in prog.steps]
    assert kinds == ["move_to", "line_to", "arc", "wait_s", "speed_mps", "waypoints"]
    assert [s.line for s in prog.steps] == [6, 9, 13, 16, 19, 22]
    assert prog.steps[1].options == {"speed_mps": 0.05}
    assert prog.steps[5].value == [(-0.15, 0.25), (-0.05, 0.28)]


def test_every_problem_is_reported_with_its_line_and_key() -> None:
    text = textwrap.dedent(
        """\
        [program]
        speed_mps = -1
        colour = "red"

        [[step]]
        move_to = [0.1, 0.2]

        [[step]]
        line_to = [0.1, "x"]

        [[step]]
        arc = { via = [0.1, 0.1] }

        [[step]]
        wait_s = 1
        gripper = "open"

        [[step]]
        gripper = "half"

        [[step]]
        wait_s = 1
        route = "joint"

        [[step]]
        line_to = [0.1, 0.2]
        sped_mps = 0.1
        """
    )
    problems = _problems(text)
    lines = {line: key for line, key, _ in problems}
    assert lines == {
        2: "program.speed_mps",
        3: "program.colour",
        9: "step 2: line_to",
        12: "step 3: arc",
        14: "step 4",
        19: "step 5: gripper",
        23: "step 6: route",
        27: "step 7: sped_mps",
    }
    messages = dict((key, msg) for _, key, msg in problems)
    assert "must be a finite number > 0 (m/s), got -1" in messages["program.speed_mps"]
    assert "known: name, speed_mps" in messages["program.colour"]
    assert "found wait_s, gripper" in messages["step 4"]
    assert "unknown key" in messages["step 7: sped_mps"]
    with pytest.raises(ProgramError) as info:
        parse_program(text, "p.toml")
    assert str(info.value).startswith("p.toml: 8 problems\n  p.toml:2: program.speed_mps:")


def test_toml_syntax_error_gives_the_line() -> None:
    problems = _problems("[program]\nname = 'x'\n\n[[step]]\nmove_to = [0.1, 0.2\n")
    assert problems[0][0] == 5 and "not valid TOML" in problems[0][2]


def test_empty_program_and_wrong_steps_table() -> None:
    assert "no steps" in _problems("[program]\nname = 'x'\n")[0][2]
    problems = _problems("[[steps]]\nmove_to = [0.1, 0.2]\n")
    assert problems[0][0] == 1 and "steps are [[step]] tables" in problems[0][2]


def test_key_locator_skips_multiline_values_and_strings() -> None:
    text = textwrap.dedent(
        """\
        [program]
        name = \"\"\"
        speed_mps = 'not a key'
        \"\"\"
        [[step]]
        waypoints = [
          [0.1, 0.2],  # wait_s = 3 is a comment
          [0.2, 0.2],
        ]
        speed_mps = 0.1
        [[step]]
        "wait_s" = 1
        """
    )
    keys = KeyLines(text)
    assert keys.line("program", "name") == 2
    assert keys.line("program", "speed_mps") == 1  # not a key: the table's line
    assert keys.line("step", 1, "waypoints") == 6
    assert keys.line("step", 1, "speed_mps") == 10
    assert keys.line("step", 2, "wait_s") == 12
    assert keys.line("nothing", "here") == 0


def test_planning_estimates_the_duration() -> None:
    plan = plan_program(parse_program(GOOD, "demo.toml"), desk())
    assert len(plan.steps) == 6
    durations = [s.item.duration_s for s in plan.steps]
    assert durations[3] == 0.25 and durations[4] == 0.0
    assert all(d > 0.3 for i, d in enumerate(durations) if i not in (3, 4))
    assert plan.duration_s == pytest.approx(sum(durations))


def test_an_unreachable_step_names_its_line_and_where() -> None:
    text = GOOD.replace("line_to = [-0.10, 0.15]", "line_to = [-0.10, -0.05]")
    with pytest.raises(StepPathError) as info:
        plan_program(parse_program(text, "demo.toml"), desk())
    err = info.value
    assert err.line == 10 and err.step == 2  # the line of its line_to key
    assert isinstance(err, PathError) and isinstance(err, ProgramError)
    assert str(err).startswith(
        "demo.toml:10: step 2 (line_to (-0.1, -0.05)): unreachable at segment 1"
    )
    assert "joints.beta.max_deg" in str(err)


def test_a_speed_above_the_arm_limit_names_its_line() -> None:
    text = GOOD.replace("speed_mps = 0.2", "speed_mps = 0.5")
    with pytest.raises(StepPathError, match=r"demo.toml:20: step 5 .*max_tip_speed_mps = 0.25"):
        plan_program(parse_program(text, "demo.toml"), desk())


def test_gripper_without_a_gripper_joint_says_so() -> None:
    text = GOOD + '\n[[step]]\ngripper = "close"\n'
    with pytest.raises(StepPathError) as info:
        plan_program(parse_program(text, "demo.toml"), desk())
    msg = str(info.value)
    assert "demo.toml:30: step 7 (gripper close)" in msg
    assert "no joint 'gripper'" in msg and "add a [joints.gripper] table" in msg


def test_gripper_steps_set_the_joint_and_wait_for_it() -> None:
    config = arm(GRIPPER_ARM)
    text = textwrap.dedent(
        """\
        [gripper]
        open_deg = 80
        closed_deg = 5

        [[step]]
        gripper = "open"
        [[step]]
        line_to = [-0.05, 0.25]
        [[step]]
        gripper = "close"
        """
    )
    loop = new_loop(config)
    seen: list[float] = []
    loop.add_listener(lambda tel: seen.append(tel["joints"]["gripper"]))
    plan = plan_program(parse_program(text), config, dict(loop.targets), loop.set_joint)
    rate = config.joints["gripper"].max_rate
    assert plan.steps[0].item.duration_s == pytest.approx(math.radians(70) / rate + 0.05)
    assert plan.steps[2].item.duration_s == pytest.approx(math.radians(75) / rate + 0.05)
    follow(loop, plan.timeline())
    assert max(seen) == pytest.approx(math.radians(80))
    assert seen[-1] == pytest.approx(math.radians(5))


def test_gripper_angles_outside_the_joint_limits_are_refused() -> None:
    text = "[gripper]\nopen_deg = 120\n\n[[step]]\ngripper = 'open'\n"
    with pytest.raises(
        StepPathError, match=r"p:2: gripper.open_deg: 120 deg is outside joints.gripper"
    ):
        plan_program(parse_program(text, "p"), arm(GRIPPER_ARM))


def test_a_program_runs_through_the_loop_within_its_plan() -> None:
    config = desk()
    loop = new_loop(config)
    plan = plan_program(parse_program(GOOD), config, dict(loop.targets), loop.set_joint)
    timeline = plan.timeline()
    run = follow(loop, timeline, settle_s=0.0)
    assert timeline.finished and timeline.ended is None
    assert len(run.tip) * loop.dt == pytest.approx(plan.duration_s, abs=0.05)
    assert run.tip[-1] == pytest.approx((-0.05, 0.28), abs=1e-9)
    assert set(run.status) <= {"ok", "stopped", "near_singular"}


def test_errors_are_armjog_errors_and_value_errors() -> None:
    with pytest.raises(ProgramError) as info:
        parse_program("[[step]]\nwait_s = -1\n")
    assert isinstance(info.value, ArmjogError) and isinstance(info.value, ValueError)
    assert json.dumps(info.value.problems[0].__dict__)


def test_a_wait_longer_than_an_hour_is_refused_with_its_line() -> None:
    with pytest.raises(ProgramError) as info:
        parse_program("[[step]]\nwait_s = 3600\n\n[[step]]\nwait_s = 1e9\n", "p.toml")
    assert "p.toml:5: step 2: wait_s: must be at most 3600 s" in str(info.value)
    assert len(info.value.problems) == 1  # an hour itself is fine
