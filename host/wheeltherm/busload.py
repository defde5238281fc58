"""CAN bus load from the DBC: each periodic message's worst-case frame length
(bit stuffing included) times its rate (``GenMsgCycleTime``), over the bit rate.

A classic data frame with an 11-bit identifier and n data bytes has
34 + 8n bits that bit stuffing covers (SOF, identifier, RTR, IDE, r0, DLC,
data, CRC) and 13 that it does not (CRC delimiter, ACK slot and delimiter,
end of frame, intermission); the transmitter inserts a stuff bit after five
equal bits, at worst one every four bits after the first:
(34 + 8n - 1) // 4 (Bosch CAN 2.0 part A, 3.1.1 and 3.2; the worst case of
Davis et al., "Controller Area Network (CAN) schedulability analysis",
Real-Time Systems 35, 2007, eq. 1). An 8-byte frame: 135 bits at worst
(111 without stuffing). An extended (29-bit) frame: 54 + 8n stuffed, 13 not.
"""

from __future__ import annotations

from dataclasses import dataclass

from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage

BIT_RATES = (500_000, 1_000_000)


def worst_case_bits(length: int, extended: bool = False) -> int:
    """Worst-case bits on the wire of one classic data frame of ``length`` bytes."""
    stuffed = (54 if extended else 34) + 8 * length
    return stuffed + 13 + (stuffed - 1) // 4


@dataclass(frozen=True)
class Load:
    frames_per_s: float
    bits_per_s: float

    def share(self, bit_rate: int) -> float:
        """Of the bus's bit rate, 0..1."""
        return self.bits_per_s / bit_rate


def message_load(msg: DbcMessage) -> Load:
    if not msg.cycle_time:
        return Load(0.0, 0.0)
    rate = 1000.0 / msg.cycle_time
    return Load(rate, rate * worst_case_bits(msg.length, msg.is_extended_frame))


def bus_load(db: Database, sender: str | None = None) -> Load:
    """Every periodic message of ``sender`` (all senders if None)."""
    msgs = [m for m in db.messages if sender is None or sender in m.senders]
    loads = [message_load(m) for m in msgs]
    return Load(sum(x.frames_per_s for x in loads), sum(x.bits_per_s for x in loads))


def report(db: Database, sender: str = "WheelTherm") -> dict[str, float]:
    """The figures ``make bench`` prints: the ECU's output and the whole DBC."""
    ecu, everything = bus_load(db, sender), bus_load(db)
    out: dict[str, float] = {"ecu_frames_per_s": ecu.frames_per_s, "ecu_bits_per_s": ecu.bits_per_s,
                             "all_frames_per_s": everything.frames_per_s, "all_bits_per_s": everything.bits_per_s}
    for rate in BIT_RATES:
        out[f"ecu_load_pct_{rate // 1000}k"] = round(100.0 * ecu.share(rate), 2)
        out[f"all_load_pct_{rate // 1000}k"] = round(100.0 * everything.share(rate), 2)
    return out
