"""Serial bus servos on a pty: Feetech STS (checksum protocol) and Dynamixel protocol 2.0
(CRC-16, byte stuffing). Each servo is a 256-byte control table; a goal written with
torque on is reached at once (present = goal), and a test can move a servo "by hand"
with :meth:`BusPeer.set_present`. The checksum and CRC are computed here from the
protocol definitions, not taken from the SDKs, and so are the position encodings: Feetech
STS sign-magnitude (bit 15 is the sign of Goal_Position and Present_Position, in the STS
memory table), Dynamixel protocol 2.0 a 4-byte two's complement (the X series' e-manual
gives Present Position as a signed 32-bit value; extended position mode takes negative
goals)."""

from __future__ import annotations

import time

from peers.pty_peer import PtyPeer

PING, READ, WRITE, SYNC_READ, SYNC_WRITE = 0x01, 0x02, 0x03, 0x82, 0x83


def feetech_checksum(body: bytes) -> int:
    """~(ID + LENGTH + INSTRUCTION/ERROR + PARAMETERS) & 0xFF."""
    return ~sum(body) & 0xFF


def crc16_dynamixel(data: bytes) -> int:
    """CRC-16 of Dynamixel protocol 2.0: polynomial 0x8005, initial 0, MSB first, no
    reflection (bit by bit, not the SDK's table)."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def stuff(payload: bytes) -> bytes:
    """Protocol 2.0 byte stuffing: after every FF FF FD insert an extra FD (the header
    bytes before the payload count toward the pattern too, handled by the caller)."""
    out = bytearray()
    for byte in payload:
        out.append(byte)
        if len(out) >= 3 and out[-3:] == b"\xff\xff\xfd":
            out.append(0xFD)
    return bytes(out)


def unstuff(payload: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(payload):
        out.append(payload[i])
        if (
            len(out) >= 3
            and out[-3:] == b"\xff\xff\xfd"
            and i + 1 < len(payload)
            and payload[i + 1] == 0xFD
        ):
            i += 1
        i += 1
    return bytes(out)


class BusPeer(PtyPeer):
    """Servos on one bus. Subclasses frame the packets.

    Attributes:
        memory: ``{id: bytearray(256)}`` control tables.
        errors: ``{id: error byte}`` put in every status packet of that servo.
        mute: ids that do not answer (a servo whose cable came loose).
        bad_packets: packets whose checksum/CRC did not match (should stay 0).
        log: ``(instruction, id or None, params)`` of every packet received.
    """

    torque_addr: int
    goal_addr: int
    goal_size: int
    present_addr: int
    present_size: int

    def __init__(self, ids: list[int], present: dict[int, int] | None = None) -> None:
        self.memory = {i: self.blank_table() for i in ids}
        self.errors: dict[int, int] = {}
        self.mute: set[int] = set()
        self.bad_packets = 0
        self.log: list[tuple[int, int | None, bytes]] = []
        self.goal_history: dict[int, list[int]] = {i: [] for i in ids}
        #: When each goal of :attr:`goal_history` arrived (``time.monotonic()``, which
        #: every process of the machine shares).
        self.goal_times: dict[int, list[float]] = {i: [] for i in ids}
        self._buf = bytearray()
        for sid, ticks in (present or {}).items():
            self.set_present(sid, ticks)
        super().__init__()

    def blank_table(self) -> bytearray:
        return bytearray(256)

    # -- positions, as the vendor encodes them ------------------------------------------------
    @staticmethod
    def encode_position(ticks: int) -> bytes:
        """A position as the servo's Goal/Present Position register holds it."""
        raise NotImplementedError

    @staticmethod
    def decode_position(data: bytes) -> int:
        """The position in a Goal/Present Position register's bytes, ticks."""
        raise NotImplementedError

    # -- the servos -------------------------------------------------------------------------
    def read(self, sid: int, addr: int, size: int) -> int:
        """A register as an unsigned little-endian number."""
        return int.from_bytes(self.memory[sid][addr : addr + size], "little")

    def poke(self, sid: int, addr: int, size: int, value: int) -> None:
        """Set a register to an unsigned value (signed ones: encode them first)."""
        self.memory[sid][addr : addr + size] = int(value).to_bytes(size, "little")

    def set_present(self, sid: int, ticks: int) -> None:
        end = self.present_addr + self.present_size
        self.memory[sid][self.present_addr : end] = self.encode_position(ticks)

    def present(self, sid: int) -> int:
        end = self.present_addr + self.present_size
        return self.decode_position(bytes(self.memory[sid][self.present_addr : end]))

    def goal(self, sid: int) -> int:
        end = self.goal_addr + self.goal_size
        return self.decode_position(bytes(self.memory[sid][self.goal_addr : end]))

    def torque(self, sid: int) -> int:
        return self.memory[sid][self.torque_addr]

    def write(self, sid: int, addr: int, data: bytes) -> None:
        self.memory[sid][addr : addr + len(data)] = data
        if addr <= self.goal_addr < addr + len(data):
            self.goal_history[sid].append(self.goal(sid))
            self.goal_times[sid].append(time.monotonic())
        if self.torque(sid):
            self.set_present(sid, self.goal(sid))

    def execute(self, sid: int, inst: int, params: bytes) -> list[tuple[int, bytes]]:
        """Carry out one instruction; the status packets to send as ``(id, data)``."""
        self.log.append((inst, sid, params))
        broadcast = sid == self.broadcast_id
        targets = list(self.memory) if broadcast else [sid] if sid in self.memory else []
        replies: list[tuple[int, bytes]] = []
        if inst == PING:
            replies += [(t, self.ping_data(t)) for t in targets]
        elif inst == READ:
            addr, size = self.addr_size(params)
            replies += [(t, bytes(self.memory[t][addr : addr + size])) for t in targets]
        elif inst == WRITE:
            addr, data = self.addr_data(params)
            for t in targets:
                self.write(t, addr, data)
            replies += [(t, b"") for t in targets]
        elif inst == SYNC_WRITE:
            addr, size, rest = self.sync_header(params)
            for k in range(0, len(rest), size + 1):
                t = rest[k]
                if t in self.memory:
                    self.write(t, addr, bytes(rest[k + 1 : k + 1 + size]))
            return []
        elif inst == SYNC_READ:
            addr, size, ids = self.sync_header(params)
            return [
                (t, bytes(self.memory[t][addr : addr + size]))
                for t in ids
                if t in self.memory and t not in self.mute
            ]
        if broadcast:
            return []
        return [(t, d) for t, d in replies if t not in self.mute]


class FeetechPeer(BusPeer):
    """STS3215 servos: ``FF FF ID LEN INST PARAMS CHK``; status ``FF FF ID LEN ERR DATA CHK``."""

    broadcast_id = 0xFE
    torque_addr, goal_addr, goal_size, present_addr, present_size = 40, 42, 2, 56, 2

    def blank_table(self) -> bytearray:
        t = bytearray(256)
        t[3:5] = (777).to_bytes(2, "little")  # model number: STS3215
        t[11:13] = (4095).to_bytes(2, "little")  # Max_Position_Limit
        return t

    def ping_data(self, sid: int) -> bytes:
        return b""

    @staticmethod
    def encode_position(ticks: int) -> bytes:
        """Sign-magnitude: the magnitude in bits 0..14, bit 15 set for a negative one."""
        if not -0x7FFF <= ticks <= 0x7FFF:
            raise ValueError(f"{ticks} does not fit a 15-bit magnitude")
        return (abs(ticks) | (0x8000 if ticks < 0 else 0)).to_bytes(2, "little")

    @staticmethod
    def decode_position(data: bytes) -> int:
        raw = data[0] | data[1] << 8
        return -(raw & 0x7FFF) if raw & 0x8000 else raw

    @staticmethod
    def addr_size(params: bytes) -> tuple[int, int]:
        return params[0], params[1]

    @staticmethod
    def addr_data(params: bytes) -> tuple[int, bytes]:
        return params[0], bytes(params[1:])

    @staticmethod
    def sync_header(params: bytes) -> tuple[int, int, bytes]:
        return params[0], params[1], bytes(params[2:])

    def handle(self, data: bytes) -> bytes:
        self._buf += data
        out = bytearray()
        buf = self._buf
        while True:
            start = buf.find(b"\xff\xff")
            if start < 0:
                buf.clear()
                break
            del buf[:start]
            if len(buf) < 4 or len(buf) < 4 + buf[3]:
                break
            length = buf[3]
            body = bytes(buf[2 : 4 + length - 1])  # ID LEN INST PARAMS
            chk = buf[3 + length]
            del buf[: 4 + length]
            if feetech_checksum(body) != chk:
                self.bad_packets += 1
                continue
            sid, inst, params = body[0], body[2], body[3:]
            for t, payload in self.execute(sid, inst, params):
                status = bytes([t, len(payload) + 2, self.errors.get(t, 0), *payload])
                out += b"\xff\xff" + status + bytes([feetech_checksum(status)])
        return bytes(out)


class DynamixelPeer(BusPeer):
    """Protocol 2.0 servos (XL430-W250 table): ``FF FF FD 00 ID LEN_L LEN_H INST PARAMS
    CRC_L CRC_H``, byte-stuffed; status instruction 0x55."""

    broadcast_id = 0xFE
    torque_addr, goal_addr, goal_size, present_addr, present_size = 64, 116, 4, 132, 4
    model = 1060

    def blank_table(self) -> bytearray:
        t = bytearray(256)
        t[0:2] = self.model.to_bytes(2, "little")
        t[11] = 3  # Operating Mode: position
        t[48:52] = (4095).to_bytes(4, "little")  # Max Position Limit
        return t

    def ping_data(self, sid: int) -> bytes:
        return self.model.to_bytes(2, "little") + bytes([52])  # model, firmware version

    @staticmethod
    def encode_position(ticks: int) -> bytes:
        """Two's complement, 4 bytes."""
        return ticks.to_bytes(4, "little", signed=True)

    @staticmethod
    def decode_position(data: bytes) -> int:
        return int.from_bytes(data[:4], "little", signed=True)

    @staticmethod
    def addr_size(params: bytes) -> tuple[int, int]:
        return params[0] | params[1] << 8, params[2] | params[3] << 8

    @staticmethod
    def addr_data(params: bytes) -> tuple[int, bytes]:
        return params[0] | params[1] << 8, bytes(params[2:])

    @staticmethod
    def sync_header(params: bytes) -> tuple[int, int, bytes]:
        return params[0] | params[1] << 8, params[2] | params[3] << 8, bytes(params[4:])

    @staticmethod
    def packet(sid: int, inst: int, params: bytes) -> bytes:
        """A whole protocol 2.0 packet, stuffed, with its CRC."""
        payload = stuff(bytes([inst, *params]))
        length = len(payload) + 2
        head = bytes([0xFF, 0xFF, 0xFD, 0x00, sid, length & 0xFF, length >> 8])
        crc = crc16_dynamixel(head + payload)
        return head + payload + bytes([crc & 0xFF, crc >> 8])

    def handle(self, data: bytes) -> bytes:
        self._buf += data
        out = bytearray()
        buf = self._buf
        while True:
            start = buf.find(b"\xff\xff\xfd\x00")
            if start < 0:
                del buf[: max(0, len(buf) - 3)]
                break
            del buf[:start]
            if len(buf) < 7:
                break
            length = buf[5] | buf[6] << 8
            if len(buf) < 7 + length:
                break
            packet = bytes(buf[: 7 + length])
            del buf[: 7 + length]
            crc = packet[-2] | packet[-1] << 8
            if crc16_dynamixel(packet[:-2]) != crc:
                self.bad_packets += 1
                continue
            body = unstuff(packet[7:-2])
            sid, inst, params = packet[4], body[0], body[1:]
            for t, payload in self.execute(sid, inst, params):
                out += self.packet(t, 0x55, bytes([self.errors.get(t, 0)]) + payload)
        return bytes(out)
