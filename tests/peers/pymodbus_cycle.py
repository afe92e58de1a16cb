#!/usr/bin/env python3
"""Baseline for benches/modbus.rs: one control cycle's traffic with pymodbus's sync client.

Reads the default map's input block (20 holding registers at 0, unit 1) and writes its
output block (8 holding registers at 100), N times; prints per-cycle median / p99 / p99.9
in microseconds as one JSON line.

Usage: pymodbus_cycle.py PORT N
"""

import json
import sys
import time

from pymodbus.client import ModbusTcpClient


def main(port, n):
    client = ModbusTcpClient("127.0.0.1", port=port, timeout=1)
    if not client.connect():
        raise SystemExit(f"cannot connect to 127.0.0.1:{port}")
    out = [0x3E80, 0, 0x3DCC, 0xCCCD, 0, 0, 1, 1]
    samples = []
    for i in range(n + n // 10):
        t0 = time.perf_counter_ns()
        r = client.read_holding_registers(0, count=22, device_id=1)
        if r.isError() or len(r.registers) != 20:
            raise SystemExit(f"read failed: {r}")
        out[6] = i & 0xFFFF
        w = client.write_registers(100, out, device_id=1)
        if w.isError():
            raise SystemExit(f"write failed: {w}")
        t1 = time.perf_counter_ns()
        if i >= n // 10:  # the first 10 % warm up
            samples.append((t1 - t0) / 1000.0)
    client.close()
    samples.sort()

    def q(p):
        return samples[min(len(samples) - 1, int(p * len(samples)))]

    print(json.dumps({"n": len(samples), "median_us": q(0.5), "p99_us": q(0.99), "p999_us": q(0.999)}))


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
