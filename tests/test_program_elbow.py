"""``elbow = "up" | "down"`` on move_to: the side the elbow ends on, planned and run."""

from __future__ import annotations

import math
import textwrap

import pytest

from armjog.control.settings import jog_settings
from armjog.moves.planner import elbow_side
from armjog.moves.program import ProgramError, StepPathError, parse_program, plan_program
from test_moves_support import desk, follow, new_loop


def program(*steps: str) -> str:
    return "\n".join(f"[[step]]\n{textwrap.dedent(s).strip()}\n" for s in steps)


@pytest.mark.parametrize(
    ("target", "elbow"),
    [((0.15, 0.15), "up"), ((0.15, 0.15), "down"), ((-0.15, 0.2), "up"), ((-0.15, 0.2), "down")],
)
def test_move_to_ends_with_the_elbow_where_asked(target: tuple[float, float], elbow: str) -> None:
    """From the start pose (elbow down toward +x) to both sides, planned and then
    followed by the real loop: the arm ends on the asked side, at the target."""
    config = desk()
    model = jog_settings(config).model
    loop = new_loop(config)
    text = program(f'move_to = [{target[0]}, {target[1]}]\nelbow = "{elbow}"')
    plan = plan_program(parse_program(text), config, dict(loop.targets), loop.set_joint)
    run = follow(loop, plan.timeline(), settle_s=0.5)
    assert run.tip[-1] == pytest.approx(target, abs=1e-6)
    assert elbow_side(model, (loop.targets["alpha"], loop.targets["beta"])) == elbow
    assert set(run.status) <= {"ok", "stopped", "near_singular", "scaled", "at_limit"}


def test_without_elbow_the_branch_is_kept() -> None:
    config = desk()
    model = jog_settings(config).model
    start = elbow_side(model, (config.start["alpha"], config.start["beta"]))
    plan = plan_program(parse_program(program("move_to = [0.15, 0.15]")), config)
    assert elbow_side(model, plan.steps[0].plan.end_pose) == start  # type: ignore[union-attr]


def test_elbow_is_checked_with_line_and_key() -> None:
    text = program(
        'move_to = [0.1, 0.2]\nelbow = "left"',
        'line_to = [0.1, 0.1]\nelbow = "up"',
    )
    with pytest.raises(ProgramError) as info:
        parse_program(text, "p.toml")
    message = str(info.value)
    assert 'p.toml:3: step 1: elbow: must be "up" or "down", got \'left\'' in message
    assert "p.toml:7: step 2: elbow: only move_to takes elbow" in message


def test_changing_the_elbow_needs_the_joint_route() -> None:
    config = desk()
    model = jog_settings(config).model
    start = elbow_side(model, (config.start["alpha"], config.start["beta"]))
    other = "up" if start == "down" else "down"
    text = program(f'move_to = [0.15, 0.15]\nelbow = "{other}"\nroute = "cartesian"')
    with pytest.raises(StepPathError) as info:
        plan_program(parse_program(text, "p.toml"), config)
    assert "p.toml:2: step 1" in str(info.value)  # the line of its move_to
    assert f"the elbow is to be {other}" in str(info.value) and 'route = "joint"' in str(info.value)


def test_an_elbow_that_cannot_be_had_there_is_refused_not_swapped() -> None:
    """(0.3, 0.1) m with the elbow down needs alpha below its 0° stop on the desk arm:
    refused, saying so, instead of quietly taking the other side (which works)."""
    config = desk()
    model = jog_settings(config).model
    down = program('move_to = [0.3, 0.1]\nelbow = "down"')
    with pytest.raises(StepPathError) as info:
        plan_program(parse_program(down), config)
    assert "alpha = " in str(info.value) and "with the elbow down" in str(info.value)
    up = plan_program(parse_program(program('move_to = [0.3, 0.1]\nelbow = "up"')), config)
    assert elbow_side(model, up.steps[0].plan.end_pose) == "up"  # type: ignore[union-attr]
    assert math.isfinite(up.duration_s)
