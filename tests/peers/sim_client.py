#!/usr/bin/env python3
"""Independent client for the antisway Modbus server (default map, unit 1), pymodbus 3.16.

Reads the PLC -> daemon block and decodes it with Python's own struct code (f32 ABCD),
probes the server's access rules, writes a daemon -> PLC block, and prints one JSON line.

Usage: sim_client.py PORT
"""

import json
import struct
import sys

from pymodbus.client import ModbusTcpClient


def f32_abcd(words):
    return struct.unpack(">f", struct.pack(">HH", words[0], words[1]))[0]


def exception_code(response):
    return getattr(response, "exception_code", None) if response.isError() else None


def main(port):
    client = ModbusTcpClient("127.0.0.1", port=port, timeout=2)
    if not client.connect():
        raise SystemExit(f"cannot connect to 127.0.0.1:{port}")
    r = client.read_holding_registers(0, count=14, device_id=1)
    if r.isError():
        raise SystemExit(f"read failed: {r}")
    regs = r.registers
    report = {
        "trolley_position": f32_abcd(regs[0:2]),
        "trolley_velocity": f32_abcd(regs[2:4]),
        "cable_length": f32_abcd(regs[4:6]),
        "mass": f32_abcd(regs[6:8]),
        "sway_angle": f32_abcd(regs[8:10]),
        "operator_acceleration": f32_abcd(regs[10:12]),
        "plc_heartbeat": regs[12],
        "control_word": regs[13],
        # Access rules.
        "read_beyond_map": exception_code(client.read_holding_registers(0, count=23, device_id=1)),
        "read_input_table": exception_code(client.read_input_registers(0, count=1, device_id=1)),
        "write_plc_owned": exception_code(client.write_register(12, 99, device_id=1)),
        "write_past_outputs": exception_code(client.write_registers(100, [0] * 11, device_id=1)),
    }
    hi, lo = struct.unpack(">HH", struct.pack(">f", -0.5))
    w = client.write_registers(100, [hi, lo], device_id=1)
    report["write_command_ok"] = not w.isError()
    back = client.read_holding_registers(100, count=2, device_id=1)
    report["command_read_back"] = f32_abcd(back.registers) if not back.isError() else None
    client.close()
    print(json.dumps(report))


if __name__ == "__main__":
    main(int(sys.argv[1]))
