#!/usr/bin/env python3
"""Collects the per-scenario metrics CSVs written by `antisway simulate --out DIR` into the
scenario x variant summary tables of docs/simulate.md (Markdown on stdout).

    python3 docs/simulate_summary.py DIR [VARIANT,VARIANT,...]
    python3 docs/simulate_summary.py DIR --grid-summary
    python3 docs/simulate_summary.py --goal LABEL=DIR:VARIANT [LABEL=DIR:VARIANT ...]
    python3 docs/simulate_summary.py --compact DEFAULTS_DIR BEST_DIR

Only formats what the simulator wrote: no number is computed here except the mm rounding,
the worst/median rows over the 9 grid scenarios (--grid-summary) and the transfer margin.
"""
import csv
import glob
import os
import statistics
import sys

ORDER = [
    "grid_20t_15m", "grid_20t_25m", "grid_20t_35m", "grid_50t_15m", "grid_50t_25m",
    "grid_50t_35m", "grid_80t_15m", "grid_80t_25m", "grid_80t_35m",
    "hoist_while_travelling", "load_cell_error_80t", "sensorless", "gust",
]


def load(d):
    rows = {}
    variants = []
    for path in glob.glob(os.path.join(d, "*_metrics.csv")):
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                rows[(r["scenario"], r["variant"])] = r
                if r["variant"] not in variants:
                    variants.append(r["variant"])
    scenarios = [s for s in ORDER if any(k[0] == s for k in rows)]
    scenarios += sorted({k[0] for k in rows} - set(scenarios))
    return rows, scenarios, variants


def cell_residual(r):
    s = f"{float(r['residual_sway_m']) * 1000:.0f}"
    if r["window_complete"] != "true":
        s += " (cut)"
    if r["meets_goal"] == "true":
        s += " **G**"
    return s


def table(title, rows, scenarios, variants, cell):
    print(title + "\n")
    print("| scenario | " + " | ".join(variants) + " |")
    print("|---|" + "---:|" * len(variants))
    for s in scenarios:
        print(f"| {s} | " + " | ".join(cell(rows[(s, v)]) if (s, v) in rows else ""
                                       for v in variants) + " |")
    print()


def grid_summary(rows, variants):
    """Worst and median over the 9 grid scenarios: residual [mm], transfer margin [T]."""
    grid = [s for s in ORDER if s.startswith("grid_")]
    print("| variant | grid residual worst / median [mm] | grid transfer - move time, worst [T] | grid goal met |")
    print("|---|---:|---:|---:|")
    for v in variants:
        rs = [rows[(s, v)] for s in grid if (s, v) in rows]
        if not rs:
            continue
        res = [float(r["residual_sway_m"]) * 1000 for r in rs]
        margin = [(float(r["transfer_time_s"]) - float(r["operator_move_time_s"]))
                  / float(r["period_at_stop_s"]) for r in rs]
        met = sum(r["meets_goal"] == "true" for r in rs)
        print(f"| {v} | {max(res):.0f} / {statistics.median(res):.0f} | {max(margin):.2f} | {met}/{len(rs)} |")
    print()


def goal_table(specs):
    """One row per configuration LABEL=DIR:VARIANT; per goal scenario the residual [mm] and
    the transfer time minus its bound (move time + 0.5 T) [s]; P/F = goal met."""
    scen = [s for s in ORDER if s not in ("sensorless", "gust")]
    short = {"hoist_while_travelling": "hoist", "load_cell_error_80t": "load cell +20%"}
    print("| configuration | " + " | ".join(short.get(s, s.replace("grid_", "")) for s in scen)
          + " | goal met | gust [mm] |")
    print("|---|" + "---:|" * len(scen) + "---:|---:|")
    for spec in specs:
        label, rest = spec.split("=", 1)
        d, v = rest.rsplit(":", 1)
        rows, _, _ = load(d)
        cells, met = [], 0
        for s in scen:
            r = rows[(s, v)]
            ex = float(r["transfer_time_s"]) - float(r["operator_move_time_s"]) \
                - 0.5 * float(r["period_at_stop_s"])
            ok = r["meets_goal"] == "true"
            met += ok
            cells.append(f"{float(r['residual_sway_m']) * 1000:.0f} / {ex:+.2f} {'P' if ok else 'F'}")
        g = rows.get(("gust", v))
        gust = f"{float(g['residual_sway_m']) * 1000:.0f}" if g else ""
        print(f"| {label} | " + " | ".join(cells) + f" | {met}/{len(scen)} | {gust} |")
    print()


def compact(default_dir, best_dir):
    """The README table: residual [mm] / transfer [s] per variant on the key scenarios."""
    rd, _, _ = load(default_dir)
    rb, _, _ = load(best_dir)
    grid = [s for s in ORDER if s.startswith("grid_")]
    specs = [("none", rd, "none"), ("zv-eq1", rd, "zv-eq1"), ("zv-eq47", rd, "zv-eq47"),
             ("zvd-eq1", rd, "zvd-eq1"), ("zvd-eq47", rd, "zvd-eq47"), ("ssc-eq1", rd, "ssc-eq1"),
             ("ssc-eq47 (defaults)", rd, "ssc-eq47"), ("ssc-sensorless", rd, "ssc-sensorless"),
             ("ssc+zv-eq47 (defaults)", rd, "ssc+zv-eq47"),
             ("**best: ssc+zv-eq47, kc 0.07**", rb, "ssc+zv-eq47")]

    def cell(rows, s, v):
        r = rows[(s, v)]
        return f"{float(r['residual_sway_m']) * 1000:.0f} / {float(r['transfer_time_s']):.1f}"

    print("| variant | 9-grid residual worst / median [mm] | grid goal met | 80 t / 15 m | "
          "hoist 15 -> 35 m | gust (at rest) [mm] | load cell +20 % |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for label, rows, v in specs:
        res = [float(rows[(s, v)]["residual_sway_m"]) * 1000 for s in grid]
        met = sum(rows[(s, v)]["meets_goal"] == "true" for s in grid)
        gust = float(rows[("gust", v)]["residual_sway_m"]) * 1000
        print(f"| {label} | {max(res):.0f} / {statistics.median(res):.0f} | {met}/9 | "
              f"{cell(rows, 'grid_80t_15m', v)} | {cell(rows, 'hoist_while_travelling', v)} | "
              f"{gust:.0f} | {cell(rows, 'load_cell_error_80t', v)} |")
    print()


def main():
    if "--compact" in sys.argv:
        d, b = [a for a in sys.argv[1:] if a != "--compact"]
        compact(d, b)
        return
    if "--goal" in sys.argv:
        goal_table([a for a in sys.argv[1:] if a != "--goal"])
        return
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    rows, scenarios, variants = load(args[0])
    if len(args) > 1:
        variants = [v for v in args[1].split(",") if v]
    if "--grid-summary" in sys.argv:
        grid_summary(rows, variants)
        return
    table("Residual sway [mm] (5 s .. 30 s after the trolley stops; **G** = meets the goal)",
          rows, scenarios, variants, cell_residual)
    table("Fixed-window residual sway [mm] (5 s .. 30 s after the operator's own motion ends / the gust ends)",
          rows, scenarios, variants,
          lambda r: f"{float(r['residual_sway_fixed_window_m']) * 1000:.0f}")
    table("Transfer time [s] (goal: <= move time 19.33 s + 0.5 T)", rows, scenarios, variants,
          lambda r: f"{float(r['transfer_time_s']):.2f}")
    table("Final position error [mm] (trolley minus the operator's own end position)",
          rows, scenarios, variants,
          lambda r: f"{float(r['final_position_error_m']) * 1000:.0f}")


if __name__ == "__main__":
    main()
