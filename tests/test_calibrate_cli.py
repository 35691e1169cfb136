"""``armjog calibrate`` driven through a pseudo-terminal (the real entry point in a
subprocess) against protocol peers on ptys: Feetech and Dynamixel buses (a joint moved
"by hand" between commands with the peer's present position; an overload, a silent
servo, a servo's own position limit made to happen mid-move), and a StandardFirmata
board (moved only by the commands). The arm file is rewritten with its comments kept."""

from __future__ import annotations

import itertools
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from armjog.backends import registry
from armjog.cli.calibrate_cmd import write_text
from armjog.config import load_config
from calibrate_support import PATIENT_CLI, PtyCli
from peers.bus_servos import DynamixelPeer, FeetechPeer
from peers.firmata import FirmataPeer

if sys.version_info >= (3, 11):
    import tomllib
else:  # the package's own fallback (pyproject: tomli before 3.11)
    import tomli as tomllib

FEETECH_FILE = """\
# my SO-101, calibrated by hand
[arm]
l1 = 0.116   # m
l2 = 0.135
elbow = "relative"

[joints.alpha]           # shoulder_lift
min_deg = 0.0
max_deg = 180.0
id = 2

[joints.beta]
min_deg = -150.0
max_deg = -10.0
id = 3
raw_min = 300
raw_max = 2000
raw_zero = 2048          # keep this comment
direction = 1

[start]
alpha_deg = 60.0
beta_deg = -90.0

[backend]
kind = "feetech"
port = "{port}"
"""

#: alpha with a range, 1000..3100 ticks, and its zero: -2.1..182.5 deg.
ALPHA_RANGE = "id = 2\nraw_min = 1000\nraw_max = 3100\nraw_zero = 1024\n"

FIRMATA_FILE = """\
# desk arm
[arm]
l1 = 0.20
l2 = 0.15

[joints.alpha]
min_deg = 10.0
max_deg = 100.0
pin = 9   # D9

[joints.beta]
min_deg = 20.0
max_deg = 160.0
pin = 10

[backend]
kind = "firmata"
port = "{port}"
"""

#: Ticks per degree of an STS3215 / Dynamixel X.
K = 4096 / 360


def arm_file(
    tmp_path: Path, port: str, *, alpha_range: bool = False, kind: str = "feetech"
) -> Path:
    text = FEETECH_FILE.format(port=port).replace('"feetech"', f'"{kind}"')
    if alpha_range:
        text = text.replace("id = 2\n", ALPHA_RANGE, 1)
    path = tmp_path / "so101.toml"
    path.write_text(text, encoding="utf-8")
    return path


def ramp_ok(goals: list[int], speed_dps: float) -> bool:
    """Every goal at most one ramp step (speed × 20 ms, rounded to whole ticks) from the
    one before."""
    step = speed_dps * K * 0.02
    return all(abs(b - a) <= step + 1 for a, b in itertools.pairwise(goals))


class TrippingFeetech(FeetechPeer):
    """A Feetech bus whose servo ``sid`` starts reporting ``error`` (or falls silent) once
    it has been sent ``trip_at`` goals in all."""

    def __init__(self, ids: list[int], present: dict[int, int]) -> None:
        self.trip: tuple[int, int, int | None] | None = None  # (sid, at, error or None: mute)
        super().__init__(ids, present)

    def write(self, sid: int, addr: int, data: bytes) -> None:
        super().write(sid, addr, data)
        trip = self.trip
        if trip is not None and sid == trip[0] and len(self.goal_history[sid]) >= trip[1]:
            if trip[2] is None:
                self.mute.add(sid)
            else:
                self.errors[sid] = trip[2]


class LimitedDynamixel(DynamixelPeer):
    """An XL430 that takes no goal outside its Min/Max Position Limit (addresses 52/48):
    a sync write has no status packet, so the goal is just not taken."""

    def write(self, sid: int, addr: int, data: bytes) -> None:
        if addr == self.goal_addr:
            ticks = self.decode_position(data[:4])
            if not self.read(sid, 52, 4) <= ticks <= self.read(sid, 48, 4):
                return
        super().write(sid, addr, data)


def test_bus_servo_joint_by_hand(tmp_path):
    """Torque off on this joint only, moved by hand to each mark (the peer's present
    position changes between commands), two angles marked: limits, zero and direction."""
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path)
        original = path.read_text()
        with PtyCli("--config", str(path), "--joint", "alpha") as cli:
            cli.expect("alpha [2048 ticks = ")
            cli.expect("]> ")
            cli.send("free")
            cli.expect("move it by hand")
            assert peer.wait_for(lambda: peer.torque(2) == 0)
            for ticks, command in ((1000, "low"), (3100, "high"), (1024, "at 0"), (2048, "at 90")):
                cli.expect("]> ")
                with peer.lock:
                    peer.set_present(2, ticks)
                cli.send(command)
            cli.expect("]> ")
            cli.send("done")
            cli.expect("holds again where it is")
            cli.expect("? [y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
    text = path.read_text(encoding="utf-8")
    assert "# my SO-101, calibrated by hand" in text and "# keep this comment" in text
    alpha = tomllib.loads(text)["joints"]["alpha"]
    assert alpha == {
        "min_deg": 0.0,
        "max_deg": 180.0,
        "id": 2,
        "raw_min": 1000,
        "raw_max": 3100,
        "raw_zero": 1024,
        "direction": 1,
    }
    assert (tmp_path / "so101.toml.bak").read_text() == original
    assert registry.validate_backend(load_config(path)) == []


@pytest.mark.parametrize("kind", ["feetech", "dynamixel"])
def test_free_releases_only_this_joint_and_hold_takes_it_back_without_a_jump(tmp_path, kind):
    peer_class = FeetechPeer if kind == "feetech" else DynamixelPeer
    with peer_class([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path, kind=kind)
        with PtyCli("--config", str(path), "--joint", "alpha") as cli:
            cli.expect("]> ")
            assert peer.wait_for(lambda: peer.torque(2) == 1 and peer.torque(3) == 1)
            cli.send("free")
            cli.expect("the other joints hold")
            assert peer.wait_for(lambda: peer.torque(2) == 0)
            assert peer.torque(3) == 1  # the elbow still holds
            with peer.lock:
                peer.set_present(2, 1500)  # moved by hand
                goals_of_2 = len(peer.goal_history[2])
            cli.expect("]> ")
            cli.send("hold")
            cli.expect("it holds where it is")
            assert peer.wait_for(lambda: peer.torque(2) == 1)
            with peer.lock:
                assert peer.goal_history[2][goals_of_2:] == [1500]  # goal = present: no jump
                assert peer.present(2) == 1500
            cli.expect("]> ")
            cli.send("free")
            cli.expect("]> ")
            cli.send("skip")
            cli.expect("holds again where it is")  # not left limp without a word
            assert cli.finish() == 0, cli.out
        with peer.lock:
            assert peer.torque(2) == 1 and peer.torque(3) == 1
            assert set(peer.goal_history[3]) == {1000}  # never moved: held where it was


def test_goals_are_ramped_and_kept_in_the_range_unless_confirmed(tmp_path):
    """'step 500' then '+': ramped, not one jump; 'g 9999 ticks' is never sent; a goal
    past the file's range goes only once confirmed; 'g 90' asks for its unit; 'g abc'
    is explained."""
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path, alpha_range=True)
        with PtyCli("--config", str(path), "--joint", "alpha", "--speed-dps", "60") as cli:
            cli.expect("range [1000, 3100] ticks = [-2.1, 182.5]°")
            cli.expect("zero 1024 ticks")
            cli.expect("]> ")
            cli.send("step 500")
            cli.expect("]> ")
            cli.send("+")
            cli.expect("at 2548 ticks")
            cli.expect("]> ")
            cli.send("g 90")
            cli.expect("90 what? Give the unit: 'g 90 ticks', or 'g 90 deg'")
            cli.expect("]> ")
            cli.send("g abc")
            cli.expect("'g' needs a number and its unit")
            cli.expect("]> ")
            cli.send("g 9999 ticks")
            cli.expect("not moved: 9999 ticks is outside what the feetech servo takes")
            cli.expect("]> ")
            cli.send("g 3300 ticks")
            cli.expect("is past the file's range [1000, 3100] by 200 ticks (17.6°)")
            cli.send("n")
            cli.expect("not moved")
            cli.expect("]> ")
            with peer.lock:
                assert max(peer.goal_history[2]) == 2548
            cli.send("g 3300 ticks")
            cli.expect("[y/N] ")
            cli.send("y")
            cli.expect("at 3300 ticks")
            cli.expect("]> ")
            cli.send("g 90 deg")
            cli.expect("at 2048 ticks (90.0°)")
            cli.expect("]> ")
            cli.send("quit")
            assert cli.finish() == 1, cli.out
        with peer.lock:
            goals = list(peer.goal_history[2])
    assert ramp_ok(goals, 60), goals
    assert max(goals) == 3300 and min(goals) >= 1000
    assert 2548 in goals and goals[-1] == 2048


@pytest.mark.parametrize("fault", ["overload", "silent"])
def test_a_fault_mid_move_stops_the_move_and_says_so(tmp_path, fault):
    """The servo reports overload (or stops answering) a few goals into a move: no more
    goals are sent, the message says what happened, the marks made before are written."""
    with TrippingFeetech([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path, alpha_range=True)
        with PtyCli("--config", str(path), "--joint", "alpha", "--speed-dps", "20") as cli:
            cli.expect("]> ")
            cli.send("low")
            cli.expect("low limit = 2048")
            with peer.lock:
                peer.set_present(2, 1000)
            cli.expect("]> ")
            cli.send("high")  # the marks are the wrong way round: sorted when written
            cli.expect("high limit = 1000")
            with peer.lock:
                peer.set_present(2, 2048)
                peer.trip = (2, len(peer.goal_history[2]) + 10, 32 if fault == "overload" else None)
            cli.expect("]> ")
            cli.send("g 3000 ticks")
            said = cli.expect("]> ")
            with peer.lock:
                tripped = len(peer.goal_history[2]) - peer.trip[1]
                last = peer.goal_history[2][-1]
            assert "the move was stopped" in said and "Your marks are kept" in said, said
            if fault == "overload":
                assert "reports overload" in said, said
            else:
                assert "did not answer" in said, said
            assert "at 3000" not in said
            assert tripped <= 1  # the goal after which it failed, no more
            assert last < 2300
            cli.send("done")
            cli.expect("? [y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert alpha["raw_min"] == 1000 and alpha["raw_max"] == 2048


def test_a_servo_position_limit_is_reported_not_claimed(tmp_path):
    """A Dynamixel whose Max Position Limit (3099) is narrower than the file's range
    (3200): calibrate still connects and says so; a goal past the limit stops there and
    the move says why."""
    with LimitedDynamixel([2, 3], {2: 2048, 3: 1000}) as peer:
        peer.poke(2, 48, 4, 3099)
        path = arm_file(tmp_path, peer.path, alpha_range=True, kind="dynamixel")
        path.write_text(path.read_text().replace("raw_max = 3100", "raw_max = 3200"))
        with PtyCli("--config", str(path), "--joint", "alpha", "--speed-dps", "60") as cli:
            cli.expect("the servo itself takes goals in [0, 3099] ticks only")
            cli.expect("]> ")
            cli.send("g 3150 ticks")
            said = cli.expect("]> ")
            assert "the servo's own position limit is 3099 ticks" in said, said
            assert "at 3150" not in said
            with peer.lock:
                assert peer.present(2) <= 3099
            cli.send("quit")
            assert cli.finish() == 1


def test_a_key_stops_a_move_and_keeps_the_marks(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path, alpha_range=True)
        with PtyCli("--config", str(path), "--joint", "alpha", "--speed-dps", "5") as cli:
            cli.expect("]> ")
            cli.send("low")
            cli.expect("]> ")
            cli.send("at 90")
            cli.expect("marked 90 deg at 2048 ticks")
            cli.expect("]> ")
            cli.send("g 3000 ticks")  # 84 deg at 5 deg/s: 17 s
            cli.expect("(a key stops)")
            assert peer.wait_for(lambda: len(peer.goal_history[2]) > 40)  # 45 ticks
            cli.key("x")
            cli.expect("stopped at")
            cli.expect("]> ")
            with peer.lock:
                count = len(peer.goal_history[2])
                where = peer.present(2)
            time.sleep(0.3)
            with peer.lock:
                assert len(peer.goal_history[2]) == count  # nothing more sent
            assert 2048 + 30 < where < 2500
            cli.send("high")
            cli.expect(f"high limit = {where} ticks")
            cli.expect("]> ")
            cli.send("done")
            cli.expect("[y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert (alpha["raw_min"], alpha["raw_max"], alpha["raw_zero"]) == (2048, where, 1024)


def test_two_angles_at_one_position_are_refused(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path)
        with PtyCli("--config", str(path), "--joint", "alpha") as cli:
            cli.expect("]> ")
            cli.send("at 0")
            cli.expect("]> ")
            cli.send("at 90")
            cli.expect("2048 ticks is where you marked 0 deg")
            cli.expect("]> ")
            cli.send("done")  # one mark: a zero, no direction
            cli.expect("[y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert alpha["raw_zero"] == 2048 and "direction" not in alpha


def test_a_file_with_new_problems_is_not_written(tmp_path):
    """A hand-moved servo below 0 ticks (a homing offset can put it there) marked as the
    low limit: the range is not one the servo takes, so check-config would fail: the
    file is left as it was."""
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path)
        before = path.read_text()
        with PtyCli("--config", str(path), "--joint", "alpha", "--yes") as cli:
            cli.expect("]> ")
            cli.send("free")
            cli.expect("]> ")
            with peer.lock:
                peer.set_present(2, -20)
            cli.send("low")
            cli.expect("low limit = -20")
            with peer.lock:
                peer.set_present(2, 3000)
            cli.expect("]> ")
            cli.send("high")
            cli.expect("]> ")
            cli.send("done")
            said = cli.expect("would have new problems:")
            assert cli.finish() == 1, cli.out
    assert "joints.alpha.raw_min" in cli.out[len(said) :], cli.out
    assert path.read_text() == before
    assert not (tmp_path / "so101.toml.bak").exists()


def test_a_range_narrower_than_the_jog_limits_brings_them_in_and_the_file_passes(tmp_path):
    """A new range, 1500..3000 ticks = 41.84..173.67 deg, inside the jog limits 0..180
    deg: the limits are written as the range's ends (to 0.1 deg, inward), said so, and
    the file written passes check-config."""
    with FeetechPeer([2, 3], {2: 1500, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path, alpha_range=True)
        with PtyCli("--config", str(path), "--joint", "alpha", "--yes") as cli:
            cli.expect("]> ")
            cli.send("low")
            cli.expect("]> ")
            cli.send("free")
            cli.expect("]> ")
            with peer.lock:
                peer.set_present(2, 3000)
            cli.send("high")
            cli.expect("]> ")
            cli.send("done")
            cli.expect("wrote ")
            assert cli.finish() == 0, cli.out
    assert "joints.alpha.min_deg = 41.9 (it was 0): the jog limit reached past" in cli.out
    assert "still has problems" not in cli.out, cli.out
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert (alpha["raw_min"], alpha["min_deg"]) == (1500, 41.9)
    assert (alpha["raw_max"], alpha["max_deg"]) == (3000, 173.6)  # 173.67 deg: in too
    check = subprocess.run(
        [sys.executable, "-m", "armjog.cli.main", "check-config", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert check.returncode == 0, check.stdout + check.stderr


def test_sweep_records_the_extremes_a_hand_move_reached(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path, alpha_range=True)
        with PtyCli("--config", str(path), "--joint", "alpha") as cli:
            cli.expect("]> ")
            cli.send("sweep")
            cli.expect("then press a key")
            assert peer.wait_for(lambda: peer.torque(2) == 0)
            assert peer.torque(3) == 1
            for ticks in (1800, 1200, 905, 1500, 2600, 3210, 2900):
                with peer.lock:
                    peer.set_present(2, ticks)
                cli.expect(f"now {ticks} |")
            cli.expect("min 905 | now 2900 | max 3210 ticks")
            cli.key("\n")
            cli.expect("swept from 905 ticks")
            cli.expect("[Y/n] ")
            assert peer.wait_for(lambda: peer.torque(2) == 1)  # taken back where it is
            assert peer.goal(2) == 2900
            cli.send("y")
            cli.expect("]> ")
            cli.send("done")
            cli.expect("[y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert alpha["raw_min"] == 905 and alpha["raw_max"] == 3210


def test_the_direction_check_moves_a_little_and_turns_a_wrong_direction_round(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path, alpha_range=True)
        with PtyCli("--config", str(path), "--joint", "alpha", "--speed-dps", "30") as cli:
            cli.expect("]> ")
            cli.send("check")
            cli.expect("did it turn the way its angle grows?")
            with peer.lock:
                assert peer.present(2) == 2048 + 34  # 3 deg the way the angle grows
            cli.send("n")
            cli.expect("it will be written as -1")
            with peer.lock:
                assert peer.present(2) == 2048  # and back
            cli.expect("]> ")
            cli.send("done")
            cli.expect("the zero must be marked again")
            cli.expect("]> ")
            cli.send("at 90")
            cli.expect("]> ")
            cli.send("done")
            cli.expect("[y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
        with peer.lock:
            goals = list(peer.goal_history[2])
    assert ramp_ok(goals, 30) and max(goals) == 2082
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert alpha["direction"] == -1 and alpha["raw_zero"] == round(2048 + 90 * K)


def test_quit_asks_before_dropping_finished_joints_and_write_keeps_them(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path)
        with PtyCli("--config", str(path)) as cli:
            cli.expect("alpha [")
            cli.expect("]> ")
            cli.send("at 90")
            cli.expect("]> ")
            cli.send("done")
            cli.expect("beta [")
            cli.expect("]> ")
            cli.send("quit")
            cli.expect("quit without writing the marks of alpha? ('write' writes them) [y/N] ")
            cli.send("n")
            cli.expect("]> ")
            cli.send("write")
            cli.expect("[y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
    data = tomllib.loads(path.read_text())["joints"]
    assert data["alpha"]["raw_zero"] == 1024  # 90 deg at 2048 ticks
    assert data["beta"]["raw_zero"] == 2048 and data["beta"]["raw_min"] == 300


def test_a_step_after_moving_by_hand_starts_from_where_the_joint_is(tmp_path):
    """Torque off, moved by hand to 1000, then '+': the goal is 1010, not the old position
    plus a step (which would make the joint jump back)."""
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path)
        with PtyCli("--config", str(path), "--joint", "alpha", "--step", "10") as cli:
            cli.expect("]> ")
            cli.send("free")
            cli.expect("]> ")
            with peer.lock:
                peer.set_present(2, 1000)
            cli.send("+")
            cli.expect("at 1010 ticks")
            assert peer.wait_for(lambda: peer.torque(2) == 1 and peer.goal(2) == 1010)
            assert 2058 not in peer.goal_history[2]
            cli.expect("]> ")
            cli.send("quit")
            assert cli.finish() == 1


def test_a_wrong_mark_is_explained_and_the_joint_stays_open(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = arm_file(tmp_path, peer.path)
        with PtyCli("--config", str(path), "--joint", "alpha") as cli:
            cli.expect("]> ")
            cli.send("low")
            cli.expect("]> ")
            cli.send("done")
            cli.expect("mark both limits")
            cli.send("at nan")
            cli.expect("finite")
            cli.send("quit")
            cli.expect("[y/N] ")
            cli.send("y")
            assert cli.finish() == 1


def test_hobby_servo_moved_slowly_by_commands(tmp_path):
    """The servo's position is unknown: Enter sends the middle of the range; 'g N us'
    ramps at --speed-dps; the marks give the µs per degree as well."""
    with FirmataPeer() as peer:
        path = tmp_path / "desk.toml"
        path.write_text(FIRMATA_FILE.format(port=peer.path), encoding="utf-8")
        with PtyCli(
            "--config", str(path), "--joint", "alpha", "--speed-dps", "400", "--yes"
        ) as cli:
            cli.expect("Enter sends")
            cli.send("")
            for command in (
                "g 1000 us",
                "low",
                "g 2000 us",
                "high",
                "g 1050 us",
                "at 0",
                "g 2050 us",
                "at 90",
                "-",
                "+",
                "done",
            ):
                cli.expect("]> ")
                cli.send(command)
            assert cli.finish() == 0, cli.out
        with peer.lock:
            pulses = [e[2] for e in peer.events if e[:2] == ("pulse", 9)]
    assert pulses[0] == round(0.5 * (544 + 2908))  # the middle of what Firmata can send
    steps = [abs(b - a) for a, b in itertools.pairwise(pulses)]
    assert max(steps) <= 400 * 2000 / 180 * 0.02 + 1  # the ramp: speed × 20 ms per step
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert alpha["pulse_min_us"] == 1000.0 and alpha["pulse_max_us"] == 2000.0
    assert alpha["pulse_zero_us"] == 1050.0
    assert alpha["us_per_deg"] == pytest.approx(1000 / 90, abs=1e-3)
    assert alpha["direction"] == 1
    assert "pin = 9   # D9" in path.read_text()


def test_backups_keep_several_versions(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text("v0\n")
    for i in range(1, 8):
        write_text(path, f"v{i}\n")
    assert path.read_text() == "v7\n"
    assert (tmp_path / "arm.toml.bak").read_text() == "v6\n"
    assert [(tmp_path / f"arm.toml.bak.{i}").read_text() for i in range(1, 5)] == [
        "v5\n",
        "v4\n",
        "v3\n",
        "v2\n",
    ]
    assert not (tmp_path / "arm.toml.bak.5").exists()


def test_a_script_on_a_pipe_runs_every_command_in_turn(tmp_path):
    """On a pipe the lines are commands, all sent at once: none is taken for the key
    that stops a move."""
    with FirmataPeer() as peer:
        path = tmp_path / "desk.toml"
        path.write_text(FIRMATA_FILE.format(port=peer.path), encoding="utf-8")
        script = "\ng 1000 us\nlow\ng 2000 us\nhigh\ndone\n"
        args = ["--config", str(path), "--joint", "alpha", "--speed-dps", "400", "--yes"]
        result = subprocess.run(
            [sys.executable, PATIENT_CLI, "calibrate", *args],
            input=script,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "stopped" not in result.stdout
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert (alpha["pulse_min_us"], alpha["pulse_max_us"]) == (1000.0, 2000.0)


EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize(
    ("example", "peer_class", "yaw", "pitch", "ids"),
    [
        ("so101_feetech.toml", FeetechPeer, "shoulder_pan", "wrist_flex", [1, 2, 3, 4, 5, 6]),
        ("pincherx100_dynamixel.toml", DynamixelPeer, "waist", "wrist_angle", [1, 2, 3, 4, 5]),
    ],
)
def test_a_spatial_arms_yaw_and_wrist_are_calibrated_like_any_joint(
    tmp_path, example, peer_class, yaw, pitch, ids
):
    """On a whole cylindrical arm (its joints named by [arm.roles], none called alpha or
    beta): the yaw's direction check speaks of its own sense (counter-clockwise seen from
    above) and moves the yaw only; marks on the yaw and the wrist pitch give their keys;
    the file written still passes check-config for its bus."""
    with peer_class(ids, dict.fromkeys(ids, 2048)) as peer:
        text = (EXAMPLES / example).read_text(encoding="utf-8")
        text = re.sub(r'(?m)^port = "[^"]*"', f'port = "{peer.path}"', text)
        path = tmp_path / example
        path.write_text(text, encoding="utf-8")
        config = load_config(path)
        yaw_id = config.joints[yaw].hardware["id"]
        pitch_id = config.joints[pitch].hardware["id"]
        yaw_dir = config.joints[yaw].hardware["direction"]
        pitch_dir = config.joints[pitch].hardware["direction"]
        with PtyCli(
            "--config", str(path), "--joint", yaw, "--joint", pitch, "--speed-dps", "60"
        ) as cli:
            cli.expect(f"{yaw} [2048 ticks = ")
            cli.expect("]> ")
            cli.send("check")
            cli.expect("counter-clockwise seen from above")
            cli.expect("did it turn the way its angle grows?")
            with peer.lock:
                assert peer.present(yaw_id) == 2048 + yaw_dir * 34  # 3° of the yaw
                assert all(peer.present(i) == 2048 for i in ids if i != yaw_id)
            cli.send("y")
            cli.expect(f"direction {yaw_dir:+d} confirmed")
            cli.expect("]> ")
            cli.send("free")
            cli.expect("the other joints hold")
            marks = ((50, "low"), (3950, "high"), (2000, "at 0"), (2000 + yaw_dir * 1024, "at 90"))
            for ticks, command in marks:
                cli.expect("]> ")
                with peer.lock:
                    peer.set_present(yaw_id, ticks)
                cli.send(command)
            cli.expect("]> ")
            cli.send("done")
            cli.expect(f"{pitch} [")
            cli.expect("]> ")
            cli.send("check")
            cli.expect("up, for a link pointing forward")
            cli.expect("did it turn the way its angle grows?")
            cli.send("y")
            cli.expect("]> ")
            cli.send("free")
            for ticks, command in ((2048, "at 0"), (2048 + pitch_dir * 512, "at 45")):
                cli.expect("]> ")
                with peer.lock:
                    peer.set_present(pitch_id, ticks)
                cli.send(command)
            cli.expect("]> ")
            cli.send("done")
            cli.expect("? [y/N] ")
            cli.send("y")
            assert cli.finish() == 0, cli.out
        written = tomllib.loads(path.read_text(encoding="utf-8"))["joints"]
        assert (written[yaw]["raw_min"], written[yaw]["raw_max"]) == (50, 3950)
        assert (written[yaw]["raw_zero"], written[yaw]["direction"]) == (2000, yaw_dir)
        assert (written[pitch]["raw_zero"], written[pitch]["direction"]) == (2048, pitch_dir)
        assert registry.validate_backend(load_config(path)) == []


def test_hobby_servo_ends_are_written_on_standardfirmatas_grid(tmp_path):
    """Ends marked off StandardFirmata's 4 µs grid are written inward onto it (the min
    up, the max down), said so, and check-config then has no grid note for them."""
    with FirmataPeer() as peer:
        path = tmp_path / "desk.toml"
        path.write_text(FIRMATA_FILE.format(port=peer.path), encoding="utf-8")
        script = "\ng 1001 us\nlow\ng 1999 us\nhigh\ndone\n"
        args = ["--config", str(path), "--joint", "alpha", "--speed-dps", "400", "--yes"]
        result = subprocess.run(
            [sys.executable, PATIENT_CLI, "calibrate", *args],
            input=script,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "pulse_min_us 1001 -> 1004 µs, inward onto StandardFirmata's 4 µs grid" in result.stdout
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert (alpha["pulse_min_us"], alpha["pulse_max_us"]) == (1004.0, 1996.0)
    assert not [n for n in registry.notes(load_config(path)) if n[0].startswith("joints.alpha")]
