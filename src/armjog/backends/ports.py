"""Serial ports: what is plugged in, what it probably is, and the port of a device
found by its USB serial number (pyserial's port listing, ``serial.tools.list_ports``).

A port's path can change when a board is unplugged and plugged back in
(``/dev/ttyACM0`` becomes ``/dev/ttyACM1``); its USB serial number does not. An arm
file's ``[backend]`` may therefore give ``serial_number`` instead of (or as well as)
``port``: the backend looks the device up each time it connects, reconnects included.
On Linux, ``/dev/serial/by-id/...`` links name a device the same way and work as a
``port`` as they are.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from armjog.backends.base import import_extra
from armjog.errors import BackendIOError

#: What a USB vendor:product id probably is, for ``armjog ports``.
KNOWN_DEVICES = {
    (0x2341, 0x0043): 'an Arduino Uno R3 (for StandardFirmata: kind = "firmata")',
    (0x2341, 0x0001): 'an Arduino Uno (for StandardFirmata: kind = "firmata")',
    (0x2A03, 0x0043): 'an Arduino Uno (for StandardFirmata: kind = "firmata")',
    (0x2341, 0x0042): 'an Arduino Mega 2560 (for StandardFirmata: kind = "firmata")',
    (0x2341, 0x0010): 'an Arduino Mega 2560 (for StandardFirmata: kind = "firmata")',
    (0x2341, 0x8036): 'an Arduino Leonardo (for StandardFirmata: kind = "firmata")',
    (0x2341, 0x0058): 'an Arduino Nano Every (for StandardFirmata: kind = "firmata")',
    (0x1A86, 0x7523): "a CH340 USB-serial chip: an Arduino clone (Nano, Uno) or a bus "
    "servo adapter",
    (0x1A86, 0x5523): "a CH341 USB-serial chip: an Arduino clone or a bus servo adapter",
    (0x1A86, 0x55D3): "a CH343 USB-serial chip: a bus servo adapter such as the "
    'Waveshare board of the SO-101 (kind = "feetech")',
    (0x1A86, 0x55D4): "a CH9102 USB-serial chip: an ESP32 board or a bus servo adapter",
    (0x0403, 0x6014): 'an FTDI FT232H: a ROBOTIS U2D2 (kind = "dynamixel") or another '
    "FT232H adapter",
    (0x0403, 0x6001): "an FTDI FT232R USB-serial adapter (an older Arduino, or a bus adapter)",
    (0x0403, 0x6015): "an FTDI FT-X USB-serial adapter",
    (0x0403, 0x6010): "an FTDI FT2232 USB-serial adapter",
    (0x10C4, 0xEA60): "a Silicon Labs CP210x USB-serial adapter",
}


@dataclass(frozen=True)
class PortInfo:
    """One serial device as pyserial lists it.

    Attributes:
        device: Its path now (``/dev/ttyACM0``).
        vid: USB vendor id, or None (not a USB device).
        pid: USB product id, or None.
        serial_number: The USB serial number, or None where the device has none.
        description: pyserial's description ("Arduino Uno", "USB Serial").
        manufacturer: The USB manufacturer string, or None.
        by_id: The device's ``/dev/serial/by-id/...`` link, or None.
    """

    device: str
    vid: int | None
    pid: int | None
    serial_number: str | None
    description: str
    manufacturer: str | None
    by_id: str | None

    @property
    def usb_id(self) -> str:
        """``VID:PID`` in hex, or "" for a port that is not USB."""
        if self.vid is None or self.pid is None:
            return ""
        return f"{self.vid:04x}:{self.pid:04x}"

    @property
    def probably(self) -> str:
        """What the device probably is, in words."""
        if self.vid is None or self.pid is None:
            return "not a USB device (a built-in serial port?)"
        known = KNOWN_DEVICES.get((self.vid, self.pid))
        if known is not None:
            return known
        if self.vid == 0x2341 or self.vid == 0x2A03:
            return 'an Arduino board (for StandardFirmata: kind = "firmata")'
        return "an unknown USB serial device"

    def arm_file_line(self) -> str:
        """The line to paste into the arm file's ``[backend]`` so that it finds this
        device again if its path changes."""
        if self.serial_number:
            return f'serial_number = "{self.serial_number}"'
        if self.by_id:
            return f'port = "{self.by_id}"'
        return f'port = "{self.device}"   # no serial number: the path may change'


def _by_id_links() -> dict[str, str]:
    """``{device path: /dev/serial/by-id link}`` where such links exist (Linux)."""
    import os

    directory = "/dev/serial/by-id"
    out: dict[str, str] = {}
    try:
        names = sorted(os.listdir(directory))
    except OSError:
        return out
    for name in names:
        link = os.path.join(directory, name)
        out.setdefault(os.path.realpath(link), link)
    return out


def list_ports() -> list[PortInfo]:
    """Every serial device pyserial lists, by path."""
    list_ports_mod = import_extra("serial.tools.list_ports", "firmata")
    links = _by_id_links()
    out = []
    for info in list_ports_mod.comports():
        device = str(info.device)
        out.append(
            PortInfo(
                device=device,
                vid=info.vid,
                pid=info.pid,
                serial_number=info.serial_number or None,
                description=str(info.description or ""),
                manufacturer=info.manufacturer or None,
                by_id=links.get(device),
            )
        )
    return sorted(out, key=lambda p: p.device)


def find_port(serial_number: str) -> str:
    """The path of the device whose USB serial number is ``serial_number``.

    Raises:
        BackendIOError: no such device is plugged in (a reconnect tries again).
    """
    ports = list_ports()
    for port in ports:
        if port.serial_number == serial_number:
            return port.device
    plugged = ", ".join(
        f"{p.device} ({p.serial_number or 'no serial number'})" for p in ports if p.vid is not None
    )
    raise BackendIOError(
        f"no serial device with serial_number {serial_number!r} is plugged in "
        f"(USB serial devices now: {plugged or 'none'}); armjog ports lists them"
    )


def describe(ports: list[PortInfo]) -> list[str]:
    """The lines ``armjog ports`` prints for ``ports``."""
    if not ports:
        return [
            "no serial devices found; plug the board or adapter in (on Linux, if it still "
            "does not show, check `dmesg` and that you are in the dialout group)"
        ]
    lines: list[str] = []
    for p in ports:
        ident = f" {p.usb_id}" if p.usb_id else ""
        lines.append(f"{p.device}{ident}: {p.probably}")
        details = [d for d in (p.description, p.manufacturer) if d and d != "n/a"]
        if p.serial_number:
            details.append(f"serial number {p.serial_number}")
        if details:
            lines.append(f"  {'; '.join(details)}")
        if p.by_id:
            lines.append(f"  also {p.by_id}")
        if p.vid is not None:
            lines.append(f"  for the arm file's [backend]: {p.arm_file_line()}")
    return lines


def port_of(backend: Any) -> str:
    """The path a backend with ``port`` and ``serial_number`` attributes opens now: the
    device with that serial number where one is given (looked up on every connect),
    else its ``port``."""
    serial_number = getattr(backend, "serial_number", None)
    if serial_number:
        backend.port = find_port(serial_number)
    return str(backend.port)
