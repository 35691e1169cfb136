"""The PCA9685 backend: Adafruit's real ``adafruit_pca9685`` driver runs against an
in-memory I²C bus holding the chip's registers (mocked hardware: no Raspberry Pi or
Blinka board detection here). The pulse widths are checked from the LEDn registers and
the prescaler alone, as a scope on the output would."""

from __future__ import annotations

import math

import pytest

from armjog.backends import registry
from armjog.backends.calibration import Calibration, JointCalibration
from armjog.backends.pca9685 import PCA9685Backend
from armjog.errors import BackendIOError
from peers.configs import PWM_JOINTS, ManualClock, config
from peers.i2c_pca9685 import FakeI2C, PCA9685Chip

K_US = 2000 / 180 * 180 / math.pi
CHANNELS = {"alpha": 0, "beta": 1, "wrist": 15}


def calibration() -> Calibration:
    return Calibration(
        {
            "alpha": JointCalibration("alpha", 500, K_US, 1, 600, 2400),
            "beta": JointCalibration("beta", 2500, K_US, -1, 700, 2300),
            "wrist": JointCalibration("wrist", 1500, K_US, 1, 1000, 2000),
        }
    )


def make(bus, clock=None, **kw) -> PCA9685Backend:
    return PCA9685Backend(
        CHANNELS, calibration(), clock or ManualClock(), i2c_factory=lambda: bus, **kw
    )


@pytest.fixture
def chip():
    return PCA9685Chip()


@pytest.fixture
def bus(chip):
    return FakeI2C({0x40: chip})


def test_pulse_widths_at_50_hz(chip, bus):
    backend = make(bus)
    backend.connect()
    assert chip.frequency_hz() == pytest.approx(50.0, rel=1e-3)
    assert chip.pulse_us(0) is None  # nothing sent yet: the outputs stay off
    for alpha_deg in (10.0, 45.0, 90.0, 137.3, 170.0):
        backend.write_targets({"alpha": math.radians(alpha_deg), "beta": 1.0, "wrist": 0.0})
        want = 500 + alpha_deg * 2000 / 180
        tick_us = 1e6 / 50.0 / 4096
        assert chip.pulse_us(0) == pytest.approx(want, abs=tick_us / 2 + 0.2)
    assert chip.pulse_us(1) == pytest.approx(2500 - math.degrees(1.0) * 2000 / 180, abs=2.6)
    assert chip.pulse_us(15) == pytest.approx(1500, abs=2.6)
    assert chip.regs[0x00] & 0x20  # auto-increment on, or LEDn writes would go astray
    backend.close()


def test_clamped_to_the_calibrated_range(chip, bus):
    """Less than 1 deg beyond: clamped and reported; more: refused, nothing sent."""
    backend = make(bus)
    backend.connect()
    backend.write_targets({"alpha": math.radians(171.5), "beta": math.radians(17.5), "wrist": 0.0})
    assert chip.pulse_us(0) == pytest.approx(2400, abs=2.6)
    assert chip.pulse_us(1) == pytest.approx(2300, abs=2.6)
    assert backend.status()["clamped"] == ["alpha", "beta"]
    with pytest.raises(BackendIOError, match=r"joint alpha's motor .* 79 deg beyond"):
        backend.write_targets({"alpha": math.radians(250)})
    assert chip.pulse_us(0) == pytest.approx(2400, abs=2.6)
    assert backend.status()["connected"] is True


def test_a_restart_picks_up_the_running_pulses(chip, bus):
    """The board keeps pulsing while the program restarts: the new backend reads the
    registers and ramps from there instead of jumping."""
    clock = ManualClock()
    first = make(bus, clock)
    first.connect()
    first.write_targets({"alpha": math.radians(30), "beta": 1.0, "wrist": 0.0})
    first.close()  # hold: the pulses keep running
    assert chip.pulse_us(0) == pytest.approx(500 + 30 * 2000 / 180, abs=2.6)

    second = make(bus, clock, startup_speed_dps=30.0)
    second.connect()
    assert second.status()["pose_known"] == ["alpha", "beta", "wrist"]
    before = chip.pulse_us(0)
    second.write_targets({"alpha": math.radians(90), "beta": 1.0, "wrist": 0.0})
    assert chip.pulse_us(0) == pytest.approx(before, abs=2.6)  # no jump
    for _ in range(300):
        clock.t += 0.01
        second.write_targets({"alpha": math.radians(90)})
    assert chip.pulse_us(0) == pytest.approx(1500, abs=2.6)
    assert second.status()["jumped"] == []


def test_torque_off_turns_the_outputs_off(chip, bus):
    backend = make(bus, on_stop="torque_off")
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    backend.stop()
    assert [chip.pulse_us(ch) for ch in (0, 1, 15)] == [None, None, None]


def test_a_lost_bus_and_a_power_glitch_are_faults(chip, bus):
    clock = ManualClock()
    backend = make(bus, clock)
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    bus.fail = True
    with pytest.raises(BackendIOError, match="I2C"):
        backend.write_targets({"alpha": 1.1})
    with pytest.raises(BackendIOError, match="PCA9685"):
        backend.connect()
    bus.fail = False
    backend.connect()
    backend.write_targets({"alpha": 1.0})

    chip.power_on()  # the chip's logic supply dipped: asleep, outputs off
    clock.t += 1.0
    with pytest.raises(BackendIOError, match="lost its settings"):
        backend.write_targets({"alpha": 1.0})
    backend.connect()
    backend.write_targets({"alpha": 1.0})
    assert chip.pulse_us(0) == pytest.approx(500 + math.degrees(1.0) * 2000 / 180, abs=2.6)


@pytest.mark.parametrize("on_stop", ["hold", "torque_off"])
def test_lost_settings_with_torque_off_turn_the_outputs_off(chip, bus, on_stop):
    """Someone reprogrammed the frequency (the chip still answers): the pulses are wrong
    and it is a fault; with on_stop = "torque_off" every output goes full off before the
    bus is closed, with "hold" the outputs are left as they are."""
    clock = ManualClock()
    backend = make(bus, clock, on_stop=on_stop)
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    chip.regs[0xFE] = 100  # PRE_SCALE: another frequency
    clock.t += 1.0
    with pytest.raises(BackendIOError, match="lost its settings") as info:
        backend.write_targets({"alpha": 1.0})
    backend.stop()  # the loop's stop after a fault: the backend is disconnected
    pulses = [chip.pulse_us(ch) for ch in (0, 1, 15)]
    if on_stop == "hold":
        assert None not in pulses
        assert backend.status()["after_fault"] is None
    else:
        assert pulses == [None, None, None]
        assert "every output set to full off" in str(info.value)
        assert backend.status()["released"] is True


def test_released_by_a_fault_the_servos_stay_limp_through_a_reconnect(chip, bus):
    """on_stop = "torque_off": the fault turned every output off. A reconnect leaves them
    off and says the joints are released (the jog loop then writes nothing until a
    motion is commanded); the next write pulses again, from the last pulses."""
    clock = ManualClock()
    backend = make(bus, clock, on_stop="torque_off")
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    assert backend.released is False
    chip.regs[0xFE] = 100  # PRE_SCALE: another frequency
    clock.t += 1.0
    with pytest.raises(BackendIOError, match="lost its settings"):
        backend.write_targets({"alpha": 1.0})
    assert [chip.pulse_us(ch) for ch in (0, 1, 15)] == [None, None, None]
    backend.connect()
    assert backend.released is True and backend.settling is False
    assert [chip.pulse_us(ch) for ch in (0, 1, 15)] == [None, None, None]
    assert backend.status()["released"] is True
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})  # commanded again
    assert backend.released is False
    assert None not in [chip.pulse_us(ch) for ch in (0, 1, 15)]


def test_torque_off_after_a_power_glitch_writes_whole_registers(chip, bus):
    """A chip that restarted has auto-increment off: the full-off writes must turn it on
    first, or the four LEDn bytes would all land in LEDn_ON_L."""
    clock = ManualClock()
    backend = make(bus, clock, on_stop="torque_off")
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    chip.power_on()
    clock.t += 1.0
    with pytest.raises(BackendIOError, match=r"lost its settings.*full off"):
        backend.write_targets({"alpha": 1.0})
    assert [chip.channel(ch) for ch in (0, 1, 15)] == [(0, 0x1000)] * 3


def test_a_lost_bus_cannot_turn_the_outputs_off_and_says_so(chip, bus):
    backend = make(bus, on_stop="torque_off")
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    bus.fail = True
    with pytest.raises(BackendIOError, match="the link is dead, so the joints could not be"):
        backend.write_targets({"alpha": 1.1})
    assert chip.pulse_us(0) is not None  # still pulsing: nothing could reach the chip


def test_no_chip_at_the_address():
    backend = make(FakeI2C({}))
    with pytest.raises(BackendIOError, match="0x40"):
        backend.connect()


def test_built_from_a_config(chip, bus, tmp_path):
    cfg = config(
        tmp_path,
        PWM_JOINTS.format(alpha_addr="channel = 0", beta_addr="channel = 1"),
        'kind = "pca9685"\npwm_frequency_hz = 60',
    )
    backend = registry.make_backend(cfg, ManualClock(), i2c_factory=lambda: bus)
    backend.connect()
    backend.write_targets(dict(cfg.start))
    assert chip.frequency_hz() == pytest.approx(60.0, rel=5e-3)
    assert chip.pulse_us(0) == pytest.approx(500 + 60 * 11.1111, abs=1e6 / 60 / 4096)
