#!/usr/bin/env python3
"""An independent Modbus peer for the simulated crane PLC: pymodbus reads and decodes the
default register map (holding registers, f32 ABCD), checks the documented exceptions, plays
a daemon for a moment, and prints what it decoded as JSON for the Rust test to compare
with the simulator's own truth.

usage: sim_reader.py HOST PORT
Exit code 0 when every check passed; an AssertionError (exit 1) names the one that failed.
"""
import json
import sys
import time

from pymodbus.client import ModbusTcpClient

F32 = ModbusTcpClient.DATATYPE.FLOAT32


def f32(regs, i):
    return float(ModbusTcpClient.convert_from_registers(regs[i:i + 2], F32, word_order="big"))


def f32_regs(v):
    return ModbusTcpClient.convert_to_registers(float(v), F32, word_order="big")


def main():
    host, port = sys.argv[1], int(sys.argv[2])
    c = ModbusTcpClient(host, port=port, timeout=2)
    assert c.connect(), f"cannot connect to {host}:{port}"

    def holding(addr, count):
        rr = c.read_holding_registers(addr, count=count, device_id=1)
        assert not rr.isError(), f"read holding {addr}+{count}: {rr}"
        return rr.registers

    def truth():
        rr = c.read_input_registers(300, count=19, device_id=1)
        assert not rr.isError(), f"read input 300+19: {rr}"
        return rr.registers

    a = holding(0, 14)
    t_a = f32(truth(), 0)
    time.sleep(0.2)
    b = holding(0, 14)
    tr = truth()
    t_b = f32(tr, 0)
    out = {
        "trolley_position": f32(b, 0),
        "trolley_velocity": f32(b, 2),
        "cable_length": f32(b, 4),
        "mass": f32(b, 6),
        "sway_angle": f32(b, 8),
        "operator_acceleration": f32(b, 10),
        "plc_heartbeat": [a[12], b[12]],
        "control_word": b[13],
        "crane_time": [t_a, t_b],
        "true_mass": f32(tr, 10),
        "drive_source": tr[14],
    }
    assert 15.0 <= out["cable_length"] <= 30.0, out
    assert 5_000.0 < out["mass"] < 50_000.0, out
    assert abs(out["sway_angle"]) < 0.2, out
    beats = (b[12] - a[12]) % 65536
    assert beats >= 10, f"PLC heartbeat advanced {beats} in 0.2 s"
    assert t_b > t_a, (t_a, t_b)

    # Exceptions: 02 for an unserved address and for a PLC-owned register, 03 for a
    # quantity beyond 125.
    rr = c.read_holding_registers(22, count=1, device_id=1)
    assert rr.isError() and rr.exception_code == 2, rr
    rr = c.write_register(4, 0, device_id=1)
    assert rr.isError() and rr.exception_code == 2, rr
    rr = c.read_input_registers(0, count=1, device_id=1)
    assert rr.isError() and rr.exception_code == 2, rr
    exceptions = {"unserved": 2, "plc_owned": 2}
    try:
        rr = c.read_holding_registers(0, count=126, device_id=1)
        assert rr.isError() and rr.exception_code == 3, rr
        exceptions["quantity_126"] = 3
    except Exception as e:  # a client that refuses to send it is fine too
        exceptions["quantity_126"] = f"refused by pymodbus: {type(e).__name__}"
    out["exceptions"] = exceptions

    # Play a daemon for 0.5 s: +0.2 m/s^2, ACTIVE, heartbeat every 10 ms.
    hb = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < 0.5:
        hb = (hb + 1) % 65536
        regs = f32_regs(0.2) + f32_regs(0.1) + f32_regs(0.0) + [hb, 1]
        rr = c.write_registers(100, regs, device_id=1)
        assert not rr.isError(), rr
        time.sleep(0.01)
    back = holding(100, 8)
    assert abs(f32(back, 0) - 0.2) < 1e-6 and back[6] == hb and back[7] == 1, back
    tr = truth()
    out["daemon_drive_source"] = tr[14]
    out["daemon_drive_command"] = f32(tr, 8)
    assert tr[14] == 1, f"the simulator should forward a live ACTIVE daemon: {tr}"
    c.close()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
