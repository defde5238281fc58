"""The bus itself: python-can on vcan0/vcan1, and the firmware binary answering on it."""

from __future__ import annotations

import socket
import struct
import time

import can
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

from wheeltherm import replay

pytestmark = pytest.mark.vcan

CAN_FRAME = struct.Struct("=IB3x8s")  # struct can_frame: id, len, pad, data


def test_python_can_sends_and_receives_on_vcan0_only() -> None:
    with can.Bus(interface="socketcan", channel="vcan0") as a, \
            can.Bus(interface="socketcan", channel="vcan0") as b, \
            can.Bus(interface="socketcan", channel="vcan1") as other:
        sent = [can.Message(arbitration_id=0x100 + i, data=bytes([i] * 8), is_extended_id=False)
                for i in range(50)]
        for m in sent:
            a.send(m)
        got = [b.recv(2.0) for _ in sent]
        assert [(m.arbitration_id, bytes(m.data)) for m in got if m] == \
               [(m.arbitration_id, bytes(m.data)) for m in sent]
        assert other.recv(0.2) is None


def test_firmware_answers_a_sync_with_a_protected_status_frame() -> None:
    ecu = replay.Ecu("vcan0", sync=True)  # returns once the ECU has bound its socket
    try:
        with socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as s:
            s.bind(("vcan0",))
            s.settimeout(replay.TICK_TIMEOUT_S)
            s.send(CAN_FRAME.pack(replay.SYNC_ID, 0, b""))
            deadline = time.monotonic() + replay.TICK_TIMEOUT_S
            while True:
                can_id, dlc, data = CAN_FRAME.unpack(s.recv(CAN_FRAME.size))
                if can_id == 0x210 or time.monotonic() > deadline:
                    break
        assert can_id == 0x210 and dlc == 8
        assert data[0] == compute_profile2_crc(data, 0x10)
        assert data[1] & 0x0F == 0  # first frame of its alive counter
    finally:
        ecu.proc.terminate()
        assert ecu.proc.wait(timeout=replay.TICK_TIMEOUT_S) == 0
