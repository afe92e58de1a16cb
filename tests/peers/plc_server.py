#!/usr/bin/env python3
"""A small independent PLC for the client peer tests (pymodbus 3.16).

It serves a NON-default register map, encoded here with Python's own `struct` code (not
with antisway's codec), and prints every write it receives, decoded the same independent
way, as one JSON line on stdout. The Rust test (tests/realtime/plc/client_peers.rs) uses the matching
TOML map; see RETROFIT_MAP there.

Layout (unit id 7):
  input registers 300..=304  trolley_position f32 CDAB @300, trolley_velocity i16 x0.001
                             @302, cable_length u32 CDAB x0.001 @303
  input registers 310..=313  mass u16 x10 kg @310, sway_angle i16 x0.001 @311
                             (0x8000 = no sensor), PLC heartbeat u16 @313 (312 is free)
  holding registers 40..=41  operator_acceleration f32 CDAB
  discrete input 20          control word bit 0 (anti-sway enable)
  holding 500..=504          daemon -> PLC: acceleration_command f32 CDAB @500,
                             frequency_hz u16 x0.0001 @502, sway_angle_out i16 x0.001 @503,
                             daemon_heartbeat u16 @504
  coil 10                    daemon -> PLC: status word bit 0 (ACTIVE)
Registers in 305..=309 are NOT defined: reading them is an exception (so the client's
read plan must not span that gap).

Usage: plc_server.py PORT
"""

import asyncio
import json
import struct
import sys

from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

UNIT = 7

# The values the PLC reports (engineering units), and the raw registers for them.
VALUES = {
    "trolley_position": 41.25,
    "trolley_velocity": -2.345,
    "cable_length": 31.337,
    "mass": 40750.0,
    "operator_acceleration": 0.25,
    "plc_heartbeat": 17,
}


def f32_cdab(value):
    hi, lo = struct.unpack(">HH", struct.pack(">f", value))
    return [lo, hi]


def from_f32_cdab(words):
    lo, hi = words
    return struct.unpack(">f", struct.pack(">HH", hi, lo))[0]


def i16(value):
    return struct.unpack(">H", struct.pack(">h", value))[0]


def from_i16(word):
    return struct.unpack(">h", struct.pack(">H", word))[0]


def u32_cdab(value):
    return [value & 0xFFFF, value >> 16]


def input_block_300():
    return (
        f32_cdab(VALUES["trolley_position"])
        + [i16(round(VALUES["trolley_velocity"] / 0.001))]
        + u32_cdab(round(VALUES["cable_length"] / 0.001))
    )


def input_block_310():
    return [
        round(VALUES["mass"] / 10),
        0x8000,  # sway sensor absent
        0,
        VALUES["plc_heartbeat"],
    ]


def emit(record):
    sys.stdout.write(json.dumps(record) + "\n")
    sys.stdout.flush()


async def on_access(function_code, _start, address, count, _registers, set_values):
    """Decode every write independently and report it."""
    if set_values is None:
        return None
    values = list(set_values)
    if function_code == 16 and address == 500 and count == 5:
        emit(
            {
                "fc": 16,
                "address": address,
                "acceleration_command": from_f32_cdab(values[0:2]),
                "frequency_hz": values[2] * 0.0001,
                "sway_angle_out": from_i16(values[3]) * 0.001,
                "daemon_heartbeat": values[4],
            }
        )
    elif function_code == 15 and address == 10 and count == 1:
        emit({"fc": 15, "address": address, "status_active": bool(values[0])})
    else:
        emit({"fc": function_code, "address": address, "count": count, "unexpected": True})
    return None


def device():
    regs = DataType.REGISTERS
    coils = [SimData(10, values=[False], datatype=DataType.BITS)]
    discretes = [SimData(20, values=[True], datatype=DataType.BITS)]
    holding = [
        SimData(40, values=f32_cdab(VALUES["operator_acceleration"]), datatype=regs),
        SimData(500, count=5, values=0, datatype=regs),
    ]
    inputs = [
        SimData(300, values=input_block_300(), datatype=regs),
        SimData(310, values=input_block_310(), datatype=regs),
    ]
    return SimDevice(id=UNIT, simdata=(coils, discretes, holding, inputs), action=on_access)


async def main(port):
    server = ModbusTcpServer(device(), address=("127.0.0.1", port))
    await server.serve_forever(background=True)
    emit({"ready": port})
    await asyncio.Event().wait()


if __name__ == "__main__":
    asyncio.run(main(int(sys.argv[1])))
