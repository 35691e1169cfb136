"""A StandardFirmata board, as far as servos go: decodes SERVO_CONFIG, analog and
extended-analog messages, pin modes and version queries, following the Firmata protocol
(MIDI-style 7-bit data bytes) rather than any client library, and clamps each pulse into
the limits as the AVR Servo library keeps them (4 µs steps)."""

from __future__ import annotations

from peers.pty_peer import PtyPeer

PIN_MODE_SERVO = 0x04


def servo_limit(value_us: int, base_us: int) -> int:
    """A SERVO_CONFIG limit as the AVR Servo library keeps it: ``attach()`` stores
    ``(base - value) / 4`` in an int8 (C division: toward zero), and the limit is
    ``base - 4 * that`` (base 544 for min, 2400 for max)."""
    diff = base_us - value_us
    quarter = abs(diff) // 4 * (1 if diff >= 0 else -1)
    return base_us - 4 * quarter


class FirmataPeer(PtyPeer):
    """Records what a host sends: :attr:`events` as tuples, :attr:`pulses` by pin.

    Attributes:
        events: ``("servo_config", pin, min_us, max_us)``, ``("pulse", pin, us)``,
            ``("pin_mode", pin, mode)``, ``("digital", pin, value)``, ``("version_query",)``.
        pulses: The pulse width each attached servo pin is producing, µs.
        modes: Each pin's mode.
    """

    version = (2, 5)

    def __init__(self) -> None:
        #: False: carry out what arrives but send nothing back (a board whose TX line
        #: broke), unlike :attr:`silent`, which drops everything.
        self.answers = True
        self.events: list[tuple[object, ...]] = []
        self.pulses: dict[int, int] = {}
        self.modes: dict[int, int] = {}
        #: Each attached pin's limits as the Servo library keeps them, µs.
        self.limits: dict[int, tuple[int, int]] = {}
        self._buf = bytearray()
        super().__init__()

    def handle(self, data: bytes) -> bytes:
        self._buf += data
        out = bytearray()
        buf = self._buf
        while buf:
            cmd = buf[0]
            if cmd == 0xF9:
                self.events.append(("version_query",))
                out += bytes([0xF9, *self.version])
                del buf[:1]
            elif cmd == 0xF0:
                end = buf.find(0xF7)
                if end < 0:
                    break
                self._sysex(bytes(buf[1:end]))
                del buf[: end + 1]
            elif 0xE0 <= cmd <= 0xEF:
                if len(buf) < 3:
                    break
                self._pulse(cmd & 0x0F, buf[1] | (buf[2] << 7))
                del buf[:3]
            elif cmd in (0xF4, 0xF5):
                if len(buf) < 3:
                    break
                pin, value = buf[1], buf[2]
                if cmd == 0xF4:
                    self.events.append(("pin_mode", pin, value))
                    self.modes[pin] = value
                    if value != PIN_MODE_SERVO:
                        self.pulses.pop(pin, None)  # StandardFirmata detaches the servo
                else:
                    self.events.append(("digital", pin, value))
                del buf[:3]
            else:
                self.events.append(("unknown", cmd))
                del buf[:1]
        return bytes(out) if self.answers else b""

    def _sysex(self, body: bytes) -> None:
        if body[0] == 0x70 and len(body) == 6:
            pin = body[1]
            lo, hi = body[2] | (body[3] << 7), body[4] | (body[5] << 7)
            self.events.append(("servo_config", pin, lo, hi))
            self.modes[pin] = PIN_MODE_SERVO
            self.limits[pin] = (servo_limit(lo, 544), servo_limit(hi, 2400))
        elif body[0] == 0x6F:
            pin = body[1]
            value = sum(b << (7 * i) for i, b in enumerate(body[2:]))
            self._pulse(pin, value)
        else:
            self.events.append(("sysex", body[0]))

    def _pulse(self, pin: int, value: int) -> None:
        self.events.append(("pulse", pin, value))
        if self.modes.get(pin) == PIN_MODE_SERVO:
            lo, hi = self.limits.get(pin, (544, 2400))
            # Servo.write(): below 544 a value is degrees (not used by armjog); then
            # writeMicroseconds() clamps into the attached limits
            self.pulses[pin] = min(max(value, lo), hi) if value >= 544 else value
