#!/usr/bin/python3
"""Figures of a wtsim campaign: reads DIR/summary.json and the runs' telemetry, writes PNGs to
DIR/figures/. Uses Debian's python3-matplotlib (Agg backend, no display).

  plot_campaign.py DIR

For every group of wind runs: per multiple, the acceleration and the speed of each strategy
beside the real turbine (the paper's Figs. 9-12), and the wind (Fig. 5). For every group of
torque_sine runs: the acceleration deviation against the multiple per strategy (Fig. 4). When
runs have tuning (compensation.design, an identification window): the deviation of each design
over the matched design's, against the plant's lambda0, a panel per plant k0 (groups with tuning
get no time plots: their runs differ in the plant, not only in the strategy and the multiple).
For every group of real-time runs (wtsim campaign --realtime): each run's speed and acceleration
beside the offline bench's prediction (GROUP_prediction.png). When the runs' turbine has
published steady states, or the runs span three wind speeds or more: the power curve, rotor
speed and pitch against wind speed, the published points beside them (power_curve.png).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

WINDOW_S = (100.0, 160.0)  # the stretch of the turbulent runs shown in time plots
ZOOM_S = (120.0, 124.0)  # and close up, where runs differ in their preview


TEXT_COLUMNS = {"fault"}  # the latched fault's name; every other column is a number


def read_telemetry(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {k: [r[k] if k in TEXT_COLUMNS else float(r[k]) for r in rows] for k in rows[0].keys()}


def window(t, *series, span=WINDOW_S):
    lo, hi = span
    if not t or t[-1] < hi:
        lo, hi = (t[0] if t else 0.0), (t[-1] if t else 0.0)
    idx = [i for i, x in enumerate(t) if lo <= x <= hi]
    return [[s[i] for i in idx] for s in (t,) + series]


def save(fig, out, name, rect=(0, 0, 1, 1)):
    path = os.path.join(out, name)
    fig.tight_layout(rect=rect)
    fig.savefig(path + ".tmp.png", dpi=110)
    os.replace(path + ".tmp.png", path)
    plt.close(fig)


def run_label(r):
    preview = r["metrics"].get("preview", "none")
    return r["strategy"] + ("" if preview == "none" else f", preview {preview}")


def plot_wind_group(group, runs, root, out):
    by_m = {}
    for r in runs:
        by_m.setdefault(r["multiple"], []).append(r)
    first = None
    for m, rs in sorted(by_m.items()):
        rs = [r for r in rs if r["metrics"]["stable"]]
        if not rs:
            continue
        # A run's label: its strategy, and its preview when it reads the wind ahead (the
        # preview group's runs differ in it alone).
        tel = {run_label(r): read_telemetry(os.path.join(root, r["telemetry"])) for r in rs}
        any_t = next(iter(tel.values()))
        first = first or any_t
        for what, col, ref, unit in (
            ("acceleration", "accel_radps2", "ref_accel_radps2", "rad/s²"),
            ("speed", "speed_radps", "ref_speed_radps", "rad/s"),
        ):
            fig, ax = plt.subplots(figsize=(9, 3.6))
            t, r_ = window(any_t["time_s"], any_t[ref])
            ax.plot(t, r_, color="black", lw=1.6, label="real turbine")
            for s, d in sorted(tel.items()):
                t, y = window(d["time_s"], d[col])
                ax.plot(t, y, lw=0.9, label=f"bench, {s}")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(f"{what} ({unit})")
            ax.set_title(f"{group}: {what} at M = {m:g}")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
            save(fig, out, f"{group}_{what}_M{m:g}.png")
        # With preview, a few seconds close up: the 180 ms by which the bench without preview
        # trails the real turbine, and the bench with preview on it.
        if any(r["metrics"].get("preview", "none") != "none" for r in rs):
            fig, ax = plt.subplots(figsize=(9, 3.6))
            t, r_ = window(any_t["time_s"], any_t["ref_accel_radps2"], span=ZOOM_S)
            ax.plot(t, r_, color="black", lw=1.6, label="real turbine (undelayed)")
            for s, d in sorted(tel.items()):
                t, y = window(d["time_s"], d["accel_radps2"], span=ZOOM_S)
                ax.plot(t, y, lw=1.0, marker=".", ms=3, label=f"bench, {s}")
            ax.set_xlabel("time (s)")
            ax.set_ylabel("acceleration (rad/s²)")
            ax.set_title(f"{group}: acceleration at M = {m:g}, close up")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
            save(fig, out, f"{group}_acceleration_zoom_M{m:g}.png")
    if first:
        fig, ax = plt.subplots(figsize=(9, 3.0))
        ax.plot(first["time_s"], first["wind_mps"], lw=0.8)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("wind speed (m/s)")
        ax.set_title(f"{group}: turbulent wind input")
        ax.grid(alpha=0.3)
        save(fig, out, f"{group}_wind.png")


def plot_sine_group(group, runs, root, out):
    # The deviation component in time, a few multiples per strategy (the paper's Fig. 4).
    shown = [2, 5, 10, 20]
    strategies = sorted({r["strategy"] for r in runs})
    fig, axes = plt.subplots(len(strategies), 1, figsize=(8, 2.6 * len(strategies)), squeeze=False)
    for ax, s in zip(axes[:, 0], strategies):
        for r in sorted(runs, key=lambda r: r["multiple"]):
            if r["strategy"] != s or r["multiple"] not in shown or not r["metrics"]["stable"]:
                continue
            d = read_telemetry(os.path.join(root, r["telemetry"]))
            t = d["time_s"]
            lo = t[-1] - 2.0
            idx = [i for i, x in enumerate(t) if x >= lo]
            ax.plot([t[i] for i in idx],
                    [d["accel_radps2"][i] - d["ref_aligned_accel_radps2"][i] for i in idx],
                    lw=1.0, label=f"M = {r['multiple']:g}")
        ax.set_title(f"{group}: deviation from the delayed real turbine, {s}")
        ax.set_ylabel("a − a_ref (rad/s²)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("time (s)")
    save(fig, out, f"{group}_deviation_time.png")

    fig, ax = plt.subplots(figsize=(7, 4))
    for s in sorted({r["strategy"] for r in runs}):
        pts = sorted(
            (r["multiple"], r["metrics"]["acc_dev_peak"] / max(r["metrics"]["ref_acc_rms"], 1e-300)
             / 2 ** 0.5)
            for r in runs
            # a run with no score (null deviations: it stopped before its metrics window) is left out
            if r["strategy"] == s and r["metrics"]["stable"]
            and r["metrics"]["acc_dev_peak"] is not None
        )
        if pts:
            ax.plot([p[0] for p in pts], [max(p[1], 1e-17) for p in pts], "o-", label=s)
    ax.set_yscale("log")
    ax.set_xlabel("inertia compensation multiple M")
    ax.set_ylabel("deviation amplitude / target amplitude")
    ax.set_title(f"{group}: acceleration deviation under a unit sinusoidal ΔT")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    save(fig, out, f"{group}_deviation_vs_multiple.png")


DESIGNS = ("configured", "identified", "tracking")  # each over "matched"


def deviation(r):
    m = r["metrics"]
    return m["acc_dev_rms_rel"] if m["stable"] else None


def plot_design_ratio(name, runs, out):
    # The runs' design label ("design") and plant are the campaign's (record.cpp), not redone here.
    by_plant = {}
    for r in runs:
        p = r["plant"]
        by_plant.setdefault((p["k0"], p["lambda"], p["inertia_kgm2"]), {}).setdefault(r["design"], r)
    # A ratio needs the matched design's run of the same plant: none, no figure.
    by_plant = {k: v for k, v in by_plant.items() if "matched" in v and len(v) > 1}
    k0s = sorted({k[0] for k in by_plant})
    if not k0s:
        return
    fig, axes = plt.subplots(1, len(k0s), figsize=(2.7 * len(k0s) + 1, 4.2), sharey=True,
                             squeeze=False)
    # Identified and tracking often coincide: told apart by marker and line.
    style = {"configured": dict(color="tab:red", marker="o", ms=6, ls="-"),
             "identified": dict(color="tab:blue", marker="o", ms=8, ls="-", mfc="none", mew=1.5),
             "tracking": dict(color="tab:green", marker="s", ms=4, ls="--")}
    for ax, k0 in zip(axes[0], k0s):
        for n, d in enumerate(DESIGNS):
            pts, lost = [], []
            for (k, lam, _j), rs in sorted(by_plant.items()):
                if k != k0 or d not in rs:
                    continue
                ref = deviation(rs["matched"]) if "matched" in rs else None
                v = deviation(rs[d])
                if v is not None and ref:
                    pts.append((lam, v / ref))
                elif v is None:
                    lost.append(lam)
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], label=d, **style[d])
            if lost:  # no score (tripped or diverged): a row of crosses at the top, one per design
                ax.plot(lost, [0.96 - 0.06 * n] * len(lost), "x", color=style[d]["color"], ms=7,
                        mew=2, ls="none", transform=ax.get_xaxis_transform(),
                        label=f"{d}: no score (tripped)")
        ax.axhline(1.0, color="black", lw=1.0)
        ax.axhline(1.2, color="gray", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_xlim(0.0, 1.0)
        ax.set_title(f"plant k0 = {k0}")
        ax.set_xlabel("plant λ0")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("acc. dev. RMS / matched design's")
    handles = {}
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=min(len(handles), 3),
               fontsize=8)
    fig.suptitle(f"{name}: deviation over the matched design (1: matched; dashed: 1.2×)")
    save(fig, out, f"{name}_deviation_ratio.png", rect=(0, 0.14, 1, 0.95))


def plot_prediction_group(group, runs, root, out):
    """Real-time runs: each run's speed and acceleration beside the offline bench's prediction
    for the same scenario (predicted.csv next to its telemetry), a column per run."""
    runs = [r for r in runs if r.get("realtime")]
    if not runs:
        return
    fig, axes = plt.subplots(2, len(runs), figsize=(4.2 * len(runs), 6), squeeze=False)
    for i, r in enumerate(runs):
        real = read_telemetry(os.path.join(root, r["telemetry"]))
        pred = read_telemetry(os.path.join(root, os.path.dirname(r["telemetry"]), "predicted.csv"))
        for row, (key, label) in enumerate((("speed_radps", "speed (rad/s)"),
                                            ("accel_radps2", "acceleration (rad/s²)"))):
            ax = axes[row][i]
            ax.plot(pred["time_s"], pred[key], color="0.6", lw=1.6, label="offline prediction")
            ax.plot(real["time_s"], real[key], color="tab:blue", lw=0.9, label="real-time run")
            if key == "speed_radps":
                rt = r["realtime"]
                p = rt.get("prediction_rms_radps")
                what = (f"prediction error RMS {p:.3g} rad/s" if p is not None
                        else f"no prediction: {rt.get('prediction_missing', '')}")
                ax.set_title(f"{r['id']}\n{what}", fontsize=8)
            ax.set_ylabel(label)
            ax.set_xlabel("t (s)")
            ax.grid(alpha=0.3)
        if i == 0:
            axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{group}: the real-time runs beside the offline bench's prediction")
    save(fig, out, f"{group}_prediction.png", rect=(0, 0, 1, 0.95))


def plot_power_curve(name, runs, out):
    """The emulated turbine's means over each run's metrics window against its mean wind: the
    electrical power, the rotor speed and the pitch (POWER_CURVE.png). A group of runs at three
    or more wind speeds is a line, other runs are markers per strategy; the turbine file's
    published steady states are drawn beside them."""
    panels = (("power_kw", "electrical power (kW)"), ("rotor_rpm", "rotor speed (rpm)"),
              ("pitch_deg", "pitch (deg)"))
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.5, 9), sharex=True)
    groups = {}
    for r in runs:
        groups.setdefault(r["group"], []).append(r)
    for g, members in groups.items():
        winds = {round(r["metrics"]["turbine"]["wind_mps"], 6) for r in members}
        sweep = len(winds) >= 3 and len(winds) == len(members)
        by_strategy = {}
        for r in members:
            by_strategy.setdefault(r["strategy"], []).append(r)
        for strategy, rs in by_strategy.items():
            rs = sorted(rs, key=lambda r: r["metrics"]["turbine"]["wind_mps"])
            x = [r["metrics"]["turbine"]["wind_mps"] for r in rs]
            for ax, (key, _) in zip(axes, panels):
                y = [r["metrics"]["turbine"][key] for r in rs]
                label = f"{g} ({strategy})"
                if sweep:
                    ax.plot(x, y, "-o", ms=3, lw=1.2, label=label)
                else:
                    ax.plot(x, y, "s", ms=5, mfc="none", label=label)
    published = next((r["published"] for r in runs if r.get("published")), None)
    if published:
        states = published["steady_states"]
        for ax, (key, _) in zip(axes, panels):
            ax.plot([p["wind_mps"] for p in states], [p[key] for p in states], "kx", ms=9,
                    mew=2, label=published["source"])
    for ax, (_, ylabel) in zip(axes, panels):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel("mean wind over the metrics window (m/s)")
    fig.suptitle(f"{name}: the emulated turbine against wind speed")
    save(fig, out, "power_curve.png", rect=(0, 0, 1, 0.96))


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: plot_campaign.py CAMPAIGN_OUTPUT_DIR")
    root = sys.argv[1]
    with open(os.path.join(root, "summary.json")) as f:
        summary = json.load(f)
    out = os.path.join(root, "figures")
    os.makedirs(out, exist_ok=True)
    groups = {}
    for r in summary["runs"]:
        groups.setdefault(r["group"], []).append(r)
    turbine = [r for r in summary["runs"]
               if r["metrics"].get("turbine") and r["metrics"]["stable"]]
    if turbine and (any(r.get("published") for r in turbine) or
                    len({r["metrics"]["turbine"]["wind_mps"] for r in turbine}) >= 3):
        plot_power_curve(summary["campaign"], turbine, out)
    tuned = [r for r in summary["runs"] if r["metrics"].get("tuning") and r.get("plant")]
    if tuned:
        plot_design_ratio(summary["campaign"], tuned, out)
    for g, runs in groups.items():
        plot_prediction_group(g, runs, root, out)
        # Real-time runs have the prediction figure (their telemetry has no reference columns);
        # runs with tuning the design ratio.
        if any(r.get("realtime") or r["metrics"].get("tuning") for r in runs):
            continue
        if all(r["input"] == "torque_sine" for r in runs):
            plot_sine_group(g, runs, root, out)
        elif any(r["metrics"]["stable"] for r in runs):
            plot_wind_group(g, [r for r in runs if r["input"] == "wind"], root, out)


if __name__ == "__main__":
    main()
