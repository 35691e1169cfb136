"""An in-memory I²C bus with PCA9685 chips on it: the registers, not the driver.

Implements the ``busio.I2C`` methods Adafruit's drivers call (``try_lock``, ``unlock``,
``writeto``, ``readfrom_into``, ``writeto_then_readfrom``, ``deinit``) and the parts of
the PCA9685 datasheet that matter to servos: the register pointer auto-increments only
when MODE1's AI bit is set, PRE_SCALE is only writable while MODE1's SLEEP bit is set,
and the power-on state is MODE1 = 0x11 (asleep), PRE_SCALE = 0x1E, every LEDn full off.
"""

from __future__ import annotations

import errno

MODE1, PRE_SCALE, LED0_ON_L = 0x00, 0xFE, 0x06
SLEEP, AI = 0x10, 0x20
OSC_HZ = 25_000_000


class PCA9685Chip:
    def __init__(self) -> None:
        self.power_on()

    def power_on(self) -> None:
        self.regs = bytearray(256)
        self.regs[MODE1] = 0x11
        self.regs[0x01] = 0x04
        self.regs[PRE_SCALE] = 0x1E
        for ch in range(16):
            self.regs[LED0_ON_L + 4 * ch + 3] = 0x10  # LEDn_OFF_H bit 4: full off
        self.pointer = 0

    def write(self, data: bytes) -> None:
        if not data:
            return
        self.pointer = data[0]
        for byte in data[1:]:
            self._store(self.pointer, byte)
            if self.regs[MODE1] & AI:
                self.pointer = (self.pointer + 1) & 0xFF

    def _store(self, reg: int, value: int) -> None:
        if reg == PRE_SCALE and not self.regs[MODE1] & SLEEP:
            return  # datasheet: writes to PRE_SCALE are blocked while awake
        if reg == MODE1:
            value &= 0x7F  # RESTART is cleared by writing 1
        self.regs[reg] = value

    def read(self, n: int) -> bytes:
        out = bytearray()
        for _ in range(n):
            out.append(self.regs[self.pointer])
            if self.regs[MODE1] & AI:
                self.pointer = (self.pointer + 1) & 0xFF
        return bytes(out)

    def channel(self, ch: int) -> tuple[int, int]:
        base = LED0_ON_L + 4 * ch
        r = self.regs
        return r[base] | r[base + 1] << 8, r[base + 2] | r[base + 3] << 8

    def pulse_us(self, ch: int) -> float | None:
        """The pulse width on a channel, µs, from the registers and the 25 MHz clock:
        (OFF − ON) ticks of (PRE_SCALE + 1) / 25 MHz each; None if full off/on or asleep."""
        on, off = self.channel(ch)
        if off & 0x1000 or on & 0x1000 or self.regs[MODE1] & SLEEP:
            return None
        return ((off - on) % 4096) * (self.regs[PRE_SCALE] + 1) / OSC_HZ * 1e6

    def frequency_hz(self) -> float:
        return OSC_HZ / 4096 / (self.regs[PRE_SCALE] + 1)


class FakeI2C:
    """A bus; :attr:`fail` makes every transfer raise EREMOTEIO like a cut cable."""

    def __init__(self, chips: dict[int, PCA9685Chip]) -> None:
        self.chips = chips
        self.fail = False
        self.locked = False
        self.transfers = 0

    def _chip(self, address: int) -> PCA9685Chip:
        self.transfers += 1
        if self.fail or address not in self.chips:
            raise OSError(errno.EREMOTEIO, "Remote I/O error")
        return self.chips[address]

    def try_lock(self) -> bool:
        if self.locked:
            return False
        self.locked = True
        return True

    def unlock(self) -> None:
        self.locked = False

    def writeto(
        self, address: int, buffer: bytes, *, start: int = 0, end: int | None = None
    ) -> None:
        self._chip(address).write(bytes(buffer[start:end]))

    def readfrom_into(
        self, address: int, buffer: bytearray, *, start: int = 0, end: int | None = None
    ) -> None:
        end = len(buffer) if end is None else end
        buffer[start:end] = self._chip(address).read(end - start)

    def writeto_then_readfrom(
        self,
        address: int,
        buffer_out: bytes,
        buffer_in: bytearray,
        *,
        out_start: int = 0,
        out_end: int | None = None,
        in_start: int = 0,
        in_end: int | None = None,
    ) -> None:
        self.writeto(address, buffer_out, start=out_start, end=out_end)
        self.readfrom_into(address, buffer_in, start=in_start, end=in_end)

    def deinit(self) -> None:
        pass
